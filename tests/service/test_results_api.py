"""Read-back endpoints on outputs put into the store directly (no worker needed)."""

from __future__ import annotations

import io
import uuid

import numpy as np
import pytest
from fastapi.testclient import TestClient

from synergy_core.results import SweepResult
from synergy_store import outputs
from synergy_store.db import session_scope
from synergy_store.settings import Settings

from .fakes import ROWS, add_policy, add_synergy_set, evaluation, finished_job

PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 16


@pytest.fixture
def stored(settings: Settings) -> dict[str, uuid.UUID]:
    with session_scope(settings.database_url) as s:
        pol = add_policy(s)
        syn = add_synergy_set(s, seed=1, max_l=3)
        ev = outputs.save_evaluation(s, finished_job(s, "evaluate"), evaluation(2), pol, {"name": "original"}, {"target_set": "horizontal"}).id
        nan = np.full((2, 2), np.nan)
        nan[1, 1] = 1.5
        sw = SweepResult(lh_values=[0, 1], ls_values=[0, 1], target_error_mean=nan, target_error_std=nan, home_error_mean=nan,
                         home_error_std=nan, cell_errors_cm=np.zeros((2, 2, 1, 8)), cell_home_errors_cm=np.zeros((2, 2, 1, 8)))
        swid = outputs.save_sweep(s, finished_job(s, "sweep"), sw).id
        rows = [{"target_set": "frontal", "method": "synergies", "source": "horizontal+sagittal", "L_h": 1, "L_s": 1,
                 "target_error_cm": {"mean": 1.0, "std": 0.5}, "initial_error_cm": {"mean": 0.4, "std": 0.1}}]
        ex = outputs.save_experiment(s, finished_job(s, "experiment"), rows, {"preset": "smoke"}).id
        outputs.save_figure(s, "experiment", ex, "table3", PNG)
        outputs.save_figure(s, "sweep", swid, "error_map", PNG)
    return {"policy": pol, "synergy": syn, "evaluation": ev, "sweep": swid, "experiment": ex}


def test_policy_and_download(client: TestClient, stored: dict) -> None:
    r = client.get(f"/policies/{stored['policy']}").json()
    assert r["target_set"] == "horizontal" and r["steps"] == 1000 and r["download_url"].endswith("/download")
    d = client.get(r["download_url"])
    assert d.status_code == 200 and d.headers["content-type"] == "application/zip" and d.content.startswith(b"PK")


def test_synergies_json_has_w_h_r2(client: TestClient, stored: dict) -> None:
    r = client.get(f"/synergies/{stored['synergy']}").json()
    assert r["max_synergies"] == 3 and len(r["r2_curve"]) == 3 and r["X_shape"] == [ROWS, 8]
    for k in ("1", "2", "3"):
        W = np.array(r["synergies"][k]["W"])
        assert W.shape == (ROWS, int(k)) and (W >= 0).all()
        assert np.array(r["synergies"][k]["H"]).shape == (int(k), 8)
    one = client.get(f"/synergies/{stored['synergy']}", params={"n": 2}).json()
    assert list(one["synergies"]) == ["2"]


def test_synergies_npy_and_csv(client: TestClient, stored: dict) -> None:
    r = client.get(f"/synergies/{stored['synergy']}", params={"format": "npy", "n": 2})
    W = np.load(io.BytesIO(r.content), allow_pickle=False)
    assert W.shape == (ROWS, 2)
    c = client.get(f"/synergies/{stored['synergy']}", params={"format": "csv"})
    assert c.headers["content-type"].startswith("text/csv")
    assert np.loadtxt(io.StringIO(c.text), delimiter=",").shape == (ROWS, 3)
    X = np.load(io.BytesIO(client.get(f"/synergies/{stored['synergy']}", params={"format": "npy", "matrix": "X"}).content))
    assert X.shape == (ROWS, 8)


@pytest.mark.parametrize("query", [{"n": 4}, {"n": 0}, {"n": "x"}, {"format": "xml"}, {"matrix": "Q"}, {"format": "csv", "n": 9}])
def test_synergies_bad_queries_are_422(client: TestClient, stored: dict, query: dict) -> None:
    assert client.get(f"/synergies/{stored['synergy']}", params=query).status_code == 422


def test_evaluation(client: TestClient, stored: dict) -> None:
    r = client.get(f"/evaluations/{stored['evaluation']}").json()
    assert np.array(r["actions"]).shape == (8, 100, 7) and set(r["summary"]) == {"target_error_cm", "initial_error_cm"}


def test_sweep_nan_cells_are_null(client: TestClient, stored: dict) -> None:
    r = client.get(f"/sweeps/{stored['sweep']}").json()
    assert r["target_error_mean"] == [[None, None], [None, 1.5]] and r["best_cell"] == {"L_h": 1, "L_s": 1}
    assert r["figures"][0]["name"] == "error_map"


def test_experiment_rows_and_figures(client: TestClient, stored: dict) -> None:
    r = client.get(f"/experiments/{stored['experiment']}").json()
    row = r["rows"][0]
    assert set(row) >= {"target_set", "method", "source", "L_h", "L_s", "target_error_cm", "initial_error_cm"}
    assert client.get(f"/experiments/{stored['experiment']}/figures").json()[0]["name"] == "table3"
    f = client.get(f"/experiments/{stored['experiment']}/figures/table3")
    assert f.status_code == 200 and f.headers["content-type"] == "image/png" and f.content == PNG
    assert client.get(f"/experiments/{stored['experiment']}/figures/table3.png").status_code == 200
    assert client.get(f"/experiments/{stored['experiment']}/figures/nope").status_code == 404
    assert client.get(f"/experiments/{stored['experiment']}/figures/..%2F..%2Fetc").status_code in (404, 422)
    assert client.get(f"/experiments/{stored['experiment']}/figures/" + "x" * 100).status_code == 422


def test_ids_of_another_kind_are_404(client: TestClient, stored: dict) -> None:
    assert client.get(f"/synergies/{stored['policy']}").status_code == 404
    assert client.get(f"/policies/{stored['synergy']}/download").status_code == 404
