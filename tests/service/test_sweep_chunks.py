"""A sweep's cells in chunk jobs: each chunk searches its cells batched in one core call,
stores every cell's result and series point as it ends, and the map is the core's own
``sweep`` bit for bit, however the cells are dealt."""

from __future__ import annotations

import uuid
import warnings
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from synergy_core import sweep as core
from synergy_core.params import SweepParams
from synergy_store import outputs
from synergy_store.db import session_scope
from synergy_store.models import Generalization
from synergy_store.settings import Settings

from .conftest import wait_for
from .fakes import add_synergy_set, extraction

GRID = {"lh_values": [0, 1, 2], "ls_values": [0, 1]}


@pytest.fixture
def synergies(settings: Settings) -> list[str]:
    with session_scope(settings.database_url) as s:
        return [str(add_synergy_set(s, seed=i, max_l=2)) for i in range(2)]


def in_process(sources: list[str], cma: dict[str, Any]) -> np.ndarray:
    p = SweepParams.model_validate({"sources": sources, **GRID, "cma": cma})
    result, _ = core.sweep([extraction(0, max_l=2), extraction(1, max_l=2)], p)
    return result.cell_errors_cm


def run_sweep(client: TestClient, sources: list[str], cma: dict[str, Any]) -> dict:
    job = wait_for(client, client.post("/jobs", json={"kind": "sweep", "params": {"sources": sources, **GRID, "cma": cma}}).json()["id"])
    assert job["status"] == "succeeded", job
    return job


@pytest.mark.parametrize("chunks, kinds", [(0, ["sweep_chunk"]), (2, ["sweep_chunk", "sweep_chunk"]), (3, ["sweep_cell", "sweep_chunk", "sweep_chunk"])])
def test_chunks_give_the_core_map_bit_for_bit(client: TestClient, celery_worker: Any, settings: Settings, synergies: list[str], chunks: int, kinds: list[str]) -> None:
    settings.sweep_chunks = chunks  # 0: one per worker slot, and the test's worker has one
    cma = {"generations": 3, "repeats": 2}
    job = run_sweep(client, synergies, cma)
    assert sorted(c["kind"] for c in job["children"]) == sorted(kinds)
    sweep = client.get(job["outputs"][0]["url"]).json()
    served = np.array([[np.nan if v is None else v for v in row] for row in sweep["target_error_mean"]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the all-NaN cell L' = 0
        expected = np.nanmean(in_process(synergies, cma).reshape(3, 2, -1), -1)
    assert np.array_equal(served, expected, equal_nan=True)
    # one stored result per cell, each linked from the sweep's series
    points = [p for p in client.get(f"/jobs/{job['id']}/series").json()["items"] if "L_h" in p]
    assert sorted((p["L_h"], p["L_s"]) for p in points) == sorted(core.cells(SweepParams.model_validate({"sources": synergies, **GRID})))
    with session_scope(settings.database_url, write=False) as s:
        for p in points:
            row = s.get(Generalization, uuid.UUID(p["generalization_id"]))
            assert row is not None and str(row.job_id) == p["job_id"] and row.n_synergies == [p["L_h"], p["L_s"]]


def test_neighbour_starts_run_as_one_chunk_as_on_the_command_line(client: TestClient, celery_worker: Any, settings: Settings, synergies: list[str]) -> None:
    settings.sweep_chunks = 4
    cma = {"generations": 3, "repeats": 1, "init": "neighbour"}
    job = run_sweep(client, synergies, cma)
    assert [c["role"] for c in job["children"]] == ["chunk:0"]
    with session_scope(settings.database_url, write=False) as s:
        chunk = outputs.outputs_of_job(s, Generalization, uuid.UUID(job["children"][0]["id"]))
        served = {tuple(r.n_synergies): outputs.load_generalization(s, r).target_error_cm for r in chunk}
    p = SweepParams.model_validate({"sources": synergies, **GRID, "cma": cma})
    _, cells = core.sweep([extraction(0, max_l=2), extraction(1, max_l=2)], p)
    assert set(served) == set(cells) and all(np.array_equal(served[c], cells[c].target_error_cm) for c in cells)


def test_chunks_deal_every_cell_once_and_dear_cells_evenly() -> None:
    p = SweepParams.model_validate({"sources": ["a", "b"], "lh_values": list(range(9)), "ls_values": list(range(9))})
    dealt = core.chunks(p, 2)
    assert sorted(c for chunk in dealt for c in chunk) == sorted(core.cells(p)) and len(dealt) == 2
    dims = [sum(lh + ls for lh, ls in chunk) for chunk in dealt]
    assert abs(dims[0] - dims[1]) <= 8 and abs(len(dealt[0]) - len(dealt[1])) <= 1
    assert core.chunks(p, 1) == [core.cells(p)] and len(core.chunks(p, 500)) == 80


def test_a_chunk_run_again_searches_only_the_cells_it_had_not_stored(settings: Settings, synergies: list[str]) -> None:
    """A chunk whose worker died after storing some cells: the next run keeps those and
    stores the others, each cell once."""
    from synergy_store import jobs
    from synergy_worker import runner, steps

    cma = {"generations": 2, "repeats": 1}
    body = SweepParams.model_validate({"sources": synergies, **GRID, "cma": cma}).model_dump(mode="json")
    cells = [[1, 0], [1, 1], [2, 1]]
    with session_scope(settings.database_url) as s:
        jid = jobs.create_job(s, "sweep_chunk", {"sweep": body, "cells": cells}).id
    first = runner.claim(settings, jid)
    assert first is not None
    p = SweepParams.model_validate(body)
    _, alone = core.sweep([extraction(0, max_l=2), extraction(1, max_l=2)], p, only=[(1, 0)])
    with session_scope(settings.database_url) as s:
        kept = outputs.save_generalization(s, jid, alone[(1, 0)]).id
    with session_scope(settings.database_url) as s:  # its lease lapses: the next claim takes it over
        jobs.get_job(s, jid).lease_expires_at = jobs.db_now(s)  # type: ignore[union-attr]
    ctx = runner.claim(settings, jid)
    assert ctx is not None
    writer = steps.sweep_chunk(ctx)
    with session_scope(settings.database_url) as s:
        writer(s)
        rows = outputs.outputs_of_job(s, Generalization, jid)
        assert sorted(r.n_synergies for r in rows) == sorted(cells) and kept in {r.id for r in rows}
