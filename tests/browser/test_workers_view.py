"""The workers under the jobs list, in headless Chromium: who serves which queue and what
each runs, and a queue nobody serves named as such, following the store without a reload."""

from __future__ import annotations

import uuid
from pathlib import Path
from typing import Any

import pytest

from synergy_store import workers
from synergy_store.db import session_scope

from .conftest import Watch, service

pytestmark = pytest.mark.slow


def beat(url: str, name: str, queues: list[str], running: list[uuid.UUID]) -> None:
    """A worker's row as that worker's own heartbeat writes it."""
    with session_scope(url) as s:
        workers.beat(s, workers.Presence(name=name, host="node-1", pid=4321, queues=queues, concurrency=2), running)


def test_the_list_shows_the_live_workers_and_a_queue_nobody_serves(page: Any, tmp_path: Path) -> None:
    with service(tmp_path, worker_heartbeat_seconds=60.0) as (base, settings):
        watch = Watch(page, base)
        page.goto(f"{base}/ui/")
        body = page.locator("#workers")
        body.get_by_text("no live worker: queued jobs wait until one starts").wait_for()

        job = uuid.uuid4()
        beat(settings.database_url, "synergy-4321@node-1", ["compute"], [job])
        row = page.locator('#workers tr.worker[data-name="synergy-4321@node-1"]')
        row.wait_for()
        assert row.locator("td.queues").inner_text() == "compute"
        assert row.locator(f'td.running a[href="/ui/jobs/{job}"]').count() == 1
        assert body.locator("tr.unserved").inner_text() == "no live worker on queue train: its jobs wait"

        beat(settings.database_url, "synergy-99@node-2", ["train"], [])
        page.locator('#workers tr.worker[data-name="synergy-99@node-2"]').wait_for()
        assert body.locator("tr.unserved").count() == 0
        assert page.locator('#workers tr.worker[data-name="synergy-99@node-2"] td.running').inner_text() == "idle"
        assert watch.errors == [] and watch.foreign == []
