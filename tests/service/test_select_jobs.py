"""The select kind: candidate policies in, the chosen pair and every score out, over HTTP."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from .conftest import wait_for


def _train(client: TestClient, plane: str, seed: int) -> dict[str, Any]:
    body = {"kind": "train", "params": {"preset": "smoke", "total_steps": 1600, "n_envs": 16, "seed": seed, "torch_threads": 1, "task": {"target_set": plane}}}
    job = wait_for(client, client.post("/jobs", json=body).json()["id"], timeout=300)
    assert job["status"] == "succeeded", job
    return job


def _small(horizontal: list[str], sagittal: list[str], **kw: Any) -> dict[str, Any]:
    return {"kind": "select", "params": {"horizontal": horizontal, "sagittal": sagittal, "validation_sets": ["lower"], "cell": [1, 1], "cma": {"generations": 3, "repeats": 1}, **kw}}


def test_a_select_job_scores_candidates_named_by_policy_or_train_job_and_stores_the_choice(client: TestClient, celery_worker: Any) -> None:
    h = [_train(client, "horizontal", seed) for seed in (0, 1)]
    s = _train(client, "sagittal", 2)
    policy_ids = [next(o["id"] for o in j["outputs"] if o["type"] == "policy") for j in h]
    # One candidate by its policy id, one by the train job that made it.
    job = wait_for(client, client.post("/jobs", json=_small([policy_ids[0], h[1]["id"]], [s["id"]])).json()["id"], timeout=300)
    assert job["status"] == "succeeded", job
    (out,) = [o for o in job["outputs"] if o["type"] == "selection"]
    body = client.get(out["url"]).json()
    assert {c["policy_id"] for c in body["candidates"] if c["plane"] == "horizontal"} == set(policy_ids)
    best = min(body["pairs"], key=lambda p: p["score_cm"])
    assert body["chosen"] == {"horizontal": best["horizontal"], "sagittal": best["sagittal"]}
    assert body["rule"]["validation_sets"] == ["lower"] and body["searches"] > 0


def test_a_select_job_refuses_a_test_set_and_a_policy_of_the_wrong_plane(client: TestClient, celery_worker: Any) -> None:
    r = client.post("/jobs", json=_small(["x"], ["y"], validation_sets=["frontal"]))
    assert r.status_code == 422 and "validation_sets" in r.text
    h = _train(client, "horizontal", 0)
    job = wait_for(client, client.post("/jobs", json=_small([h["id"]], [h["id"]])).json()["id"], timeout=300)
    assert job["status"] == "failed" and "trained on the horizontal targets, not the sagittal ones" in (job["error"] or ""), job
