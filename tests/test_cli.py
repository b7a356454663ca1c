"""The command line's smoke path, end to end on tiny budgets, and its error messages."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synergy_core.experiment.files import read_npz
from synergy_core.generalize import Simulators
from synergy_core.bodies import body_of
from synergy_core.params import TaskParams
from synergy_core.simulate import reach_errors_cm, simulate_controls
from synergy_core.synergies import synergy_matrix
from synergy_core.task import ReachingTask

TINY = '{"train_steps": 1000, "generations": 3, "grid_max": 1}'
ROW_KEYS = {"target_set", "method", "source", "L_h", "L_s", "target_error_cm", "initial_error_cm"}


def synergy(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "synergy_cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, check=check, timeout=600)


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("smoke")
    proc = synergy("experiment", "run", "--preset", "smoke", "--params", TINY, "--out", str(out))
    assert "summary:" in proc.stdout and "target set" in proc.stdout
    return out


def test_summary_json_contract(smoke_run):
    rows = json.loads((smoke_run / "summary.json").read_text())["rows"]
    assert {r["target_set"] for r in rows} == {"horizontal", "sagittal", "frontal", "upper"}
    for r in rows:
        assert ROW_KEYS <= set(r)
        assert r["method"] in ("policy", "synergies")
        assert set(r["target_error_cm"]) == {"mean", "std"} and set(r["initial_error_cm"]) == {"mean", "std"}
        if r["method"] == "policy":
            assert r["L_h"] is None and r["L_s"] is None and r["source"] in ("horizontal", "sagittal")
        else:
            assert r["L_h"] + r["L_s"] >= 1


def test_trajectories_recompute_the_reported_errors(smoke_run):
    rows = json.loads((smoke_run / "summary.json").read_text())["rows"]
    arm = body_of(None)
    for r in rows:
        name = f"{r['target_set']}__policy_{r['source']}" if r["method"] == "policy" else f"{r['target_set']}__Lh{r['L_h']}_Ls{r['L_s']}"
        arrays = read_npz(smoke_run / "trajectories" / f"{name}.npz")
        assert arrays["targets"].shape == (8, 3)
        assert arrays["torques"].shape == (8, 100, 7) and np.abs(arrays["torques"]).max() <= 1
        assert arrays["hand"].shape == (8, 101, 3)
        sims = Simulators.build(arm, ReachingTask.from_params(TaskParams(target_set=r["target_set"]), arm))
        torques = arrays.get("torques_all_repeats", arrays["torques"][None]).reshape(-1, 100, 7)
        hand = simulate_controls(sims.sim, sims.kin, torques).hand
        err, home = reach_errors_cm(hand, np.tile(arrays["targets"], (len(torques) // 8, 1)), sims.task)
        sims.sim.close()
        assert err.mean() == pytest.approx(r["target_error_cm"]["mean"], rel=1e-9)
        assert home.mean() == pytest.approx(r["initial_error_cm"]["mean"], rel=1e-9)


def test_figures_and_records(smoke_run):
    pngs = list((smoke_run / "figures").glob("*.png"))
    assert len(pngs) >= 10
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    run = json.loads((smoke_run / "run.json").read_text())
    assert run["status"] == "succeeded" and run["packages"]["mujoco"]
    assert [s["started_at"] for s in run["stretches"]] == [run["started_at"]]
    assert run["stretches"][-1]["timings"] == run["timings"]
    assert json.loads((smoke_run / "maps" / "frontal.json").read_text())["lh_values"] == [0, 1]


def test_step_commands_on_the_smoke_policies(smoke_run, tmp_path):
    policy = smoke_run / "policies" / "horizontal.zip"
    out = synergy("evaluate", str(policy), "--target-set", "frontal", "--out", str(tmp_path / "ev.npz")).stdout
    assert "error at the target" in out
    assert read_npz(tmp_path / "ev.npz")["hand"].shape == (8, 101, 3)
    synergy("extract", str(policy), "--out", str(tmp_path / "h.npz"), "--max-synergies", "3")
    shorter = '{"arm": {"name": "shorter"}}'
    synergy("evaluate", str(policy), "--params", shorter, "--out", str(tmp_path / "ev_shorter.npz"))
    synergy("extract", str(policy), "--params", shorter, "--out", str(tmp_path / "h_shorter.npz"), "--max-synergies", "1")
    X_own, X_shorter = read_npz(tmp_path / "h.npz")["X"], read_npz(tmp_path / "h_shorter.npz")["X"]
    assert np.array_equal(X_shorter, synergy_matrix(read_npz(tmp_path / "ev_shorter.npz")["actions"]))
    assert not np.array_equal(X_shorter, X_own)
    sag = smoke_run / "synergies" / "sagittal.npz"
    out = synergy("generalize", "--repertory", f"{tmp_path / 'h.npz'}:2", "--repertory", f"{sag}:1",
                  "--target-set", "upper", "--generations", "3", "--out", str(tmp_path / "g.npz")).stdout
    assert "L' = 3" in out
    out = synergy("sweep", str(tmp_path / "h.npz"), str(sag), "--grid-max", "1", "--generations", "2", "--repeats", "1").stdout
    assert "best cell" in out


def test_bad_parameters_say_which_and_why():
    proc = synergy("experiment", "run", "--out", "/tmp/never", "--params", '{"generations": 999999}', check=False)
    assert proc.returncode == 2
    assert "generations" in proc.stderr and "5000" in proc.stderr


def test_help_is_there_for_every_command():
    out = synergy("--help").stdout
    for cmd in ("train", "evaluate", "extract", "generalize", "sweep", "experiment", "bench", "serve", "worker"):
        assert cmd in out
    assert "--preset" in synergy("experiment", "run", "--help").stdout
