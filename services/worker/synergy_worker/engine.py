"""What the two tasks do: ``run_job`` (claim a queued job and run it) and ``advance_job``
(move an orchestrating job to its next stage once its children have all finished)."""

from __future__ import annotations

import base64
import json
import logging
import uuid
from datetime import timedelta
from typing import Any

from sqlalchemy.orm import Session

from synergy_core.progress import Cancelled
from synergy_store import jobs as store
from synergy_store import recovery
from synergy_store.broker import send_advance, send_run
from synergy_store.db import session_factory
from synergy_store.kinds import KINDS
from synergy_store.models import FINISHED
from synergy_store.settings import Settings

from . import series
from .flows import FLOWS
from .stage import Done, Next
from .runner import Heartbeat, JobContext, LeaseLost, claim, commit_retrying, describe, give_up, run_claimed, worker_id
from .steps import STEPS

log = logging.getLogger("synergy.worker")


def run_job(settings: Settings, celery: Any, job_id: uuid.UUID) -> str:
    """Claim and run one job. A message for a job that is gone, finished or held by a live
    worker is a duplicate: drop it (the store, not the broker, decides who runs what)."""
    if give_up(settings, job_id):
        _notify_parent(settings, celery, job_id)
        return "failed"
    ctx = claim(settings, job_id)
    if ctx is None:
        log.info("job %s: not claimable (duplicate message, finished or cancelled)", job_id)
        return "skipped"
    writes = session_factory(settings.database_url, write=True)
    kind = KINDS.get(ctx.kind)
    if kind is not None and kind.runs == "graph":
        start, _ = FLOWS[ctx.kind]
        return _drive(ctx, writes, celery, lambda c: start(c))
    step = STEPS.get(ctx.kind) if kind is not None else None
    if step is None:
        with writes() as s, s.begin():
            store.finish(s, job_id, ctx.owner, "failed", error=f"unknown job kind {ctx.kind!r}")
        return "failed"
    status = run_claimed(ctx, writes, step)
    _notify_parent(settings, celery, job_id)
    return status


def advance_job(settings: Settings, celery: Any, job_id: uuid.UUID) -> str:
    """Called whenever a child ends. A failed (or cancelled) child ends the parent at once,
    stopping its siblings; otherwise the last child of the stage moves the parent on."""
    reads = session_factory(settings.database_url)
    writes = session_factory(settings.database_url, write=True)
    with reads() as s:
        job = store.get_job(s, job_id)
        if job is None or job.status != "running" or job.stage is None or job.kind not in FLOWS:
            return "skipped"
        mine = set((job.state or {}).get("_stage_children", []))
        stage_kids = {str(k.id): k for k in store.children(s, job_id) if str(k.id) in mine}
        stage, span = job.stage, (job.state or {}).get("span")
    bad = [k for k in stage_kids.values() if k.status in ("failed", "cancelled")]
    if not bad and any(k.status not in FINISHED for k in stage_kids.values()):
        return "waiting"
    owner = worker_id()
    # Readers showed the stage's span filling as its children ran (jobs.service.read), so
    # the job moves on from the span's end, not back to the start it was released at.
    done_at = float(span[1]) if span and not bad else None
    with writes() as s, s.begin():
        if not store.take_for_advance(s, job_id, owner, stage, settings.lease_seconds, progress=done_at):
            return "skipped"  # another advance won
        row = store.get_job(s, job_id)
        assert row is not None
        s.refresh(row)
        ctx = JobContext(job_id, row.kind, dict(row.params), settings, owner, reads, dict(row.state or {}))
    if bad:
        k = bad[0]
        status = "cancelled" if k.status == "cancelled" else "failed"
        error = None if status == "cancelled" else f"step {k.role} ({k.kind} job {k.id}) failed: {k.error}"
        with writes() as s, s.begin():
            _cancel_rest(s, job_id)
            store.finish(s, job_id, owner, status, message=f"step {k.role} {k.status}", error=error)
        _notify_parent(settings, celery, job_id)
        return status
    _, stages = FLOWS[ctx.kind]
    return _drive(ctx, writes, celery, lambda c: stages[stage](c, stage_kids))


def _drive(ctx: JobContext, writes: Any, celery: Any, fn: Any) -> str:
    """Run one orchestration step under the lease: either hand out the next children and
    let go of the job, or write the final outputs."""
    holder: dict[str, Any] = {}

    def step(c: JobContext) -> Any:
        result = fn(c)
        holder["result"] = result
        if isinstance(result, Done):
            return result.writer
        return _spawn(c, result, holder)

    return _drive_impl(ctx, writes, celery, step, holder)


