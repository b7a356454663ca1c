"""End to end: HTTP -> worker -> database -> HTTP for a small experiment (real PPO,
NMF, CMA-ES at the smallest budgets), and a real PPO job cancelled mid-run."""

from __future__ import annotations

import io
import time
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from .conftest import wait_for

pytestmark = pytest.mark.slow

TINY = {"kind": "experiment", "params": {"preset": "smoke", "train_steps": 2000, "generations": 3, "seed": 0}}
ROW_KEYS = {"target_set", "method", "source", "L_h", "L_s", "target_error_cm", "initial_error_cm"}


def test_small_experiment_end_to_end(client: TestClient, celery_worker: Any) -> None:
    job = wait_for(client, client.post("/jobs", json=TINY).json()["id"], timeout=400)
    assert job["status"] == "succeeded", job["error"]
    roles = {c["role"] for c in job["children"]}
    assert {"train:horizontal", "train:sagittal", "extract:horizontal", "extract:sagittal", "sweep:frontal", "sweep:upper", "progress"} <= roles
    assert all(c["status"] == "succeeded" for c in job["children"])

    exp = client.get(job["outputs"][0]["url"]).json()
    rows = exp["rows"]
    assert rows and all(ROW_KEYS <= set(r) for r in rows)
    assert {r["target_set"] for r in rows} >= {"horizontal", "sagittal", "frontal", "upper"}
    for r in rows:
        for k in ("target_error_cm", "initial_error_cm"):
            assert set(r[k]) == {"mean", "std"} and r[k]["mean"] >= 0
    names = {f["name"] for f in exp["figures"]}
    assert "table3" in names and "error_maps" in names, exp["meta"].get("figure_error")
    png = client.get(f"{exp['url']}/figures/table3")
    assert png.headers["content-type"] == "image/png" and png.content.startswith(b"\x89PNG")

    # The synergy matrix read back: 1400 x L, non-negative, R^2 in [0, 1], and X is the
    # split of the very torques stored with the extraction's evaluation.
    syn = client.get(f"/synergies/{exp['meta']['synergies']['horizontal']}").json()
    assert all(0.0 <= r2 <= 1.0 for r2 in syn["r2_curve"])
    ev = client.get(f"/evaluations/{syn['evaluation_id']}").json()
    a = np.array(ev["actions"])
    n, t, m = a.shape
    X = np.load(io.BytesIO(client.get(syn["url"], params={"format": "npy", "matrix": "X"}).content), allow_pickle=False)
    expected = np.concatenate([np.maximum(a, 0).reshape(n, -1), np.maximum(-a, 0).reshape(n, -1)], axis=1).T
    assert X.shape == (2 * m * t, n) == (1400, 8) and np.allclose(X, expected)
    for key, s in syn["synergies"].items():
        W, H = np.array(s["W"]), np.array(s["H"])
        L = int(key)
        assert W.shape == (1400, L) and H.shape == (L, n) and (W >= 0).all() and (H >= 0).all()
        WH = (W @ H).T
        a_hat = (WH[:, : 700] - WH[:, 700:]).reshape(n, t, m)
        r2 = 1 - ((a - a_hat) ** 2).sum() / ((a - a.mean()) ** 2).sum()
        assert abs(r2 - s["r2"]) < 0.05 and -1e-9 <= r2 <= 1.0

    sweep = client.get(f"/sweeps/{exp['meta']['sweeps']['frontal']}").json()
    grid = np.array(sweep["target_error_mean"], dtype=float)
    assert grid.shape == (len(sweep["lh_values"]), len(sweep["ls_values"])) and np.isnan(grid[0, 0])
    policy = client.get(f"/policies/{exp['meta']['policies']['horizontal']}").json()
    assert policy["learning_curve"] and client.get(policy["download_url"]).content[:2] == b"PK"

    # The same policy's synergies from its trials on another arm: the evaluation records that arm.
    body = {"kind": "extract", "params": {"policy": policy["id"], "arm": {"name": "shorter"}, "max_synergies": 2}}
    other = wait_for(client, client.post("/jobs", json=body).json()["id"], timeout=120)
    assert other["status"] == "succeeded", other["error"]
    (link,) = [o for o in other["outputs"] if o["type"] == "synergy_set"]
    moved = client.get(link["url"]).json()
    assert client.get(f"/evaluations/{moved['evaluation_id']}").json()["arm"]["name"] == "shorter"
    assert client.get(f"/evaluations/{syn['evaluation_id']}").json()["arm"]["name"] == "original"


def test_cancel_stops_real_ppo_within_seconds(client: TestClient, celery_worker: Any) -> None:
    body = {"kind": "train", "params": {"preset": "smoke", "total_steps": 2_000_000}}
    jid = client.post("/jobs", json=body).json()["id"]
    wait_for(client, jid, until=lambda j: j["status"] == "running" and j["progress"] > 0, timeout=120)
    t0 = time.monotonic()
    client.post(f"/jobs/{jid}/cancel")
    job = wait_for(client, jid, timeout=90)
    # The core checks between PPO steps, not inside an update: a few seconds on an idle
    # machine, up to ~20 s on a loaded 2-core box. The 2M-step job would run for many
    # minutes, so a minute's bound still shows the cancel stopped it, without flaking.
    assert job["status"] == "cancelled" and time.monotonic() - t0 < 60 and job["outputs"] == []
