"""One function per job kind: load inputs from the store, call the core, hand back a
writer for the outputs. No science here: every number comes from ``synergy_core``.
The core is imported inside the functions so importing the worker stays cheap."""

from __future__ import annotations

import shutil
import uuid
from typing import Any

from sqlalchemy.orm import Session

from synergy_core.params import EvaluateParams, ExtractParams, GeneralizeParams, SweepParams, TrainParams
from synergy_store import jobs as store
from synergy_store import outputs
from synergy_store.db import session_factory
from synergy_store.models import Generalization, Policy, SynergySetRow

from . import series
from .runner import JobContext, LeaseLost, Writer, commit_retrying


class MissingInput(Exception):
    """A referenced output is gone (or never existed): the job fails with this message."""


def load_policy_row(s: Session, ref: str) -> Policy:
    row = outputs.resolve(s, Policy, ref)
    if row is None:
        raise MissingInput(f"no policy with id {ref!r}")
    return row


def load_synergy_row(s: Session, ref: str) -> SynergySetRow:
    row = outputs.resolve(s, SynergySetRow, ref)
    if row is None:
        raise MissingInput(f"no synergy set with id {ref!r}")
    return row


def policy_handle(row: Policy) -> Any:
    from synergy_core.training.policy import load_policy_weights

    return load_policy_weights(row.weights, row.config)  # no pickle: weights_only, config from JSON


def train(ctx: JobContext) -> Writer:
    from synergy_core.training import latest_checkpoint, train_policy

    from synergy_core.training.shipped import load_shipped_policy, shipped_policy_path

    p = TrainParams.model_validate(ctx.params)
    # Checkpoints are per job, so a redelivered job resumes where the lost worker stopped.
    ckpt = ctx.settings.checkpoint_dir / str(ctx.job_id)
    if p.shipped and (path := shipped_policy_path(p)):
        result = load_shipped_policy(path)  # our own asset, never a client's upload
    else:
        ckpt.mkdir(parents=True, exist_ok=True)
        result = train_policy(p, ctx.reporter, checkpoint_dir=ckpt, resume_from=latest_checkpoint(ckpt), snapshot_dir=ckpt / "snapshots")
    stored = outputs.stored_policy(result)
    snapshots = _snapshots_before_the_end(ckpt / "snapshots", result)
    arm = p.arm.model_dump(mode="json")

    def write(s: Session) -> None:
        outputs.save_policy(s, ctx.job_id, result, arm, p.task.target_set, stored)
        for snapshot, snapshot_stored in snapshots:
            outputs.save_policy(s, ctx.job_id, snapshot, arm, p.task.target_set, snapshot_stored, snapshot_steps=snapshot.steps)
        _learning_curve_figure(s, ctx.job_id, result)

    # Only once the policy is in the store: a final write that fails keeps what resumes it.
    ctx.after_commit.append(lambda: shutil.rmtree(ckpt, ignore_errors=True))
    return write


def _snapshots_before_the_end(directory: Any, result: Any) -> list[tuple[Any, outputs.StoredPolicy]]:
    """The run's weights along the way (``TrainParams.snapshot_every``), each as a result of
    its own (the curve up to it) with its stored form; the one at the end is the result."""
    from synergy_core.results import TrainResult
    from synergy_core.training.callbacks import snapshots_before_the_end
    from synergy_core.training.policy import sb3_zip

    found = []
    for steps, path, curve in snapshots_before_the_end(directory, result.steps, result.learning_curve):
        weights = path.read_bytes()
        snapshot = TrainResult(policy_zip=b"", config=result.config, learning_curve=curve, steps=steps, wall_time_s=curve[-1].get("wall_s", 0.0) if curve else 0.0)
        found.append((snapshot, outputs.StoredPolicy(weights=weights, download_bytes=len(sb3_zip(weights, result.config)))))
    return found


def _learning_curve_figure(s: Session, job_id: uuid.UUID, result: Any) -> None:
    try:
        from synergy_core.figures.curves import learning_curve_png
    except ImportError:  # figures are optional extras of a train job
        return
    row = outputs.output_of_job(s, Policy, job_id)
    try:
        png = learning_curve_png({str(row.target_set): result.learning_curve})
    except Exception:  # a figure must never fail the training it illustrates
        return
    outputs.save_figure(s, "policy", row.id, "learning_curve", png)


def evaluate(ctx: JobContext) -> Writer:
    from synergy_core.evaluation import evaluate_policy

    p = EvaluateParams.model_validate(ctx.params)
    with ctx.reads() as s:
        row = load_policy_row(s, p.policy)
    handle = policy_handle(row)
    ctx.reporter(0.1, "rolling out the policy")
    result = evaluate_policy(handle, p.task, p.arm)
    arm = (p.arm or handle.train_params.arm).model_dump(mode="json")

    def write(s: Session) -> None:
        outputs.save_evaluation(s, ctx.job_id, result, row.id, arm, p.task.model_dump(mode="json"))

    return write