def _spawn(ctx: JobContext, nxt: Next, holder: dict[str, Any]) -> Any:
    def write(s: Session) -> None:
        ids = []
        for child in nxt.children:
            job = store.create_job(s, child.kind, child.params, parent_id=ctx.job_id, role=child.role)
            ids.append((job.id, job.queue))
        # The stage's own children: the next advance hands exactly these to the stage function.
        state = {**nxt.state, "span": list(nxt.span), "_stage_children": [str(i) for i, _ in ids]}
        if not store.release_to_parent(s, ctx.job_id, ctx.owner, nxt.stage, state, nxt.message):
            raise _NotReleased(ctx.job_id)
        series.append_stage(s, ctx, nxt.stage, nxt.message, [(c.role, i) for c, (i, _) in zip(nxt.children, ids)], nxt.span)
        store.set_progress(s, ctx.job_id, nxt.span[0])
        holder["spawned"] = ids

    return write


class _NotReleased(Exception):
    """Handing out the next children failed: cancelled meanwhile, or the lease was lost."""


def _drive_impl(ctx: JobContext, writes: Any, celery: Any, step: Any, holder: dict[str, Any]) -> str:
    hb = Heartbeat(ctx, writes)
    hb.start()
    try:  # the lease is renewed until the final transaction has committed
        return _drive_and_record(ctx, writes, celery, step, holder)
    finally:
        hb.stop.set()
        hb.join()


def _drive_and_record(ctx: JobContext, writes: Any, celery: Any, step: Any, holder: dict[str, Any]) -> str:
    error, writer, cancelled = None, None, False
    try:
        writer = step(ctx)
    except Cancelled:
        cancelled = True
    except Exception as e:
        log.exception("job %s: orchestration step failed", ctx.job_id)
        error = describe(e)
    if ctx._lost.is_set():
        return "lost"
    result = holder.get("result")

    def final(s: Session) -> None:
        if writer is not None and error is None and not cancelled:
            writer(s)
        if not (isinstance(result, Next) and error is None and not cancelled):  # else: waits for its children
            status = "cancelled" if cancelled else ("failed" if error else "succeeded")
            if not store.finish(s, ctx.job_id, ctx.owner, status, message="done" if status == "succeeded" else status, error=error):
                raise LeaseLost(ctx.job_id)  # roll the outputs back: the job is not ours

    try:
        commit_retrying(writes, final)
    except LeaseLost:
        return "lost"
    except _NotReleased:  # the children were rolled back; end the job as asked, if still ours
        ended: list[bool] = []
        commit_retrying(writes, lambda s: ended.append(store.finish(s, ctx.job_id, ctx.owner, "cancelled", message="cancelled")))
        if ended[-1]:
            _notify_parent(ctx.settings, celery, ctx.job_id)
        return "cancelled" if ended[-1] else "lost"
    except Exception as e:
        log.exception("job %s: storing the orchestration step failed", ctx.job_id)
        error = f"storing results failed: {describe(e)}"
        commit_retrying(writes, lambda s: store.finish(s, ctx.job_id, ctx.owner, "failed", error=error))
        _notify_parent(ctx.settings, celery, ctx.job_id)
        return "failed"
    if isinstance(result, Next) and "spawned" in holder:
        _enqueue_many(celery, holder["spawned"])
        if not holder["spawned"]:
            send_advance(celery, ctx.job_id)
        return "waiting"
    _notify_parent(ctx.settings, celery, ctx.job_id)
    return "failed" if error else ("cancelled" if cancelled else "succeeded")


def _enqueue_many(celery: Any, ids: list[tuple[uuid.UUID, str]]) -> None:
    """Fan the children out as one Celery group (one message each, sent together)."""
    from celery import group

    from synergy_store.broker import RUN_JOB

    if len(ids) == 1:
        send_run(celery, ids[0][0], ids[0][1])
        return
    sigs = [celery.signature(RUN_JOB, args=[str(i)], queue=q, routing_key=q, immutable=True) for i, q in ids]
    group(sigs).apply_async()


def _cancel_rest(s: Session, job_id: uuid.UUID) -> None:
    """One step failed: stop its still-running siblings' subtrees (cooperatively)."""
    for kid in store.children(s, job_id):
        if kid.status not in FINISHED:
            try:
                store.request_cancel(s, kid.id)
            except store.Conflict:
                pass


def _notify_parent(settings: Settings, celery: Any, job_id: uuid.UUID) -> None:
    with session_factory(settings.database_url)() as s:
        job = store.get_job(s, job_id)
        parent = job.parent_id if job is not None and job.status in FINISHED else None
    if parent is not None:
        send_advance(celery, parent)


