"""One pipeline, two executors: the same small experiment run in-process into a folder
(``synergy experiment run``) and as child jobs through the service gives the same table 3,
number for number (real PPO, NMF and CMA-ES at the smallest budgets)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from synergy_core.experiment import run_experiment
from synergy_core.params import ExperimentParams

from .conftest import wait_for

pytestmark = pytest.mark.slow

PARAMS = {"preset": "smoke", "train_steps": 2000, "generations": 3, "seed": 0}


def test_the_folder_and_the_service_give_the_same_table(client: TestClient, celery_worker: Any, tmp_path: Path) -> None:
    job = wait_for(client, client.post("/jobs", json={"kind": "experiment", "params": PARAMS}).json()["id"], timeout=400)
    assert job["status"] == "succeeded", job["error"]
    exp = client.get(job["outputs"][0]["url"]).json()
    served = {"rows": exp["rows"]} | {k: exp["meta"][k] for k in ("preset", "seed", "generations", "repeats")}

    run_experiment(ExperimentParams.model_validate(PARAMS), tmp_path / "run")
    local = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert len(local["rows"]) > 0 and set(local) == set(served)
    # JSON both ways, so a float is compared as the text both sides print: bit for bit.
    assert json.dumps(served, sort_keys=True) == json.dumps(local, sort_keys=True)
