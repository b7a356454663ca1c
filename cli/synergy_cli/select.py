"""``synergy select``: choose a pair of repertories among candidate policies by their
validation score (``synergy_core.selection``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

SNAPSHOTS = "snapshots"


def candidate_files(spec: str) -> list[tuple[str, Path, dict[str, Any]]]:
    """(name, policy file, meta) for one --horizontal/--sagittal argument: a policy file, or
    a training folder (``scripts/train_fast.py --out``), whose snapshots along the run are
    the candidates (its final policy when it kept none)."""
    from synergy_core.training.callbacks import snapshot_paths

    path = Path(spec)
    if path.is_file():
        return [(f"{path.parent.name}/{path.stem}", path, {"source": str(path)})]
    snaps = snapshot_paths(path / SNAPSHOTS)
    if snaps:
        return [(f"{path.name}@{steps}", p, {"source": str(p), "steps": steps}) for steps, p in snaps]
    final = path / "policy.zip"
    if final.is_file():
        return [(path.name, final, {"source": str(final)})]
    raise SystemExit(f"{spec}: neither a policy file nor a training folder with {SNAPSHOTS}/ or policy.zip")


def cmd_select(a: argparse.Namespace) -> None:
    from synergy_core.experiment.candidates import cached_candidate, policy_file_loader
    from synergy_core.experiment.files import write_json
    from synergy_core.params import SelectParams

    from .science import _model, _progress_bar

    files = {plane: [f for spec in getattr(a, plane) for f in candidate_files(spec)] for plane in ("horizontal", "sagittal")}
    fields = {"horizontal": [str(f[1]) for f in files["horizontal"]], "sagittal": [str(f[1]) for f in files["sagittal"]]}
    fields |= {"cma.repeats": a.repeats, "cma.generations": a.generations, "qualify_cm": a.qualify_cm, "top": a.top}
    if a.validation_sets:
        fields["validation_sets"] = a.validation_sets
    params = _model(SelectParams, fields, a.params)
    cache = Path(a.cache) if a.cache else None
    candidates = {}
    for plane, found in files.items():
        reporter, bar = _progress_bar(f"candidates {plane}")
        with bar:
            out = []
            for k, (name, path, meta) in enumerate(found):
                reporter(k / len(found), f"evaluate and extract {name}")
                out.append(cached_candidate(name, policy_file_loader(path), meta, cache))
            reporter(1.0, f"{len(found)} candidates")
        candidates[plane] = out
        for c in out:
            print(f"{plane:<10} {c.name:<40} own plane {c.own_error_cm:6.3f} cm (home {c.own_home_cm:.3f})")
    from synergy_core.selection import select_pair

    reporter, bar = _progress_bar("validation searches")
    with bar:
        result = select_pair(candidates["horizontal"], candidates["sagittal"], params, reporter)  # type: ignore[arg-type]
    print(f"validation ({', '.join(params.validation_sets)} at (L_h, L_s) = {tuple(params.cell)}), mean target error (cm):")
    for p in sorted(result.pairs, key=lambda p: p.score):
        mark = "*" if (p.horizontal, p.sagittal) == result.chosen else " "
        per_set = "  ".join(f"{k} {v:.3f}" for k, v in p.per_set_cm.items())
        print(f"{mark} {p.score:6.3f}  {p.horizontal} + {p.sagittal}  ({per_set}; round {p.round})")
    print(f"chosen: {result.chosen[0]} + {result.chosen[1]}; {result.searches} searches in {result.search_wall_s:.0f} s")
    if a.out:
        record = result.record() | {"params": params.model_dump(mode="json")}
        print(f"saved {write_json(Path(a.out), record)}")


def add_select_command(add: Any, params_help: str) -> None:
    p = add("select", cmd_select, "Choose a pair of repertories among candidate policies by how they generalise to the validation planes (lower, tilted).")
    p.add_argument("--horizontal", nargs="+", required=True, metavar="POLICY_OR_RUN", help="candidate horizontal policies, or training folders whose snapshots are candidates")
    p.add_argument("--sagittal", nargs="+", required=True, metavar="POLICY_OR_RUN", help="candidate sagittal policies, or training folders whose snapshots are candidates")
    p.add_argument("--validation-sets", nargs="+", choices=["lower", "tilted"], default=None, help="default: lower tilted (test sets are refused)")
    p.add_argument("--repeats", type=int, default=None, help="CMA-ES runs per target (default 2)")
    p.add_argument("--generations", type=int, default=None)
    p.add_argument("--qualify-cm", type=float, default=None, help="own-plane bound (default 1 cm)")
    p.add_argument("--top", type=int, default=None, help="pairs of the best this many per plane scored in full (default 3)")
    p.add_argument("--cache", help="keep each candidate's extraction and own-plane errors here (reused when run again)")
    p.add_argument("--out", help="save every candidate, every pair scored and the chosen pair as JSON")
    p.add_argument("--params", help=params_help)