def reap_lapsed(settings: Settings, celery: Any) -> int:
    """End the jobs past their deadline, and re-send those whose worker stopped renewing
    its lease (killed, host gone): the broker may not redeliver them for a long time
    (Redis: the visibility timeout); the run that gets one gives up on its last attempt."""
    with session_factory(settings.database_url, write=True)() as s, s.begin():
        overdue = store.fail_overdue(s, settings.job_deadlines())
    for jid, parent in overdue:
        log.warning("job %s: deadline exceeded, failed", jid)
        if parent is not None:
            send_advance(celery, parent)
    with session_factory(settings.database_url)() as s:
        lapsed = recovery.lapsed_leases(s)
    for jid, q, stage in lapsed:
        send_advance(celery, jid) if stage else send_run(celery, jid, q)
    if lapsed:
        log.warning("re-sent %d jobs whose lease lapsed", len(lapsed))
    return len(lapsed) + resend_unqueued(settings, celery)


def broker_queue_size(celery: Any, queue: str) -> int:
    """Messages waiting in ``queue`` (kombu's virtual transports: Redis, SQLAlchemy, memory)."""
    with celery.connection_for_read() as conn:
        return int(conn.default_channel.queue_declare(queue=queue, passive=False).message_count)


def queued_job_ids(celery: Any, queue: str) -> set[str] | None:
    """The job ids the messages of ``queue`` carry, waiting or delivered and not yet acked
    (Redis and the in-memory transport); None where the transport cannot be read so."""
    with celery.connection_for_read() as conn:
        ch = conn.default_channel
        if hasattr(ch, "_q_for_pri") and hasattr(ch, "client"):  # kombu's Redis channel
            raw = [m for pri in ch.priority_steps for m in ch.client.lrange(ch._q_for_pri(queue, pri), 0, -1)]
            messages = [json.loads(m) for m in raw]
            for value in ch.client.hvals(ch.unacked_key):
                message, _exchange, routing_key = json.loads(value)
                if routing_key == queue:
                    messages.append(message)
        elif type(ch).__module__ == "kombu.transport.memory":
            waiting = ch.queues.get(queue)
            messages = list(waiting.queue) if waiting is not None else []
        else:
            return None
    return {jid for m in messages if (jid := _job_id_of(m)) is not None}


def _job_id_of(message: dict[str, Any]) -> str | None:
    """The job id of one of our task messages (Celery protocol 2: body = [args, kwargs, embed])."""
    try:
        body = message["body"]
        if message.get("properties", {}).get("body_encoding") == "base64":
            body = base64.b64decode(body)
        args = json.loads(body)[0]
        return str(args[0])
    except (KeyError, IndexError, TypeError, ValueError):
        return None


def resend_unqueued(settings: Settings, celery: Any) -> int:
    """Queued jobs whose message vanished (a broker restarted without persistence, or a
    send failed after the commit): the jobs queued for longer than a lease whose id no
    message in their queue carries are re-sent (by ids, not counts: two copies of one
    job's message must not hide another job's loss). Waiting orchestrators whose
    children all finished that long ago get their advance again. Duplicates are dropped
    by the claim, and a re-send fills the queue, so a healthy broker sees none of this."""
    with session_factory(settings.database_url)() as s:
        old = store.db_now(s) - timedelta(seconds=settings.lease_seconds)
        queued = recovery.queued_jobs(s, before=old)
        stuck = recovery.waiting_parents(s, idle_since=old)
    sent = 0
    by_queue: dict[str, list[uuid.UUID]] = {}
    for jid, q in queued:
        by_queue.setdefault(q, []).append(jid)
    for q, ids in by_queue.items():
        present = queued_job_ids(celery, q)
        if present is None:  # a transport we cannot read: compare counts instead
            missing = ids if broker_queue_size(celery, q) < len(ids) else []
        else:
            missing = [jid for jid in ids if str(jid) not in present]
        for jid in missing:
            send_run(celery, jid, q)
        sent += len(missing)
    for jid in stuck:
        send_advance(celery, jid)
    sent += len(stuck)
    if sent:
        log.warning("re-sent %d jobs that the store says should run but the broker had no message for", sent)
    return sent


def recover(settings: Settings, celery: Any) -> int:
    """Re-send run messages for queued jobs and lapsed leases, and advances for waiting
    orchestrators whose children are all done. Idempotent: claims sort out duplicates."""
    with session_factory(settings.database_url)() as s:
        queued = recovery.queued_jobs(s)
        lapsed = recovery.lapsed_leases(s)
        waiting = recovery.waiting_parents(s)
    for jid, q in queued:
        send_run(celery, jid, q)
    for jid, q, stage in lapsed:
        # A lapsed orchestrator was mid-advance; a lapsed step was mid-run.
        send_advance(celery, jid) if stage else send_run(celery, jid, q)
    for jid in waiting:
        send_advance(celery, jid)
    return len(queued) + len(lapsed) + len(waiting)
