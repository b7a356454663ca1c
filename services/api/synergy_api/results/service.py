"""Reading outputs back: rows to JSON-able dicts, arrays to lists (NaN -> null)."""

from __future__ import annotations

import io
import uuid
from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from synergy_store.blobs import array_meta, get_arrays, to_npy
from synergy_store.kinds import BY_SEGMENT
from synergy_store.models import Evaluation, Experiment, Generalization, Policy, Selection, Sweep, SynergySetRow
from synergy_store.outputs import figure_names

from ..errors import ApiError, not_found

# The result routes, one per output type of the store (synergy_store.kinds): url segment ->
# its output.
RESOURCES = BY_SEGMENT


def tolist(a: np.ndarray) -> Any:
    """JSON has no NaN: missing cells (e.g. L' = 0 in a sweep) become null."""
    a = np.asarray(a)
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        return np.where(np.isfinite(a), a, None).tolist()  # type: ignore[call-overload]
    return a.tolist()


def get_row(s: Session, segment: str, rid: uuid.UUID) -> Any:
    row = s.get(RESOURCES[segment].table, rid)
    if row is None:
        raise not_found(RESOURCES[segment].noun, rid)
    return row


def _common(s: Session, segment: str, row: Any) -> dict[str, Any]:
    owner = RESOURCES[segment].type
    base = f"/{segment}/{row.id}"
    return {
        "id": str(row.id),
        "url": base,
        "job_id": str(row.job_id),
        "job_url": f"/jobs/{row.job_id}",
        "created_at": row.created_at.isoformat(),
        "figures": [{"name": n, "url": f"{base}/figures/{n}"} for n in figure_names(s, owner, row.id)],
    }


def policy(s: Session, row: Policy) -> dict[str, Any]:
    return {
        **_common(s, "policies", row),
        "download_url": f"/policies/{row.id}/download",
        "size_bytes": row.download_bytes,
        "config": row.config,
        "arm": row.arm,
        "target_set": row.target_set,
        "steps": row.steps,
        "snapshot_steps": row.snapshot_steps,
        "wall_time_s": row.wall_time_s,
        "learning_curve": row.learning_curve,
    }


def evaluation(s: Session, row: Evaluation) -> dict[str, Any]:
    arrays = get_arrays(s, "evaluation", row.id)
    return {
        **_common(s, "evaluations", row),
        "policy_id": str(row.policy_id) if row.policy_id else None,
        "arm": row.arm,
        "task": row.task,
        "summary": row.summary,
        **{k: tolist(v) for k, v in arrays.items()},
    }


def synergy_set(s: Session, row: SynergySetRow, n: int | None) -> dict[str, Any]:
    ns = [n] if n is not None else list(range(1, row.max_synergies + 1))
    if n is not None and not 1 <= n <= row.max_synergies:
        raise ApiError(422, f"n: must be between 1 and {row.max_synergies} for this synergy set", [{"loc": ["query", "n"], "msg": f"must be between 1 and {row.max_synergies}", "type": "value_error"}])
    names = [f"{m}{k}" for k in ns for m in ("W", "H")]
    arrays = get_arrays(s, "synergy_set", row.id, names)
    meta = array_meta(s, "synergy_set", row.id)
    return {
        **_common(s, "synergies", row),
        "policy_id": str(row.policy_id) if row.policy_id else None,
        "evaluation_id": str(row.evaluation_id) if row.evaluation_id else None,
        "max_synergies": row.max_synergies,
        "r2_curve": row.r2_curve,
        "X_shape": meta.get("X", {}).get("shape"),
        "synergies": {str(k): {"n_synergies": k, "r2": row.r2_curve[k - 1], "W": tolist(arrays[f"W{k}"]), "H": tolist(arrays[f"H{k}"])} for k in ns if f"W{k}" in arrays},
    }


def matrix(s: Session, row: SynergySetRow, name: str, n: int | None, fmt: str) -> tuple[bytes, str, str]:
    """One matrix (W or H for one L, or X) as .npy or CSV bytes; the default L is the largest."""
    k = n if n is not None else row.max_synergies
    if name != "X" and not 1 <= k <= row.max_synergies:
        raise ApiError(422, f"n: must be between 1 and {row.max_synergies} for this synergy set", [{"loc": ["query", "n"], "msg": f"must be between 1 and {row.max_synergies}", "type": "value_error"}])
    key = "X" if name == "X" else f"{name}{k}"
    arrays = get_arrays(s, "synergy_set", row.id, [key])
    if key not in arrays:
        raise not_found(f"matrix {key} in synergy set", row.id)
    a = arrays[key]
    if fmt == "npy":
        return to_npy(a), "application/octet-stream", f"{key}-{row.id}.npy"
    buf = io.StringIO()
    np.savetxt(buf, np.atleast_2d(a), delimiter=",", fmt="%.9g")
    return buf.getvalue().encode(), "text/csv", f"{key}-{row.id}.csv"


def generalization(s: Session, row: Generalization) -> dict[str, Any]:
    arrays = get_arrays(s, "generalization", row.id)
    return {
        **_common(s, "generalizations", row),
        "n_synergies": row.n_synergies,
        "generations": row.generations,
        "summary": row.summary,
        **{k: tolist(v) for k, v in arrays.items()},
    }


def sweep(s: Session, row: Sweep) -> dict[str, Any]:
    arrays = get_arrays(s, "sweep", row.id)
    return {
        **_common(s, "sweeps", row),
        "lh_values": row.lh_values,
        "ls_values": row.ls_values,
        "best_cell": {"L_h": row.best_cell[0], "L_s": row.best_cell[1]} if row.best_cell else None,
        **{k: tolist(v) for k, v in arrays.items()},
    }


def experiment(s: Session, row: Experiment) -> dict[str, Any]:
    return {**_common(s, "experiments", row), "rows": row.rows, "meta": row.meta}


def selection(s: Session, row: Selection) -> dict[str, Any]:
    return {**_common(s, "selections", row), **row.record}
