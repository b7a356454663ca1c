"""API keys: made here, stored as their sha256 only. A key reads ``syn_<prefix>_<secret>``:
the prefix (8 hex digits) names the key and is not secret; the secret is 32 random bytes,
so a plain sha256 is as good as a slow hash (nothing to brute-force)."""

from __future__ import annotations

import hashlib
import hmac
import secrets
import uuid
from collections.abc import Iterable
from typing import NamedTuple

from sqlalchemy import Connection, bindparam, or_, select
from sqlalchemy.orm import Session

from .models import ApiKey, utcnow

SCOPES = ("read", "submit", "admin")
_TAG = "syn"


def hash_key(key: str) -> str:
    return hashlib.sha256(key.encode()).hexdigest()


def create_key(session: Session, scopes: Iterable[str], name: str | None = None) -> tuple[ApiKey, str]:
    """A new key: (its row, the key itself; shown once and stored nowhere)."""
    scopes = sorted(set(scopes))
    bad = [s for s in scopes if s not in SCOPES]
    if bad or not scopes:
        raise ValueError(f"scopes must be among {', '.join(SCOPES)} (got {', '.join(bad) or 'none'})")
    while True:
        prefix = secrets.token_hex(4)
        if session.scalar(select(ApiKey.id).where(ApiKey.prefix == prefix)) is None:
            break
    key = f"{_TAG}_{prefix}_{secrets.token_urlsafe(32)}"
    row = ApiKey(prefix=prefix, key_hash=hash_key(key), name=name, scopes=scopes)
    session.add(row)
    session.flush()
    return row, key


def list_keys(session: Session) -> list[ApiKey]:
    return list(session.scalars(select(ApiKey).order_by(ApiKey.created_at, ApiKey.id)))


def find_key(session: Session, ident: str) -> ApiKey | None:
    """A key by its id or its prefix."""
    try:
        as_id: uuid.UUID | None = uuid.UUID(ident)
    except ValueError:
        as_id = None
    cond = ApiKey.prefix == ident.removeprefix(f"{_TAG}_")
    return session.scalar(select(ApiKey).where(or_(cond, ApiKey.id == as_id) if as_id else cond))


def revoke_key(session: Session, ident: str) -> ApiKey | None:
    row = find_key(session, ident)
    if row is not None and row.revoked_at is None:
        row.revoked_at = utcnow()
    return row


_K = ApiKey.__table__.c
_BY_PREFIX = select(_K.key_hash, _K.scopes, _K.revoked_at).where(_K.prefix == bindparam("prefix"))


class Grant(NamedTuple):
    prefix: str
    scopes: list[str]


def prefix_of(key: str) -> str | None:
    """The prefix a well-formed key names, or None."""
    parts = key.split("_", 2)
    if len(parts) != 3 or parts[0] != _TAG or not parts[1] or len(key) > 200:
        return None
    return parts[1]


def judge_row(key: str, key_hash: str | None, scopes: list[str] | None, revoked_at: object) -> Grant | None:
    """The grant of a presented key given its row's columns (all None: no such row)."""
    prefix = prefix_of(key)
    if prefix is None or key_hash is None or not hmac.compare_digest(key_hash, hash_key(key)) or revoked_at is not None:
        return None
    return Grant(prefix, list(scopes or []))


def verify(conn: Session | Connection, key: str) -> Grant | None:
    """The live key's prefix and scopes for a presented key, or None (unknown, malformed
    or revoked). Plain columns, no ORM object: it runs on every authenticated request."""
    prefix = prefix_of(key)
    if prefix is None:
        return None
    row = conn.execute(_BY_PREFIX, {"prefix": prefix}).first()
    return None if row is None else judge_row(key, row.key_hash, row.scopes, row.revoked_at)


def allows(scopes: Iterable[str], needed: str) -> bool:
    have = set(scopes)
    return "admin" in have or needed in have
