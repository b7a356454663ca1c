"""Orchestrating jobs (``sweep``, ``select``, ``experiment``) run as stages of child jobs.

No task ever waits for another: a stage creates its children and lets go of the job; each
child, when it ends, sends ``advance_job(parent)``; the advance that finds every child of
the stage finished claims the parent (a conditional update) and computes the next stage,
or the final outputs. So one worker process can run a whole experiment, and many workers
share one. An experiment's stages and their steps are ``synergy_core.experiment.graph``'s,
each child's role its step key's text; the plan, table and figures are the core's too, so
this module only moves ids around.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sqlalchemy.orm import Session

from synergy_core.params import EvaluateParams, ExperimentParams, ExtractParams, SweepParams
from synergy_store import jobs as store
from synergy_store import outputs
from synergy_store.models import Evaluation, Generalization, Job, Policy, Selection, Sweep, SynergySetRow

from . import series
from .runner import JobContext
from .select_flow import SELECT_STAGES, select_start
from .stage import Child, Done, Kids, Next, Step, child_output, stored_row
from .steps import load_policy_row, load_synergy_row


def steps(kids: Kids) -> list[tuple[Any, Job]]:
    """(experiment step key, child) of each child that is a step of the experiment's graph:
    keyed by id, two children sharing a role both count."""
    from synergy_core.experiment import graph

    return [(key, k) for k in kids.values() if (key := graph.parse_role(k.role)) is not None]


# --- sweep --------------------------------------------------------------------------------


def sweep_start(ctx: JobContext) -> Step:
    from synergy_core.sweep import chunks

    p = SweepParams.model_validate(ctx.params)
    with ctx.reads() as s:  # pin the sources to synergy-set ids once, for every cell
        sources = [str(load_synergy_row(s, ref).id) for ref in p.sources]
    p = p.model_copy(update={"sources": sources})
    body = p.model_dump(mode="json")
    dealt = chunks(p, ctx.settings.sweep_chunk_count())
    kids = [_chunk_child(body, i, chunk) for i, chunk in enumerate(dealt)]
    return Next("cells", kids, (0.02, 0.95), f"{sum(map(len, dealt))} cells in {len(kids)} jobs", {"sweep": body})


def _chunk_child(body: dict[str, Any], index: int, chunk: list[tuple[int, int]]) -> Child:
    """A chunk of one cell is that cell's own job; a larger one searches its cells batched."""
    if len(chunk) == 1:
        ((lh, ls),) = chunk
        return Child(f"cell:{lh}:{ls}", "sweep_cell", {"sweep": body, "L_h": lh, "L_s": ls})
    return Child(f"chunk:{index}", "sweep_chunk", {"sweep": body, "cells": [list(c) for c in chunk]})


def map_cells(s: Session, kids: list[Job]) -> dict[tuple[int, int], Any]:
    """Every cell result a sweep's children stored (one per cell job, several per chunk)."""
    rows = [row for k in kids if k.kind in ("sweep_cell", "sweep_chunk") for row in outputs.outputs_of_job(s, Generalization, k.id)]
    return {(int(r.n_synergies[0]), int(r.n_synergies[1])): outputs.load_generalization(s, r) for r in rows}


def sweep_cells(ctx: JobContext, kids: Kids) -> dict[tuple[int, int], Any]:
    with ctx.reads() as s:
        return map_cells(s, list(kids.values()))


def sweep_finish(ctx: JobContext, kids: Kids) -> Step:
    from synergy_core.sweep import assemble

    p = SweepParams.model_validate(ctx.state["sweep"])
    result = assemble(p, sweep_cells(ctx, kids))
    png = _try(lambda: _error_map_png(result, p))

    def write(s: Session) -> None:
        row = outputs.save_sweep(s, ctx.job_id, result)
        if png:
            outputs.save_figure(s, "sweep", row.id, "error_map", png)

    return Done(write)


def _error_map_png(result: Any, p: SweepParams) -> bytes:
    from synergy_core import figures

    return figures.error_map_png(result, f"{p.task.target_set} targets: mean error (cm)", None)


def _try(fn: Callable[[], bytes]) -> bytes | None:
    try:
        return fn()
    except Exception:  # a figure is an illustration; it must not fail the job
        return None


# --- experiment ---------------------------------------------------------------------------


