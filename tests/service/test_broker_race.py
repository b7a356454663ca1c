"""Two processes declaring the same queue of the SQLite broker at the same instant (the API's
first publish and the embedded worker's start did, and the worker died of it). kombu's
SQL transport makes a queue's row by "select, then insert", so both may see no row and
both insert. ``declare_queues`` must come through every such race, and leave one row."""

from __future__ import annotations

import multiprocessing as mp
import sqlite3
from pathlib import Path
from typing import Any

import pytest

from synergy_store.broker import declare_queues, make_celery
from synergy_store.settings import Settings

ROUNDS = 30
CTX = mp.get_context("fork")  # the children need this process's imports, not a fresh start


def _declare(url: str, queue: str, barrier: Any, results: Any, raw: bool, warm: bool) -> None:
    app = make_celery(Settings(broker_url=url))
    try:
        if warm:  # the engine open before the barrier, so the two inserts meet closely
            with app.connection_for_write() as conn:
                conn.default_channel.session
        barrier.wait(timeout=60)
        if raw:  # what a worker's consumer (or a first publish) does by itself
            with app.connection_for_write() as conn:
                conn.default_channel.queue_declare(queue=queue)
        else:
            declare_queues(app, [queue])
        results.put("ok")
    except Exception as e:
        results.put(f"{type(e).__name__}: {e}"[:300])


def race(url: str, queue: str, raw: bool = False, warm: bool = True, n: int = 2) -> list[str]:
    barrier, results = CTX.Barrier(n), CTX.Queue()
    procs = [CTX.Process(target=_declare, args=(url, queue, barrier, results, raw, warm)) for _ in range(n)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=120)
    return [results.get(timeout=10) for _ in procs]


def queue_rows(path: Path) -> dict[str, int]:
    with sqlite3.connect(path) as db:
        return dict(db.execute("SELECT name, COUNT(*) FROM kombu_queue GROUP BY name").fetchall())


def fresh_broker(tmp_path: Path, name: str) -> tuple[Path, str]:
    """A broker file whose tables exist (made by one process alone)."""
    path = tmp_path / name
    url = f"sqla+sqlite:///{path}"
    assert race(url, "setup", warm=False, n=1) == ["ok"]
    return path, url


def test_two_processes_declaring_one_queue_at_once_both_succeed(tmp_path: Path) -> None:
    # On a new file the two also race to create kombu's tables ("table already exists").
    path = tmp_path / "new.sqlite"
    assert race(f"sqla+sqlite:///{path}", "first", warm=False) == ["ok", "ok"]
    assert queue_rows(path) == {"first": 1}

    path, url = fresh_broker(tmp_path, "broker.sqlite")
    outcomes = {f"race-{i}": race(url, f"race-{i}") for i in range(ROUNDS)}
    failed = {q: o for q, o in outcomes.items() if o != ["ok", "ok"]}
    assert failed == {}
    assert queue_rows(path) == {"setup": 1} | {q: 1 for q in outcomes}


def test_kombu_alone_loses_that_race(tmp_path: Path) -> None:
    """The race is real, and the test above meets it: the same two processes declaring
    through kombu alone (today's worker start-up) fail within a few rounds."""
    _, url = fresh_broker(tmp_path, "broker.sqlite")
    for i in range(3 * ROUNDS):
        lost = [o for o in race(url, f"raw-{i}", raw=True) if o != "ok"]
        if lost:
            assert "IntegrityError" in lost[0] and "kombu_queue.name" in lost[0]
            return
    pytest.fail(f"{3 * ROUNDS} rounds and kombu never lost the race: the barrier does not make the declarations meet")
