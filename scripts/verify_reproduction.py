"""Recompute every reported error from the committed torques, with nothing but MuJoCo.

For each row of ``<dir>/summary.json`` this loads ``<dir>/trajectories/<file>.npz``,
simulates its torques on ``assets/arm7dof.xml`` (or ``--model``) with a plain ``mj_step`` loop from the
start pose (all joints 0, at rest), reads the hand site after step 50 (distance to the
target) and after step 100 (distance to the start point), and compares mean and s.d.
with the row (all repeats where the file keeps them). Exit status 1 on any mismatch.

    .venv/bin/python scripts/verify_reproduction.py results/paper
    .venv/bin/python scripts/verify_reproduction.py results/simplified_arm/paper --model results/simplified_arm/arm7dof.xml
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TARGET_STEP, FINISH_STEP = 50, 100


def hand_after_each_step(model: mujoco.MjModel, torques: np.ndarray) -> np.ndarray:
    """(T+1, 3): the hand site at the start and after each of the T steps."""
    data = mujoco.MjData(model)
    site = next(i for i in range(model.nsite) if "hand" in model.site(i).name)
    mujoco.mj_forward(model, data)
    hand = [data.site_xpos[site].copy()]
    for u in torques:
        data.ctrl[:] = u
        mujoco.mj_step(model, data)
        mujoco.mj_kinematics(model, data)  # the site where the arm now is, not where it was
        hand.append(data.site_xpos[site].copy())
    return np.array(hand)


def recompute(model: mujoco.MjModel, arrays: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    torques = arrays.get("torques_all_repeats", arrays["torques"][None])
    torques = torques.reshape(-1, *torques.shape[-2:])
    targets = np.tile(arrays["targets"], (torques.shape[0] // len(arrays["targets"]), 1))
    home = hand_after_each_step(model, np.zeros((0, model.nu)))[0]
    hands = np.array([hand_after_each_step(model, np.clip(u, -1, 1)) for u in torques])
    return 100 * np.linalg.norm(hands[:, TARGET_STEP] - targets, axis=1), 100 * np.linalg.norm(hands[:, FINISH_STEP] - home, axis=1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("directory", type=Path, nargs="?", default=ROOT / "results" / "paper")
    ap.add_argument("--model", type=Path, default=ROOT / "assets" / "arm7dof.xml", help="the arm's MJCF the torques were made on")
    ap.add_argument("--tolerance-cm", type=float, default=1e-6)
    args = ap.parse_args()
    model = mujoco.MjModel.from_xml_path(str(args.model))
    rows = json.loads((args.directory / "summary.json").read_text())["rows"]
    bad = 0
    for row in rows:
        with np.load(args.directory / "trajectories" / row["trajectories"], allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
        target, home = recompute(model, arrays)
        got = (target.mean(), target.std(), home.mean(), home.std())
        want = (row["target_error_cm"]["mean"], row["target_error_cm"]["std"], row["initial_error_cm"]["mean"], row["initial_error_cm"]["std"])
        ok = np.allclose(got, want, atol=args.tolerance_cm, rtol=0)
        bad += not ok
        print(f"{'ok ' if ok else 'BAD'} {row['trajectories']:44s} target {got[0]:7.3f} ± {got[1]:.3f} (reported {want[0]:7.3f})  home {got[2]:7.3f} (reported {want[2]:7.3f})")
    print(f"{len(rows) - bad}/{len(rows)} rows recomputed from their torques")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
