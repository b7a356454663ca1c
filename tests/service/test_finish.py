"""No work lost at the finish: the final transaction is retried on a transient database
error (the training is not redone), checkpoints go only after the outputs commit, the
lease is renewed through the final write, children are keyed by id, and job.error never
carries SQL or a traceback."""

from __future__ import annotations

import time
import uuid
from typing import Any

import pytest
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError, OperationalError

from synergy_store import jobs, recovery
from synergy_store.db import session_scope
from synergy_store.models import Job, Policy
from synergy_store.settings import Settings

pytestmark = pytest.mark.slow  # two real (tiny) PPO trainings

TINY = {"preset": "smoke", "total_steps": 1000, "n_envs": 2, "checkpoint_every": 1, "torch_threads": 1}


def _train_job(settings: Settings) -> uuid.UUID:
    with session_scope(settings.database_url) as s:
        return jobs.create_job(s, "train", TINY).id


def _count_steps(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    from synergy_worker import engine, steps

    calls: list[int] = []
    real = steps.STEPS["train"]

    def counted(ctx: Any) -> Any:
        calls.append(1)
        return real(ctx)

    monkeypatch.setitem(engine.STEPS, "train", counted)
    return calls


def _failing_finish(monkeypatch: pytest.MonkeyPatch, error: Exception, times: int, settings: Settings, jid: uuid.UUID) -> list[bool]:
    """store.finish raising ``error`` the first ``times`` calls; records whether the
    job's checkpoints still existed at each call."""
    real = jobs.finish
    seen: list[bool] = []

    def flaky(s: Any, job_id: uuid.UUID, *a: Any, **kw: Any) -> bool:
        seen.append((settings.checkpoint_dir / str(jid)).is_dir())
        if len(seen) <= times:
            raise error
        return real(s, job_id, *a, **kw)

    monkeypatch.setattr(jobs, "finish", flaky)
    return seen


def test_a_final_write_that_fails_once_is_retried_and_training_is_not_redone(settings: Settings, celery_app: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    from synergy_worker import engine

    jid = _train_job(settings)
    calls = _count_steps(monkeypatch)
    blip = OperationalError("UPDATE jobs SET ...", {}, Exception("server closed the connection unexpectedly"))
    seen = _failing_finish(monkeypatch, blip, 1, settings, jid)
    assert engine.run_job(settings, celery_app, jid) == "succeeded"
    assert calls == [1] and len(seen) == 2 and seen[0]  # trained once; checkpoints kept through the failed write
    with session_scope(settings.database_url, write=False) as s:
        job = jobs.get_job(s, jid)
        assert job is not None and job.status == "succeeded" and job.attempts == 1
        assert s.scalar(select(func.count()).select_from(Policy).where(Policy.job_id == jid)) == 1
    assert not (settings.checkpoint_dir / str(jid)).exists()  # gone once the policy committed


def test_a_final_write_that_fails_for_good_keeps_the_checkpoints_and_no_sql(settings: Settings, celery_app: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    from synergy_worker import engine

    jid = _train_job(settings)
    _count_steps(monkeypatch)
    broken = IntegrityError('INSERT INTO policies (id, job_id) VALUES (%(id)s, %(job_id)s)', {"id": "x"}, Exception("duplicate key"))
    _failing_finish(monkeypatch, broken, 1, settings, jid)
    assert engine.run_job(settings, celery_app, jid) == "failed"
    with session_scope(settings.database_url, write=False) as s:
        job = jobs.get_job(s, jid)
        assert job is not None and job.status == "failed" and job.error is not None
        assert job.error.startswith("storing results failed: IntegrityError: database error")
        assert "INSERT" not in job.error and "policies" not in job.error and "Traceback" not in job.error
    assert any((settings.checkpoint_dir / str(jid)).iterdir())  # what a retry resumes from


def test_job_errors_carry_no_traceback() -> None:
    from synergy_worker.runner import describe

    msg = describe(RuntimeError('child crashed\nTraceback (most recent call last):\n  File "x.py", line 1\nValueError: no'))
    assert msg == "RuntimeError: child crashed"


def test_the_lease_is_renewed_through_the_final_write(settings: Settings, monkeypatch: pytest.MonkeyPatch) -> None:
    from synergy_worker import runner

    short = Settings(data_dir=settings.data_dir, broker_url="memory://", heartbeat_seconds=0.1, lease_seconds=1.1)
    with session_scope(short.database_url) as s:
        jid = jobs.create_job(s, "evaluate", {}).id
    ctx = runner.claim(short, jid)
    assert ctx is not None
    renewed: list[bool] = []

    def slow_outputs(s: Any) -> None:  # writing the outputs takes twice the lease
        time.sleep(2.2)
        with session_scope(short.database_url, write=False) as other:
            renewed.append(not recovery.lapsed_leases(other))

    writes = runner.session_factory(short.database_url, write=True)
    assert runner.run_claimed(ctx, writes, lambda c: slow_outputs) == "succeeded"
    assert renewed == [True]


def test_children_are_keyed_by_id_not_role(settings: Settings, celery_app: Any) -> None:
    from synergy_worker import engine

    with session_scope(settings.database_url) as s:
        parent = jobs.create_job(s, "experiment", {"preset": "smoke"}).id
        assert jobs.claim(s, parent, "orch", 30)
        a = jobs.create_job(s, "train", {"preset": "smoke"}, parent_id=parent, role="train:horizontal").id
        b = jobs.create_job(s, "train", {"preset": "smoke"}, parent_id=parent, role="train:horizontal").id
        assert jobs.release_to_parent(s, parent, "orch", "train", {"policies": {}, "_stage_children": [str(a), str(b)], "span": [0, 0.5]}, "training")
        s.get(Job, b).status = "succeeded"  # type: ignore[union-attr]
        s.get(Job, a).status = "running"  # type: ignore[union-attr]
    assert engine.advance_job(settings, celery_app, parent) == "waiting"  # one of the two is still running


def test_a_parent_moving_on_from_a_stage_keeps_the_progress_its_readers_saw(settings: Settings) -> None:
    """While its children run, a reader sees the stage's span fill up; the advance that
    takes the parent on sets the span's end, so the progress never drops back to its start."""
    with session_scope(settings.database_url) as s:
        parent = jobs.create_job(s, "experiment", {"preset": "smoke"}).id
        assert jobs.claim(s, parent, "orch", 30)
        kid = jobs.create_job(s, "train", {"preset": "smoke"}, parent_id=parent, role="train:horizontal").id
        assert jobs.release_to_parent(s, parent, "orch", "train", {"_stage_children": [str(kid)], "span": [0.0, 0.55]}, "training")
        jobs.set_progress(s, parent, 0.0)
    with session_scope(settings.database_url) as s:
        assert jobs.take_for_advance(s, parent, "next", "train", 30, progress=0.55)
    with session_scope(settings.database_url) as s:
        assert s.get(Job, parent).progress == 0.55  # type: ignore[union-attr]
