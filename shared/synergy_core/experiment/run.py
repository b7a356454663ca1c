"""Run the paper end to end on this machine, one step after another, into a folder.

The job service runs the same steps as child jobs on many workers; both walk the stages of
``graph`` over the plan of ``plan_experiment`` and build the table with ``summary_rows``.
"""

from __future__ import annotations

import json
import time
import warnings
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from .. import constants
from ..bodies import body_of
from ..evaluation import evaluate_policy
from ..generalize import generalize
from ..params import ExperimentParams, ExtractParams, SweepParams
from ..progress import Reporter
from ..results import EvaluationResult, ExtractionResult, GeneralizationResult, SweepResult
from ..sweep import cells, sweep
from ..synergies import extract_synergies
from ..training import PolicyHandle, latest_checkpoint, load_policy, train_policy
from ..training.policy import load_policy_weights
from . import files, graph
from .candidates import select_policies
from .plan import TRAINED_SETS, ExperimentPlan, plan_experiment
from .report import make_figures, write_figures
from .summary import summary_rows

# Share of the progress bar per stage (training dominates every preset).
STAGES = {"train": 0.55, "evaluate": 0.6, "sweep": 0.93, "transfer": 0.97, "figures": 1.0}


def obtain_policy(plan: ExperimentPlan, key: str, out: Path, reporter: Reporter) -> tuple[PolicyHandle, dict[str, Any]]:
    """Load the given or shipped policy, or train it (resuming from this folder's checkpoints)."""
    given = {"horizontal": plan.params.horizontal_policy, "sagittal": plan.params.sagittal_policy}.get(key)
    if given or key in plan.shipped:
        weights, config, sidecar = files.load_policy_file(Path(given or plan.shipped[key]), plan.train[key])
        return load_policy_weights(weights, config), sidecar
    checkpoints = out / "checkpoints" / files.file_stem(key)
    result = train_policy(plan.train[key], reporter, checkpoint_dir=checkpoints, resume_from=latest_checkpoint(checkpoints))
    files.save_policy(out / "policies", key, result)
    sidecar = {k: v for k, v in result.meta().items() if k != "policy_zip"}
    return load_policy(result.policy_zip, result.config), sidecar


def sweep_fingerprint(sources: list[ExtractionResult], params: SweepParams) -> files.MapInputs:
    """What a saved cell's numbers depend on: the sweep's params and both sources' W.

    Neither the CMA-ES engine (both give bit-identical numbers, tests/test_cma_engine.py),
    nor the CMA-ES fields that change no number (``CMAParams.unused_fields``), nor, for
    searches from 0, the grid: such a cell's numbers do not depend on the cells beside it
    (tests/test_generalize.py::test_sweep_cells_match_alone), so any grid may reuse it.
    A warm-started cell (``init="neighbour"``) depends on its neighbours, hence on the grid.
    The arm's ``geometry`` enters only when it is not the simplified hand: the maps saved
    before the field existed were all made on that hand (``UNRECORDED_ARM_GEOMETRY``) and
    keep their fingerprints.
    W enters as a fixed random projection, compared with a tolerance
    (``files.W_SIGNATURE_RTOL``): one policy's W agrees to ~1e-14 on one machine and to
    ~1e-6 across CPUs, other policies differ at O(1).
    """
    grid = {"lh_values": True, "ls_values": True} if params.cma.init == "zero" else {}
    exclude: dict[str, Any] = {"cma": {"engine", *params.cma.unused_fields()}} | grid
    if params.arm.geometry == constants.UNRECORDED_ARM_GEOMETRY:
        exclude["arm"] = {"geometry"}
    inputs = params.model_dump(mode="json", exclude=exclude)
    w = np.concatenate([ex.synergies[n].W.ravel() for ex in sources for n in sorted(ex.synergies)])
    projection = np.random.default_rng(0).standard_normal((16, w.size)) / np.sqrt(w.size)
    return files.MapInputs(json.dumps(inputs, sort_keys=True), projection @ w)


def resumable_sweep(sources: list[ExtractionResult], params: SweepParams, path: Path, reporter: Reporter, search: bool = True) -> tuple[SweepResult, dict[tuple[int, int], GeneralizationResult]]:
    """``sweep``, saving every cell's activations to ``path`` as it goes and replaying the
    cells a run with the same inputs saved there before (from any grid); with
    ``search=False`` only those."""
    inputs = sweep_fingerprint(sources, params)
    kept = files.load_activations(path, inputs)  # cells of other grids stay in the file
    grid = set(cells(params))
    done = {c: h for c, h in kept.items() if c in grid}
    if done:
        reporter(0.0, f"resuming the {params.task.target_set} map: {len(done)} cells saved")
    save = lambda results: files.save_activations(path, inputs, kept | {c: r.h for c, r in results.items()})  # noqa: E731
    return sweep(sources, params, reporter, done=done, on_chunk=save, search=search)


