"""Each built-in body through the job service: train, extract, generalize and sweep jobs
with ``arm.body`` (real PPO, NMF and CMA-ES at the smallest budgets)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from synergy_core import constants
from synergy_core.bodies import body_of
from synergy_core.params import ArmParams

from .conftest import wait_for

CMA = {"generations": 2, "repeats": 1}


def _done(client: TestClient, body: dict[str, Any], timeout: float = 300) -> dict[str, Any]:
    job = wait_for(client, client.post("/jobs", json=body).json()["id"], timeout=timeout)
    assert job["status"] == "succeeded", job["error"]
    return job


def _output(job: dict[str, Any], kind: str) -> str:
    return next(o["id"] for o in job["outputs"] if o["type"] == kind)


@pytest.mark.parametrize("name", ["authors_muscles", "pusher"])
def test_a_builtin_body_trains_extracts_combines_and_sweeps_as_jobs(client: TestClient, celery_worker: Any, name: str) -> None:
    body = body_of(ArmParams(body=name))
    arm = {"body": name}
    synergies = []
    for seed, plane in enumerate(("horizontal", "sagittal")):
        train = {"preset": "smoke", "total_steps": 1600, "n_envs": 16, "seed": seed, "torch_threads": 1, "arm": arm, "task": {"target_set": plane}}
        policy = _output(_done(client, {"kind": "train", "params": train}), "policy")
        extraction = _done(client, {"kind": "extract", "params": {"policy": policy, "max_synergies": 2}})
        synergies.append(_output(extraction, "synergy_set"))
    syn = client.get(f"/synergies/{synergies[0]}").json()
    rows = (2 if body.split else 1) * body.n_actions * constants.EPISODE_STEPS
    assert np.array(syn["synergies"]["2"]["W"]).shape == (rows, 2)
    assert client.get(f"/evaluations/{syn['evaluation_id']}").json()["arm"]["body"] == name

    combine = {"repertories": [{"source": synergies[0], "n_synergies": 1}, {"source": synergies[1], "n_synergies": 1}], "arm": arm, "cma": CMA}
    g = client.get(f"/generalizations/{_output(_done(client, {'kind': 'generalize', 'params': combine}), 'generalization')}").json()
    torques = np.array(g["torques"])
    low, high = body.control_range
    assert torques.shape[-1] == body.n_actions and low <= torques.min() and torques.max() <= high

    sweep = {"sources": synergies, "lh_values": [0, 1], "ls_values": [0, 1], "arm": arm, "cma": CMA}
    grid = client.get(f"/sweeps/{_output(_done(client, {'kind': 'sweep', 'params': sweep}), 'sweep')}").json()["target_error_mean"]
    assert grid[0][0] is None and all(v is not None and v > 0 for v in (grid[0][1], grid[1][0], grid[1][1]))


def test_a_repertory_of_another_body_fails_the_job_readably(client: TestClient, celery_worker: Any) -> None:
    train = {"preset": "smoke", "total_steps": 1600, "n_envs": 16, "torch_threads": 1, "arm": {"body": "pusher"}}
    policy = _output(_done(client, {"kind": "train", "params": train}), "policy")
    pusher = _output(_done(client, {"kind": "extract", "params": {"policy": policy, "max_synergies": 1}}), "synergy_set")
    # A declared body with 2 motors needs 400 rows; the pusher's repertory has 1400.
    mjcf = '<mujoco><worldbody><body><joint name="a"/><geom size="0.1" mass="1"/><body pos="0.3 0 0"><joint name="b"/><geom size="0.1" mass="1"/><site name="tip"/></body></body></worldbody><actuator><motor joint="a" name="ma"/><motor joint="b" name="mb"/></actuator></mujoco>'
    arm = {"body": {"name": "tiny", "mjcf": mjcf, "effector": "tip"}}
    job = wait_for(client, client.post("/jobs", json={"kind": "generalize", "params": {"repertories": [{"source": pusher, "n_synergies": 1}], "arm": arm, "cma": CMA}}).json()["id"])
    assert job["status"] == "failed" and "needs 400" in (job["error"] or ""), job
