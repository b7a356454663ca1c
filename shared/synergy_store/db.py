"""Engines and sessions. SQLite gets WAL and a busy timeout so the API and workers
(separate processes) can write the same file without 'database is locked' errors."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

SQLITE_BUSY_TIMEOUT_MS = 30_000

_engines: dict[str, Engine] = {}


def _sqlite_pragmas(dbapi_conn: Any, _record: Any) -> None:
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    cur.execute("PRAGMA foreign_keys=ON")
    # WAL is durable enough with NORMAL and much faster on small progress writes.
    cur.execute("PRAGMA synchronous=NORMAL")
    cur.close()


def make_engine(url: str, autocommit: bool = False) -> Engine:
    u = make_url(url)
    if u.get_backend_name() == "sqlite":
        if u.database and u.database != ":memory:":
            Path(u.database).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(url, connect_args={"timeout": SQLITE_BUSY_TIMEOUT_MS / 1000, "check_same_thread": False})
        event.listen(engine, "connect", _sqlite_pragmas)
        # Let SQLite's own locking decide; pysqlite's implicit BEGIN would defer the write
        # lock and make conditional updates race into SQLITE_BUSY instead of waiting.
        event.listen(engine, "begin", _begin)
        _disable_pysqlite_transactions(engine)
        return engine
    if autocommit:
        # For hot reads of single rows: no BEGIN, ROLLBACK or pre-ping round trips around
        # them (the caller retries once on a dropped connection). On PostgreSQL (READ
        # COMMITTED) each statement sees its own snapshot either way.
        return create_engine(url, isolation_level="AUTOCOMMIT")
    return create_engine(url, pool_pre_ping=True)


def _begin(conn: Any) -> None:
    # Writers take the write lock up front (BEGIN IMMEDIATE waits on busy_timeout); a
    # deferred transaction that reads and then writes can fail at once with SQLITE_BUSY
    # when another writer committed in between. Readers stay deferred and never block.
    conn.exec_driver_sql("BEGIN IMMEDIATE" if conn.get_execution_options().get("write") else "BEGIN")


def _disable_pysqlite_transactions(engine: Engine) -> None:
    @event.listens_for(engine, "connect")
    def _connect(dbapi_conn: Any, _record: Any) -> None:
        dbapi_conn.isolation_level = None


def get_engine(url: str, autocommit: bool = False) -> Engine:
    """One engine per URL; ``autocommit`` gives a second one for reads (SQLite: the same,
    its own BEGIN handling stays)."""
    autocommit = autocommit and make_url(url).get_backend_name() != "sqlite"
    key = f"{url}#autocommit" if autocommit else url
    if key not in _engines:
        _engines[key] = make_engine(url, autocommit)
    return _engines[key]


def dispose_all() -> None:
    for e in _engines.values():
        e.dispose()
    _engines.clear()
    _factories.clear()


_factories: dict[tuple[str, bool], sessionmaker[Session]] = {}


def session_factory(url: str, write: bool = False) -> sessionmaker[Session]:
    key = (url, write)
    if key not in _factories:
        engine = get_engine(url)
        _factories[key] = sessionmaker(engine.execution_options(write=True) if write else engine, expire_on_commit=False)
    return _factories[key]


@contextmanager
def session_scope(url: str, write: bool = True) -> Iterator[Session]:
    """One transaction: commit on success, roll back on error."""
    with session_factory(url, write)() as s:
        with s.begin():
            yield s
