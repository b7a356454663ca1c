"""The store's rules: .npy blobs without pickles, conditional claims, leases, cancel."""

from __future__ import annotations

import threading
import time
import uuid

import numpy as np
import pytest

from synergy_store import blobs, jobs, listing, recovery
from synergy_store.db import session_scope
from synergy_store.settings import Settings, redact


def test_npy_round_trip_keeps_dtype_and_shape(settings: Settings) -> None:
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    owner = uuid.uuid4()
    with session_scope(settings.database_url) as s:
        blobs.put_arrays(s, "t", owner, {"a": a, "b": np.array([np.nan, 1.0])})
    with session_scope(settings.database_url, write=False) as s:
        back = blobs.get_arrays(s, "t", owner)
        meta = blobs.array_meta(s, "t", owner)
    assert back["a"].dtype == np.float32 and back["a"].shape == (3, 4) and np.array_equal(back["a"], a)
    assert np.isnan(back["b"][0])
    assert meta["a"] == {"dtype": "float32", "shape": [3, 4]}


def test_object_arrays_and_pickles_are_refused(settings: Settings) -> None:
    with pytest.raises(TypeError), session_scope(settings.database_url) as s:
        blobs.put_arrays(s, "t", uuid.uuid4(), {"o": np.array([{"x": 1}], dtype=object)})
    import io
    import pickle

    with pytest.raises(ValueError):
        blobs.from_npy(pickle.dumps([1, 2]))
    buf = io.BytesIO()
    np.save(buf, np.array([{"x": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError):
        blobs.from_npy(buf.getvalue())


def _job(settings: Settings, kind: str = "train") -> uuid.UUID:
    with session_scope(settings.database_url) as s:
        return jobs.create_job(s, kind, {}).id


def test_only_one_of_many_claimers_wins(settings: Settings) -> None:
    jid = _job(settings)
    wins: list[str] = []
    barrier = threading.Barrier(6)

    def claimer(i: int) -> None:
        barrier.wait()
        with session_scope(settings.database_url) as s:
            if jobs.claim(s, jid, f"w{i}", 30):
                wins.append(f"w{i}")

    threads = [threading.Thread(target=claimer, args=(i,)) for i in range(6)]
    [t.start() for t in threads]
    [t.join() for t in threads]
    assert len(wins) == 1
    with session_scope(settings.database_url) as s:
        job = jobs.get_job(s, jid)
        assert job is not None and job.status == "running" and job.lease_owner == wins[0] and job.attempts == 1


def test_lapsed_lease_is_taken_over_and_the_old_owner_cannot_finish(settings: Settings) -> None:
    jid = _job(settings)
    with session_scope(settings.database_url) as s:
        assert jobs.claim(s, jid, "old", 0.05)
    time.sleep(0.1)
    with session_scope(settings.database_url) as s:
        assert [j for j, _, _ in recovery.lapsed_leases(s)] == [jid]
        assert jobs.claim(s, jid, "new", 30)
    with session_scope(settings.database_url) as s:
        assert not jobs.heartbeat(s, jid, "old", 30).owned
        assert not jobs.finish(s, jid, "old", "succeeded")
        assert jobs.finish(s, jid, "new", "succeeded")
        job = jobs.get_job(s, jid)
        assert job is not None and job.attempts == 2 and job.progress == 1.0


def test_live_lease_is_not_taken(settings: Settings) -> None:
    jid = _job(settings)
    with session_scope(settings.database_url) as s:
        assert jobs.claim(s, jid, "a", 30)
        assert not jobs.claim(s, jid, "b", 30)


def test_heartbeat_writes_progress_and_reports_cancel(settings: Settings) -> None:
    jid = _job(settings)
    with session_scope(settings.database_url) as s:
        jobs.claim(s, jid, "w", 30)
        beat = jobs.heartbeat(s, jid, "w", 30, 0.5, "half", {"reach_cm": 3.0})
        assert beat.owned and not beat.cancel_requested
        jobs.request_cancel(s, jid)
        assert jobs.heartbeat(s, jid, "w", 30).cancel_requested
        job = jobs.get_job(s, jid)
        assert job is not None and job.progress == 0.5 and job.metrics == {"reach_cm": 3.0}


def test_cancel_queued_ends_at_once_and_finished_conflicts(settings: Settings) -> None:
    jid = _job(settings)
    with session_scope(settings.database_url) as s:
        jobs.request_cancel(s, jid)
        job = jobs.get_job(s, jid)
        assert job is not None and job.status == "cancelled"
        assert not jobs.claim(s, jid, "w", 30)
        with pytest.raises(jobs.Conflict):
            jobs.request_cancel(s, jid)
        with pytest.raises(KeyError):
            jobs.request_cancel(s, uuid.uuid4())


def test_cancel_reaches_descendants(settings: Settings) -> None:
    with session_scope(settings.database_url) as s:
        parent = jobs.create_job(s, "experiment", {})
        child = jobs.create_job(s, "sweep", {}, parent_id=parent.id, role="sweep:frontal")
        grandchild = jobs.create_job(s, "sweep_cell", {}, parent_id=child.id, role="cell:1:1")
        ids = parent.id, child.id, grandchild.id
    with session_scope(settings.database_url) as s:
        jobs.claim(s, ids[2], "w", 30)
        jobs.request_cancel(s, ids[0])
    with session_scope(settings.database_url) as s:
        got = [jobs.get_job(s, i) for i in ids]
        assert [j.status for j in got if j] == ["cancelled", "cancelled", "running"]
        assert got[2] is not None and got[2].cancel_requested


def test_stage_advances_once(settings: Settings) -> None:
    jid = _job(settings, "sweep")
    with session_scope(settings.database_url) as s:
        jobs.claim(s, jid, "w", 30)
        assert jobs.release_to_parent(s, jid, "w", "cells", {}, "waiting")
        # the advance that takes the waiting job wins; one more finds it taken
        assert jobs.take_for_advance(s, jid, "w2", "cells", 30)
        assert not jobs.take_for_advance(s, jid, "w3", "cells", 30)


def test_cursor_pagination_is_stable_and_rejects_junk(settings: Settings) -> None:
    for _ in range(5):
        _job(settings)
    seen: list[uuid.UUID] = []
    cursor = None
    with session_scope(settings.database_url, write=False) as s:
        while True:
            page, cursor = listing.list_jobs(s, limit=2, cursor=cursor)
            seen += [j.id for j in page]
            if cursor is None:
                break
        assert len(seen) == len(set(seen)) == 5
        with pytest.raises(ValueError):
            listing.list_jobs(s, cursor="not-a-cursor")


def test_request_hash_ignores_key_order() -> None:
    assert jobs.request_hash("train", {"a": 1, "b": 2}) == jobs.request_hash("train", {"b": 2, "a": 1})
    assert jobs.request_hash("train", {"a": 1}) != jobs.request_hash("evaluate", {"a": 1})


def test_urls_are_redacted_for_logs() -> None:
    assert "secret" not in redact("postgresql+psycopg://u:secret@db:5432/x")
    assert "secret" not in redact("redis://:secret@redis:6379/0")


def test_a_cancelled_job_of_a_dead_worker_ends_cancelled(settings: Settings) -> None:
    jid = _job(settings)
    with session_scope(settings.database_url) as s:
        jobs.claim(s, jid, "dead", 0.05)
        jobs.request_cancel(s, jid)
    time.sleep(0.1)
    with session_scope(settings.database_url) as s:
        assert not jobs.claim(s, jid, "new", 30)
        job = jobs.get_job(s, jid)
        assert job is not None and job.status == "cancelled" and job.finished_at is not None


def test_no_release_after_a_cancel(settings: Settings) -> None:
    jid = _job(settings, "experiment")
    with session_scope(settings.database_url) as s:
        jobs.claim(s, jid, "w", 30)
        jobs.request_cancel(s, jid)
        assert not jobs.release_to_parent(s, jid, "w", "train", {}, "training")
