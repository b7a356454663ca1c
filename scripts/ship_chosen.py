"""Ship an arm's chosen pair (results/selection/<arm>/chosen) as that arm's policies.

    .venv/bin/python scripts/ship_chosen.py original [--to assets/policies]

Each chosen weights file becomes ``<arm>_<plane>.pt`` in the shipped format, its sidecar
holding the run's config, the steps and wall time at the chosen snapshot, the selection's
record of it (own-plane error, the winning pair's validation score) and the run's learning
curve up to it. The curve is read back from the run's committed ``log.txt`` (the run's own
``learning_curve.json`` stays with its weights in the store, out of git): one line per PPO
update, its numbers at the log's precision and without the return, approx KL and clip
fraction the log does not print; ``learning_curve_source`` in the sidecar says so.
``SHA256SUMS`` is rewritten.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path
from typing import Any

from synergy_core.training.shipped import ship_weights

SELECTION = Path("results/selection")
PLANES = ("horizontal", "sagittal")
# train_fast.py's progress line: wall, process time, action std, then the PPO message.
UPDATE_LINE = re.compile(
    r"^\d\d:\d\d:\d\d\s+(?P<wall>[\d.]+)s cpu\s+[\d.]+s std (?P<std>\S+) PPO \S+ steps, "
    r"reach (?P<reach>[\d.]+) cm, home (?P<home>[\d.]+) cm(?: \| eval (?P<ev_reach>[\d.]+) / (?P<ev_home>[\d.]+) cm)?$"
)


def curve_from_log(log: Path, steps_per_update: int) -> list[dict[str, float]]:
    """The learning curve a run's progress log prints, one point per PPO update (the
    update's index times the steps it collects gives its steps)."""
    lines = [line for line in log.read_text().splitlines() if " PPO " in line]
    curve: list[dict[str, float]] = []
    for i, line in enumerate(lines, start=1):
        m = UPDATE_LINE.match(line)
        if m is None:
            raise ValueError(f"{log}: not a progress line: {line!r}")
        point = {"steps": i * steps_per_update, "target_error_cm": float(m["reach"]), "home_error_cm": float(m["home"]), "wall_s": float(m["wall"])}
        if m["std"] != "nan":
            point["action_std"] = float(m["std"])
        if m["ev_reach"] is not None:
            point |= {"eval_target_error_cm": float(m["ev_reach"]), "eval_home_error_cm": float(m["ev_home"])}
        curve.append(point)
    return curve


def run_and_steps(candidate: str) -> tuple[str, int]:
    """``h_seed20@8000000`` -> (``h_seed20``, 8000000): a candidate is its run at a snapshot."""
    run, steps = candidate.rsplit("@", 1)
    return run, int(steps)


def chosen_sidecar(arm: str, plane: str, selection: dict[str, Any]) -> tuple[bytes, dict[str, Any], str]:
    """(weights, sidecar, candidate name) of the pair's policy for ``plane``."""
    name = selection["chosen"][plane]
    run, steps = run_and_steps(name)
    folder, chosen = SELECTION / arm / run, SELECTION / arm / "chosen"
    kept = json.loads((chosen / f"{plane}.json").read_text())
    if int(kept["steps"]) != steps:
        raise ValueError(f"{chosen / plane}.json holds {kept['steps']} steps, the selection chose {name}")
    hp = kept["config"]["hyperparams"]
    curve = [p for p in curve_from_log(folder / "log.txt", hp["n_envs"] * hp["n_steps"]) if p["steps"] <= steps]
    if curve[-1]["steps"] != steps:
        raise ValueError(f"{folder}/log.txt ends at {curve[-1]['steps']} steps, before {name}")
    summary = json.loads((folder / "summary.json").read_text())
    wall = summary["wall_time_s"] if steps == summary["steps"] else curve[-1]["wall_s"]
    record = next(c for c in selection["candidates"] if c["name"] == name)
    winner = next(p for p in selection["pairs"] if all(p[q] == selection["chosen"][q] for q in PLANES))
    sidecar = {
        "config": kept["config"],
        "learning_curve": curve,
        "learning_curve_source": f"{folder}/log.txt: one point per PPO update, at the log's precision, without mean_return, approx_kl and clip_fraction",
        "steps": steps,
        "wall_time_s": wall,
        "selection": {
            "candidate": name,
            "record": str(SELECTION / arm / "selection.json"),
            "own_error_cm": record["own_error_cm"],
            "pair_validation_cm": winner["score_cm"],
            "pair_validation_per_set_cm": winner["per_set_cm"],
        },
    }
    return (chosen / f"{plane}.pt").read_bytes(), sidecar, name


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("arm", help="original, shorter or longer: results/selection/<arm>/selection.json names its pair")
    ap.add_argument("--to", type=Path, default=None, help="the shipped policies' folder (default assets/policies)")
    args = ap.parse_args()
    selection = json.loads((SELECTION / args.arm / "selection.json").read_text())
    for plane in PLANES:
        weights, sidecar, name = chosen_sidecar(args.arm, plane, selection)
        command = f"RUNS='{args.arm} | {run_and_steps(name)[0]}' sh results/selection/train_candidates.sh && sh results/selection/keep_chosen.sh {args.arm} && .venv/bin/python scripts/ship_chosen.py {args.arm}"
        print(f"shipped {ship_weights(weights, sidecar, f'{args.arm}_{plane}', command, args.to)} ({name})")


if __name__ == "__main__":
    main()