def _mean_per_cell(a: np.ndarray) -> np.ndarray:
    """Mean over a cell's searches (NaN where none is known)."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        out: np.ndarray = np.nanmean(a.reshape(*a.shape[:2], -1), axis=-1)
        return out


def extract_from(handle: PolicyHandle, params: ExtractParams) -> ExtractionResult:
    """Synergies of a policy from its 8 trials on its own learned targets."""
    return extract_synergies(evaluate_policy(handle).actions, params, body_of(handle.train_params.arm).split)


def run_experiment(params: ExperimentParams, out: Path, reporter: Reporter | None = None) -> dict[str, Any]:
    """Train (or load), evaluate, extract, sweep, transfer, tabulate and draw. Returns the summary."""
    reporter = reporter or Reporter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan = plan_experiment(params)
    t_start, timings = time.monotonic(), {}
    record = files.environment_record() | {
        "params": params.model_dump(),
        "plan": {k: v.model_dump() for k, v in plan.train.items()},
        "started_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
    stretches = files.earlier_stretches(out / "run.json")
    files.write_json(out / "run.json", record | {"status": "running", "stretches": stretches})

    handles: dict[str, PolicyHandle] = {}
    sidecars: dict[str, dict[str, Any]] = {}
    if params.selecting:  # the policies chosen among candidates on the validation planes
        handles, sidecars = select_policies(plan, out, reporter.sub(0.0, STAGES["train"]))
    else:
        trains = graph.train_stage(plan)
        for i, train in enumerate(trains):
            part = reporter.sub(STAGES["train"] * i / len(trains), STAGES["train"] * (i + 1) / len(trains))
            part(0.0, f"policy {train.policy}")
            handles[train.policy], sidecars[train.policy] = obtain_policy(plan, train.policy, out, part)
    timings["train_s"] = time.monotonic() - t_start

    reporter(STAGES["train"], "evaluating policies and extracting synergies")
    evaluations: dict[tuple[str, str], EvaluationResult] = {}
    directions32: dict[str, EvaluationResult] = {}
    extractions: dict[str, ExtractionResult] = {}
    for step in graph.analyze_stage(plan):
        if isinstance(step, graph.Extract):
            extractions[step.policy] = extract_from(handles[step.policy], plan.extract)
        elif isinstance(step, graph.Evaluate):
            evaluations[(step.source, step.target_set)] = evaluate_policy(handles[step.source], step.task(), plan.arm())
        else:
            directions32[step.source] = evaluate_policy(handles[step.source], step.task(), plan.arm())
    for key, ex in extractions.items():
        files.write_npz(out / "synergies" / f"{files.file_stem(key)}.npz", ex.arrays())
    files.write_json(out / "r2_curves.json", {k: ex.r2_curve for k, ex in extractions.items()})
    timings["evaluate_s"] = time.monotonic() - t_start - timings["train_s"]

    sweeps: dict[str, tuple[SweepResult, dict[tuple[int, int], GeneralizationResult]]] = {}
    sources = [extractions[s] for s in TRAINED_SETS]
    later = graph.sweep_stage(plan)
    lo, sets = STAGES["evaluate"], [step.target_set for step in later if isinstance(step, graph.Sweep)]
    for i, target_set in enumerate(sets):
        span = (STAGES["sweep"] - lo) / len(sets)
        result, by_cell = resumable_sweep(
            sources, plan.sweep_params(target_set), out / "maps" / f"{target_set}_activations.npz", reporter.sub(lo + span * i, lo + span * (i + 1)), search=not params.saved_cells_only
        )
        sweeps[target_set] = (result, by_cell)
        files.write_json(
            out / "maps" / f"{target_set}.json",
            result.meta()
            | {k: getattr(result, k) for k in ("target_error_mean", "target_error_std", "home_error_mean", "home_error_std")}
            | {"repeats": plan.repeats, "generations": plan.generations, "map_rule": plan.map_rule, "search_generations_mean": _mean_per_cell(result.cell_generations)},
        )
    timings["sweep_s"] = time.monotonic() - t_start - timings["train_s"] - timings["evaluate_s"]

    transfers: dict[str, GeneralizationResult] = {}
    for final in later:
        if isinstance(final, graph.Transfer):
            gp = plan.transfer_params(final.arm)
            reporter(STAGES["sweep"], f"arm transfer: {final.arm} arm's synergies on the original arm")
            transfers[final.arm] = generalize([extractions[r.source].repertory(r.n_synergies) for r in gp.repertories], gp)

    # One search with its history, for the CMA-ES progress figure.
    progress_params = plan.progress_params()
    searched = generalize([extractions[r.source].repertory(r.n_synergies) for r in progress_params.repertories], progress_params)

    rows, trajectories = summary_rows(plan, evaluations, sweeps, transfers)
    for t in trajectories:
        files.write_npz(out / "trajectories" / f"{t.name}.npz", t.arrays)
    reported = {t.name for t in trajectories}
    for old in (out / "trajectories").glob("*.npz"):  # rows an earlier stretch reported, no longer
        if old.stem not in reported:
            old.unlink()
    summary: dict[str, Any] = {"rows": rows, "preset": params.preset, "seed": params.seed, "generations": plan.generations, "repeats": plan.repeats}
    if params.selecting:
        summary["chosen"] = {key: sidecar["candidate"] for key, sidecar in sidecars.items()}
    files.write_json(out / "summary.json", summary)

    reporter(STAGES["transfer"], "drawing figures")
    write_figures(out / "figures", make_figures(plan, sidecars, evaluations, directions32, extractions, sweeps, searched, rows))
    timings["total_s"] = time.monotonic() - t_start
    stretches.append(files.stretch(record, timings))
    files.write_json(out / "run.json", record | {"status": "succeeded", "timings": timings, "stretches": stretches})
    reporter(1.0, "experiment done")
    return summary
