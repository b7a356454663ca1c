"""Lease times come from the database's clock, not the host's: on PostgreSQL a worker
whose clock runs an hour ahead neither writes leases an hour long nor takes a live one."""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import func, select

from synergy_store import jobs, models, recovery
from synergy_store.db import session_scope
from synergy_store.settings import Settings


def test_leases_use_the_database_clock(settings: Settings, monkeypatch: pytest.MonkeyPatch) -> None:
    with session_scope(settings.database_url) as s:
        jid = jobs.create_job(s, "train", {"preset": "smoke"}).id
    real = models.utcnow
    skewed = lambda: real() + timedelta(hours=1)  # noqa: E731
    monkeypatch.setattr(jobs, "utcnow", skewed)
    monkeypatch.setattr(models, "utcnow", skewed)
    with session_scope(settings.database_url) as s:
        assert jobs.claim(s, jid, "fast-clock", 30)
        db_time = s.scalar(select(func.now()))
        lease = jobs.get_job(s, jid).lease_expires_at  # type: ignore[union-attr]
    assert abs((lease - db_time).total_seconds() - 30) < 5, (lease, db_time)
    with session_scope(settings.database_url) as s:
        assert recovery.lapsed_leases(s) == []
        assert not jobs.claim(s, jid, "other-fast-clock", 30)  # the lease is live on the database's clock
