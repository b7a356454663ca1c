"""The select kind: candidate policies in, the chosen pair and every score out, over HTTP."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from synergy_store.settings import Settings

from .conftest import wait_for


def _train(client: TestClient, plane: str, seed: int) -> dict[str, Any]:
    body = {"kind": "train", "params": {"preset": "smoke", "total_steps": 1600, "n_envs": 16, "seed": seed, "torch_threads": 1, "task": {"target_set": plane}}}
    job = wait_for(client, client.post("/jobs", json=body).json()["id"], timeout=300)
    assert job["status"] == "succeeded", job
    return job


def _small(horizontal: list[str], sagittal: list[str], **kw: Any) -> dict[str, Any]:
    return {"kind": "select", "params": {"horizontal": horizontal, "sagittal": sagittal, "validation_sets": ["lower"], "cell": [1, 1], "cma": {"generations": 3, "repeats": 1}, **kw}}


def _select_here(settings: Settings, params: dict[str, Any], policy_ids: dict[str, list[str]]) -> dict[str, Any]:
    """``select_pair`` in this process on the same policies, as ``synergy select`` runs it."""
    from synergy_core.params import SelectParams
    from synergy_core.selection import prepare_candidate, select_pair
    from synergy_store import outputs
    from synergy_store.db import session_scope
    from synergy_store.models import Policy
    from synergy_worker.steps import policy_handle

    with session_scope(settings.database_url) as s:
        rows = {plane: [outputs.resolve(s, Policy, i) for i in ids] for plane, ids in policy_ids.items()}
        found = {plane: [prepare_candidate(str(r.id), policy_handle(r), {"policy_id": str(r.id), "steps": r.steps}) for r in rs] for plane, rs in rows.items()}
    return select_pair(found["horizontal"], found["sagittal"], SelectParams.model_validate(params)).record()


def test_a_select_job_scores_candidates_named_by_policy_or_train_job_and_stores_the_choice(client: TestClient, celery_worker: Any, settings: Settings) -> None:
    """Its candidates are extract jobs and its validation searches a generalize job per pair
    and set; the record is, the wall time apart, the one the rounds give batched in one
    process."""
    h = [_train(client, "horizontal", seed) for seed in (0, 1)]
    s = _train(client, "sagittal", 2)
    policy_ids = [next(o["id"] for o in j["outputs"] if o["type"] == "policy") for j in h]
    # One candidate by its policy id, one by the train job that made it.
    request = _small([policy_ids[0], h[1]["id"]], [s["id"]])
    job = wait_for(client, client.post("/jobs", json=request).json()["id"], timeout=300)
    assert job["status"] == "succeeded", job
    (out,) = [o for o in job["outputs"] if o["type"] == "selection"]
    body = client.get(out["url"]).json()
    kinds = sorted((c["role"].split(":")[0], c["kind"]) for c in job["children"])
    assert kinds.count(("candidate", "extract")) == 3 and kinds.count(("pair", "generalize")) == len(body["pairs"])  # one validation set
    here = _select_here(settings, request["params"], {"horizontal": policy_ids, "sagittal": [next(o["id"] for o in s["outputs"] if o["type"] == "policy")]})
    assert {k: v for k, v in body.items() if k in here and k != "search_wall_s"} == {k: v for k, v in here.items() if k != "search_wall_s"}
    assert {c["policy_id"] for c in body["candidates"] if c["plane"] == "horizontal"} == set(policy_ids)
    best = min(body["pairs"], key=lambda p: p["score_cm"])
    assert body["chosen"] == {"horizontal": best["horizontal"], "sagittal": best["sagittal"]}
    assert body["rule"]["validation_sets"] == ["lower"] and body["searches"] > 0


def test_a_select_job_refuses_a_test_set_and_a_policy_of_the_wrong_plane(client: TestClient, celery_worker: Any) -> None:
    r = client.post("/jobs", json=_small(["x"], ["y"], validation_sets=["frontal"]))
    assert r.status_code == 422 and "validation_sets" in r.text
    h = _train(client, "horizontal", 0)
    job = wait_for(client, client.post("/jobs", json=_small([h["id"]], [h["id"]])).json()["id"], timeout=300)
    assert job["status"] == "failed" and "trained on the horizontal targets, not the sagittal ones" in (job["error"] or ""), job


ROLLOUT = 6400  # one PPO update of the smoke recipe


def test_a_train_job_with_snapshots_stores_its_weights_along_the_run_beside_its_result(client: TestClient, celery_worker: Any) -> None:
    body = {"kind": "train", "params": {"preset": "smoke", "total_steps": 2 * ROLLOUT, "snapshot_every": ROLLOUT, "seed": 3, "torch_threads": 1}}
    job = wait_for(client, client.post("/jobs", json=body).json()["id"], timeout=300)
    assert job["status"] == "succeeded", job
    policies = [client.get(o["url"]).json() for o in job["outputs"] if o["type"] == "policy"]
    assert [(p["snapshot_steps"], p["steps"]) for p in policies] == [(0, 2 * ROLLOUT), (ROLLOUT, ROLLOUT)]
    assert policies[1]["learning_curve"] == policies[0]["learning_curve"][:1]
    # The job's id names its result, as before snapshots existed.
    ev = wait_for(client, client.post("/jobs", json={"kind": "evaluate", "params": {"policy": job["id"]}}).json()["id"], timeout=120)
    assert client.get(ev["outputs"][0]["url"]).json()["policy_id"] == policies[0]["id"]
    assert client.get(policies[1]["download_url"]).content[:2] == b"PK"


def test_an_experiment_with_candidates_trains_each_as_a_child_and_chooses_per_arm(client: TestClient, celery_worker: Any) -> None:
    params = {"preset": "smoke", "candidates": 2, "checkpoint_every": ROLLOUT, "train_steps": 2 * ROLLOUT, "generations": 3, "sweep_sets": ["frontal"], "grid_max": 1}
    job = wait_for(client, client.post("/jobs", json={"kind": "experiment", "params": params}).json()["id"], timeout=600)
    assert job["status"] == "succeeded", job["error"]
    roles = [c["role"] for c in job["children"]]
    assert {"candidate:horizontal:0", "candidate:horizontal:1", "candidate:sagittal:0", "candidate:sagittal:1", "select:original"} <= set(roles)
    assert "train:horizontal" not in roles
    exp = client.get(next(o["url"] for o in job["outputs"] if o["type"] == "experiment")).json()
    sel = client.get(f"/selections/{exp['meta']['selections']['original']}").json()
    assert len([c for c in sel["candidates"] if c["plane"] == "horizontal"]) == 4  # 2 runs x (a snapshot half-way, the result)
    assert {c["steps"] for c in sel["candidates"]} == {ROLLOUT, 2 * ROLLOUT}
    assert exp["meta"]["policies"] == sel["chosen"]  # the experiment analysed the chosen pair
    assert sel["rule"]["validation_sets"] == ["lower", "tilted"] and sel["rule"]["cell"] == [1, 1]
