"""Shipped policies through the service: a train job asking for one returns it untrained."""

from __future__ import annotations

import json
from typing import Any

from fastapi.testclient import TestClient

from synergy_core.training.shipped import SHIPPED_POLICY_DIR

from .conftest import wait_for


def test_a_shipped_train_job_returns_the_shipped_policy(client: TestClient, celery_worker: Any) -> None:
    sidecar = json.loads((SHIPPED_POLICY_DIR / "original_horizontal.json").read_text())
    body = {"kind": "train", "params": {"shipped": True, "task": {"target_set": "horizontal"}}}
    job = wait_for(client, client.post("/jobs", json=body).json()["id"])
    assert job["status"] == "succeeded", job
    (out,) = [o for o in job["outputs"] if o["type"] == "policy"]
    policy = client.get(out["url"]).json()
    assert policy["steps"] == sidecar["steps"] and policy["wall_time_s"] == sidecar["wall_time_s"]
    assert len(policy["learning_curve"]) == len(sidecar["learning_curve"])
    # the shipped policy goes on like any trained one: evaluate it through the API
    body = {"kind": "evaluate", "params": {"policy": out["id"], "task": {"target_set": "horizontal"}}}
    ev = wait_for(client, client.post("/jobs", json=body).json()["id"])
    assert ev["status"] == "succeeded", ev
    summary = client.get(ev["outputs"][0]["url"]).json()["summary"]
    assert summary["target_error_cm"]["mean"] < 1.0 and summary["initial_error_cm"]["mean"] < 1.0


def test_not_shipped_means_trained_as_asked(client: TestClient, celery_worker: Any) -> None:
    body = {"kind": "train", "params": {"shipped": True, "preset": "smoke", "total_steps": 1000, "arm": {"name": "original"},
                                        "task": {"target_set": "upper"}, "n_envs": 2}}
    job = wait_for(client, client.post("/jobs", json=body).json()["id"])
    assert job["status"] == "succeeded", job
    (out,) = [o for o in job["outputs"] if o["type"] == "policy"]
    assert client.get(out["url"]).json()["steps"] < 5000  # trained here, with the budget asked for


def test_demo_experiment_starts_from_the_shipped_policies(client: TestClient, celery_worker: Any) -> None:
    body = {"kind": "experiment", "params": {"preset": "demo", "generations": 3, "arm_transfer": False}}
    job = wait_for(client, client.post("/jobs", json=body).json()["id"], timeout=600)
    assert job["status"] == "succeeded", job
    trains = [c for c in job["children"] if c["role"].startswith("train:")]
    assert {c["role"] for c in trains} == {"train:horizontal", "train:sagittal"}
    for child in trains:  # each train child handed back its shipped policy, untrained
        out = client.get(child["url"]).json()["outputs"][0]
        name = f"original_{child['role'].split(':')[1]}"
        assert client.get(out["url"]).json()["steps"] == json.loads((SHIPPED_POLICY_DIR / f"{name}.json").read_text())["steps"]
    assert not any(c["role"] in ("sweep:horizontal", "sweep:sagittal") for c in job["children"])
    exp = next(o for o in job["outputs"] if o["type"] == "experiment")
    rows = client.get(exp["url"]).json()["rows"]
    cells = {(r["target_set"], r["L_h"], r["L_s"]) for r in rows if r["method"] == "synergies" and r["cell"] == "paper"}
    assert cells == {("frontal", 5, 4), ("frontal", 5, 0), ("frontal", 0, 8), ("upper", 5, 5), ("upper", 8, 0), ("upper", 0, 6)}
