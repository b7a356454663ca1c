"""Migrations on SQLite: upgrade from empty, downgrade/upgrade round trip, and the
migrated schema equals the models (no autogenerate diff)."""

from __future__ import annotations

from pathlib import Path

from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect

from synergy_store import migrate
from synergy_store.db import dispose_all, get_engine
from synergy_store.models import Base

TABLES = {"jobs", "policies", "evaluations", "synergy_sets", "generalizations", "sweeps", "experiments", "figures", "arrays", "api_keys", "job_series"}
HEAD = "0003"


def _tables(url: str) -> set[str]:
    return set(inspect(get_engine(url)).get_table_names())


def _no_diff(url: str) -> None:
    with get_engine(url).connect() as conn:
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []


def check_round_trip(url: str) -> None:
    migrate.upgrade(url)
    assert migrate.current(url) == HEAD
    assert TABLES <= _tables(url)
    _no_diff(url)
    # Back to 0001: the key and series tables go, the rest stays; and forward again.
    migrate.downgrade(url, "0001")
    assert migrate.current(url) == "0001"
    assert not {"api_keys", "job_series"} & _tables(url) and TABLES - {"api_keys", "job_series"} <= _tables(url)
    migrate.upgrade(url)
    assert migrate.current(url) == HEAD and "api_keys" in _tables(url)
    _no_diff(url)
    migrate.downgrade(url, "base")
    assert migrate.current(url) is None
    assert not TABLES & _tables(url)
    migrate.upgrade(url)
    assert migrate.current(url) == HEAD
    _no_diff(url)


def test_sqlite_upgrade_downgrade_upgrade(tmp_path: Path) -> None:
    try:
        check_round_trip(f"sqlite:///{tmp_path / 'm.sqlite'}")
    finally:
        dispose_all()
