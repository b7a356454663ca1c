"""Numpy arrays as ``.npy`` bytes, with dtype and shape kept in columns beside them.

``allow_pickle=False`` on both sides: an object array is refused when written and a
crafted blob cannot run code when read.
"""

from __future__ import annotations

import io
import uuid
from collections.abc import Iterable, Mapping

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from .models import ArrayBlob


def to_npy(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(array), allow_pickle=False)
    return buf.getvalue()


def from_npy(data: bytes) -> np.ndarray:
    return np.load(io.BytesIO(data), allow_pickle=False)


def put_arrays(s: Session, owner_type: str, owner_id: uuid.UUID, arrays: Mapping[str, np.ndarray]) -> None:
    for name, value in arrays.items():
        a = np.asarray(value)
        if a.dtype == object:
            raise TypeError(f"array {name!r} has dtype object; only numeric arrays are stored")
        s.add(ArrayBlob(owner_type=owner_type, owner_id=owner_id, name=name, dtype=str(a.dtype), shape=list(a.shape), data=to_npy(a)))


def get_arrays(s: Session, owner_type: str, owner_id: uuid.UUID, names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    q = select(ArrayBlob).where(ArrayBlob.owner_type == owner_type, ArrayBlob.owner_id == owner_id)
    if names is not None:
        q = q.where(ArrayBlob.name.in_(list(names)))
    return {b.name: from_npy(b.data) for b in s.scalars(q)}


def array_meta(s: Session, owner_type: str, owner_id: uuid.UUID) -> dict[str, dict[str, object]]:
    """Names, dtypes and shapes without loading the bytes."""
    q = select(ArrayBlob.name, ArrayBlob.dtype, ArrayBlob.shape).where(ArrayBlob.owner_type == owner_type, ArrayBlob.owner_id == owner_id)
    return {name: {"dtype": dtype, "shape": shape} for name, dtype, shape in s.execute(q)}