def _plan(ctx: JobContext) -> Any:
    from synergy_core.experiment import plan_experiment

    return plan_experiment(ExperimentParams.model_validate(ctx.params))


def experiment_start(ctx: JobContext) -> Step:
    from synergy_core.experiment import graph

    plan = _plan(ctx)
    if plan.params.saved_cells_only:
        raise ValueError("saved_cells_only reports an experiment folder of `synergy experiment run`; the service keeps none")
    given = {"horizontal": plan.params.horizontal_policy, "sagittal": plan.params.sagittal_policy}
    policies: dict[str, str] = {}
    kids = []
    with ctx.reads() as s:
        for step in graph.train_stage(plan):
            if isinstance(step, graph.Train) and (ref := given.get(step.policy)):
                policies[step.policy] = str(load_policy_row(s, ref).id)
            else:
                kids.append(Child(step.role, step.kind, graph.train_params(plan, step).model_dump(mode="json")))
    state = {"policies": policies}
    if not kids:
        ctx.state = state
        return experiment_analyze(ctx, {})
    if plan.params.selecting:
        return Next("candidates", kids, (0.0, 0.5), f"training {len(kids)} candidate runs", state)
    return Next("train", kids, (0.0, 0.55), f"training {len(kids)} policies", state)


def experiment_select(ctx: JobContext, kids: Kids) -> Step:
    """Candidates trained: each arm's pair chosen among them on the validation planes, one
    select job per arm (its candidates named by their policy ids)."""
    from synergy_core.experiment import graph
    from synergy_core.experiment.plan import TRAINED_SETS, policy_key

    plan = _plan(ctx)
    found: dict[str, list[str]] = {key: [] for key in plan.train}
    with ctx.reads() as s:
        for step, k in sorted(steps(kids), key=lambda sk: sk[0].role):
            if isinstance(step, graph.TrainCandidate):
                found[step.policy] += [str(row.id) for row in outputs.policy_snapshots(s, k.id)] + [str(child_output(s, Policy, k).id)]
    children = []
    for step in graph.select_stage(plan):
        h, v = (found[policy_key(step.arm, ts)] for ts in TRAINED_SETS)
        children.append(Child(step.role, step.kind, plan.select_params(h, v).model_dump(mode="json")))
    n = sum(map(len, found.values()))
    return Next("select", children, (0.5, 0.55), f"choosing {len(children)} pairs among {n} candidates on the validation planes", dict(ctx.state))


def experiment_analyze(ctx: JobContext, kids: Kids) -> Step:
    """Policies trained (or chosen): evaluate each on every target set and extract its synergies."""
    from synergy_core.experiment import graph
    from synergy_core.experiment.plan import TRAINED_SETS, policy_key

    plan = _plan(ctx)
    state = dict(ctx.state)
    with ctx.reads() as s:
        for step, k in steps(kids):
            if isinstance(step, graph.Train):
                state["policies"][step.policy] = str(child_output(s, Policy, k).id)
            elif isinstance(step, graph.Select):
                row = child_output(s, Selection, k)
                state.setdefault("selections", {})[step.arm] = str(row.id)
                for ts in TRAINED_SETS:
                    state["policies"][policy_key(step.arm, ts)] = row.chosen[ts]
    pol = state["policies"]
    children = []
    for step in graph.analyze_stage(plan):
        if isinstance(step, graph.Extract):
            params = ExtractParams(policy=pol[step.policy]).model_dump(mode="json")
        else:
            params = EvaluateParams(policy=pol[step.source], task=step.task(), arm=plan.arm()).model_dump(mode="json")
        children.append(Child(step.role, step.kind, params))
    return Next("analyze", children, (0.55, 0.6), "evaluating policies, extracting synergies", state)


