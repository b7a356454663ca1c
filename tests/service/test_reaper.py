"""The reaper compares job ids, not message counts: a queue holding two copies of one
job's message and none of another's still gets the lost one re-sent."""

from __future__ import annotations

from datetime import timedelta
from typing import Any

from sqlalchemy import update

from synergy_store import jobs
from synergy_store.broker import send_run
from synergy_store.db import session_scope
from synergy_store.models import Job, utcnow
from synergy_store.settings import Settings


def test_the_reaper_re_sends_the_jobs_no_message_names(settings: Settings, celery_app: Any) -> None:
    from synergy_worker import engine

    with session_scope(settings.database_url) as s:
        ids = [jobs.create_job(s, "generalize", {}).id for _ in range(3)]
        s.execute(update(Job).values(updated_at=utcnow() - timedelta(seconds=2 * settings.lease_seconds)))
    for _ in range(3):  # three copies of the first job's message, none of the others'
        send_run(celery_app, ids[0], "compute")
    assert engine.queued_job_ids(celery_app, "compute") == {str(ids[0])}
    assert engine.resend_unqueued(settings, celery_app) == 2
    assert engine.queued_job_ids(celery_app, "compute") == {str(i) for i in ids}
    assert engine.resend_unqueued(settings, celery_app) == 0  # nothing lost any more
