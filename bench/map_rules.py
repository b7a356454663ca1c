"""Error maps under the paper's rule (500 generations from 0) and under converged + neighbour.

    .venv/bin/python bench/map_rules.py paper-cells frontal:5,4 sagittal:8,7 ...
    .venv/bin/python bench/map_rules.py paper-block frontal 4,5 2,3,4,5,6
    .venv/bin/python bench/map_rules.py maps frontal upper horizontal sagittal
    .venv/bin/python bench/map_rules.py report
    .venv/bin/python bench/map_rules.py cell horizontal 4 7

Every map uses the synergies the simplified hand's maps were searched with
(results/simplified_arm/paper/synergies/*.npz), that arm, 3 repeats x 8 targets and
seed 0, so the paper side is results/simplified_arm/paper/maps itself. ``paper-cells`` searches a few cells
again under the paper rule: their answers must equal those saved activations bit
for bit, and their wall time, taken in the same run as the maps, prices the paper rule per
cell. ``paper-block`` sweeps a block of cells under the paper rule the way a whole map is
swept (one chunk of batched searches), so its seconds per control step price the paper
rule's maps in the same run as the converged ones. ``maps`` sweeps whole maps under ``stop="converged"``, ``init="neighbour"`` (one
after another, each into bench/results/map_rules/<set>.json; a map cut short resumes from
its ``<set>_partial.json``, its seconds summed over the stretches). ``report`` compares them cell
by cell with results/simplified_arm/paper and checks the issue's bounds (map_rules/report.json, the figure
docs/figures/map_rules.png). ``cell SET L_h L_s`` replays one cell's saved answers under
both rules and prints each search's target error and return G. Control steps are exact: each search runs generations x
popsize rollouts of T = 100 steps, one more for each start it scores (a warm-started
search with two neighbours scores both) and one for its answer.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from synergy_core import constants
from synergy_core.experiment.files import environment_record, read_npz
from synergy_core.params import ArmParams, CMAParams, SweepParams, TaskParams
from synergy_core.results import ExtractionResult
from synergy_core.sweep import cells, neighbours, sweep, sweep_cell

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "results" / "simplified_arm" / "paper"
OUT = Path(__file__).resolve().parent / "results" / "map_rules"
SETS = ("frontal", "upper", "horizontal", "sagittal")
FAST = CMAParams(repeats=constants.CMA_REPEATS, stop="converged", init="neighbour")
# Those maps: searched on two machines (the simplified-hand write-up, "A full map ...", in git history: results/README.md):
# frontal + upper 2772 s together, horizontal ~26 min, sagittal 9 min for 40 cells + ~15 min
# for the other 40 with the arm transfer and report; the same-run cell timing below is the
# measured comparison.


def sources() -> list[ExtractionResult]:
    return [ExtractionResult.from_arrays(read_npz(PAPER / "synergies" / f"{s}.npz")) for s in ("horizontal", "sagittal")]


def sweep_params(target_set: str, cma: CMAParams) -> SweepParams:
    return SweepParams(sources=["horizontal", "sagittal"], arm=ArmParams(geometry="simplified"), task=TaskParams(target_set=target_set), cma=cma)


def control_steps(lh: int, ls: int, generations: np.ndarray, scored_starts: int = 0) -> int:
    """Steps simulated by a cell's searches: generations x popsize rollouts, the starts each
    search scores to pick one (``scored_starts``), and the answer."""
    lam = constants.cma_population_size(lh + ls)
    return int(np.sum(generations) * lam * constants.EPISODE_STEPS + generations.size * (1 + scored_starts) * constants.EPISODE_STEPS)


def scored_starts(lh: int, ls: int, params: SweepParams) -> int:
    """Rollouts a warm-started search spends choosing its start: one per neighbour when it
    has two, none when it has one (or starts from 0)."""
    n = len(neighbours(lh, ls, params))
    return n if n > 1 else 0


def paper_cells(specs: list[str]) -> dict:
    """Cells searched again under the paper rule: bit-equal to the saved maps? how long?"""
    src, out = sources(), {}
    for spec in specs:
        target_set, cell = spec.split(":")
        lh, ls = (int(v) for v in cell.split(","))
        saved = read_npz(PAPER / "maps" / f"{target_set}_activations.npz")[f"h__Lh{lh}_Ls{ls}"]
        t0 = time.monotonic()
        r = sweep_cell(src, lh, ls, sweep_params(target_set, CMAParams(repeats=constants.CMA_REPEATS)))
        wall = time.monotonic() - t0
        out[spec] = {
            "wall_s": wall,
            "equal_to_results_paper": bool(np.array_equal(r.h, saved)),
            "max_abs_diff_h": float(np.max(np.abs(r.h - saved))),
            "target_error_mean_cm": float(r.target_error_cm.mean()),
            "control_steps": control_steps(lh, ls, r.search_generations),
        }
        print(spec, json.dumps(out[spec]), flush=True)
    return out


def paper_block(target_set: str, lh_values: list[int], ls_values: list[int]) -> dict:
    """A block of cells under the paper rule, batched as a map is: its wall time and steps
    price the paper rule per step; its answers are compared with the saved maps'."""
    params = sweep_params(target_set, CMAParams(repeats=constants.CMA_REPEATS)).model_copy(update={"lh_values": lh_values, "ls_values": ls_values})
    saved = read_npz(PAPER / "maps" / f"{target_set}_activations.npz")
    t0 = time.monotonic()
    _, by_cell = sweep(sources(), params)
    wall = time.monotonic() - t0
    n = constants.CMA_REPEATS * 8
    steps = sum(control_steps(lh, ls, np.full(n, constants.CMA_GENERATIONS)) for lh, ls in by_cell)
    equal = {f"{lh},{ls}": bool(np.array_equal(r.h, saved[f"h__Lh{lh}_Ls{ls}"])) for (lh, ls), r in by_cell.items()}
    return {"set": target_set, "cells": len(by_cell), "wall_s": wall, "control_steps": steps, "bit_equal_to_results_paper": equal, "machine": environment_record()}


