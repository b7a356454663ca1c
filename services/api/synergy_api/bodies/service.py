"""Bodies: checked in a child process (``synergy_core.bodies.sandbox``), stored, read
back, and put into the params of the jobs that name them.

This process never compiles an MJCF: the sandbox does, in a child with bounded memory and
time, and at most ``SYNERGY_BODY_CHECKS`` at once per API process."""

from __future__ import annotations

import threading
import uuid
from typing import Any

from pydantic import BaseModel, ValidationError
from sqlalchemy.orm import Session, sessionmaker

from synergy_core.params import BodyDeclaration
from synergy_store import bodies as store
from synergy_store.models import StoredBody
from synergy_store.settings import Settings

from ..errors import ApiError, invalid, missing, not_found
from .schemas import BodyOut, BodyPage, BodySummary

_turns: dict[int, threading.BoundedSemaphore] = {}
_turns_lock = threading.Lock()
# A refusal's leading "field: " names a field of the declaration when it is one of these.
_FIELDS = set(BodyDeclaration.model_fields)


def _turn(settings: Settings) -> threading.BoundedSemaphore:
    with _turns_lock:
        return _turns.setdefault(settings.body_checks, threading.BoundedSemaphore(settings.body_checks))


def refusal(loc: list[str | int], message: str) -> ApiError:
    """A 422 naming the declaration's field where the checker's message starts with one
    (``mjcf: MuJoCo refused the model: ...``). Its ``detail`` keeps the checker's text as
    written (MuJoCo's own, line breaks and all); its ``message`` is that text on one line."""
    head, sep, rest = message.partition(": ")
    if sep and head in _FIELDS:
        loc, message = [*loc, head], rest
    err = invalid(loc, " ".join(message.split()) if "\n" in message else message)
    err.detail = [{"loc": loc, "msg": message, "type": "body_refused"}]
    return err


def inspect(decl: BodyDeclaration, settings: Settings, loc: list[str | int]) -> dict[str, Any]:
    """What the checker describes of ``decl`` (blocking: call it off the event loop), or
    the 422 its refusal earns, at ``loc``."""
    # Imported here: importing the core's bodies package loads MuJoCo, which this process
    # never uses (it only spawns the checker), so that happens at the first body, not at
    # start (test_the_api_never_imports_torch_or_mujoco).
    from synergy_core.bodies import BodyError
    from synergy_core.bodies.sandbox import inspect_declaration

    with _turn(settings):
        try:
            return inspect_declaration(decl, timeout_s=settings.body_check_seconds, memory_mb=settings.body_check_memory_mb)
        except BodyError as e:
            raise refusal(loc, str(e)) from None


def upload(writer: sessionmaker[Session], decl: BodyDeclaration, described: dict[str, Any], submitted_by: str | None) -> BodyOut:
    with writer() as s, s.begin():
        row = store.add(s, decl.model_dump(mode="json"), described, submitted_by)
        return out(row)


def summary(row: StoredBody) -> BodySummary:
    return BodySummary(**_described(row))


def out(row: StoredBody) -> BodyOut:
    return BodyOut(**_described(row), declaration=BodyDeclaration.model_validate(row.declaration))


def _described(row: StoredBody) -> dict[str, Any]:
    keep = set(BodySummary.model_fields) - {"id", "url", "name", "created_at"}
    return {k: v for k, v in row.description.items() if k in keep} | {"id": row.id, "url": f"/bodies/{row.id}", "name": row.name, "created_at": row.created_at}


def detail(s: Session, body_id: uuid.UUID) -> BodyOut:
    row = store.get(s, body_id)
    if row is None:
        raise not_found("body", body_id)
    return out(row)


def page(s: Session, limit: int, cursor: uuid.UUID | None) -> BodyPage:
    after = None
    if cursor is not None:
        after = store.get(s, cursor)
        if after is None:
            raise missing(["query", "cursor"], f"no body with id {cursor}")
    rows, more = store.page(s, limit, after)
    return BodyPage(items=[summary(r) for r in rows], next_cursor=rows[-1].id if more else None)


# --- bodies in job params -----------------------------------------------------------------


def _bodies_in(model: BaseModel, path: tuple[str | int, ...] = ()) -> list[tuple[tuple[str | int, ...], Any]]:
    """(path, value) of every ``body`` field set in ``model``'s tree (``arm.body``, an
    experiment's ``body``), a declaration or a stored body's id."""
    found: list[tuple[tuple[str | int, ...], Any]] = []
    for name in type(model).model_fields:
        value = getattr(model, name)
        if name == "body" and (isinstance(value, BodyDeclaration) or isinstance(value, str)):
            found.append(((*path, name), value))
        elif isinstance(value, BaseModel) and not isinstance(value, BodyDeclaration):
            found.extend(_bodies_in(value, (*path, name)))
        elif isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                if isinstance(item, BaseModel):
                    found.extend(_bodies_in(item, (*path, name, i)))
    return found


def _stored_id(value: str) -> uuid.UUID | None:
    """A stored body's id, or None for a body's name (``authors``, ``pusher`` ...)."""
    try:
        return uuid.UUID(value)
    except ValueError:
        return None


def resolve_params(s: Session, kind: str, params: BaseModel, settings: Settings) -> dict[str, Any]:
    """The job's params as the store keeps them (JSON): every stored body's id replaced by
    its declaration, so a worker gets self-contained params; every declaration given
    inline checked as an upload is. An id that names no body is a 422 naming the field."""
    dumped: dict[str, Any] = params.model_dump(mode="json")
    found = _bodies_in(params)
    if not found:
        return dumped
    ids = {path: bid for path, value in found if isinstance(value, str) and (bid := _stored_id(value)) is not None}
    stored = store.declarations(s, set(ids.values())) if ids else {}
    if ids:
        # End the read: the caller reads the job it is about to write in this session, and
        # a transaction begun before that write would not see it.
        s.rollback()
    checked: set[str] = set()
    for path, value in found:
        loc: list[str | int] = ["body", kind, "params", *path]
        if isinstance(value, BodyDeclaration):
            if (text := value.model_dump_json()) not in checked:  # one check per declaration
                inspect(value, settings, loc)
                checked.add(text)
        elif path in ids:
            if ids[path] not in stored:
                raise missing(loc, f"no stored body with id {value} (upload one with POST /bodies)")
            _put(dumped, path, stored[ids[path]])
    # What the store keeps is what the params model makes of it (its own dump of the
    # declaration), so a stored body and the same declaration inline are the same request.
    try:
        validated: dict[str, Any] = type(params).model_validate(dumped).model_dump(mode="json")
    except ValidationError as e:  # a body stored under an older declaration model
        err = e.errors()[0]
        raise invalid(["body", kind, "params", *err["loc"]], f"the stored body no longer fits the declaration: {err['msg']}") from None
    return validated


def _put(tree: dict[str, Any], path: tuple[str | int, ...], value: Any) -> None:
    node: Any = tree
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
