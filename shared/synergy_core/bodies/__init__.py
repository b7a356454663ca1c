"""The bodies the method runs on, each declared once, and a user's own.

``body_of(arm)`` is the one way from params to a body: the authors' arm by default
(``authors``), ``authors_muscles``, ``pusher``, or a ``BodyDeclaration``. No code outside
a body's declaration asks which body it has: it reads the ``Body``.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

from ..params import ArmParams, BodyDeclaration, BuiltinBodyName
from .authors import authors_body
from .body import CONTROL_RANGES, Body, BodyError, refuse_link_lengths
from .declared import check_self_contained, compile_mjcf, declared_body
from .muscles import authors_muscles_body
from .pusher import pusher_body

BUILTIN_BODIES: dict[BuiltinBodyName, Callable[[ArmParams], Body]] = {
    "authors": authors_body,
    "authors_muscles": authors_muscles_body,
    "pusher": pusher_body,
}
# The link lengths and the hand shape a body of the authors' skeleton; the others ignore them.
DEFAULT_BODY: BuiltinBodyName = "authors"


@lru_cache(maxsize=32)
def _body(arm_json: str) -> Body:
    arm = ArmParams.model_validate_json(arm_json)
    body = arm.body or DEFAULT_BODY
    if isinstance(body, BodyDeclaration):
        refuse_link_lengths(arm, body.name)
        return declared_body(body)
    if body in BUILTIN_BODIES:
        return BUILTIN_BODIES[body](arm)
    raise BodyError(f"body {body!r} is the id of a body stored in the job service: it is resolved there, not in the core")


def body_of(arm: ArmParams | None) -> Body:
    """The body ``arm`` names (built once per distinct params and kept)."""
    return _body((arm or ArmParams()).model_dump_json())


__all__ = ["BUILTIN_BODIES", "CONTROL_RANGES", "Body", "BodyError", "body_of", "check_self_contained", "compile_mjcf", "declared_body"]
