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

TABLES = {"jobs", "policies", "evaluations", "synergy_sets", "generalizations", "sweeps", "experiments", "figures", "arrays", "api_keys", "job_series", "workers", "selections", "bodies"}
HEAD = "0009"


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
    # Back to 0001: the key, series, worker, selection and body tables go, the rest stays; and forward again.
    later = {"api_keys", "job_series", "workers", "selections", "bodies"}
    migrate.downgrade(url, "0001")
    assert migrate.current(url) == "0001"
    assert not later & _tables(url) and TABLES - later <= _tables(url)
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


def test_a_stored_policy_keeps_its_weights_down_to_the_zip_and_back(tmp_path: Path) -> None:
    """0004 stores weights; downgrading makes each policy's SB3 zip from them, and upgrading
    takes the zip's policy.pth again: the same tensors both ways."""
    import torch as th
    from sqlalchemy import text

    from synergy_core.results import weights_of
    from synergy_core.training.policy import load_weights
    from synergy_store.db import session_scope

    from .fakes import add_policy

    url = f"sqlite:///{tmp_path / 'p.sqlite'}"
    try:
        migrate.upgrade(url)
        with session_scope(url) as s:
            add_policy(s)
        with get_engine(url).connect() as conn:
            before = load_weights(conn.execute(text("SELECT weights FROM policies")).scalar_one())
        migrate.downgrade(url, "0003")
        with get_engine(url).connect() as conn:
            zipped = load_weights(weights_of(conn.execute(text("SELECT policy_zip FROM policies")).scalar_one()))
        migrate.upgrade(url)
        with get_engine(url).connect() as conn:
            after = load_weights(conn.execute(text("SELECT weights FROM policies")).scalar_one())
        for state in (zipped, after):
            assert state.keys() == before.keys() and all(th.equal(state[k], before[k]) for k in before)
    finally:
        dispose_all()


def test_downgrading_below_0005_drops_a_chunks_cells_and_keeps_single_results(tmp_path: Path) -> None:
    """0005 lets a sweep's chunk job store one generalization per cell; below it job_id is
    unique again: the downgrade deletes the chunk's cells and keeps every job's only one."""
    from sqlalchemy import func, select

    from synergy_store import jobs, outputs
    from synergy_store.db import session_scope
    from synergy_store.models import Generalization

    from .fakes import generalization_result

    url = f"sqlite:///{tmp_path / 'g.sqlite'}"
    try:
        migrate.upgrade(url)
        with session_scope(url) as s:
            chunk = jobs.create_job(s, "sweep_chunk", {}).id
            for cell in ([1, 0], [1, 1]):
                outputs.save_generalization(s, chunk, generalization_result(cell))
            alone = outputs.save_generalization(s, jobs.create_job(s, "generalize", {}).id, generalization_result([2])).id
        migrate.downgrade(url, "0004")
        assert migrate.current(url) == "0004"
        t = Generalization.__table__
        with get_engine(url).connect() as conn:
            assert conn.execute(select(t.c.id)).scalars().all() == [alone]
            assert conn.execute(select(func.count()).select_from(t).where(t.c.job_id == chunk)).scalar() == 0
        migrate.upgrade(url)
        _no_diff(url)
    finally:
        dispose_all()
