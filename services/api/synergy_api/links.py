"""OpenAPI links: which answer's fields name which operation's parameters, so generated
clients and schemathesis's stateful runs follow ids from one answer into the next request."""

from __future__ import annotations

from typing import Any


def link(path: str, description: str, **parameters: str) -> dict[str, Any]:
    """A link to ``GET path``, each parameter a runtime expression (``$response.body#/id``)."""
    ref = "#/paths/" + path.replace("~", "~0").replace("/", "~1") + "/get"
    return {"operationRef": ref, "description": description, "parameters": parameters}


# The read-back operation of each output type a job lists in ``outputs``, by its path.
OUTPUT_PATHS = {
    "policy": ("/policies/{policy_id}", "policy_id"),
    "evaluation": ("/evaluations/{evaluation_id}", "evaluation_id"),
    "synergy_set": ("/synergies/{synergy_id}", "synergy_id"),
    "generalization": ("/generalizations/{generalization_id}", "generalization_id"),
    "sweep": ("/sweeps/{sweep_id}", "sweep_id"),
    "experiment": ("/experiments/{experiment_id}", "experiment_id"),
}


def output_links(pointer: str) -> dict[str, Any]:
    """Links from an output's id at ``pointer`` (a JSON pointer into the body) to each
    read-back; the one of another type answers 404."""
    return {f"output_{kind}": link(path, f"Read the output back when it is a {kind}", **{param: f"$response.body#{pointer}"}) for kind, (path, param) in OUTPUT_PATHS.items()}
