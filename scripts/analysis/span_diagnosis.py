"""Where does the synergy search lose accuracy? A diagnosis on the policies' own planes.

On its own plane each target's trial is *in* the span of the policy's synergies: with L = 8
(= N trials) h = H[:, n] decodes back to the policy's own torques, exactly up to NMF's
convergence (R^2 >= 0.998 for the policies here). So for each
training plane and L, two points of the same span are compared, by the return G (eq. 2.15,
what CMA-ES maximises), the effort part of G and the errors:

- ``trial``: h = H[:, n], NMF's own reconstruction of trial n (no search);
- ``search``: the paper's search (mean 0, sigma 1e-3, 500 generations, |mean|), 1 repeat.

If ``search`` ends below ``trial`` in G, the search stopped in a worse optimum; if it ends
above ``trial`` in G but with a larger error, the reward itself prefers a less accurate
movement within the span (it saves more effort than the error costs).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python scripts/analysis/span_diagnosis.py DIR PNG > JSON

with DIR/{horizontal,sagittal}.npz an experiment's synergies (``synergies_2m_3m``: the
policies shipped before the 8 M-step ones, trained 2 and 3 M steps; ``synergies_8m``: those of
results/longer_training_8m, shipped since), e.g. DIR = results/span_diagnosis/synergies_8m,
PNG = results/span_diagnosis/policies_8m.png, JSON = results/span_diagnosis/policies_8m.json.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from synergy_core import constants
from synergy_core.arm import ArmSpec
from synergy_core.figures._common import new_figure, renders, to_png
from synergy_core.generalize import Simulators, SearchGroup, run_searches
from synergy_core.params import CMAParams, TaskParams
from synergy_core.simulate import open_loop_returns
from synergy_core.synergies import decode
from synergy_core.task import ReachingTask, effort_cost

SETS = ("horizontal", "sagittal")
LS = (4, 5, 8)


def score(sims: Simulators, W: np.ndarray, h: np.ndarray) -> dict[str, list[float]]:
    """G, its effort part and both errors (cm) of activations h (N, L), one row per target."""
    controls = np.clip(decode(W, h), -1.0, 1.0)
    g, target_cm, home_cm = open_loop_returns(sims.sim, sims.kin, controls, sims.task.targets, sims.task)
    effort = effort_cost(controls, sims.task).sum(axis=1)
    return {"G": g.tolist(), "effort": effort.tolist(), "target_error_cm": target_cm.tolist(), "home_error_cm": home_cm.tolist()}


def summarise(rows: dict[str, dict[str, list[float]]]) -> dict[str, float | int]:
    trial, search = rows["trial"], rows["search"]
    g_t, g_s = np.array(trial["G"]), np.array(search["G"])
    e_t, e_s = np.array(trial["target_error_cm"]), np.array(search["target_error_cm"])
    out: dict[str, float | int] = {f"{k}_target_error_cm": float(np.mean(v["target_error_cm"])) for k, v in rows.items()}
    out |= {f"{k}_G": float(np.mean(v["G"])) for k, v in rows.items()}
    out |= {f"{k}_effort": float(np.mean(v["effort"])) for k, v in rows.items()}
    out["targets_search_worse_G_than_trial"] = int(np.sum(g_s < g_t))
    out["targets_search_better_G_but_less_accurate"] = int(np.sum((g_s >= g_t) & (e_s > e_t)))
    return out


@renders
def trade_png(report: dict[str, dict]) -> bytes:
    """Per panel (set, L): each target's arrow from its trial to the search's answer, in
    (effort part of -G, error at the target)."""
    keys = [k for k in report if isinstance(report[k], dict)]
    fig = new_figure(3.2 * len(LS), 2.9 * len(SETS))
    axes = fig.subplots(len(SETS), len(LS), squeeze=False)
    for ax, key in zip(axes.flat, keys):
        rows = report[key]["per_target"]
        x0, y0 = 1e3 * np.array(rows["trial"]["effort"]), np.array(rows["trial"]["target_error_cm"])
        x1, y1 = 1e3 * np.array(rows["search"]["effort"]), np.array(rows["search"]["target_error_cm"])
        ax.scatter(x0, y0, s=14, color="tab:blue", label="trial h = H[:, n]")
        ax.scatter(x1, y1, s=14, color="tab:red", label="CMA-ES answer")
        for a, b, c, d in zip(x0, y0, x1, y1):
            ax.annotate("", (c, d), (a, b), arrowprops={"arrowstyle": "->", "color": "0.5", "lw": 0.8})
        ax.set_title(key.replace("_L", ", L = "))
        ax.set_xlabel("effort, k2 sum |a|^2 dt (x 1e-3)")
        ax.set_ylabel("error at the target (cm)")
    axes.flat[0].legend(fontsize=7)
    return to_png(fig)


def main() -> None:
    folder = sys.argv[1] if len(sys.argv) > 1 else "results/paper/synergies"
    arm = ArmSpec()
    report: dict[str, dict] = {"synergies": folder, "generations": constants.CMA_GENERATIONS}
    for target_set in SETS:
        sims = Simulators.build(arm, ReachingTask.from_params(TaskParams(target_set=target_set), arm))
        data = np.load(f"{folder}/{target_set}.npz")
        try:
            for L in LS:
                W, H = data[f"W{L}"], data[f"H{L}"]
                found = run_searches([SearchGroup(W=W, targets=sims.task.targets, repeats=1)], sims, CMAParams(), None)[0]
                rows = {
                    "trial": score(sims, W, H.T),
                    "search": score(sims, W, found.h[0]),
                }
                report[f"{target_set}_L{L}"] = {"summary": summarise(rows), "per_target": rows}
        finally:
            sims.close()
    if len(sys.argv) > 2:
        with open(sys.argv[2], "wb") as f:
            f.write(trade_png(report))
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