def one_map(target_set: str) -> dict:
    """One converged + neighbour map, resuming from ``<set>_partial.json`` (every cell's h
    and generation counts, and the seconds spent, saved after each chunk of cells)."""
    params = sweep_params(target_set, FAST)
    partial_path = OUT / f"{target_set}_partial.json"
    partial = json.loads(partial_path.read_text()) if partial_path.is_file() else {"wall_s": 0.0, "cells": {}}
    done = {_cell(k): np.array(v["h"]) for k, v in partial["cells"].items()}
    gens = {k: v["generations"] for k, v in partial["cells"].items()}
    t0, spent = time.monotonic(), partial["wall_s"]

    def save(results) -> None:
        for (lh, ls), r in results.items():
            if f"{lh},{ls}" not in gens:
                gens[f"{lh},{ls}"] = r.search_generations.ravel().tolist()
        cells_saved = {f"{lh},{ls}": {"h": r.h.tolist(), "generations": gens[f"{lh},{ls}"]} for (lh, ls), r in results.items()}
        partial_path.write_text(json.dumps({"wall_s": spent + time.monotonic() - t0, "cells": cells_saved}))

    result, by_cell = sweep(sources(), params, done=done, on_chunk=save)
    save(by_cell)
    wall = spent + time.monotonic() - t0
    steps = sum(control_steps(lh, ls, np.array(gens[f"{lh},{ls}"]), scored_starts(lh, ls, params)) for lh, ls in by_cell)
    return {
        "set": target_set,
        "cma": FAST.model_dump(),
        "wall_s": wall,
        "control_steps": steps,
        "target_error_mean": result.target_error_mean.tolist(),
        "search_generations": gens,
        "h": {f"{lh},{ls}": r.h.tolist() for (lh, ls), r in by_cell.items()},
    }


def _cell(key: str) -> tuple[int, int]:
    lh, ls = key.split(",")
    return int(lh), int(ls)


def run_maps(sets: list[str]) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for target_set in sets:
        if (OUT / f"{target_set}.json").is_file():
            continue
        record = one_map(target_set) | {"machine": environment_record()}
        (OUT / f"{target_set}.json").write_text(json.dumps(record))
        (OUT / f"{target_set}_partial.json").unlink(missing_ok=True)  # the whole map holds all it had
        print(target_set, f"wall {record['wall_s']:.0f} s, {record['control_steps']:.3e} steps", flush=True)


def paper_side(target_set: str) -> tuple[np.ndarray, int]:
    """The saved map and its exact control steps (every search 500 generations)."""
    saved = json.loads((PAPER / "maps" / f"{target_set}.json").read_text())
    params = sweep_params(target_set, CMAParams(repeats=constants.CMA_REPEATS))
    n = constants.CMA_REPEATS * 8
    steps = sum(control_steps(lh, ls, np.full(n, constants.CMA_GENERATIONS)) for lh, ls in cells(params))
    return np.array(saved["target_error_mean"], dtype=float), steps


