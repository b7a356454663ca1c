"""Every job kind and every output type, declared once.

A kind says what a request carries (its parameter model, and which of its fields name
earlier outputs), where it waits (its queue), how a worker runs it (one step, or a graph
of stages that releases child jobs) and what it stores. The API's request schemas and
their OpenAPI, its reference checks and output links, the queue routing and the worker's
dispatch are all read from here.

To add a kind: one ``Kind`` below (and its ``Output`` if it stores a new table), plus its
step function in ``synergy_worker.steps.STEPS`` (or its stages in
``synergy_worker.flows.FLOWS`` for a graph) and, for a kind clients submit, its cost
function in ``synergy_core.cost``. A test checks that the worker covers every kind and the
API prices every public one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

from synergy_core import cost
from synergy_core.params import (
    EvaluateParams,
    ExperimentParams,
    ExtractParams,
    GeneralizeParams,
    SelectParams,
    StrictModel,
    SweepParams,
    TrainParams,
)

from .models import OUTPUT_TABLES

TRAIN_QUEUE = "train"
COMPUTE_QUEUE = "compute"
QUEUES = (TRAIN_QUEUE, COMPUTE_QUEUE)


@dataclass(frozen=True)
class Output:
    """A stored result: its type (``models.OUTPUT_TABLES``, whose table holds it) and its
    URL segment."""

    type: str
    segment: str
    noun: str  # in messages: "no synergy set with id ..."

    @property
    def table(self) -> type:
        return OUTPUT_TABLES[self.type]

    def url(self, output_id: Any) -> str:
        return f"/{self.segment}/{output_id}"


OUTPUTS: dict[str, Output] = {
    o.type: o
    for o in (
        Output("policy", "policies", "policy"),
        Output("evaluation", "evaluations", "evaluation"),
        Output("synergy_set", "synergies", "synergy set"),
        Output("generalization", "generalizations", "generalization"),
        Output("sweep", "sweeps", "sweep"),
        Output("experiment", "experiments", "experiment"),
        Output("selection", "selections", "selection"),
    )
}
BY_SEGMENT: dict[str, Output] = {o.segment: o for o in OUTPUTS.values()}

Path = tuple[str | int, ...]  # into the params; "*" stands for every item of a list


@dataclass(frozen=True)
class Reference:
    """A field naming an earlier output (its id, or the id of the job that made it).

    ``at_most_synergies``: a field that may not ask for more synergies than the named set
    holds (a ``"*"`` in it takes the reference's own list index)."""

    path: Path
    output: str
    at_most_synergies: Path | None = None


@dataclass(frozen=True)
class Kind:
    name: str
    params: type[StrictModel] | None  # None: created by the worker only, as a stage's child
    queue: str
    runs: Literal["step", "graph"]
    output: str | None
    references: tuple[Reference, ...] = ()
    params_optional: bool = False  # a request may leave ``params`` out: every default applies
    price: Callable[[Any], cost.Cost] | None = None  # its cost before it runs, children included (public kinds)
    summary: str = ""


KINDS: dict[str, Kind] = {
    k.name: k
    for k in (
        Kind("train", TrainParams, TRAIN_QUEUE, "step", "policy", params_optional=True, price=cost.train_cost, summary="Train a PPO reaching policy (or take the shipped one)."),
        Kind("evaluate", EvaluateParams, COMPUTE_QUEUE, "step", "evaluation", (Reference(("policy",), "policy"),), price=cost.evaluate_cost, summary="Run a policy deterministically on a target set."),
        Kind("extract", ExtractParams, COMPUTE_QUEUE, "step", "synergy_set", (Reference(("policy",), "policy"),), price=cost.extract_cost, summary="Extract NMF synergies from a policy's torques."),
        Kind(
            "generalize",
            GeneralizeParams,
            COMPUTE_QUEUE,
            "step",
            "generalization",
            (Reference(("repertories", "*", "source"), "synergy_set", ("repertories", "*", "n_synergies")),),
            price=cost.generalize_cost,
            summary="Combine synergy repertories; CMA-ES tunes their activations per target.",
        ),
        Kind(
            "sweep",
            SweepParams,
            COMPUTE_QUEUE,
            "graph",
            "sweep",
            (Reference(("sources", 0), "synergy_set", ("lh_values",)), Reference(("sources", 1), "synergy_set", ("ls_values",))),
            price=cost.sweep_cost,
            summary="An error map over (L_h, L_s), one generalisation per cell.",
        ),
        Kind(
            "select",
            SelectParams,
            COMPUTE_QUEUE,
            "graph",
            "selection",
            (Reference(("horizontal", "*"), "policy"), Reference(("sagittal", "*"), "policy")),
            price=cost.select_cost,
            summary="Choose a pair of repertories among candidate policies by their scores on the validation planes.",
        ),
        Kind(
            "experiment",
            ExperimentParams,
            COMPUTE_QUEUE,
            "graph",
            "experiment",
            (Reference(("horizontal_policy",), "policy"), Reference(("sagittal_policy",), "policy")),
            params_optional=True,
            price=cost.experiment_cost,
            summary="The paper end to end: policies, synergies, maps, table 3, figures.",
        ),
        Kind("sweep_cell", None, COMPUTE_QUEUE, "step", "generalization", summary="One cell of a sweep's map."),
        Kind("sweep_chunk", None, COMPUTE_QUEUE, "step", "generalization", summary="Cells of a sweep's map, searched batched; one generalization per cell."),
    )
}
PUBLIC_KINDS: tuple[str, ...] = tuple(name for name, k in KINDS.items() if k.params is not None)


def queue_for(kind: str) -> str:
    """Training takes hours; everything else minutes. Separate queues keep short jobs moving."""
    return KINDS[kind].queue


@dataclass(frozen=True)
class Named:
    """One id a request names: where, which, and the synergy count it asks of it."""

    loc: list[str | int]
    ref: str
    bound_loc: list[str | int] | None
    bound: int | list[int] | None


def referenced(params: dict[str, Any], ref: Reference) -> list[Named]:
    """Each id ``ref`` names in ``params``; absent or null fields name nothing."""
    found: list[Named] = []

    def walk(node: Any, rest: Path, loc: list[str | int], index: int | None) -> None:
        if node is None:
            return
        if not rest:
            bound_loc = [index if p == "*" else p for p in ref.at_most_synergies] if ref.at_most_synergies else None
            found.append(Named(loc, node, bound_loc, _at(params, bound_loc) if bound_loc else None))
            return
        head, tail = rest[0], rest[1:]
        if head == "*":
            for i, item in enumerate(node):
                walk(item, tail, [*loc, i], i)
        elif isinstance(head, int):
            if head < len(node):
                walk(node[head], tail, [*loc, head], index)
        elif isinstance(node, dict):
            walk(node.get(head), tail, [*loc, head], index)

    walk(params, ref.path, [], None)
    return found


def _at(params: dict[str, Any], loc: list[Any]) -> Any:
    node: Any = params
    for part in loc:
        node = node[part]
    return node
