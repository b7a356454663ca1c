"""The client and the workers: ``Client.workers()`` lists the live ones, typed; ``wait``
(and ``synergy jobs wait``) warns once, not blind, when no live worker serves the job's
queue, and stays quiet when one does. The real app in-process, a real worker thread."""

from __future__ import annotations

import argparse
import asyncio
import warnings
from typing import Any

import httpx
import pytest

from service.test_workers import BEAT, beating, settings  # noqa: F401  (fixtures)
from synergy_client import AsyncClient, Client, NoWorkerWarning, WaitTimeout, Worker
from synergy_client import cli
from synergy_store.settings import Settings
from synergy_worker import presence

from .conftest import BASE, FAST_RETRY
from .test_jobs import GENERALIZE, synergy_set



def test_workers_are_typed_and_the_async_client_agrees(api: Client, app: Any, beating: presence.WorkerBeat) -> None:  # noqa: F811
    (me,) = api.workers()
    assert isinstance(me, Worker) and me.name == beating.me.name and me.queues == ["compute", "train"] and me.current_job is None

    async def listed() -> list[Worker]:
        async with AsyncClient(BASE, transport=httpx.ASGITransport(app=app), retry=FAST_RETRY) as c:
            return await c.workers()

    # The worker may beat between the two reads: everything but the beat's time agrees.
    (again,) = asyncio.run(listed())
    assert again.model_copy(update={"last_beat": me.last_beat}) == me


def test_wait_warns_once_when_no_worker_serves_the_queue(api: Client) -> None:
    job = api.submit("train", {"preset": "smoke"})  # no worker: it stays queued
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(WaitTimeout) as e:
            api.wait(job.id, timeout=2 * BEAT + 1.0)
    # The job changed meanwhile (it now says it waits for a worker): still one warning.
    assert e.value.job is not None and e.value.job.message == "waiting for a worker on queue train"
    mine = [w for w in caught if issubclass(w.category, NoWorkerWarning)]
    assert len(mine) == 1, [str(w.message) for w in caught]
    assert str(mine[0].message).startswith(f"no live worker serves queue train: job {job.id} stays queued")


def test_wait_is_quiet_when_a_worker_serves_the_queue(api: Client, settings: Settings, beating: presence.WorkerBeat) -> None:  # noqa: F811
    params = {"repertories": [{"source": synergy_set(settings), "n_synergies": 1}], **GENERALIZE}
    with warnings.catch_warnings():
        warnings.simplefilter("error", NoWorkerWarning)
        assert api.wait(api.submit("generalize", params).id, timeout=120).status == "succeeded"


def test_jobs_wait_prints_the_warning_as_a_line(api: Client, capsys: pytest.CaptureFixture[str]) -> None:
    job = api.submit("train", {"preset": "smoke"})
    with pytest.raises(WaitTimeout):
        cli.cmd_wait(api, argparse.Namespace(id=str(job.id), timeout=2 * BEAT + 1.0))
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("warning: ")]
    assert lines == [f"warning: no live worker serves queue train: job {job.id} stays queued until one starts (`synergy worker --queues train`)"]
