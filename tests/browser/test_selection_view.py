"""A select job's page in headless Chromium: the validation scores as a grid of the pairs
searched, the chosen pair marked, every candidate with whether it qualified."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from synergy_core.selection import PairScore, SelectionResult
from synergy_store import jobs, outputs
from synergy_store.db import session_scope

from .conftest import service
from .test_dashboard import SHOTS

pytestmark = pytest.mark.slow

RESULT = SelectionResult(
    candidates=[
        {"name": "h@4000000", "plane": "horizontal", "own_error_cm": 0.81, "own_home_cm": 0.3, "qualified": True},
        {"name": "h@8000000", "plane": "horizontal", "own_error_cm": 0.79, "own_home_cm": 0.3, "qualified": True},
        {"name": "h@1000000", "plane": "horizontal", "own_error_cm": 3.2, "own_home_cm": 2.0, "qualified": False},
        {"name": "s@8000000", "plane": "sagittal", "own_error_cm": 0.83, "own_home_cm": 0.4, "qualified": True},
        {"name": "s@6000000", "plane": "sagittal", "own_error_cm": 0.95, "own_home_cm": 0.4, "qualified": True},
    ],
    pairs=[
        PairScore("h@4000000", "s@8000000", {"lower": 1.2, "tilted": 1.0}, {"lower": 0.3, "tilted": 0.3}, "horizontal"),
        PairScore("h@8000000", "s@8000000", {"lower": 1.4, "tilted": 1.2}, {"lower": 0.3, "tilted": 0.3}, "horizontal"),
        PairScore("h@4000000", "s@6000000", {"lower": 0.9, "tilted": 0.8}, {"lower": 0.3, "tilted": 0.3}, "sagittal"),
    ],
    chosen=("h@4000000", "s@6000000"),
    bounds_cm={"horizontal": 1.0, "sagittal": 1.0},
    rule={"validation_sets": ["lower", "tilted"], "cell": [5, 5], "repeats": 2, "generations": 500},
    searches=96,
    search_wall_s=40.4,
)


def test_the_select_page_shows_the_grid_with_the_chosen_pair_and_the_candidates(page: Any, tmp_path: Path) -> None:
    with service(tmp_path) as (base, settings):
        with session_scope(settings.database_url) as s:
            job = jobs.create_job(s, "select", {"horizontal": ["h"], "sagittal": ["s"]})
            job.status, job.progress = "succeeded", 1.0
            outputs.save_selection(s, job.id, RESULT.record())
            job_id = job.id
        page.goto(f"{base}/ui/jobs/{job_id}")
        page.locator("#selection-grid").wait_for(timeout=10_000)
        rows = page.locator("#selection-grid tbody tr")
        assert rows.count() == 2  # the qualified horizontal candidates only
        heads = page.locator("#selection-grid thead th").all_inner_texts()
        assert heads[1:] == ["s@8000000", "s@6000000"]
        chosen = page.locator('#selection-grid td.chosen')
        assert chosen.count() == 1 and chosen.get_attribute("data-pair") == "h@4000000|s@6000000"
        assert chosen.inner_text() == "0.850 ★"
        assert page.locator('td[data-pair="h@8000000|s@6000000"]').inner_text() == ""  # never searched
        assert page.locator("#selection-chosen").inner_text() == "chosen: h@4000000 + s@6000000"
        assert "no" in page.locator("table.kv tbody tr", has_text="h@1000000").inner_text()
        assert "96 searches in 40 s" in page.locator("#view").inner_text()
        if SHOTS:
            page.screenshot(path=str(Path(SHOTS) / "select.png"), full_page=True)


def test_an_experiment_page_shows_each_arms_selection_grid_once_chosen(page: Any, tmp_path: Path) -> None:
    with service(tmp_path) as (base, settings):
        with session_scope(settings.database_url) as s:
            exp = jobs.create_job(s, "experiment", {"preset": "smoke", "candidates": 2})
            exp.status = "running"
            for arm, status in (("original", "succeeded"), ("shorter", "running")):
                child = jobs.create_job(s, "select", {"horizontal": ["h"], "sagittal": ["s"]}, parent_id=exp.id, role=f"select:{arm}")
                child.status = status
                if status == "succeeded":
                    outputs.save_selection(s, child.id, RESULT.record())
            exp_id = exp.id
        page.goto(f"{base}/ui/jobs/{exp_id}")
        page.locator("#selection-grid-original").wait_for(timeout=10_000)
        assert page.locator("#selection-grid-original td.chosen").get_attribute("data-pair") == "h@4000000|s@6000000"
        assert page.locator("#selection-chosen-original").inner_text() == "chosen: h@4000000 + s@6000000"
        assert "original arm" in page.locator("#selections").inner_text()
        assert page.locator("#selection-grid-shorter").count() == 0  # still choosing
