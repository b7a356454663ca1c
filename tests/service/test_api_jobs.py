"""/jobs over HTTP without a worker: submission, validation, idempotency, listing,
ETag and long-poll, cancel, and the errors every endpoint gives for bad input."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
import uuid

import pytest
from fastapi.testclient import TestClient

from synergy_store import jobs
from synergy_store.db import session_scope
from synergy_store.settings import Settings

SMOKE = {"kind": "experiment", "params": {"preset": "smoke"}}


def test_submit_answers_202_with_location_and_the_job(client: TestClient) -> None:
    r = client.post("/jobs", json=SMOKE)
    assert r.status_code == 202
    job = r.json()
    assert r.headers["location"] == f"/jobs/{job['id']}" == job["url"]
    assert job["status"] == "queued" and job["progress"] == 0.0 and job["kind"] == "experiment"
    assert job["params"]["preset"] == "smoke" and job["children"] == [] and job["outputs"] == []


def test_submit_enqueues_only_the_job_id(client: TestClient, celery_app) -> None:
    sent = []
    orig = celery_app.send_task
    celery_app.send_task = lambda name, args=None, **kw: sent.append((name, args, kw.get("queue")))  # type: ignore[method-assign]
    try:
        jid = client.post("/jobs", json={"kind": "train", "params": {"preset": "smoke"}}).json()["id"]
        client.post("/jobs", json=SMOKE)
    finally:
        celery_app.send_task = orig  # type: ignore[method-assign]
    assert sent[0] == ("synergy.run_job", [jid], "train")
    assert sent[1][2] == "compute"


def test_idempotency_key_same_body_same_job_other_body_409(client: TestClient) -> None:
    a = client.post("/jobs", json=SMOKE, headers={"Idempotency-Key": "k-1"})
    b = client.post("/jobs", json=SMOKE, headers={"Idempotency-Key": "k-1"})
    assert a.status_code == b.status_code == 202 and a.json()["id"] == b.json()["id"]
    assert b.headers.get("idempotent-replayed") == "true"
    c = client.post("/jobs", json={"kind": "experiment", "params": {"preset": "fast"}}, headers={"Idempotency-Key": "k-1"})
    assert c.status_code == 409 and "Idempotency-Key" in c.json()["message"]
    assert len(client.get("/jobs").json()["items"]) == 1


@pytest.mark.parametrize(
    ("body", "field", "bound"),
    [
        ({"kind": "train", "params": {"total_steps": 10**12}}, "total_steps", "50000000"),
        ({"kind": "train", "params": {"total_steps": 1}}, "total_steps", "1000"),
        ({"kind": "train", "params": {"n_envs": 0}}, "n_envs", "1"),
        ({"kind": "experiment", "params": {"generations": 100000}}, "generations", "5000"),
        ({"kind": "experiment", "params": {"grid_max": 99}}, "grid_max", ""),
        ({"kind": "experiment", "params": {"repeats": 11}}, "repeats", "10"),
        ({"kind": "experiment", "params": {"preset": "huge"}}, "preset", "smoke"),
        ({"kind": "sweep", "params": {"sources": ["a"]}}, "sources", "2"),
        ({"kind": "generalize", "params": {"repertories": []}}, "repertories", "1"),
        ({"kind": "train", "params": {"task": {"targets": [[9, 9, 9]]}}}, "targets", "2"),
        ({"kind": "train", "params": {"bogus": 1}}, "bogus", ""),
        ({"kind": "evaluate", "params": {}}, "policy", ""),
    ],
)
def test_out_of_bounds_is_422_naming_field_and_bound(client: TestClient, body: dict, field: str, bound: str) -> None:
    r = client.post("/jobs", json=body)
    assert r.status_code == 422, r.text
    msg = r.json()["message"]
    assert field in msg and bound in msg, msg
    assert isinstance(r.json()["detail"], list)


@pytest.mark.parametrize(
    "body",
    [{}, {"kind": "nope"}, {"kind": "train", "params": "x"}, [], "text", {"kind": None}, {"kind": "train", "params": {"seed": -1}}, {"kind": "train", "extra": 1}],
)
def test_malformed_bodies_are_422(client: TestClient, body: object) -> None:
    r = client.post("/jobs", json=body)
    assert r.status_code == 422 and r.json()["message"]


def test_non_json_body_is_422(client: TestClient) -> None:
    r = client.post("/jobs", content=b"\xff\x00not json", headers={"content-type": "application/json"})
    assert r.status_code == 422


def test_oversized_body_is_413(client: TestClient) -> None:
    r = client.post("/jobs", content=b"{" + b" " * 2_000_000 + b"}", headers={"content-type": "application/json"})
    assert r.status_code == 413


def test_unknown_references_are_404_naming_the_field(client: TestClient) -> None:
    for body, field in [
        ({"kind": "evaluate", "params": {"policy": "nope"}}, "policy"),
        ({"kind": "extract", "params": {"policy": str(uuid.uuid4())}}, "policy"),
        ({"kind": "generalize", "params": {"repertories": [{"source": str(uuid.uuid4()), "n_synergies": 2}]}}, "repertories.0.source"),
        ({"kind": "sweep", "params": {"sources": [str(uuid.uuid4()), str(uuid.uuid4())]}}, "sources.0"),
        ({"kind": "experiment", "params": {"horizontal_policy": "x"}}, "horizontal_policy"),
    ]:
        r = client.post("/jobs", json=body)
        assert r.status_code == 404 and field in r.json()["message"], r.text


def test_asking_more_synergies_than_a_set_holds_is_422_naming_the_field(client: TestClient, settings: Settings) -> None:
    from .fakes import add_synergy_set

    with session_scope(settings.database_url) as s:
        a, b = (str(add_synergy_set(s, seed=i, max_l=3)) for i in range(2))
    for body, field, bound in [
        ({"kind": "generalize", "params": {"repertories": [{"source": a, "n_synergies": 2}, {"source": b, "n_synergies": 4}]}},
         "repertories.1.n_synergies", "must be at most 3"),
        ({"kind": "sweep", "params": {"sources": [a, b], "lh_values": [0, 4], "ls_values": [0, 1]}}, "lh_values", "values must be at most 3"),
        ({"kind": "sweep", "params": {"sources": [a, b], "lh_values": [0, 1], "ls_values": [5]}}, "ls_values", "values must be at most 3"),
    ]:
        r = client.post("/jobs", json=body)
        assert r.status_code == 422 and field in r.json()["message"] and bound in r.json()["message"], r.text
    ok = client.post("/jobs", json={"kind": "sweep", "params": {"sources": [a, b], "lh_values": [0, 3], "ls_values": [0, 3]}})
    assert ok.status_code == 202, ok.text


def test_list_filters_newest_first_and_cursor(client: TestClient) -> None:
    ids = [client.post("/jobs", json={"kind": "train", "params": {"seed": i}}).json()["id"] for i in range(5)]
    client.post("/jobs", json=SMOKE)
    page = client.get("/jobs", params={"kind": "train", "limit": 2}).json()
    assert [j["id"] for j in page["items"]] == ids[::-1][:2]
    got = [j["id"] for j in page["items"]]
    while page["next_cursor"]:
        page = client.get("/jobs", params={"kind": "train", "limit": 2, "cursor": page["next_cursor"]}).json()
        got += [j["id"] for j in page["items"]]
    assert got == ids[::-1]
    assert len(client.get("/jobs", params={"status": "queued"}).json()["items"]) == 6
    assert client.get("/jobs", params={"status": "running"}).json()["items"] == []


@pytest.mark.parametrize(
    "params",
    [{"status": "bogus"}, {"kind": "bogus"}, {"limit": 0}, {"limit": 1000}, {"limit": "x"}, {"cursor": "garbage"}, {"cursor": "x" * 300}],
)
def test_list_bad_queries_are_422(client: TestClient, params: dict) -> None:
    assert client.get("/jobs", params=params).status_code == 422


def test_etag_304_and_change(client: TestClient, settings: Settings) -> None:
    jid = client.post("/jobs", json=SMOKE).json()["id"]
    r = client.get(f"/jobs/{jid}")
    tag = r.headers["etag"]
    assert client.get(f"/jobs/{jid}", headers={"If-None-Match": tag}).status_code == 304
    with session_scope(settings.database_url) as s:
        jobs.claim(s, uuid.UUID(jid), "w", 30)
    r2 = client.get(f"/jobs/{jid}", headers={"If-None-Match": tag})
    assert r2.status_code == 200 and r2.json()["status"] == "running" and r2.headers["etag"] != tag


def test_long_poll_returns_on_change_and_is_bounded(client: TestClient, settings: Settings) -> None:
    jid = client.post("/jobs", json=SMOKE).json()["id"]
    tag = client.get(f"/jobs/{jid}").headers["etag"]
    t0 = time.monotonic()
    assert client.get(f"/jobs/{jid}", params={"wait": 0.6}, headers={"If-None-Match": tag}).status_code == 304
    assert 0.5 < time.monotonic() - t0 < 3

    def later() -> None:
        time.sleep(0.5)
        with session_scope(settings.database_url) as s:
            jobs.claim(s, uuid.UUID(jid), "w", 30)

    threading.Thread(target=later).start()
    t0 = time.monotonic()
    r = client.get(f"/jobs/{jid}", params={"wait": 10}, headers={"If-None-Match": tag})
    assert r.status_code == 200 and r.json()["status"] == "running" and time.monotonic() - t0 < 5
    assert client.get(f"/jobs/{jid}", params={"wait": 31}).status_code == 422
    assert client.get(f"/jobs/{jid}", params={"wait": -1}).status_code == 422


def test_cancel_queued_then_again_is_409(client: TestClient) -> None:
    jid = client.post("/jobs", json=SMOKE).json()["id"]
    r = client.post(f"/jobs/{jid}/cancel")
    assert r.status_code == 202 and r.json()["status"] == "cancelled"
    r = client.post(f"/jobs/{jid}/cancel")
    assert r.status_code == 409 and "already cancelled" in r.json()["message"]


def test_cancel_running_is_cooperative_and_repeatable(client: TestClient, settings: Settings) -> None:
    jid = client.post("/jobs", json=SMOKE).json()["id"]
    with session_scope(settings.database_url) as s:
        jobs.claim(s, uuid.UUID(jid), "w", 30)
    for _ in range(2):
        r = client.post(f"/jobs/{jid}/cancel")
        assert r.status_code == 202 and r.json()["status"] == "running" and r.json()["cancel_requested"]


BAD_IDS = ["not-a-uuid", "1234", "%20", "00000000-0000-0000-0000-00000000000g"]
GET_ROUTES = ["/jobs/{}", "/policies/{}", "/policies/{}/download", "/evaluations/{}", "/synergies/{}", "/generalizations/{}", "/sweeps/{}", "/experiments/{}", "/experiments/{}/figures", "/experiments/{}/figures/table3", "/sweeps/{}/figures/error_map", "/policies/{}/figures/learning_curve", "/synergies/{}/figures/r2_curve", "/generalizations/{}/figures", "/evaluations/{}/figures"]


@pytest.mark.parametrize("route", GET_ROUTES)
def test_unknown_ids_are_404_and_malformed_ids_422(client: TestClient, route: str) -> None:
    r = client.get(route.format(uuid.uuid4()))
    assert r.status_code == 404 and "no " in r.json()["message"]
    for bad in BAD_IDS:
        r = client.get(route.format(bad))
        assert r.status_code in (404, 422), (route, bad, r.status_code)
        assert r.status_code < 500


def test_cancel_unknown_and_malformed(client: TestClient) -> None:
    assert client.post(f"/jobs/{uuid.uuid4()}/cancel").status_code == 404
    assert client.post("/jobs/nope/cancel").status_code == 422


def test_health_and_ready(client: TestClient) -> None:
    assert client.get("/healthz").json() == {"status": "ok"}
    r = client.get("/readyz")
    assert r.status_code == 200 and r.json()["checks"] == {"database": "ok", "broker": "ok"}


def test_ready_is_503_when_the_broker_is_down(settings: Settings) -> None:
    from synergy_api.main import create_app

    bad = settings.model_copy(update={"broker_url": "redis://127.0.0.1:1/0"})
    with TestClient(create_app(bad)) as c:
        r = c.get("/readyz")
    assert r.status_code == 503 and r.json()["checks"]["broker"] != "ok" and r.json()["checks"]["database"] == "ok"


def test_openapi_documents_bounds_and_the_smoke_example(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    text = str(spec)
    assert "50000000" in text and "'preset': 'smoke'" in text
    for path in ["/jobs", "/jobs/{job_id}", "/jobs/{job_id}/cancel", "/policies/{policy_id}/download", "/synergies/{synergy_id}", "/experiments/{experiment_id}", "/healthz", "/readyz"]:
        assert path in spec["paths"]


def test_the_api_never_imports_torch_or_mujoco() -> None:
    code = (
        "import sys\n"
        "from fastapi.testclient import TestClient\n"
        "from synergy_api.main import create_app\n"
        "from synergy_store.settings import Settings\n"
        "import tempfile\n"
        "d = tempfile.mkdtemp()\n"
        "from synergy_store import migrate\n"
        "s = Settings(data_dir=d, broker_url='memory://')\n"
        "migrate.upgrade(s.database_url)\n"
        "c = TestClient(create_app(s), base_url='http://127.0.0.1')\n"  # an open API answers loopback Host names only
        "assert c.post('/jobs', json={'kind': 'experiment', 'params': {'preset': 'smoke'}}).status_code == 202\n"
        "c.get('/jobs'); c.get('/openapi.json'); c.get('/readyz')\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('torch', 'mujoco', 'stable_baselines3', 'gymnasium', 'sklearn', 'cma', 'matplotlib', 'synergy_worker')]\n"
        "print(bad)\n"
        "assert not bad, bad\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
