"""Jobs through the client against the real app: submit, list, wait, cancel, typed errors,
and retries that never make a second job."""

from __future__ import annotations

import threading
import time
import uuid
from typing import Any

import httpx
import pytest

from service.fakes import add_policy, add_synergy_set
from synergy_client import (
    AsyncClient, Client, Conflict, Forbidden, InvalidRequest, Job, JobCancelled, JobFailed, NotFound, Retry, ServerError,
    Unauthorized, WaitTimeout,
)
from synergy_store.db import dispose_all, session_scope
from synergy_store.settings import Settings

from .conftest import BASE, FAST_RETRY, Faults, SyncASGITransport

GENERALIZE = {"cma": {"generations": 2, "repeats": 1}}


def synergy_set(settings: Settings, seed: int = 3, max_l: int = 2) -> str:
    with session_scope(settings.database_url) as s:
        return str(add_synergy_set(s, seed=seed, max_l=max_l))


def test_submit_returns_a_typed_job_and_a_generated_key_replays_it(api: Client, faults: Faults) -> None:
    job = api.submit("train", {"preset": "smoke", "total_steps": 1000})
    assert isinstance(job, Job) and job.status == "queued" and job.kind == "train" and job.url == f"/jobs/{job.id}"
    assert job.params["total_steps"] == 1000
    again = api.submit("train", {"preset": "smoke", "total_steps": 1000})
    assert again.id != job.id  # a new call is a new request: a new key
    same = api.submit("train", {"preset": "smoke"}, idempotency_key="k-1")
    assert api.submit("train", {"preset": "smoke"}, idempotency_key="k-1").id == same.id
    with pytest.raises(Conflict, match="Idempotency-Key"):
        api.submit("train", {"preset": "fast"}, idempotency_key="k-1")


def test_a_submit_whose_answer_is_lost_is_retried_into_the_same_job(api: Client, faults: Faults) -> None:
    faults.add("POST", "/jobs", "drop", times=2)  # the job is created, the 202 never arrives, twice
    job = api.submit("train", {"preset": "smoke", "total_steps": 1000, "seed": 7})
    assert faults.seen.count(("POST", "/jobs")) == 3
    listed = [j for j in api.jobs(kind="train") if j.id == job.id]
    assert len(listed) == 1 and len(list(api.jobs())) == 1


def test_refused_connections_and_503_are_retried_honouring_retry_after(api: Client, faults: Faults) -> None:
    jid = api.submit("train", {"preset": "smoke"}).id
    faults.add("GET", f"/jobs/{jid}", "refuse")
    faults.add("GET", f"/jobs/{jid}", "status 503 1")
    faults.add("GET", f"/jobs/{jid}", "status 429")
    t0 = time.monotonic()
    assert api.job(jid).id == jid
    assert time.monotonic() - t0 >= 1.0  # Retry-After: 1 was waited for
    assert faults.tries.count(("GET", f"/jobs/{jid}")) == 4 and faults.seen.count(("GET", f"/jobs/{jid}")) == 1


def test_retries_stop_at_the_limit_with_a_typed_error(api: Client, faults: Faults) -> None:
    faults.add("GET", "/jobs", "status 502", times=FAST_RETRY.attempts)
    with pytest.raises(ServerError) as e:
        list(api.jobs())
    assert e.value.status_code == 502 and faults.seen == []
    faults.add("GET", "/jobs", "refuse", times=FAST_RETRY.attempts)
    with pytest.raises(httpx.ConnectError):
        list(api.jobs())


def test_a_request_that_is_not_safe_to_repeat_is_not_repeated() -> None:
    retry = Retry(attempts=5)
    lost, refused = httpx.RemoteProtocolError("gone"), httpx.ConnectError("refused")
    assert not retry.retries_error(lost, idempotent=False, attempt=0)
    assert retry.retries_error(refused, idempotent=False, attempt=0)  # never sent: safe
    assert retry.retries_error(lost, idempotent=True, attempt=3) and not retry.retries_error(lost, idempotent=True, attempt=4)
    assert not retry.retries_status(503, idempotent=False, attempt=0) and not retry.retries_status(500, idempotent=True, attempt=0)
    assert {retry.delay(0, "7"), retry.delay(0, "Wed, 21 Oct 2015 07:28:00 GMT")} == {7.0, 0.0}
    assert all(0 <= retry.delay(3) <= 4.0 for _ in range(50))  # full jitter under the cap


def test_jobs_iterates_every_page_with_filters(api: Client) -> None:
    made = [api.submit("train", {"preset": "smoke", "seed": i}).id for i in range(5)]
    api.cancel(made[0])
    assert [j.id for j in api.jobs(limit=2)] == made[::-1]
    assert [j.id for j in api.jobs(status="queued", kind="train", limit=2)] == made[:0:-1]
    assert [j.id for j in api.jobs(status="cancelled")] == [made[0]]
    assert list(api.jobs(kind="sweep")) == []


