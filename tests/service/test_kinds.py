"""The job kinds are declared once (``synergy_store.kinds``) and every other place reads
them from there: a kind the worker cannot run, the API cannot accept or the cost model
cannot price is a failing test, not a job that fails at run time."""

from __future__ import annotations

import pytest

from synergy_api.jobs.schemas import SUBMIT_MODELS
from synergy_api.results.service import RESOURCES
from synergy_store.kinds import KINDS, OUTPUTS, PUBLIC_KINDS, Reference, queue_for, referenced
from synergy_worker.flows import FLOWS
from synergy_worker.steps import STEPS


def test_the_worker_runs_every_kind_one_way() -> None:
    assert set(STEPS) == {k for k, v in KINDS.items() if v.runs == "step"}
    assert set(FLOWS) == {k for k, v in KINDS.items() if v.runs == "graph"}


def test_every_public_kind_is_accepted_priced_and_routed() -> None:
    assert set(SUBMIT_MODELS) == set(PUBLIC_KINDS) == {k for k, v in KINDS.items() if v.price is not None}
    for name in PUBLIC_KINDS:
        schema = SUBMIT_MODELS[name].model_json_schema()
        assert schema["properties"]["kind"]["const"] == name
        assert ("params" in schema.get("required", [])) is not KINDS[name].params_optional
    assert queue_for("train") == "train" and {queue_for(k) for k in KINDS if k != "train"} == {"compute"}


def test_every_output_has_its_result_route_and_every_kind_stores_a_known_output() -> None:
    assert set(RESOURCES) == {o.segment for o in OUTPUTS.values()}
    assert {k.output for k in KINDS.values()} <= set(OUTPUTS)
    assert all(r.output in OUTPUTS for k in KINDS.values() for r in k.references)


@pytest.mark.parametrize(("ref", "params", "expected"), [
    (Reference(("policy",), "policy"), {"policy": "p1"}, [(["policy"], "p1", None, None)]),
    (Reference(("policy",), "policy"), {"policy": None}, []),
    (Reference(("repertories", "*", "source"), "synergy_set", ("repertories", "*", "n_synergies")),
     {"repertories": [{"source": "a", "n_synergies": 3}, {"source": "b", "n_synergies": 5}]},
     [(["repertories", 0, "source"], "a", ["repertories", 0, "n_synergies"], 3),
      (["repertories", 1, "source"], "b", ["repertories", 1, "n_synergies"], 5)]),
    (Reference(("sources", 1), "synergy_set", ("ls_values",)), {"sources": ["a", "b"], "ls_values": [0, 4, 2]},
     [(["sources", 1], "b", ["ls_values"], [0, 4, 2])]),
])
def test_references_are_found_where_the_kind_declares_them(ref: Reference, params: dict, expected: list) -> None:
    assert [(n.loc, n.ref, n.bound_loc, n.bound) for n in referenced(params, ref)] == expected
