"""A request body's JSON types as the schema states them: pydantic's lax mode, which
validates a route's body, would also take 0 for false or "5" for 5. JSON Schema counts
10.0 as an integer, so strict mode's refusal of it is not kept."""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Any

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from pydantic import TypeAdapter, ValidationError


def strict_json(adapter: TypeAdapter[Any]) -> Callable[[Request], Awaitable[None]]:
    """A route dependency that validates the body with ``adapter`` in strict mode first."""

    async def strict_json_types(request: Request) -> None:
        try:
            adapter.validate_json(await request.body(), strict=True)
        except ValidationError as e:
            refused = [err for err in e.errors() if not _integral_float(err)]
            if refused:
                raise RequestValidationError([{**err, "loc": ("body", *err["loc"])} for err in refused]) from None

    return strict_json_types


def _integral_float(err: Any) -> bool:
    value = err.get("input")
    return err["type"] == "int_type" and isinstance(value, float) and value.is_integer()