def experiment_sweep(ctx: JobContext, kids: Kids) -> Step:
    """Synergies ready: sweep every target set's map, run the transfer and progress searches."""
    from synergy_core.experiment import graph

    plan = _plan(ctx)
    state = dict(ctx.state)
    with ctx.reads() as s:
        done = steps(kids)
        state["synergies"] = {key.policy: str(child_output(s, SynergySetRow, k).id) for key, k in done if isinstance(key, graph.Extract)}
        state["evaluations"] = {key.role: str(child_output(s, Evaluation, k).id) for key, k in done if isinstance(key, (graph.Evaluate, graph.Evaluate32))}
    syn = state["synergies"]

    def pinned(gp: Any) -> dict[str, Any]:
        reps = [r.model_copy(update={"source": syn[r.source]}) for r in gp.repertories]
        return gp.model_copy(update={"repertories": reps}).model_dump(mode="json")

    children = []
    for step in graph.sweep_stage(plan):
        if isinstance(step, graph.Sweep):
            sp = plan.sweep_params(step.target_set)
            params = sp.model_copy(update={"sources": [syn[k] for k in sp.sources]}).model_dump(mode="json")
        elif isinstance(step, graph.Transfer):
            params = pinned(plan.transfer_params(step.arm))
        else:
            params = pinned(plan.progress_params())
        children.append(Child(step.role, step.kind, params))
    return Next("sweep", children, (0.6, 0.95), "sweeping the error maps", state)


def experiment_finish(ctx: JobContext, kids: Kids) -> Step:
    """Everything ran: table 3 and the figures, from the core's own summary and report."""
    from synergy_core.experiment import graph
    from synergy_core.experiment.report import make_figures
    from synergy_core.experiment.summary import summary_rows

    plan = _plan(ctx)
    st = ctx.state
    with ctx.reads() as s:
        evs = {graph.parse_role(r): outputs.load_evaluation(s, stored_row(s, Evaluation, i)) for r, i in st["evaluations"].items()}
        extractions = {k: outputs.load_extraction(s, stored_row(s, SynergySetRow, i)) for k, i in st["synergies"].items()}
        sidecars = {k: {"learning_curve": stored_row(s, Policy, i).learning_curve} for k, i in st["policies"].items()}
        sweeps, sweep_ids, gens = {}, {}, {}
        for step, k in steps(kids):
            if isinstance(step, graph.Sweep):
                row = child_output(s, Sweep, k)
                sweeps[step.target_set] = (outputs.load_sweep(s, row), map_cells(s, store.children(s, k.id)))
                sweep_ids[step.target_set] = str(row.id)
            elif isinstance(step, (graph.Transfer, graph.Progress)):
                gens[step] = outputs.load_generalization(s, child_output(s, Generalization, k))
    evaluations = {(key.source, key.target_set): ev for key, ev in evs.items() if isinstance(key, graph.Evaluate)}
    directions32 = {key.source: ev for key, ev in evs.items() if isinstance(key, graph.Evaluate32)}
    transfers = {key.arm: g for key, g in gens.items() if isinstance(key, graph.Transfer)}
    rows, _trajectories = summary_rows(plan, evaluations, sweeps, transfers)  # type: ignore[arg-type]
    ctx.reporter.check()
    ctx.reporter(0.97, "drawing figures")
    pngs: dict[str, bytes] = {}
    try:
        pngs = make_figures(plan, sidecars, evaluations, directions32, extractions, sweeps, gens[graph.Progress()], rows)  # type: ignore[arg-type]
    except Exception as e:  # the table is the result; figures are best effort, but say so
        ctx.state["figure_error"] = f"{type(e).__name__}: {e}"[:500]
    meta = {
        "preset": plan.params.preset,
        "seed": plan.params.seed,
        "generations": plan.generations,
        "repeats": plan.repeats,
        "grid_max": plan.grid_max,
        "policies": st["policies"],
        "synergies": st["synergies"],
        "sweeps": sweep_ids,
        "figure_error": ctx.state.get("figure_error"),
    }
    if "selections" in st:
        meta["selections"] = st["selections"]

    def write(s: Session) -> None:
        row = outputs.save_experiment(s, ctx.job_id, rows, meta)
        series.append(s, ctx.job_id, [{"stage": "finished", "message": "table 3 and figures stored", "experiment_id": str(row.id), "progress": [1.0, 1.0]}])
        for name, png in pngs.items():
            outputs.save_figure(s, "experiment", row.id, name, png)

    return Done(write)


StageFn = Callable[[JobContext, Kids], Step]

FLOWS: dict[str, tuple[Callable[[JobContext], Step], dict[str, StageFn]]] = {
    # kind: (start, {stage whose children just finished: what comes next})
    "sweep": (sweep_start, {"cells": sweep_finish}),
    "select": (select_start, SELECT_STAGES),
    "experiment": (experiment_start, {"candidates": experiment_select, "train": experiment_analyze, "select": experiment_analyze, "analyze": experiment_sweep, "sweep": experiment_finish}),
}