def converged_side(target_set: str) -> dict | None:
    """A finished map's record, or a map part-way: its saved cells replayed (h decoded and
    simulated again, exactly as the sweep would report them), the others NaN."""
    path, partial_path = OUT / f"{target_set}.json", OUT / f"{target_set}_partial.json"
    if path.is_file():
        return json.loads(path.read_text()) | {"complete": True}
    if not partial_path.is_file():
        return None
    partial = json.loads(partial_path.read_text())
    done = {_cell(k): np.array(v["h"]) for k, v in partial["cells"].items()}
    params = sweep_params(target_set, FAST)
    result, _ = sweep(sources(), params, done=done, search=False)
    gens = {k: v["generations"] for k, v in partial["cells"].items()}
    steps = sum(control_steps(*_cell(k), np.array(g), scored_starts(*_cell(k), params)) for k, g in gens.items())
    return {"wall_s": partial["wall_s"], "control_steps": steps, "target_error_mean": result.target_error_mean.tolist(), "search_generations": gens, "complete": False}


def report() -> dict:
    timing = json.loads((OUT / "paper_cells.json").read_text())
    rows, total = {}, {"paper_steps": 0, "fast_steps": 0, "fast_wall_s": 0.0}
    for target_set in SETS:
        fast = converged_side(target_set)
        if fast is None:
            continue
        paper, paper_steps = paper_side(target_set)
        ours = np.array(fast["target_error_mean"], dtype=float)
        searched = np.isfinite(ours)
        n = constants.CMA_REPEATS * 8
        paper_steps = sum(control_steps(*_cell(k), np.full(n, constants.CMA_GENERATIONS)) for k in fast["search_generations"])
        bound = np.maximum(0.05, 0.05 * paper)
        diff = ours - paper
        best_p = np.unravel_index(np.nanargmin(paper), paper.shape)
        best_f = np.unravel_index(np.nanargmin(ours), ours.shape)
        gens = np.concatenate([np.array(v) for v in fast["search_generations"].values()])
        if not fast["complete"]:  # best cells only among the cells searched so far
            best_p = np.unravel_index(np.nanargmin(np.where(searched, paper, np.nan)), paper.shape)
        rows[target_set] = {
            "complete": fast["complete"],
            "cells_searched": int(np.sum(searched)),
            "cells_within_bound": int(np.sum(np.abs(diff) <= bound)),
            "cells": int(np.sum(np.isfinite(paper))),
            "cells_outside": {f"{i},{j}": [round(float(paper[i, j]), 4), round(float(ours[i, j]), 4)] for i, j in zip(*np.nonzero(np.abs(diff) > bound))},
            "largest_abs_diff_cm": float(np.nanmax(np.abs(diff))),
            "mean_diff_cm": float(np.nanmean(diff)),
            "best_cell_paper": [int(best_p[0]), int(best_p[1]), float(paper[best_p])],
            "best_cell_fast": [int(best_f[0]), int(best_f[1]), float(ours[best_f])],
            "best_same_or_within_0.05": bool(best_p == best_f or abs(float(ours[best_f]) - float(paper[best_p])) <= 0.05),
            "paper_steps": paper_steps,
            "fast_steps": fast["control_steps"],
            "steps_ratio": fast["control_steps"] / paper_steps,
            "mean_generations": float(gens.mean()),
            "fast_wall_s": fast["wall_s"],
            "per_cell": {"paper": paper.tolist(), "fast": ours.tolist()},
        }
        total["paper_steps"] += paper_steps
        total["fast_steps"] += fast["control_steps"]
        total["fast_wall_s"] += fast["wall_s"]
    # The paper rule's wall time in this run: seconds per control step of a block of cells
    # batched as a map is (single cells batch less, so they would flatter the ratio).
    block_path = OUT / "paper_block.json"
    block = json.loads(block_path.read_text()) if block_path.is_file() else None
    if block is not None:
        total["paper_wall_s_from_block"] = block["wall_s"] / block["control_steps"] * total["paper_steps"]
    cell_steps = sum(v["control_steps"] for v in timing.values())
    cell_wall = sum(v["wall_s"] for v in timing.values())
    total["paper_wall_s_from_cells"] = cell_wall / cell_steps * total["paper_steps"]
    paper_wall = total.get("paper_wall_s_from_block", total["paper_wall_s_from_cells"])
    total["steps_ratio"] = total["fast_steps"] / total["paper_steps"]
    total["wall_ratio"] = total["fast_wall_s"] / paper_wall
    total["paper_cells_bit_equal"] = {k: v["equal_to_results_paper"] for k, v in timing.items()}
    out = {"sets": rows, "total": total, "paper_cells": timing, "paper_block": block}
    (OUT / "report.json").write_text(json.dumps(out, indent=1))
    figure(rows)
    return out


