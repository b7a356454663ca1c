"""Markdown from JSON schemas, for scripts/gen_docs.py: a model's fields as a table with
their types, bounds, defaults and descriptions, as pydantic and the OpenAPI declare them."""

from __future__ import annotations

import json
from typing import Any


def cell(text: Any) -> str:
    """One Markdown table cell: no newlines, pipes escaped."""
    return " ".join(str(text).split()).replace("|", "\\|")


def code(value: Any) -> str:
    return f"`{json.dumps(value)}`" if value is not None else "`null`"


def schema_type(s: dict[str, Any]) -> str:
    if "$ref" in s:
        name = s["$ref"].rsplit("/", 1)[-1]
        return f"[{name}](#{name.lower()})"
    for key in ("anyOf", "oneOf"):
        if key in s:
            return " or ".join(schema_type(x) for x in s[key])
    if "enum" in s:
        return " | ".join(f"`{json.dumps(v)}`" for v in s["enum"])
    if "const" in s:
        return f"`{json.dumps(s['const'])}`"
    t = s.get("type", "any")
    if t == "array":
        if "prefixItems" in s:
            inner = ", ".join(schema_type(x) + bounds(x, " ") for x in s["prefixItems"])
            return f"[{inner}]"
        items = s.get("items", {})
        return f"list of {schema_type(items)}{bounds(items, ' ')}"
    if t == "object" and "additionalProperties" in s and isinstance(s["additionalProperties"], dict):
        return f"object of {schema_type(s['additionalProperties'])}"
    return str(t)


def bounds(s: dict[str, Any], lead: str = "") -> str:
    parts = []
    for key, sym in (("minimum", "≥"), ("exclusiveMinimum", ">"), ("maximum", "≤"), ("exclusiveMaximum", "<")):
        if key in s:
            parts.append(f"{sym} {s[key]:g}" if isinstance(s[key], float) else f"{sym} {s[key]}")
    for key, label in (("minItems", "items ≥"), ("maxItems", "items ≤"), ("minLength", "length ≥"), ("maxLength", "length ≤")):
        if key in s:
            parts.append(f"{label} {s[key]}")
    if s.get("uniqueItems"):
        parts.append("unique")
    for alt in s.get("anyOf", []):
        if alt.get("type") != "null" and (b := bounds(alt)):
            parts.append(b)
    text = ", ".join(parts)
    return f"{lead}({text})" if lead and text else text


def fields_table(schema: dict[str, Any]) -> str:
    props = schema.get("properties", {})
    if not props:
        return "No fields.\n"
    required = set(schema.get("required", []))
    rows = ["| field | type | bounds | default | description |", "|---|---|---|---|---|"]
    for name, s in props.items():
        default = "required" if name in required else (code(s["default"]) if "default" in s else "")
        rows.append(f"| `{name}` | {cell(schema_type(s))} | {cell(bounds(s))} | {cell(default)} | {cell(s.get('description', ''))} |")
    return "\n".join(rows) + "\n"


def models_section(schemas: dict[str, dict[str, Any]], level: str = "##") -> str:
    out = []
    for name, schema in schemas.items():
        out.append(f"\n{level} {name}\n\n")
        if doc := schema.get("description"):
            out.append(" ".join(doc.split()) + "\n\n")
        if "properties" in schema or schema.get("type") == "object":
            out.append(fields_table(schema))
        else:
            out.append(f"{cell(schema_type(schema))} {cell(bounds(schema))}\n")
    return "".join(out)
