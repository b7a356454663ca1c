"""Read-back of outputs: policies, evaluations, synergies, generalisations, sweeps,
experiments, and the PNG figures under each."""

from __future__ import annotations

import uuid
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Path, Query
from fastapi.responses import Response

from synergy_core import paper
from synergy_core.constants import MAX_SYNERGIES
from synergy_store.outputs import get_figure

from ..deps import ReadSession
from ..errors import error_responses, not_found
from ..links import link
from . import service
from .schemas import (
    EvaluationOut,
    ExperimentOut,
    FigureLink,
    GeneralizationOut,
    PaperOut,
    PolicyOut,
    SelectionOut,
    SweepOut,
    SynergySetOut,
)

router = APIRouter(tags=["results"])
FigureName = Annotated[str, Path(max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$", description="A name from the figures list; `.png` may follow.")]
BINARY = {"schema": {"type": "string", "format": "binary"}}


def _answer(segment: str, what: str, content: dict[str, Any] | None = None) -> dict[int | str, dict[str, Any]]:
    """The 200 of a result's JSON read-back, linked to its job and figures, and its errors."""
    links = {
        "job": link("/jobs/{job_id}", "The job that made it", job_id="$response.body#/job_id"),
        "figures": link(f"/{segment}/{{rid}}/figures", "Its figures", rid="$response.body#/id"),
        "figure": link(f"/{segment}/{{rid}}/figures/{{name}}", "Its first figure", rid="$response.body#/id", name="$response.body#/figures/0/name"),
    }
    if segment == "policies":
        links["download"] = link("/policies/{policy_id}/download", "The zip", policy_id="$response.body#/id")
    ok: dict[str, Any] = {"description": what, "links": links}
    if content:
        ok["content"] = content  # beside the JSON of response_model
    return {200: ok, **_errors(segment)}


def _errors(segment: str) -> dict[int | str, dict[str, Any]]:
    return error_responses(404, 422, descriptions={404: f"No {service.RESOURCES[segment].noun} with this id", 422: "Malformed id or query"})


@router.get("/policies/{policy_id}", response_model=PolicyOut, responses=_answer("policies", "The policy"))
def get_policy(policy_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    return service.policy(session, service.get_row(session, "policies", policy_id))


@router.get("/policies/{policy_id}/download", response_class=Response, responses={200: {"description": "The policy's zip", "content": {"application/zip": BINARY}}, **_errors("policies")})
def download_policy(policy_id: uuid.UUID, session: ReadSession) -> Response:
    """The stable-baselines3 zip, made now from the stored weights and config (the store
    keeps no pickle). ``PPO.load`` reads it; like any SB3 zip it holds pickled objects, so
    load only zips you trust."""
    from synergy_core.training.policy import sb3_zip  # torch and SB3, loaded on the first download only

    row = service.get_row(session, "policies", policy_id)
    return Response(sb3_zip(row.weights, row.config), media_type="application/zip", headers={"Content-Disposition": f'attachment; filename="policy-{row.id}.zip"'})


@router.get("/evaluations/{evaluation_id}", response_model=EvaluationOut, responses=_answer("evaluations", "The evaluation"))
def get_evaluation(evaluation_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    return service.evaluation(session, service.get_row(session, "evaluations", evaluation_id))


@router.get(
    "/synergies/{synergy_id}",
    response_model=SynergySetOut,
    responses={
        **_answer("synergies", "json: W, H and R^2 per L; npy/csv: one matrix", content={"text/csv": {"schema": {"type": "string"}}, "application/octet-stream": BINARY}),
    },
)
def get_synergies(
    synergy_id: uuid.UUID,
    session: ReadSession,
    n: Annotated[
        int | None, Query(ge=1, le=MAX_SYNERGIES, description="Number of synergies L, at most the set's max_synergies (422 beyond); JSON default: every L, npy/csv default: the largest.")
    ] = None,
    format: Annotated[Literal["json", "npy", "csv"], Query(description="json: W, H and R^2; npy/csv: one matrix.")] = "json",
    matrix: Annotated[Literal["W", "H", "X"], Query(description="Which matrix for npy/csv.")] = "W",
) -> Any:
    row = service.get_row(session, "synergies", synergy_id)
    if format == "json":
        return service.synergy_set(session, row, n)
    data, media, filename = service.matrix(session, row, matrix, n, format)
    return Response(data, media_type=media, headers={"Content-Disposition": f'attachment; filename="{filename}"'})


@router.get("/generalizations/{generalization_id}", response_model=GeneralizationOut, responses=_answer("generalizations", "The generalisation"))
def get_generalization(generalization_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    return service.generalization(session, service.get_row(session, "generalizations", generalization_id))


@router.get("/sweeps/{sweep_id}", response_model=SweepOut, responses=_answer("sweeps", "The sweep"))
def get_sweep(sweep_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    return service.sweep(session, service.get_row(session, "sweeps", sweep_id))


@router.get("/experiments/{experiment_id}", response_model=ExperimentOut, responses=_answer("experiments", "The experiment"))
def get_experiment(experiment_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    """The table-3 rows, in the shape of the command line's summary.json."""
    return service.experiment(session, service.get_row(session, "experiments", experiment_id))


@router.get("/selections/{selection_id}", response_model=SelectionOut, responses=_answer("selections", "The selection"))
def get_selection(selection_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    """The chosen pair, every candidate's own-plane errors and every scored pair's validation errors."""
    return service.selection(session, service.get_row(session, "selections", selection_id))


@router.get("/paper", response_model=PaperOut, responses={200: {"description": "The paper's figures"}})
def get_paper() -> dict[str, Any]:
    """The paper's own figures (Kutsuzawa & Hayashibe 2022, table 3 and §3.3), to set ours beside."""
    return {"table3": [r.as_summary_row() for r in paper.TABLE3], "combined_cells": {s: list(c) for s, c in paper.COMBINED_CELLS.items()}}


def _figure_routes(segment: str) -> None:
    owner = service.RESOURCES[segment].type

    @router.get(f"/{segment}/{{rid}}/figures", name=f"{segment}_figures", response_model=list[FigureLink], responses=_errors(segment))
    def list_figures(rid: uuid.UUID, session: ReadSession) -> list[dict[str, str]]:
        row = service.get_row(session, segment, rid)
        return service._common(session, segment, row)["figures"]

    @router.get(
        f"/{segment}/{{rid}}/figures/{{name}}",
        name=f"{segment}_figure",
        response_class=Response,
        responses={
            200: {"description": "The figure", "content": {"image/png": BINARY}},
            **error_responses(404, 422, descriptions={404: f"No such {service.RESOURCES[segment].noun}, or no figure of this name under it", 422: "Malformed id or name"}),
        },
    )
    def figure(rid: uuid.UUID, name: FigureName, session: ReadSession) -> Response:
        service.get_row(session, segment, rid)
        fig = get_figure(session, owner, rid, name.removesuffix(".png"))
        if fig is None:
            raise not_found(f"figure {name!r} under {segment}", rid)
        return Response(fig.png, media_type="image/png")


for _segment in service.RESOURCES:
    _figure_routes(_segment)
