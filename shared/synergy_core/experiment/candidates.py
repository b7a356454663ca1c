"""The experiment's selection stage on this machine: each policy's candidate runs, each
candidate's own-plane errors and repertory, and each arm's pair chosen on the validation
planes (``synergy_core.selection``), into the experiment's folder.

``candidates/<policy>_<k>/`` holds candidate run k of a policy: its final policy
(``policy.zip``, ``policy.json``), its weights along the run (``snapshots/``), its
checkpoints, and each of its candidates' extraction and own-plane errors
(``prepared/``), so a stopped experiment resumes where it stopped. ``selection/<arm>.json``
is ``synergy select``'s record of that arm's choice; ``policies/<policy>.pt`` and ``.json``
the chosen weights, in the shipped policies' format.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..progress import Reporter
from ..results import ExtractionResult
from ..selection import Candidate, prepare_candidate, select_pair
from ..training import PolicyHandle, latest_checkpoint, load_policy, train_policy
from ..training.callbacks import snapshots_before_the_end
from ..training.policy import load_policy_weights
from . import files, graph
from .plan import TRAINED_SETS, ExperimentPlan, policy_key


def cache_stem(name: str) -> str:
    """The file stem under which ``cached_candidate`` keeps candidate ``name`` (``h_seed2@8000000``
    -> ``h_seed2_at_8000000``)."""
    return name.replace("/", "__").replace("@", "_at_").replace(":", "_")


def cached_candidate(name: str, handle: Callable[[], PolicyHandle], meta: dict[str, Any], cache: Path | None) -> Candidate:
    """A candidate, its extraction and own-plane errors read from ``cache`` when there
    (``handle`` is then never called), else prepared and written there."""
    stem = cache_stem(name)
    if cache is not None and (cache / f"{stem}.json").is_file():
        info = json.loads((cache / f"{stem}.json").read_text())
        extraction = ExtractionResult.from_arrays(files.read_npz(cache / f"{stem}.npz"))
        return Candidate(name, info["plane"], info["own_error_cm"], info["own_home_cm"], extraction, meta)
    candidate = prepare_candidate(name, handle(), meta)
    if cache is not None:
        files.write_npz(cache / f"{stem}.npz", candidate.extraction.arrays())
        files.write_json(cache / f"{stem}.json", {"plane": candidate.plane, "own_error_cm": candidate.own_error_cm, "own_home_cm": candidate.own_home_cm, **meta})
    return candidate


def policy_file_loader(path: Path) -> Callable[[], PolicyHandle]:
    """Loads a policy file (``files.load_policy_file``) when called."""

    def load() -> PolicyHandle:
        weights, config, _ = files.load_policy_file(path)
        return load_policy_weights(weights, config)

    return load


def run_candidates(plan: ExperimentPlan, step: graph.TrainCandidate, out: Path, reporter: Reporter) -> tuple[list[Candidate], dict[str, dict[str, Any]]]:
    """Train (or resume, or find finished) one candidate run; its candidates (the snapshots
    before the end, then the final policy) and, by candidate name, what the chosen one's
    files record (config, learning curve up to it, steps)."""
    params = graph.train_params(plan, step)
    folder = out / "candidates" / f"{files.file_stem(step.policy)}_{step.index}"
    checkpoints = folder / "checkpoints"
    result = train_policy(params, reporter, checkpoint_dir=checkpoints, resume_from=latest_checkpoint(checkpoints), snapshot_dir=folder / "snapshots")
    files.save_policy(folder, "policy", result)
    run = f"{step.policy}:seed{params.seed}"
    found: list[tuple[str, Callable[[], PolicyHandle], int, Path | None, list[dict[str, Any]]]] = [
        (f"{run}@{steps}", policy_file_loader(path), steps, path, curve) for steps, path, curve in snapshots_before_the_end(folder / "snapshots", result.steps, result.learning_curve)
    ]
    found.append((run, lambda: load_policy(result.policy_zip, result.config), result.steps, None, result.learning_curve))
    candidates, records = [], {}
    for name, handle, steps, path, curve in found:
        meta = {"policy": step.policy, "seed": params.seed, "steps": steps}
        candidates.append(cached_candidate(name, handle, meta, folder / "prepared"))
        records[name] = {"config": result.config, "learning_curve": curve, "steps": steps, "weights": path, "handle": handle, "candidate": name}
    return candidates, records


def select_policies(plan: ExperimentPlan, out: Path, reporter: Reporter) -> tuple[dict[str, PolicyHandle], dict[str, dict[str, Any]]]:
    """Every candidate run, then each arm's pair chosen on the validation planes: the
    chosen policies' handles and sidecars by policy key, as ``obtain_policy`` gives them."""
    runs = graph.train_stage(plan)
    by_key: dict[str, list[Candidate]] = {key: [] for key in plan.train}
    records: dict[str, dict[str, Any]] = {}
    share = 0.8  # of the stage's bar: the trainings; the rest the validation searches
    for i, step in enumerate(runs):
        assert isinstance(step, graph.TrainCandidate)
        part = reporter.sub(share * i / len(runs), share * (i + 1) / len(runs))
        part(0.0, f"candidate {step.index} of policy {step.policy}")
        found, recs = run_candidates(plan, step, out, part)
        by_key[step.policy] += found
        records |= recs
    handles, sidecars = {}, {}
    selects = graph.select_stage(plan)
    for j, select in enumerate(selects):
        h, s = (by_key[policy_key(select.arm, ts)] for ts in TRAINED_SETS)
        params = plan.select_params([c.name for c in h], [c.name for c in s])
        part = reporter.sub(share + (1 - share) * j / len(selects), share + (1 - share) * (j + 1) / len(selects))
        result = select_pair(h, s, params, part)
        files.write_json(out / "selection" / f"{select.arm}.json", result.record() | {"params": params.model_dump(mode="json")})
        for ts, name in zip(TRAINED_SETS, result.chosen):
            key, rec = policy_key(select.arm, ts), records[name]
            handles[key] = rec["handle"]()
            sidecars[key] = {k: rec[k] for k in ("config", "learning_curve", "steps", "candidate")}
            _save_chosen(out / "policies", key, handles[key], rec)
    return handles, sidecars


def _save_chosen(directory: Path, key: str, handle: PolicyHandle, rec: dict[str, Any]) -> None:
    """The chosen weights as ``<key>.pt`` and its sidecar, the shipped policies' format."""
    import io

    import torch as th

    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{files.file_stem(key)}.pt"
    if rec["weights"] is not None:
        path.write_bytes(Path(rec["weights"]).read_bytes())
    else:
        buffer = io.BytesIO()
        th.save(handle.model.state_dict(), buffer)
        path.write_bytes(buffer.getvalue())
    files.write_json(path.with_suffix(".json"), {k: rec[k] for k in ("config", "learning_curve", "steps", "candidate")})
