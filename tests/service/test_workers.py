"""Workers the store can see: each worker heartbeats its row, ``GET /workers`` lists the
live ones, ``/readyz`` names a queue nobody serves where the settings ask for workers, and
a job queued where no live worker could take it says so. A real Celery worker (a thread,
in-memory broker) and the real SQLite store; only the beat interval is short."""

from __future__ import annotations

import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from synergy_store import migrate
from synergy_store import workers as store
from synergy_store.db import dispose_all, session_scope
from synergy_store.settings import Settings
from synergy_worker import presence

from .conftest import LOCAL, make_settings, wait_for
from .fakes import add_synergy_set

BEAT = 0.3


@pytest.fixture
def settings(tmp_path: Path) -> Iterator[Settings]:
    s = make_settings(tmp_path, worker_heartbeat_seconds=BEAT)
    migrate.upgrade(s.database_url)
    yield s
    dispose_all()


@pytest.fixture
def beating(settings: Settings, celery_worker: Any) -> Iterator[presence.WorkerBeat]:
    """What ``worker_ready`` starts in `synergy worker` (the test controller sends no signal)."""
    beat = presence.WorkerBeat(settings, presence.presence_of(celery_worker.consumer))
    beat.start_beating()
    yield beat
    beat.stop()


def api(settings: Settings, celery_app: Any, **changes: Any) -> TestClient:
    from synergy_api.main import create_app

    return TestClient(create_app(settings.model_copy(update=changes), celery=celery_app), base_url=LOCAL)


def fake_worker(settings: Settings, name: str, queues: list[str], running: list[uuid.UUID] | None = None) -> store.Presence:
    """A row as another process's worker writes it (its own beat, through the repository)."""
    me = store.Presence(name=name, host="elsewhere", pid=4242, queues=queues, concurrency=2)
    with session_scope(settings.database_url) as s:
        store.beat(s, me, running or [])
    return me


def long_generalize(settings: Settings, generations: int = 400) -> dict[str, Any]:
    with session_scope(settings.database_url) as s:
        src = str(add_synergy_set(s, seed=1, max_l=2))
    return {"kind": "generalize", "params": {"repertories": [{"source": src, "n_synergies": 2}], "cma": {"generations": generations}}}


def test_the_list_shows_a_live_worker_its_queues_and_the_job_it_runs(settings: Settings, client: TestClient, beating: presence.WorkerBeat) -> None:
    listed = client.get("/workers").json()
    assert listed["heartbeat_seconds"] == BEAT
    (me,) = listed["items"]
    assert me["name"] == beating.me.name and me["queues"] == ["compute", "train"] and me["concurrency"] == 1
    assert me["current_job"] is None and me["running_jobs"] == []

    job = client.post("/jobs", json=long_generalize(settings)).json()
    wait_for(client, job["id"], timeout=60, until=lambda j: j["status"] == "running")
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and client.get("/workers").json()["items"][0]["current_job"] != job["id"]:
        time.sleep(BEAT / 2)
    (me,) = client.get("/workers").json()["items"]
    assert me["current_job"] == job["id"] and me["running_jobs"] == [job["id"]]
    client.post(f"/jobs/{job['id']}/cancel")
    wait_for(client, job["id"], timeout=60)


def test_a_silent_worker_drops_off_within_two_beats_and_a_clean_stop_removes_its_row(settings: Settings, client: TestClient) -> None:
    fake_worker(settings, "gone@elsewhere", ["train"])
    assert [w["name"] for w in client.get("/workers").json()["items"]] == ["gone@elsewhere"]
    time.sleep(2 * BEAT + 0.1)
    assert client.get("/workers").json()["items"] == []

    me = fake_worker(settings, "leaving@elsewhere", ["compute"])
    with session_scope(settings.database_url) as s:
        store.forget(s, me.name)
    assert client.get("/workers").json()["items"] == []


def test_readyz_needs_a_live_worker_on_every_queue_only_where_asked(settings: Settings, celery_app: Any) -> None:
    with api(settings, celery_app) as c:  # the default: workers may live elsewhere, or come later
        r = c.get("/readyz")
        assert r.status_code == 200 and "workers" not in r.json()["checks"]
    with api(settings, celery_app, require_workers=True) as c:
        r = c.get("/readyz")
        assert r.status_code == 503 and r.json()["status"] == "not ready"
        assert r.json()["checks"]["workers"].startswith("no live worker on queue train, compute")
        fake_worker(settings, "a@elsewhere", ["compute"])
        r = c.get("/readyz")
        assert r.status_code == 503 and r.json()["checks"]["workers"].startswith("no live worker on queue train ")
        fake_worker(settings, "b@elsewhere", ["train"])
        r = c.get("/readyz")
        assert r.status_code == 200 and r.json()["checks"] == {"database": "ok", "broker": "ok", "workers": "ok"}


def test_the_environment_turns_the_worker_check_on(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("SYNERGY_REQUIRE_WORKERS", "1")
    assert Settings(data_dir=tmp_path).require_workers is True
    monkeypatch.setenv("SYNERGY_REQUIRE_WORKERS", "no")
    assert Settings(data_dir=tmp_path).require_workers is False


def test_a_job_queued_with_no_worker_for_its_queue_says_so(settings: Settings, client: TestClient) -> None:
    job = client.post("/jobs", json={"kind": "train", "params": {"shipped": True}}).json()
    assert job["message"] == "queued" and job["queue"] == "train"  # too young to tell
    first = client.get(f"/jobs/{job['id']}")
    assert first.json()["message"] == "queued"
    # A long-poll on that state wakes when the job starts to wait visibly.
    started = time.monotonic()
    woke = client.get(f"/jobs/{job['id']}", params={"wait": 10}, headers={"If-None-Match": first.headers["etag"]})
    assert woke.status_code == 200 and time.monotonic() - started < 5
    waiting = "waiting for a worker on queue train"
    assert woke.json()["message"] == waiting and woke.json()["status"] == "queued"
    assert client.get(f"/jobs/{job['id']}").json()["message"] == waiting  # the fast read says the same
    assert [j["message"] for j in client.get("/jobs").json()["items"]] == [waiting]

    fake_worker(settings, "c@elsewhere", ["compute"])  # a worker, but not on this job's queue
    assert client.get(f"/jobs/{job['id']}").json()["message"] == waiting
    fake_worker(settings, "t@elsewhere", ["train"])
    assert client.get(f"/jobs/{job['id']}").json()["message"] == "queued"


def test_workers_is_typed_in_the_openapi(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    ok = spec["paths"]["/workers"]["get"]["responses"]["200"]["content"]["application/json"]["schema"]
    assert ok == {"$ref": "#/components/schemas/WorkerList"}
    worker = spec["components"]["schemas"]["WorkerOut"]
    assert {"name", "host", "pid", "queues", "concurrency", "current_job", "running_jobs", "last_beat"} <= set(worker["properties"])
    assert "queue" in spec["components"]["schemas"]["JobOut"]["required"]
