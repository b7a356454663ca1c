"""The client against the service's OpenAPI: every operation has a client method (each
method is called here against the real app and must reach every operation), and the
model the client parses each route's body with agrees with that route's response schema,
field by field, for whatever component schemas the service declares. A route whose
schema is an untyped object is covered by parsing its real body, which every call does."""

from __future__ import annotations

import inspect
import re
import uuid
from pathlib import Path
from typing import Any

import pytest

from synergy_client import AsyncClient, Client, JobCancelled, NotFound
from synergy_client._ops import ROUTES, RESULT_SEGMENTS

from .conftest import Faults
from .test_results import stored  # noqa: F401  (fixture)

# A planar two-link arm: two motors, its tip a site (what `upload_body` is called with).
TWO_LINK = """<mujoco><worldbody><body name="upper"><joint name="shoulder" axis="0 0 1"/><geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
<body name="fore" pos="0.3 0 0"><joint name="elbow" axis="0 0 1"/><geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02"/><site name="tip" pos="0.25 0 0"/></body>
</body></worldbody><actuator><motor name="shoulder" joint="shoulder"/><motor name="elbow" joint="elbow"/></actuator></mujoco>"""

# Browser pages (a dashboard) are not API operations and need no client method.
PAGES = re.compile(r"^/(ui(/.*)?)?$")


def operations(app: Any) -> dict[tuple[str, str], dict[str, Any]]:
    """(METHOD, path with {} for each parameter) -> the operation."""
    return {
        (method.upper(), re.sub(r"\{[^}]+\}", "{}", path)): op
        for path, item in app.openapi()["paths"].items() if not PAGES.match(path)
        for method, op in item.items() if method in ("get", "post", "put", "patch", "delete")
    }


def template_of(method: str, path: str, ops: set[tuple[str, str]]) -> tuple[str, str] | None:
    for m, t in ops:
        if m == method and re.fullmatch(re.escape(t).replace(r"\{\}", "[^/]+"), path):
            return m, t
    return None


def public_methods(cls: type) -> dict[str, list[str]]:
    return {n: list(inspect.signature(f).parameters) for n, f in vars(cls).items() if callable(f) and not n.startswith("_")}


def call_every_method(api: Client, ids: dict[str, uuid.UUID], tmp: Path, has_series: bool) -> set[str]:
    """Each public method at least once; returns the names called. Ids of outputs not in
    ``ids`` get a 404 from their route, which still is the route."""
    called: set[str] = set()

    def run(name: str, *args: Any, **kw: Any) -> Any:
        called.add(name)
        out = getattr(api, name)(*args, **kw)
        return list(out) if inspect.isgenerator(out) else out

    run("health")
    run("ready")
    run("workers")
    body = run("upload_body", {"name": "two-link", "mjcf": TWO_LINK, "effector": "tip"})
    run("body", body.id)
    run("bodies")
    job = run("submit", "train", {"preset": "smoke"})
    run("job", job.id)
    run("jobs", kind="train")
    run("cancel", job.id)
    with pytest.raises(JobCancelled):
        run("wait", job.id, timeout=5)
    if has_series:
        run("series", job.id, poll=0.2)
    else:  # the route is not in this service yet: the method meets its 404
        with pytest.raises(NotFound):
            run("series", job.id)
    run("policy", ids["policy"])
    run("download_policy", ids["policy"], tmp / "policy.zip")
    run("evaluation", ids["evaluation"])
    run("synergy_set", ids["synergy"], n=1)
    run("synergy_matrix", ids["synergy"], "H", 2)
    run("synergies", ids["synergy"])
    run("sweep", ids["sweep"])
    with pytest.raises(NotFound):
        run("generalization", uuid.uuid4())
    paper = run("paper")
    assert paper.row("frontal", "synergies", "horizontal+sagittal", 5, 4).target_error_cm.mean == 0.621
    run("selection", ids["selection"])
    exp = run("experiment", ids["experiment"])
    run("figure", exp.figures[0].url, tmp / "table3.png")
    for segment in RESULT_SEGMENTS:
        url = f"/{segment}/{ids.get(segment, uuid.uuid4())}"
        try:
            run("figures", url)
        except NotFound:
            pass
        with pytest.raises(NotFound):
            run("figure", f"{url}/figures/none", tmp / "none.png")
    return called


def test_every_operation_has_a_client_method(app: Any, api: Client, faults: Faults, stored: dict, tmp_path: Path) -> None:  # noqa: F811
    ops = operations(app)
    ids = {"policies": stored["policy"], "evaluations": stored["evaluation"], "synergies": stored["synergy"], "sweeps": stored["sweep"],
           "experiments": stored["experiment"], "selections": stored["selection"], **stored}
    called = call_every_method(api, ids, tmp_path, has_series=("GET", "/jobs/{}/series") in ops)
    reached = {template_of(m, p, set(ops)) for m, p in faults.seen}
    assert set(ops) - reached == set(), "operations no client method reaches"
    assert called == set(public_methods(Client)) - {"close"}, "every method is exercised here"
    assert set(ops) <= set(ROUTES), "operations missing from the client's route table"


def test_async_client_has_the_same_methods() -> None:
    sync, aio = public_methods(Client), public_methods(AsyncClient)
    assert sync == aio


# --- models against schemas ---------------------------------------------------------------