def figure(rows: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(rows), 3, figsize=(11, 3.3 * len(rows)), constrained_layout=True, squeeze=False)
    for row, (target_set, r) in zip(axes, rows.items()):
        paper, fast = (np.array(r["per_cell"][k], dtype=float) for k in ("paper", "fast"))
        vmax = np.nanmax([paper, fast])
        for ax, data, title in ((row[0], paper, "paper rule (500 gen.)"), (row[1], fast, "converged + neighbour")):
            im = ax.imshow(data, origin="lower", cmap="viridis", vmin=0, vmax=vmax)
            ax.set_title(f"{target_set}: {title}", fontsize=9)
            fig.colorbar(im, ax=ax, label="target error (cm)")
        d = fast - paper
        lim = max(0.05, float(np.nanmax(np.abs(d))))
        im = row[2].imshow(d, origin="lower", cmap="RdBu_r", vmin=-lim, vmax=lim)
        row[2].set_title(f"{target_set}: difference (cm), {r['steps_ratio']:.2f} of the steps", fontsize=9)
        fig.colorbar(im, ax=row[2], label="converged - paper (cm)")
        for ax in row:
            ax.set_xlabel("L_s (sagittal synergies)")
            ax.set_ylabel("L_h (horizontal synergies)")
    path = ROOT / "docs" / "figures" / "map_rules.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)


def cell_both_ways(target_set: str, lh: int, ls: int) -> dict:
    """One cell's searches under both rules, replayed from their saved h: each search's
    target error (cm) and return G of its torques, (R, N) each."""
    from synergy_core.generalize import Simulators
    from synergy_core.bodies import body_of
    from synergy_core.task import ReachingTask
    from synergy_core.simulate import open_loop_returns

    saved = json.loads((OUT / f"{target_set}.json").read_text())["h"][f"{lh},{ls}"]
    paper_h = read_npz(PAPER / "maps" / f"{target_set}_activations.npz")[f"h__Lh{lh}_Ls{ls}"]
    out = {}
    for rule, cma, h in (("paper", CMAParams(repeats=constants.CMA_REPEATS), paper_h), ("converged", FAST, np.array(saved))):
        params = sweep_params(target_set, cma)
        _, by_cell = sweep(sources(), params, done={(lh, ls): h}, search=False)
        r = by_cell[(lh, ls)]
        body = body_of(params.arm)
        sims = Simulators.build(body, ReachingTask.from_params(params.task, body))
        try:
            torques = r.torques.reshape(-1, *r.torques.shape[2:])
            G, _, _ = open_loop_returns(sims.sim, sims.kin, torques, np.tile(r.targets, (r.h.shape[0], 1)), sims.task)
        finally:
            sims.close()
        out[rule] = {"target_error_cm": np.round(r.target_error_cm, 4).tolist(), "G": G.reshape(r.h.shape[:2]).tolist(), "mean_target_error_cm": float(r.target_error_cm.mean())}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", choices=["paper-cells", "paper-block", "maps", "report", "cell"])
    parser.add_argument("args", nargs="*")
    a = parser.parse_args()
    if a.what == "paper-cells":
        OUT.mkdir(parents=True, exist_ok=True)
        (OUT / "paper_cells.json").write_text(json.dumps(paper_cells(a.args) | {}, indent=1))
    elif a.what == "paper-block":
        target_set, lh, ls = a.args
        record = paper_block(target_set, [int(v) for v in lh.split(",")], [int(v) for v in ls.split(",")])
        OUT.mkdir(parents=True, exist_ok=True)
        (OUT / "paper_block.json").write_text(json.dumps(record, indent=1))
    elif a.what == "maps":
        run_maps(a.args or list(SETS))
    elif a.what == "cell":
        target_set, lh, ls = a.args
        json.dump(cell_both_ways(target_set, int(lh), int(ls)), sys.stdout, indent=1)
    else:
        out = report()
        json.dump({"total": out["total"], "sets": {k: {q: v for q, v in r.items() if q != "per_cell"} for k, r in out["sets"].items()}}, sys.stdout, indent=1)


if __name__ == "__main__":
    main()
