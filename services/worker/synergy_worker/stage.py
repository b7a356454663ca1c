"""What an orchestrating job's stage hands back (``Next`` children, or ``Done`` with the
final writer), and the helpers stages share to read their children's outputs."""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field
from typing import Any

from sqlalchemy.orm import Session

from synergy_store import outputs
from synergy_store.models import Job

from .runner import Writer


@dataclass
class Child:
    role: str
    kind: str
    params: dict[str, Any]


@dataclass
class Next:
    """Run these children, then come back at ``stage``; progress spans [start, end] meanwhile."""

    stage: str
    children: list[Child]
    span: tuple[float, float]
    message: str
    state: dict[str, Any] = field(default_factory=dict)


@dataclass
class Done:
    writer: Writer


Step = Next | Done
Kids = dict[str, Job]  # id -> child job of the stage just finished


def child_output(s: Session, table: type, job: Job) -> Any:
    row = outputs.output_of_job(s, table, job.id)
    if row is None:
        raise RuntimeError(f"child {job.role} ({job.id}) succeeded without its {table.__tablename__} output")
    return row


def stored_row(s: Session, table: type, ident: str) -> Any:
    row = s.get(table, uuid.UUID(ident))
    if row is None:
        raise RuntimeError(f"{table.__tablename__} {ident} is gone")
    return row