def resolve(schema: dict[str, Any], defs: dict[str, Any]) -> dict[str, Any]:
    while "$ref" in schema:
        schema = defs[schema["$ref"].split("/")[-1]]
    return schema


def variants(schema: dict[str, Any], defs: dict[str, Any]) -> list[dict[str, Any]]:
    schema = resolve(schema, defs)
    if "anyOf" in schema or "oneOf" in schema:
        return [v for s in schema.get("anyOf", schema.get("oneOf", [])) for v in variants(s, defs)]
    return [schema]


def kind(schema: dict[str, Any]) -> tuple[Any, ...]:
    if "enum" in schema or "const" in schema:
        return ("enum", frozenset(schema.get("enum", [schema.get("const")])))
    t = schema.get("type")
    if t == "string":
        return ("string", schema.get("format") if schema.get("format") in ("uuid", "date-time") else None)
    if t == "integer" or t == "number":  # an int is a valid number; keep them apart anyway
        return (t,)
    if t == "object" and "properties" not in schema:
        return ("map",)
    return (t or "any",)


def compare(server: dict, sdefs: dict, client: dict, cdefs: dict, where: str, out: list[str]) -> None:
    s_vars, c_vars = variants(server, sdefs), variants(client, cdefs)
    s_kinds, c_kinds = {kind(v) for v in s_vars}, {kind(v) for v in c_vars}
    if ("any",) in s_kinds or ("any",) in c_kinds:
        return
    if s_kinds == {("map",)} and c_kinds == {("object",)} and all(untyped_map(v) for v in s_vars):
        return  # the server promises any object; the client may type what it reads (parsed for real elsewhere)
    if s_kinds != c_kinds:
        out.append(f"{where}: server {sorted(map(str, s_kinds))}, client {sorted(map(str, c_kinds))}")
        return
    for s in s_vars:
        c = next(v for v in c_vars if kind(v) == kind(s))
        if kind(s) == ("object",):
            sp, cp = s.get("properties", {}), c.get("properties", {})
            if c.get("additionalProperties") is True:  # an open client model names only what it relies on
                sp = {k: v for k, v in sp.items() if k in cp}
            if set(sp) != set(cp):
                out.append(f"{where}: fields only on the server {sorted(set(sp) - set(cp))}, only in the client {sorted(set(cp) - set(sp))}")
            if extra := set(c.get("required", [])) - set(s.get("required", [])):
                out.append(f"{where}: the client requires {sorted(extra)}, which the server may leave out")
            for name in set(sp) & set(cp):
                compare(sp[name], sdefs, cp[name], cdefs, f"{where}.{name}", out)
        elif kind(s) == ("array",) and "items" in s and "items" in c:
            compare(s["items"], sdefs, c["items"], cdefs, f"{where}[]", out)
        elif kind(s) == ("map",) and isinstance(s.get("additionalProperties"), dict) and isinstance(c.get("additionalProperties"), dict):
            compare(s["additionalProperties"], sdefs, c["additionalProperties"], cdefs, f"{where}{{}}", out)


def untyped_map(schema: dict[str, Any]) -> bool:
    extra = schema.get("additionalProperties", True)
    return extra is True or extra == {}


def typed(schema: dict[str, Any], defs: dict[str, Any]) -> bool:
    s = resolve(schema, defs)
    return "properties" in s or (s.get("type") == "array" and typed(s.get("items", {}), defs))


def success_schema(op: dict[str, Any]) -> dict[str, Any] | None:
    for status, response in op.get("responses", {}).items():
        if status.startswith("2"):
            return response.get("content", {}).get("application/json", {}).get("schema")
    return None


def test_client_models_match_the_response_schemas(app: Any) -> None:
    spec = app.openapi()
    sdefs = spec.get("components", {}).get("schemas", {})
    mismatches: list[str] = []
    compared = []
    for (method, route), op in operations(app).items():
        schema = success_schema(op)
        if schema is None or not typed(schema, sdefs):
            continue  # bytes, or an untyped object (parsed for real by the other tests)
        adapter = ROUTES.get((method, route))
        assert adapter is not None, f"{method} {route} answers typed JSON the client does not parse"
        client = adapter.json_schema(mode="validation", ref_template="#/$defs/{model}")
        compare(schema, sdefs, client, client.get("$defs", {}), f"{method} {route}", mismatches)
        compared.append(route)
    assert mismatches == []
    assert {"/jobs", "/jobs/{}", "/jobs/{}/cancel"} <= set(compared)


def test_the_comparison_sees_drift(app: Any) -> None:
    from pydantic import TypeAdapter

    from synergy_client import Job, JobSummary, Link

    spec = app.openapi()
    sdefs = spec["components"]["schemas"]
    server = success_schema(operations(app)[("GET", "/jobs/{}")])
    for model in (JobSummary, Link):  # fields missing; types that differ
        client = TypeAdapter(model).json_schema(ref_template="#/$defs/{model}")
        out: list[str] = []
        compare(server, sdefs, client, client.get("$defs", {}), "job", out)
        assert out, model
    narrowed = {**sdefs, "JobOut": {**sdefs["JobOut"], "properties": {**sdefs["JobOut"]["properties"], "attempts": {"type": "string"}}}}
    client = TypeAdapter(Job).json_schema(ref_template="#/$defs/{model}")
    out = []
    compare(server, narrowed, client, client.get("$defs", {}), "job", out)
    assert len(out) == 1 and out[0].startswith("job.attempts: server")
