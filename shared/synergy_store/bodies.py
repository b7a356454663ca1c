"""Stored bodies: users' own MJCF bodies, each checked once when it is uploaded
(``synergy_core.bodies.sandbox``) and then named by id in the params of any job."""

from __future__ import annotations

import uuid
from typing import Any

from sqlalchemy import and_, or_, select
from sqlalchemy.orm import Session

from .models import StoredBody


def add(s: Session, declaration: dict[str, Any], description: dict[str, Any], submitted_by: str | None = None) -> StoredBody:
    """Store a checked body: its declaration as validated, and what the checker described."""
    row = StoredBody(id=uuid.uuid4(), name=str(declaration["name"]), declaration=declaration, description=description, submitted_by=submitted_by)
    s.add(row)
    s.flush()
    return row


def get(s: Session, body_id: uuid.UUID) -> StoredBody | None:
    return s.get(StoredBody, body_id)


def declarations(s: Session, body_ids: set[uuid.UUID]) -> dict[uuid.UUID, dict[str, Any]]:
    """The declarations of those of ``body_ids`` that are stored, by id (one statement)."""
    if not body_ids:
        return {}
    rows = s.execute(select(StoredBody.id, StoredBody.declaration).where(StoredBody.id.in_(body_ids)))
    return {bid: decl for bid, decl in rows}


def page(s: Session, limit: int, after: StoredBody | None = None) -> tuple[list[StoredBody], bool]:
    """Newest first, after the body ``after`` (the last of the page before); and whether
    more follow. Keyset on (created_at, id), so pages stay put as bodies are added."""
    q = select(StoredBody)
    if after is not None:
        q = q.where(or_(StoredBody.created_at < after.created_at, and_(StoredBody.created_at == after.created_at, StoredBody.id < after.id)))
    rows = list(s.scalars(q.order_by(StoredBody.created_at.desc(), StoredBody.id.desc()).limit(limit + 1)))
    return rows[:limit], len(rows) > limit
