"""The science sub-commands of ``synergy``: every step of the method on this machine.

Each builds the same parameter model the HTTP API validates (flags for the common fields,
``--params JSON`` for any other), shows a progress bar and writes its outputs to files.
The parser also lists the service and client sub-commands, so ``synergy --help`` shows
them all; ``synergy_cli.main`` hands those to their packages.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, get_args

from pydantic import BaseModel
from synergy_core.budgets import TrainPresetName
from synergy_core.params import TargetSetName

TARGET_SETS = list(get_args(TargetSetName))


def _progress_bar(desc: str):
    from tqdm import tqdm

    from synergy_core.progress import Reporter

    bar = tqdm(total=1000, desc=desc, unit="‰", dynamic_ncols=True, bar_format="{l_bar}{bar}| {elapsed}<{remaining} {postfix}")

    def report(fraction: float, message: str, metrics: dict | None = None) -> None:
        bar.n = int(1000 * fraction)
        bar.set_postfix_str(message[:70], refresh=False)
        bar.refresh()

    return Reporter(report), bar


def _model(cls: type[BaseModel], fields: dict[str, Any], extra_json: str | None) -> BaseModel:
    data = json.loads(extra_json) if extra_json else {}
    for key, value in fields.items():
        if value is None:
            continue
        node = data
        *path, leaf = key.split(".")
        for part in path:
            node = node.setdefault(part, {})
        node[leaf] = value
    return cls.model_validate(data)


def _print_errors(summary: dict[str, dict[str, float]], label: str = "") -> None:
    t, h = summary["target_error_cm"], summary["initial_error_cm"]
    print(f"{label}error at the target {t['mean']:.3f} ± {t['std']:.3f} cm, back home {h['mean']:.3f} ± {h['std']:.3f} cm")


def print_table(rows: list[dict]) -> None:
    """Table 3 as text: one line a row."""
    print(f"{'target set':<11} {'method':<10} {'source':<20} {'L_h':>3} {'L_s':>3}  {'at target (cm)':>16}  {'at home (cm)':>16}")
    for r in rows:
        lh = "" if r["L_h"] is None else r["L_h"]
        ls = "" if r["L_s"] is None else r["L_s"]
        src = r["source"] if r.get("arm", "original") == "original" else f"{r['arm']} arm"
        t, h = r["target_error_cm"], r["initial_error_cm"]
        print(f"{r['target_set']:<11} {r['method']:<10} {src:<20} {lh!s:>3} {ls!s:>3}  {t['mean']:>7.3f} ± {t['std']:<6.3f}  {h['mean']:>7.3f} ± {h['std']:<6.3f}")


# --- bodies -----------------------------------------------------------------------------


def _add_body_options(p: argparse.ArgumentParser, default_help: str = "the authors' arm") -> None:
    from synergy_core.params import BuiltinBodyName

    g = p.add_argument_group("body (ArmParams.body)")
    g.add_argument("--body", metavar="NAME|MODEL.xml", default=None, help=f"a built-in body ({', '.join(get_args(BuiltinBodyName))}) or an MJCF file of one's own (default: {default_help})")
    g.add_argument("--effector", default=None, help="with MODEL.xml: the site (or body) that reaches the targets")
    g.add_argument("--actuators", default=None, help="with MODEL.xml: the actuators the policy drives, comma-separated (default: all)")
    g.add_argument("--body-joints", default=None, help="with MODEL.xml: the body's joints, comma-separated (default: those its actuators drive)")
    g.add_argument("--home", default=None, help="with MODEL.xml: the start pose, one position per body joint, comma-separated (default: qpos0)")
    g.add_argument(
        "--control", choices=["signed", "excitation"], default=None, help="with MODEL.xml: torques in [-1, 1] or excitations in [0, 1] (default: excitation when every actuator is a muscle)"
    )


def _body_value(a: argparse.Namespace) -> str | dict[str, Any] | None:
    """``--body`` as ArmParams.body takes it: a built-in name, or a declaration of the file."""
    from synergy_core.params import BuiltinBodyName

    if a.body is None:
        return None
    if a.body in get_args(BuiltinBodyName):
        return str(a.body)
    path = Path(a.body)
    if not path.is_file():
        raise SystemExit(f"--body {a.body!r}: neither a built-in body ({', '.join(get_args(BuiltinBodyName))}) nor a file")
    if a.effector is None:
        raise SystemExit("--body MODEL.xml needs --effector: the site (or body) that reaches the targets")
    listed = {k: [x.strip() for x in v.split(",") if x.strip()] for k, v in (("actuators", a.actuators), ("joints", a.body_joints)) if v}
    decl: dict[str, Any] = {"name": "".join(c if c.isalnum() or c in "_.-" else "_" for c in path.stem)[:64] or "body", "mjcf": path.read_text(), "effector": a.effector, **listed}
    if a.home:
        decl["home"] = [float(x) for x in a.home.split(",")]
    if a.control:
        decl["control"] = a.control
    return decl


def cmd_body(a: argparse.Namespace) -> None:
    from synergy_core.bodies import BodyError, body_of
    from synergy_core.params import ArmParams

    try:
        body = body_of(ArmParams.model_validate({"body": _body_value(a)}))
    except (BodyError, ValueError) as e:
        raise SystemExit(f"body: {e}") from None
    print(json.dumps(body.describe(), indent=2))


# --- subcommands ------------------------------------------------------------------------


def cmd_train(a: argparse.Namespace) -> None:
    from synergy_core.experiment.files import save_policy
    from synergy_core.params import TrainParams
    from synergy_core.training import latest_checkpoint, train_policy

    p = _model(TrainParams, {"preset": a.preset, "task.target_set": a.target_set, "arm.name": a.arm, "arm.body": _body_value(a), "total_steps": a.steps, "seed": a.seed}, a.params)
    out = Path(a.out)
    ckpt = out / "checkpoints"
    reporter, bar = _progress_bar(f"train {p.task.target_set}")
    with bar:
        result = train_policy(p, reporter, checkpoint_dir=ckpt, resume_from=latest_checkpoint(ckpt) if a.resume else None)
    path = save_policy(out, "policy", result)
    last = result.learning_curve[-1] if result.learning_curve else {}
    print(f"policy: {path} ({result.steps} steps, {result.wall_time_s:.0f} s); last update: {json.dumps(last)}")


def cmd_evaluate(a: argparse.Namespace) -> None:
    from synergy_core.evaluation import evaluate_policy
    from synergy_core.experiment.files import load_policy_file, write_npz
    from synergy_core.params import EvaluateParams
    from synergy_core.training.policy import load_policy_weights

    p = _model(EvaluateParams, {"policy": a.policy, "task.target_set": a.target_set, "task.n_directions": a.n_directions, "arm.body": _body_value(a)}, a.params)
    weights, config, _ = load_policy_file(Path(p.policy))
    result = evaluate_policy(load_policy_weights(weights, config), p.task, p.arm)
    for i, (t, h) in enumerate(zip(result.target_error_cm, result.home_error_cm)):
        print(f"target {i:2d}: {t:7.3f} cm at the target, {h:7.3f} cm at home")
    _print_errors(result.summary())
    if a.out:
        print(f"saved {write_npz(Path(a.out), result.arrays())}")


def cmd_extract(a: argparse.Namespace) -> None:
    from synergy_core.evaluation import evaluate_policy
    from synergy_core.experiment.files import load_policy_file, write_npz
    from synergy_core.params import ExtractParams
    from synergy_core.bodies import body_of
    from synergy_core.synergies import extract_synergies
    from synergy_core.training.policy import load_policy_weights

    p = _model(ExtractParams, {"policy": a.policy, "max_synergies": a.max_synergies, "arm.body": _body_value(a)}, a.params)
    weights, config, _ = load_policy_file(Path(p.policy))
    handle = load_policy_weights(weights, config)
    ev = evaluate_policy(handle, p.task, p.arm)
    result = extract_synergies(ev.actions, p, body_of(p.arm or handle.train_params.arm).split)
    for n, r2 in enumerate(result.r2_curve, start=1):
        print(f"L = {n}: R^2 = {r2:.4f}")
    print(f"saved {write_npz(Path(a.out), result.arrays())}")


def _repertories(specs: list[str]):
    from synergy_core.experiment.files import read_npz
    from synergy_core.params import RepertoryRef
    from synergy_core.results import ExtractionResult

    refs, mats = [], []
    for spec in specs:
        path, _, n = spec.rpartition(":")
        if not path:
            raise SystemExit(f"--repertory {spec!r}: expected FILE.npz:N_SYNERGIES")
        refs.append(RepertoryRef(source=path, n_synergies=int(n)))
        mats.append(ExtractionResult.from_arrays(read_npz(Path(path))).repertory(int(n)))
    return refs, mats


def cmd_generalize(a: argparse.Namespace) -> None:
    from synergy_core.experiment.files import write_npz
    from synergy_core.generalize import generalize
    from synergy_core.params import GeneralizeParams

    refs, mats = _repertories(a.repertory)
    fields = {"task.target_set": a.target_set, "cma.generations": a.generations, "cma.repeats": a.repeats, "cma.seed": a.seed, "arm.body": _body_value(a)}
    p = _model(GeneralizeParams, fields | {"repertories": [r.model_dump() for r in refs] or None}, a.params)
    reporter, bar = _progress_bar(f"CMA-ES {p.task.target_set}")
    with bar:
        result = generalize(mats, p, reporter)
    _print_errors(result.summary(), f"L' = {sum(result.n_synergies)}: ")
    if a.out:
        print(f"saved {write_npz(Path(a.out), result.arrays())}")


def cmd_sweep(a: argparse.Namespace) -> None:
    from synergy_core.experiment.files import read_npz, write_json
    from synergy_core.params import SweepParams
    from synergy_core.results import ExtractionResult
    from synergy_core.sweep import sweep

    grid = list(range(a.grid_max + 1)) if a.grid_max is not None else None
    fields = {"sources": a.sources, "task.target_set": a.target_set, "lh_values": grid, "ls_values": grid, "cma.generations": a.generations, "cma.repeats": a.repeats, "arm.body": _body_value(a)}
    p = _model(SweepParams, fields, a.params)
    sources = [ExtractionResult.from_arrays(read_npz(Path(s))) for s in p.sources]
    reporter, bar = _progress_bar(f"sweep {p.task.target_set}")
    with bar:
        result, _ = sweep(sources, p, reporter)
    print("mean target error (cm), rows L_h, columns L_s:")
    print("      " + " ".join(f"{ls:>6}" for ls in result.ls_values))
    for lh, row in zip(result.lh_values, result.target_error_mean):
        print(f"{lh:>5} " + " ".join("     -" if v != v else f"{v:6.2f}" for v in row))
    print(f"best cell (L_h, L_s) = {result.best_cell()}")
    if a.out:
        print(f"saved {write_json(Path(a.out), result.meta() | result.arrays())}")


def cmd_experiment(a: argparse.Namespace) -> None:
    from synergy_core.experiment import run_experiment
    from synergy_core.params import ExperimentParams

    fields = {"preset": a.preset, "seed": a.seed, "horizontal_policy": a.horizontal_policy, "sagittal_policy": a.sagittal_policy, "body": _body_value(a)}
    p = _model(ExperimentParams, fields, a.params)
    out = Path(a.out)
    reporter, bar = _progress_bar(f"experiment {p.preset}")
    with bar:
        summary = run_experiment(p, out, reporter)
    print_table(summary["rows"])
    print(f"\nsummary: {out / 'summary.json'}\nfigures: {out / 'figures'}")


def cmd_bench(a: argparse.Namespace) -> None:
    from synergy_core.bench import run_benchmarks

    result = run_benchmarks(quick=a.quick)
    print(json.dumps(result, indent=None if a.json else 2))


def cmd_arm(a: argparse.Namespace) -> None:
    from synergy_core.arm import ASSET_PATH, ArmSpec, arm_mjcf, write_asset
    from synergy_core.params import ArmParams

    spec = ArmSpec.from_params(
        ArmParams(
            name=a.name,
            upper_arm_length=a.upper,
            forearm_length=a.fore,
            **({"geometry": a.geometry} if a.geometry else {}),
        )
    )
    if a.write:
        print(f"wrote {write_asset(Path(a.write) if a.write != '-' else ASSET_PATH, spec)}")
    else:
        sys.stdout.write(arm_mjcf(spec))


def build_parser() -> argparse.ArgumentParser:
    from .select import add_select_command

    parser = argparse.ArgumentParser(
        prog="synergy",
        description="Motor-synergy generalisation (Kutsuzawa & Hayashibe 2022): train reaching policies, "
        "extract synergies, combine them to reach new targets. Start with: synergy experiment run --preset smoke --out runs/smoke",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    params_help = 'extra parameters as JSON, validated by the same model as the HTTP API (e.g. \'{"cma": {"sigma0": 0.01}}\')'

    def add(name: str, fn, help_: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_, description=help_)
        p.set_defaults(fn=fn)
        return p

    p = add("train", cmd_train, "Train a PPO reaching policy; writes OUT/policy.zip, OUT/policy.json and checkpoints.")
    p.add_argument("--target-set", choices=TARGET_SETS, default=None)
    p.add_argument("--preset", choices=get_args(TrainPresetName), default=None, help="the PPO recipe (TrainParams.preset; default fast)")
    p.add_argument("--arm", choices=["original", "shorter", "longer"], default=None)
    p.add_argument("--steps", type=int, default=None, help="environment steps (default: the preset's)")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--resume", action="store_true", help="go on from OUT/checkpoints")
    p.add_argument("--out", required=True)
    p.add_argument("--params", help=params_help)
    _add_body_options(p)

    p = add("evaluate", cmd_evaluate, "Run a policy deterministically on a target set and print the errors (cm).")
    p.add_argument("policy", help="a policy .zip written by 'synergy train' or 'synergy experiment', or a shipped .pt (assets/policies)")
    p.add_argument("--target-set", choices=TARGET_SETS, default=None)
    p.add_argument("--n-directions", type=int, choices=[8, 32], default=None)
    p.add_argument("--out", help="save actions, hand trajectories and errors as .npz")
    p.add_argument("--params", help=params_help)
    _add_body_options(p, "the policy's own")

    p = add("extract", cmd_extract, "Extract NMF synergies (L = 1..8) of a policy on its learned targets; prints R^2.")
    p.add_argument("policy")
    p.add_argument("--max-synergies", type=int, default=None)
    p.add_argument("--out", required=True, help="output .npz (X, W1..W8, H1..H8, r2_curve)")
    p.add_argument("--params", help=params_help)
    _add_body_options(p, "the policy's own")

    p = add("generalize", cmd_generalize, "Combine synergy repertories and tune their activations with CMA-ES per target.")
    p.add_argument("--repertory", action="append", default=[], metavar="FILE.npz:N", help="an extraction and how many of its synergies to use; repeat to combine (W' = [W_1 W_2])")
    p.add_argument("--target-set", choices=TARGET_SETS, default=None)
    p.add_argument("--generations", type=int, default=None)
    p.add_argument("--repeats", type=int, default=None)
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--out", help="save h, torques, trajectories, errors and CMA-ES history as .npz")
    p.add_argument("--params", help=params_help)
    _add_body_options(p)

    p = add("sweep", cmd_sweep, "Error map over (L_h, L_s): CMA-ES per cell, mean over repeats x targets.")
    p.add_argument("sources", nargs=2, metavar="EXTRACTION.npz", help="gives L_h, then L_s")
    p.add_argument("--target-set", choices=TARGET_SETS, default=None)
    p.add_argument("--grid-max", type=int, default=None, help="sweep L_h, L_s over 0..GRID_MAX (default 8)")
    p.add_argument("--generations", type=int, default=None)
    p.add_argument("--repeats", type=int, default=None)
    p.add_argument("--out", help="save the maps as JSON")
    p.add_argument("--params", help=params_help)
    _add_body_options(p)

    add_select_command(add, params_help)

    p = add("experiment", cmd_experiment, "The paper end to end: policies, synergies, error maps, table 3, figures.")
    esub = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    r = esub.add_parser("run", help="run an experiment into --out (summary.json, figures/, trajectories/, ...)")
    r.set_defaults(fn=cmd_experiment)
    r.add_argument(
        "--preset",
        choices=["smoke", "demo", "fast", "paper"],
        default=None,
        help="smoke: minutes, tiny budgets; demo: the shipped policies at the paper's cells (minutes); fast: our tuned PPO + full maps; paper: the paper's budgets",
    )
    r.add_argument("--seed", type=int, default=None)
    r.add_argument("--horizontal-policy", help="use this policy .zip instead of training one")
    r.add_argument("--sagittal-policy", help="use this policy .zip instead of training one")
    r.add_argument("--out", required=True)
    r.add_argument("--params", help=params_help)
    _add_body_options(r)

    p = add("bench", cmd_bench, "Measure simulation, PPO-env and CMA-ES throughput on this machine.")
    p.add_argument("--json", action="store_true", help="one JSON object on one line")
    p.add_argument("--quick", action="store_true", help="shorter measurements (less precise)")

    p = add("body", cmd_body, "Show a body: its actuators, effector, joints and start position, as the science commands will use it.")
    _add_body_options(p)

    p = add("arm", cmd_arm, "Print the arm's MJCF (or --write it) for any link lengths.")
    p.add_argument("--name", choices=["original", "shorter", "longer"], default="original")
    p.add_argument("--upper", type=float, default=None, help="shoulder-to-elbow length (m)")
    p.add_argument("--fore", type=float, default=None, help="elbow-to-wrist length (m)")
    p.add_argument("--geometry", choices=["authors", "simplified"], default=None, help="the hand's geoms (default: ArmParams')")
    p.add_argument("--write", nargs="?", const="-", help="write the file (default: assets/arm7dof.xml)")

    for name, help_ in (
        ("serve", "Start the HTTP API (and, on the embedded default, a worker)."),
        ("worker", "Start a Celery worker."),
        ("db", "Database commands (upgrade)."),
        ("keys", "Create, list and revoke API keys."),
        ("jobs", "List, submit, follow, cancel and download jobs of a running service (SYNERGY_URL)."),
    ):
        s = sub.add_parser(name, help=help_, add_help=False)
        s.set_defaults(fn=None)
    return parser
