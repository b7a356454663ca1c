"""Integration tests: the service flows against the real PostgreSQL and Redis on this
machine. Each run gets a fresh PostgreSQL database (dropped afterwards) and its own Redis
database index, so nothing else on the servers is touched. Skipped, with the reason, when
a server is unreachable."""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from synergy_store import migrate
from synergy_store.db import dispose_all
from synergy_store.settings import Settings

from service.conftest import celery_app, celery_worker, celery_worker_parameters, client  # noqa: F401  (fixtures)

PG_ADMIN_URL = os.environ.get("SYNERGY_TEST_POSTGRES_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test")
REDIS_URL = os.environ.get("SYNERGY_TEST_REDIS_URL", "redis://127.0.0.1:6379/13")


def _pg_reason() -> str | None:
    try:
        with create_engine(PG_ADMIN_URL, connect_args={"connect_timeout": 3}).connect() as c:
            c.execute(text("SELECT 1"))
    except Exception as e:
        return f"PostgreSQL unreachable at {make_url(PG_ADMIN_URL).render_as_string(hide_password=True)}: {type(e).__name__}"
    return None


def _redis_reason() -> str | None:
    try:
        import redis

        redis.Redis.from_url(REDIS_URL, socket_connect_timeout=3).ping()
    except Exception as e:
        return f"Redis unreachable at {REDIS_URL}: {type(e).__name__}"
    return None


@pytest.fixture(scope="session")
def pg_url() -> Iterator[str]:
    reason = _pg_reason()
    if reason:
        pytest.skip(reason)
    name = f"synergy_it_{uuid.uuid4().hex[:10]}"
    admin = create_engine(PG_ADMIN_URL, isolation_level="AUTOCOMMIT")
    with admin.connect() as c:
        c.execute(text(f'CREATE DATABASE "{name}"'))
    url = make_url(PG_ADMIN_URL).set(database=name).render_as_string(hide_password=False)
    yield url
    dispose_all()
    with admin.connect() as c:
        c.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
    admin.dispose()


@pytest.fixture(scope="session")
def redis_url() -> str:
    reason = _redis_reason()
    if reason:
        pytest.skip(reason)
    return REDIS_URL


@pytest.fixture
def settings(tmp_path: Path, pg_url: str, redis_url: str) -> Iterator[Settings]:
    """PostgreSQL store (schema rebuilt per test) and the Redis broker."""
    migrate.downgrade(pg_url, "base") if migrate.current(pg_url) else None
    migrate.upgrade(pg_url)
    s = Settings(data_dir=tmp_path, database_url=pg_url, broker_url=redis_url, heartbeat_seconds=0.2, lease_seconds=30.0, auth="off")
    yield s
    _purge(redis_url)


def _purge(url: str) -> None:
    import redis

    r = redis.Redis.from_url(url)
    for q in ("train", "compute"):
        r.delete(q)
    r.delete("unacked", "unacked_index")


def pytest_collection_modifyitems(items: list[Any]) -> None:
    here = Path(__file__).parent
    for item in items:
        if here in Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.integration)