def test_typed_errors(api: Client, settings: Settings) -> None:
    with pytest.raises(NotFound, match="no job"):
        api.job(uuid.uuid4())
    with pytest.raises(InvalidRequest) as e:
        api.submit("train", {"total_steps": 10**12})
    assert e.value.field == "body.train.params.total_steps" and "less than or equal" in e.value.message
    with pytest.raises(NotFound) as missing:
        api.submit("generalize", {"repertories": [{"source": str(uuid.uuid4()), "n_synergies": 1}]})
    assert missing.value.field == "body.generalize.params.repertories.0.source" and "no synergy set" in missing.value.message
    with pytest.raises(NotFound):
        api.synergies(uuid.uuid4())


def test_keys_unauthorized_and_forbidden(tmp_path: Any, loop: Any) -> None:
    from service.test_auth import new_key
    from synergy_api.main import create_app
    from synergy_store import migrate

    from service.conftest import make_settings

    s = make_settings(tmp_path, auth="required")
    migrate.upgrade(s.database_url)
    try:
        transport = SyncASGITransport(create_app(s), loop)
        with pytest.raises(Unauthorized, match="401"):
            Client(BASE, api_key="", transport=transport).job(uuid.uuid4())
        reader = Client(BASE, api_key=new_key(s, "read"), transport=transport)
        with pytest.raises(Forbidden, match="submit"):
            reader.submit("train", {"preset": "smoke"})
        writer = Client(BASE, api_key=new_key(s, "read", "submit"), transport=transport)
        assert reader.job(writer.submit("train", {"preset": "smoke"}).id).status == "queued"
    finally:
        dispose_all()


def test_cancel_and_wait_on_a_cancelled_job(api: Client) -> None:
    jid = api.submit("train", {"preset": "smoke"}).id  # no worker: it stays queued
    out: list[Any] = []
    waiter = threading.Thread(target=lambda: out.append(_raises(lambda: api.wait(jid, timeout=30, on_change=out.append))))
    waiter.start()
    time.sleep(0.5)
    assert api.cancel(jid).status == "cancelled"
    waiter.join(30)
    err = out[-1]
    assert isinstance(err, JobCancelled) and err.job.id == jid and err.job.status == "cancelled"
    assert [j.status for j in out[:-1]] == ["queued", "cancelled"]
    assert api.cancel(jid).status == "cancelled"  # again, as a retried cancel would: the same answer


def _raises(fn: Any) -> BaseException | None:
    try:
        fn()
    except BaseException as e:  # noqa: BLE001  (handed to the test thread)
        return e
    return None


def test_wait_times_out_with_the_last_state(api: Client) -> None:
    jid = api.submit("train", {"preset": "smoke"}).id
    with pytest.raises(WaitTimeout) as e:
        api.wait(jid, timeout=0.6)
    assert e.value.job is not None and e.value.job.status == "queued"


@pytest.mark.slow
def test_wait_across_a_failing_job_and_a_succeeding_one(api: Client, settings: Settings, celery_worker: Any) -> None:
    with session_scope(settings.database_url) as s:
        broken = str(add_policy(s, junk=True))  # its weights are no policy: the evaluation fails
    seen: list[str] = []
    with pytest.raises(JobFailed) as e:
        api.wait(api.submit("evaluate", {"policy": broken}).id, timeout=120, on_change=lambda j: seen.append(j.status))
    assert e.value.job.status == "failed" and e.value.job.error and seen[-1] == "failed"
    with pytest.raises(Conflict, match="already failed"):
        api.cancel(e.value.job.id)
    job = api.wait(api.submit("generalize", {"repertories": [{"source": synergy_set(settings), "n_synergies": 2}], **GENERALIZE}).id, timeout=120)
    assert job.status == "succeeded" and job.output("generalization").url.startswith("/generalizations/")
    assert api.generalization(job).n_synergies == [2]


@pytest.mark.slow
def test_async_client_same_flows(app: Any, settings: Settings, celery_worker: Any) -> None:
    import asyncio

    async def flow() -> None:
        async with AsyncClient(BASE, transport=httpx.ASGITransport(app=app), retry=FAST_RETRY) as c:
            assert (await c.health()).status == "ok" and (await c.ready()).status == "ready"
            params = {"repertories": [{"source": synergy_set(settings), "n_synergies": 1}], **GENERALIZE}
            job = await c.wait((await c.submit("generalize", params)).id, timeout=120)
            assert [j.id async for j in c.jobs(kind="generalize")] == [job.id]
            g = await c.generalization(job)
            assert g.h.shape[-1] == 1 and g.target_error_cm.shape == g.home_error_cm.shape
            long = await c.submit("generalize", {**params, "cma": {"generations": 5000}})
            await c.cancel(long.id)
            with pytest.raises(JobCancelled) as e:
                await c.wait(long.id, timeout=60)
            assert e.value.job.id == long.id
            with pytest.raises(NotFound):
                await c.job(uuid.uuid4())

    asyncio.run(flow())
