"""The Celery app's configuration and the one message the service sends: "run job X".

It lives beside the store (not in the worker) so the API can enqueue by task *name*
without importing the worker, whose tasks pull in the science core.
"""

from __future__ import annotations

import logging
import time
import uuid
from collections.abc import Sequence
from typing import TYPE_CHECKING

from .kinds import COMPUTE_QUEUE, QUEUES
from .settings import Settings

if TYPE_CHECKING:
    from celery import Celery

log = logging.getLogger(__name__)

RUN_JOB = "synergy.run_job"
ADVANCE_JOB = "synergy.advance_job"


def make_celery(settings: Settings) -> "Celery":
    from celery import Celery
    from kombu import Queue

    app = Celery("synergy", broker=settings.broker_url, backend=settings.result_backend or None)
    options: dict[str, object] = {}
    if settings.broker_url.startswith(("redis", "rediss", "sentinel")):
        # Redis redelivers an unacked message after visibility_timeout; it must exceed the
        # longest task or a second worker starts the same training (celery #5935).
        options = {"visibility_timeout": settings.visibility_timeout}
    app.conf.update(
        task_acks_late=True,  # the message goes away only once the task ran
        task_reject_on_worker_lost=True,  # a killed worker's message goes back on the queue
        worker_prefetch_multiplier=1,  # a worker busy training must not hoard cell tasks
        task_ignore_result=True,  # the store is where results go; no result backend needed
        task_default_queue=COMPUTE_QUEUE,
        task_queues=[Queue(q, routing_key=q) for q in QUEUES],
        broker_transport_options=options,
        broker_connection_retry_on_startup=True,
        worker_hijack_root_logger=False,
        task_serializer="json",
        accept_content=["json"],
    )
    return app


def send_run(app: "Celery", job_id: uuid.UUID, queue: str) -> None:
    app.send_task(RUN_JOB, args=[str(job_id)], queue=queue, routing_key=queue)


def send_advance(app: "Celery", job_id: uuid.UUID) -> None:
    app.send_task(ADVANCE_JOB, args=[str(job_id)], queue=COMPUTE_QUEUE, routing_key=COMPUTE_QUEUE)


DECLARE_TRIES = 8


def declare_queues(app: "Celery", queues: Sequence[str] = QUEUES, tries: int = DECLARE_TRIES) -> None:
    """Declare every queue (its exchange, the queue, the binding) as Celery would, before
    anything publishes or consumes. kombu's SQL transport makes a queue's row by "select,
    then insert", guarded within a process but not across processes: the loser of two
    first declarations gets a unique-key error, which in a worker's consumer is fatal.
    Declared once up front, the rows exist and later declarations only read them; a
    declaration that still loses such a race (or finds the broker not up yet) is tried
    again on a fresh connection, whose session the failure has not spoiled."""
    for attempt in range(1, tries + 1):
        try:
            with app.connection_for_write() as conn:
                conn.ensure_connection(max_retries=1, timeout=5)
                channel = conn.channel()
                try:
                    for name in queues:
                        app.amqp.queues[name](channel).declare()
                finally:
                    channel.close()
            return
        except Exception as e:  # a lost race (IntegrityError), a locked file, a broker not up yet
            if attempt == tries:
                raise
            log.info("declaring queues %s: %s; trying again", ",".join(queues), type(e).__name__)
            time.sleep(min(0.05 * 2**attempt, 2.0))


def broker_reachable(app: "Celery", timeout: float = 2.0) -> tuple[bool, str]:
    try:
        with app.connection_for_write() as conn:
            conn.ensure_connection(max_retries=1, timeout=timeout)
        return True, "ok"
    except Exception as e:  # any failure means "not ready"; the reason goes to /readyz
        return False, f"{type(e).__name__}: {e}"[:300]