def extract(ctx: JobContext) -> Writer:
    """Synergies from a policy's trials on its own (or the given) targets and arm."""
    from synergy_core.bodies import body_of
    from synergy_core.evaluation import evaluate_policy
    from synergy_core.synergies import extract_synergies

    p = ExtractParams.model_validate(ctx.params)
    with ctx.reads() as s:
        row = load_policy_row(s, p.policy)
    handle = policy_handle(row)
    task = p.task or handle.train_params.task
    arm = p.arm or handle.train_params.arm
    ctx.reporter(0.1, "rolling out the policy")
    ev = evaluate_policy(handle, task, arm)
    ctx.reporter.check()
    ctx.reporter(0.3, "NMF on the action matrix")
    result = extract_synergies(ev.actions, p, body_of(arm).split)

    def write(s: Session) -> None:
        ev_row = outputs.save_evaluation(s, ctx.job_id, ev, row.id, arm.model_dump(mode="json"), task.model_dump(mode="json"))
        syn = outputs.save_extraction(s, ctx.job_id, result, row.id, ev_row.id)
        _r2_figure(s, syn.id, result)

    return write


def _r2_figure(s: Session, owner_id: uuid.UUID, result: Any) -> None:
    try:
        from synergy_core.figures.curves import r2_curve_png

        outputs.save_figure(s, "synergy_set", owner_id, "r2_curve", r2_curve_png({"policy": result.r2_curve}))
    except Exception:  # optional illustration
        return


def repertories(ctx: JobContext, refs: list[tuple[str, int]]) -> list[Any]:
    """W of each referenced extraction, cut to its n_synergies columns."""
    out = []
    with ctx.reads() as s:
        for ref, n in refs:
            out.append(outputs.load_extraction(s, load_synergy_row(s, ref)).repertory(n))
    return out


def generalize(ctx: JobContext) -> Writer:
    from synergy_core.generalize import generalize as run

    p = GeneralizeParams.model_validate(ctx.params)
    reps = repertories(ctx, [(r.source, r.n_synergies) for r in p.repertories])
    result = run(reps, p, ctx.reporter)

    def write(s: Session) -> None:
        outputs.save_generalization(s, ctx.job_id, result)

    return write


def sweep_cell(ctx: JobContext) -> Writer:
    """One (L_h, L_s) cell of a sweep, fanned out as its own job."""
    from synergy_core.sweep import cell_point, sweep_cell as run

    p = SweepParams.model_validate(ctx.params["sweep"])
    lh, ls = int(ctx.params["L_h"]), int(ctx.params["L_s"])
    with ctx.reads() as s:
        sources = [outputs.load_extraction(s, load_synergy_row(s, ref)) for ref in p.sources]
    result = run(sources, lh, ls, p, ctx.reporter)

    def write(s: Session) -> None:
        row = outputs.save_generalization(s, ctx.job_id, result)
        series.append_cell(s, ctx.job_id, row.id, cell_point(lh, ls, result))

    return write


def sweep_chunk(ctx: JobContext) -> Writer:
    """Several cells of a sweep, searched in one batched core call as ``synergy sweep`` does.
    Each cell's result is stored, and put into the sweep's series, as it ends (each in its
    own transaction, while the job still holds its lease), so a chunk run again after its
    worker died searches only the cells it had not stored."""
    from synergy_core.sweep import cell_point, sweep as run

    p = SweepParams.model_validate(ctx.params["sweep"])
    chunk = [(int(lh), int(ls)) for lh, ls in ctx.params["cells"]]
    with ctx.reads() as s:
        sources = [outputs.load_extraction(s, load_synergy_row(s, ref)) for ref in p.sources]
        stored = {(int(r.n_synergies[0]), int(r.n_synergies[1])): r for r in outputs.outputs_of_job(s, Generalization, ctx.job_id)}
        # neighbour starts need the answers of the cells searched before the crash
        done = {c: outputs.load_generalization(s, r).h for c, r in stored.items()} if p.cma.init == "neighbour" else {}
    writes = session_factory(ctx.settings.database_url, write=True)

    def store_cell(cell: tuple[int, int], result: Any) -> None:
        def write(s: Session) -> None:
            if not store.heartbeat(s, ctx.job_id, ctx.owner, ctx.settings.lease_seconds).owned:
                raise LeaseLost(ctx.job_id)
            row = outputs.save_generalization(s, ctx.job_id, result)
            series.append_cell(s, ctx.job_id, row.id, cell_point(*cell, result) | {"chunk": True})

        commit_retrying(writes, write)

    todo = [c for c in chunk if c not in stored]
    if todo:
        run(sources, p, ctx.reporter, done=done, only=todo, on_cell=store_cell)
    return lambda s: None


STEPS = {"train": train, "evaluate": evaluate, "extract": extract, "generalize": generalize, "sweep_cell": sweep_cell, "sweep_chunk": sweep_chunk}
