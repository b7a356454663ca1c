"""Admission control: every job is priced in simulated control steps (children included)
before it is accepted; over SYNERGY_MAX_JOB_COST it is 422 naming the cost, the limit and
the fields to lower; each API key holds at most SYNERGY_MAX_ACTIVE_JOBS_PER_KEY unfinished
jobs (429 + Retry-After); idempotency keys are per API key."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from synergy_core import cost
from synergy_core.params import ExperimentParams, GeneralizeParams, SweepParams, TrainParams
from synergy_store import keys, migrate
from synergy_store.db import dispose_all, session_scope
from synergy_store.settings import Settings

from .conftest import make_settings

PAPER = {"kind": "experiment", "params": {"preset": "paper"}}


def test_the_default_limit_admits_the_paper_preset_and_refuses_ten_times_its_search(client: TestClient) -> None:
    assert client.post("/jobs", json=PAPER).status_code == 202
    r = client.post("/jobs", json={"kind": "experiment", "params": {"preset": "paper", "generations": 5000}})
    assert r.status_code == 422, r.text
    msg = r.json()["message"]
    limit = Settings().max_job_cost
    assert f"{limit:,}" in msg and "SYNERGY_MAX_JOB_COST" in msg and "params.generations" in msg and "params.repeats" in msg
    ctx = r.json()["detail"][0]["ctx"]
    assert ctx["cost"] > ctx["limit"] == limit and f"{ctx['cost']:,}" in msg
    assert len(client.get("/jobs").json()["items"]) == 1  # nothing stored for the refused one


@pytest.fixture
def small(tmp_path: Path, celery_app: object) -> Iterator[TestClient]:
    from synergy_api.main import create_app

    s = make_settings(tmp_path / "small", max_job_cost=1_000_000)
    migrate.upgrade(s.database_url)
    with TestClient(create_app(s, celery=celery_app), base_url="http://127.0.0.1") as c:
        yield c


def test_a_job_over_the_cost_limit_gets_422_naming_cost_limit_and_fields(small: TestClient) -> None:
    assert small.post("/jobs", json={"kind": "train", "params": {"preset": "smoke"}}).status_code == 202  # 320 000 steps
    r = small.post("/jobs", json={"kind": "train", "params": {"preset": "smoke", "total_steps": 2_000_000}})
    assert r.status_code == 422
    msg = r.json()["message"]
    assert "2,000,000 simulated control steps" in msg and "1,000,000" in msg and "params.total_steps" in msg
    r = small.post("/jobs", json={"kind": "generalize", "params": {"repertories": [{"source": "x", "n_synergies": 8}], "cma": {"generations": 500}}})
    assert r.status_code == 422 and "params.cma.generations" in r.json()["message"]  # priced before its references are looked up


def test_a_job_over_the_memory_limit_gets_422_naming_its_need_the_limit_and_fields(tmp_path: Path, celery_app: object) -> None:
    from synergy_api.main import create_app

    s = make_settings(tmp_path / "tight", max_job_memory=555 * 2**20)
    migrate.upgrade(s.database_url)
    with TestClient(create_app(s, celery=celery_app), base_url="http://127.0.0.1") as c:
        assert c.post("/jobs", json={"kind": "train", "params": {"preset": "smoke"}}).status_code == 202  # about 551 MiB: admitted
        r = c.post("/jobs", json={"kind": "train", "params": {"preset": "smoke", "n_envs": 256}})
        assert r.status_code == 422, r.text
        msg, ctx = r.json()["message"], r.json()["detail"][0]["ctx"]
        assert "SYNERGY_MAX_JOB_MEMORY" in msg and "555 MiB" in msg and "params.n_envs" in msg
        assert ctx["peak_bytes"] > ctx["limit"] == 555 * 2**20
        r = c.post("/jobs", json={"kind": "generalize", "params": {"repertories": [{"source": "x", "n_synergies": 2}], "cma": {"repeats": 10},
                                                                   "task": {"n_directions": 32}}})
        assert r.status_code == 422 and "params.cma.repeats" in r.json()["message"]  # 320 searches at once
        assert len(c.get("/jobs").json()["items"]) == 1
    dispose_all()


def test_memory_estimates_bound_the_measured_peaks_and_the_paper_preset_fits_the_default() -> None:
    mib = 2**20
    measured = {  # peak RSS (MiB) with /usr/bin/time, docs/service.md
        "smoke": (cost.train_peak_bytes("smoke", None), 504_000 / 1024), "paper": (cost.train_peak_bytes("paper", None), 609_216 / 1024),
        "quick_256": (cost.train_peak_bytes("quick", 256), 591_044 / 1024), "sweep": (cost.search_peak_bytes(256), 497_820 / 1024),
    }
    for name, (estimate, peak) in measured.items():
        assert peak * mib <= estimate <= 1.3 * peak * mib, name
    paper = cost.experiment_cost(ExperimentParams(preset="paper"))
    assert paper.peak_bytes < Settings().max_job_memory


def test_sweep_grids_have_unique_values(client: TestClient) -> None:
    r = client.post("/jobs", json={"kind": "sweep", "params": {"sources": ["a", "b"], "lh_values": [1, 1, 2], "ls_values": [0, 1]}})
    assert r.status_code == 422 and "lh_values" in r.json()["message"] and "unique" in r.json()["message"]


def test_costs_follow_the_params_and_the_experiment_plan() -> None:
    from synergy_core.experiment.plan import plan_experiment
    from synergy_core.ppo_presets import PPO_PRESETS as PRESETS

    assert cost.TRAIN_PRESET_STEPS == {k: v["total_steps"] for k, v in PRESETS.items()}
    assert cost.TRAIN_PRESET_BATCH == {k: (v["n_envs"], v["batch_size"]) for k, v in PRESETS.items()}
    assert cost.train_cost(TrainParams(total_steps=5000)).steps == 5000
    g = GeneralizeParams.model_validate({"repertories": [{"source": "a", "n_synergies": 5}, {"source": "b", "n_synergies": 4}],
                                         "cma": {"generations": 10, "repeats": 2}})
    assert cost.generalize_cost(g).steps == 2 * 8 * (4 + 6) * 10 * 100  # repeats x targets x popsize(9) x generations x T
    sw = SweepParams(sources=["a", "b"], lh_values=[0, 1], ls_values=[0, 2])
    assert cost.sweep_cost(sw).steps == sum(cost.search_steps(n, sw.task, sw.cma) for n in (2, 1, 3))
    for preset in ("smoke", "demo", "fast", "paper"):
        p = ExperimentParams(preset=preset, shipped_policies=False, arm_transfer=preset != "smoke")
        plan = plan_experiment(p)
        policies = len(plan.train)
        expected = sum(cost.train_cost(tp).steps for tp in plan.train.values())
        expected += 2 * (4 * 8 + 32) * 100 + policies * 8 * 100  # evaluations and extraction rollouts
        expected += sum(cost.sweep_cost(plan.sweep_params(ts)).steps for ts in plan.sweep_sets)
        if plan.arm_transfer:
            expected += sum(cost.generalize_cost(plan.transfer_params(arm)).steps for arm in ("shorter", "longer"))
        expected += cost.generalize_cost(plan.progress_params()).steps
        assert cost.experiment_cost(p).steps == expected, preset


@pytest.fixture
def keyed(tmp_path: Path, celery_app: object) -> Iterator[tuple[TestClient, Settings]]:
    from synergy_api.main import create_app

    s = make_settings(tmp_path / "keyed", auth="required", max_active_jobs_per_key=2)
    migrate.upgrade(s.database_url)
    with TestClient(create_app(s, celery=celery_app)) as c:
        yield c, s
    dispose_all()


def _key(s: Settings, *scopes: str) -> dict[str, str]:
    with session_scope(s.database_url) as db:
        return {"Authorization": f"Bearer {keys.create_key(db, scopes)[1]}"}


def test_each_key_has_a_cap_on_active_jobs_then_429_with_retry_after(keyed: tuple[TestClient, Settings]) -> None:
    c, s = keyed
    a, b = _key(s, "read", "submit"), _key(s, "read", "submit")
    smoke = {"kind": "train", "params": {"preset": "smoke"}}
    first = c.post("/jobs", json=smoke, headers={**a, "Idempotency-Key": "one"}).json()["id"]
    assert c.post("/jobs", json=smoke, headers=a).status_code == 202
    r = c.post("/jobs", json=smoke, headers=a)
    assert r.status_code == 429 and r.headers["retry-after"].isdigit() and "SYNERGY_MAX_ACTIVE_JOBS_PER_KEY=2" in r.json()["message"]
    assert c.post("/jobs", json=smoke, headers={**a, "Idempotency-Key": "one"}).json()["id"] == first  # a replay is not a new job
    assert c.post("/jobs", json=smoke, headers=b).status_code == 202  # another key has its own cap
    assert c.post(f"/jobs/{first}/cancel", headers=a).status_code == 202
    assert c.post("/jobs", json=smoke, headers=a).status_code == 202


def test_idempotency_keys_are_per_api_key(keyed: tuple[TestClient, Settings]) -> None:
    c, s = keyed
    a, b = _key(s, "read", "submit"), _key(s, "read", "submit")
    smoke = {"kind": "train", "params": {"preset": "smoke"}}
    ja = c.post("/jobs", json=smoke, headers={**a, "Idempotency-Key": "shared"}).json()["id"]
    jb = c.post("/jobs", json=smoke, headers={**b, "Idempotency-Key": "shared"})
    assert jb.status_code == 202 and jb.json()["id"] != ja and "idempotent-replayed" not in jb.headers
    long = "k" * 255
    assert c.post("/jobs", json=smoke, headers={**b, "Idempotency-Key": long}).json()["id"] == \
        c.post("/jobs", json=smoke, headers={**b, "Idempotency-Key": long}).json()["id"]


def test_a_submit_key_cancels_only_its_own_jobs_and_admin_any(keyed: tuple[TestClient, Settings]) -> None:
    c, s = keyed
    mine, theirs, admin = _key(s, "read", "submit"), _key(s, "read", "submit"), _key(s, "admin")
    smoke = {"kind": "train", "params": {"preset": "smoke"}}
    a, b = (c.post("/jobs", json=smoke, headers=h).json()["id"] for h in (mine, theirs))
    r = c.post(f"/jobs/{b}/cancel", headers=mine)
    assert r.status_code == 403 and "another API key" in r.json()["message"]
    assert c.get(f"/jobs/{b}", headers=mine).json()["status"] == "queued"
    assert c.post(f"/jobs/{a}/cancel", headers=mine).json()["status"] == "cancelled"
    assert c.post(f"/jobs/{b}/cancel", headers=admin).json()["status"] == "cancelled"
