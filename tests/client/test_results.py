"""Result helpers: numpy arrays equal to the service's JSON, typed rows, downloads."""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
import pytest

from service.fakes import ROWS, add_policy, add_synergy_set, evaluation, finished_job
from synergy_client import Client, Experiment, Synergies
from synergy_core.results import SweepResult
from synergy_core.selection import PairScore, SelectionResult
from synergy_store import outputs
from synergy_store.db import session_scope
from synergy_store.settings import Settings

PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 16
ROW = {"target_set": "frontal", "method": "synergies", "source": "horizontal+sagittal", "L_h": 5, "L_s": 4,
       "target_error_cm": {"mean": 0.76, "std": 0.25}, "initial_error_cm": {"mean": 0.4, "std": 0.1}}
POLICY_ROW = {"target_set": "frontal", "method": "policy", "source": "horizontal", "L_h": None, "L_s": None,
              "target_error_cm": {"mean": 9.4, "std": 3.0}, "initial_error_cm": {"mean": 1.0, "std": 0.5}, "arm": "original"}

SELECTION = SelectionResult(
    candidates=[{"name": n, "plane": p, "own_error_cm": e, "own_home_cm": 0.4, "qualified": e <= 1.0} for n, p, e in (("h0", "horizontal", 0.8), ("h1", "horizontal", 1.2), ("s0", "sagittal", 0.9))],
    pairs=[PairScore("h0", "s0", {"lower": 1.1, "tilted": 0.9}, {"lower": 0.5, "tilted": 0.4}, "horizontal")],
    chosen=("h0", "s0"),
    bounds_cm={"horizontal": 1.0, "sagittal": 1.0},
    rule={"validation_sets": ["lower", "tilted"], "cell": [5, 5]},
    searches=32,
    search_wall_s=12.5,
)


@pytest.fixture
def stored(settings: Settings) -> dict[str, uuid.UUID]:
    with session_scope(settings.database_url) as s:
        pol = add_policy(s)
        ev = outputs.save_evaluation(s, finished_job(s, "evaluate"), evaluation(2), pol, {"name": "original"}, {"target_set": "horizontal"}).id
        nan = np.full((2, 3), np.nan)
        nan[1, :] = [1.5, 2.5, 3.5]
        nan[0, 1:] = [4.5, 5.5]
        sw = SweepResult(lh_values=[0, 1], ls_values=[0, 1, 2], target_error_mean=nan, target_error_std=nan / 10, home_error_mean=nan,
                         home_error_std=nan, cell_errors_cm=np.zeros((2, 3, 1, 8)), cell_home_errors_cm=np.zeros((2, 3, 1, 8)))
        swid = outputs.save_sweep(s, finished_job(s, "sweep"), sw).id
        ex = outputs.save_experiment(s, finished_job(s, "experiment"), [POLICY_ROW, ROW], {"preset": "demo"}).id
        outputs.save_figure(s, "experiment", ex, "table3", PNG)
        syn = add_synergy_set(s, seed=1, max_l=3)
        sel = outputs.save_selection(s, finished_job(s, "select"), SELECTION.record()).id
    return {"policy": pol, "synergy": syn, "evaluation": ev, "sweep": swid, "experiment": ex, "selection": sel}


def test_synergy_matrices_equal_the_json_values(api: Client, stored: dict, faults) -> None:
    syn = api.synergies(stored["synergy"])
    assert isinstance(syn, Synergies) and sorted(syn.W) == sorted(syn.H) == [1, 2, 3]
    as_json = api.synergy_set(stored["synergy"])  # every L as JSON
    for n in (1, 2, 3):
        assert syn.W[n].shape == (ROWS, n) and syn.H[n].shape == (n, 8)
        assert np.array_equal(syn.W[n], as_json.synergies[str(n)].W) and np.array_equal(syn.H[n], as_json.synergies[str(n)].H)
        assert syn.r2[n - 1] == as_json.synergies[str(n)].r2
    assert np.array_equal(syn.r2, np.asarray(as_json.r2_curve)) and syn.info.X_shape == [ROWS, 8]
    assert sum(1 for m, p in faults.seen if p == f"/synergies/{stored['synergy']}") == 2 * 3 + 1 + 1  # npy per matrix
    X = api.synergy_matrix(stored["synergy"], "X")
    assert X.shape == (ROWS, 8) and X.dtype == np.float64


def test_sweep_maps_are_arrays_with_none_at_l_zero(api: Client, stored: dict) -> None:
    sw = api.sweep(stored["sweep"])
    assert sw.target_error_mean.shape == (2, 3) and np.isnan(sw.target_error_mean[0, 0])
    assert sw.cell(0, 0) is None
    assert sw.cell(1, 2).target_error_mean == 3.5 and sw.cell(0, 1).target_error_std == pytest.approx(0.45)
    assert sw.best_cell is not None and (sw.best_cell.L_h, sw.best_cell.L_s) == (1, 0)
    assert sw.cell_errors_cm.shape == (2, 3, 1, 8)
    assert sw.model_dump(mode="json")["target_error_mean"][0] == [None, 4.5, 5.5]  # back to the service's JSON


def test_experiment_rows_are_typed_and_print_as_markdown(api: Client, stored: dict, tmp_path: Path) -> None:
    exp = api.experiment(stored["experiment"])
    assert isinstance(exp, Experiment) and exp.meta == {"preset": "demo"}
    policy_row, row = exp.rows
    assert (row.L_h, row.L_s, row.target_error_cm.mean, row.arm) == (5, 4, 0.76, "original") and policy_row.L_h is None
    md = exp.to_markdown().splitlines()
    assert md[0].startswith("| target set | method |") and len(md) == 4
    assert md[3] == "| frontal | synergies | horizontal+sagittal | 5 | 4 | 0.760 ± 0.250 | 0.400 ± 0.100 |"
    assert md[2] == "| frontal | policy | horizontal |  |  | 9.400 ± 3.000 | 1.000 ± 0.500 |"
    [fig] = api.figures(exp.url)
    assert fig == exp.figures[0] and fig.name == "table3"
    assert api.figure(fig.url, tmp_path / "t3.png").read_bytes() == PNG


def test_policy_evaluation_and_download(api: Client, stored: dict, tmp_path: Path) -> None:
    p = api.policy(stored["policy"])
    assert p.steps == 1000 and p.target_set == "horizontal" and p.arm == {"name": "original"}
    path = api.download_policy(p.id, tmp_path / "sub" / "policy.zip")
    assert path.read_bytes().startswith(b"PK") and path.stat().st_size == p.size_bytes
    ev = api.evaluation(stored["evaluation"])
    assert ev.actions.shape == (8, 100, 7) and ev.hand.shape == (8, 101, 3)
    assert ev.summary.target_error_cm.mean == pytest.approx(float(np.mean(ev.target_error_cm)))


def test_a_selection_reads_back_typed(api: Client, stored: dict) -> None:
    sel = api.selection(stored["selection"])
    assert (sel.chosen.horizontal, sel.chosen.sagittal) == ("h0", "s0")
    assert [c.qualified for c in sel.candidates] == [True, False, True]
    assert sel.pairs[0].score_cm == pytest.approx(1.0) and sel.pairs[0].per_set_cm == {"lower": 1.1, "tilted": 0.9}
