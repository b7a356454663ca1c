"""Bounded retries and deadlines: a job whose worker keeps dying ends failed after
``max_attempts`` runs instead of being re-sent forever; a job running past its kind's
deadline (``SYNERGY_JOB_DEADLINE_<KIND>``) ends failed; both tell the parent."""

from __future__ import annotations

import time
import uuid
from pathlib import Path
from typing import Any

import pytest

from synergy_store import jobs
from synergy_store.db import session_scope
from synergy_store.settings import Settings

TRAIN = {"preset": "smoke"}


def _job(settings: Settings, kind: str = "train", parent: uuid.UUID | None = None) -> uuid.UUID:
    with session_scope(settings.database_url) as s:
        return jobs.create_job(s, kind, TRAIN if kind == "train" else {}, parent_id=parent, role="step" if parent else None).id


def _die_holding(settings: Settings, jid: uuid.UUID, owner: str) -> None:
    """Claim the job as a worker that is then killed (it never renews its lease)."""
    with session_scope(settings.database_url) as s:
        assert jobs.claim(s, jid, owner, 0.05)
    time.sleep(0.1)


def test_a_job_killed_n_times_ends_failed_and_is_not_sent_again(settings: Settings, celery_app: Any) -> None:
    from synergy_worker import engine

    assert settings.max_attempts == 3  # the default
    parent = _job(settings, "experiment")
    with session_scope(settings.database_url) as s:
        assert jobs.claim(s, parent, "orchestrator", 30)
        assert jobs.release_to_parent(s, parent, "orchestrator", "train", {}, "training")
    jid = _job(settings, parent=parent)
    for attempt in (1, 2, 3):
        _die_holding(settings, jid, f"worker-{attempt}")
    sent: list[tuple[str, Any]] = []
    real = celery_app.send_task
    celery_app.send_task = lambda name, args=None, **kw: sent.append((name, args))  # type: ignore[method-assign]
    try:
        assert engine.run_job(settings, celery_app, jid) == "failed"  # the message the reaper re-sent
        assert engine.run_job(settings, celery_app, jid) == "skipped"  # and any duplicate of it
    finally:
        celery_app.send_task = real  # type: ignore[method-assign]
    with session_scope(settings.database_url, write=False) as s:
        job = jobs.get_job(s, jid)
        assert job is not None and job.status == "failed" and job.attempts == 3
        assert job.error is not None and job.error.startswith("gave up after 3 attempts: the worker of attempt 3 stopped renewing its lease")
    assert sent == [("synergy.advance_job", [str(parent)])]  # the parent hears of it and ends


def test_fewer_deaths_than_max_attempts_are_taken_over(settings: Settings) -> None:
    from synergy_worker.runner import claim, give_up

    jid = _job(settings)
    _die_holding(settings, jid, "worker-1")
    _die_holding(settings, jid, "worker-2")
    assert not give_up(settings, jid)
    ctx = claim(settings, jid)
    assert ctx is not None
    with session_scope(settings.database_url, write=False) as s:
        assert jobs.get_job(s, jid).attempts == 3  # type: ignore[union-attr]


def test_a_hung_step_past_its_deadline_ends_failed(tmp_path: Path, settings: Settings, celery_app: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    from synergy_worker import engine

    monkeypatch.setenv("SYNERGY_JOB_DEADLINE_GENERALIZE", "0.5")
    hung = Settings(data_dir=settings.data_dir, broker_url=settings.broker_url, lease_seconds=30.0)
    assert hung.job_deadlines()["generalize"] == 0.5 and hung.job_deadlines()["train"] == 3 * 24 * 3600
    jid, other = _job(hung, "generalize"), _job(hung, "train")
    with session_scope(hung.database_url) as s:
        assert jobs.claim(s, jid, "stuck-worker", 30)  # its lease stays live: the worker is alive, the step hangs
        assert jobs.claim(s, other, "busy-worker", 30)
    time.sleep(0.7)
    engine.reap_lapsed(hung, celery_app)
    with session_scope(hung.database_url) as s:
        job = jobs.get_job(s, jid)
        assert job is not None and job.status == "failed" and job.lease_owner is None
        assert job.error is not None and "deadline exceeded" in job.error and "SYNERGY_JOB_DEADLINE_GENERALIZE" in job.error
        assert not jobs.heartbeat(s, jid, "stuck-worker", 30).owned  # the hung worker can no longer commit
        assert jobs.get_job(s, other).status == "running"  # type: ignore[union-attr]
