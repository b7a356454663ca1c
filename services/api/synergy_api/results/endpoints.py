"""Read-back of outputs: policies, evaluations, synergies, generalisations, sweeps,
experiments, and the PNG figures under each."""

from __future__ import annotations

import uuid
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Path, Query
from fastapi.responses import Response

from synergy_store.outputs import get_figure

from ..deps import ReadSession
from ..errors import not_found
from . import service

router = APIRouter(tags=["results"])
ERRORS: dict[int | str, dict[str, Any]] = {404: {"description": "No such id"}, 422: {"description": "Malformed id or query"}}
FigureName = Annotated[str, Path(max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]


@router.get("/policies/{policy_id}", responses=ERRORS)
def get_policy(policy_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    return service.policy(session, service.get_row(session, "policies", policy_id))


@router.get("/policies/{policy_id}/download", responses={200: {"content": {"application/zip": {}}}, **ERRORS}, response_class=Response)
def download_policy(policy_id: uuid.UUID, session: ReadSession) -> Response:
    """The stable-baselines3 zip. It holds pickled objects: load only zips you trust (ours)."""
    row = service.get_row(session, "policies", policy_id)
    return Response(row.policy_zip, media_type="application/zip", headers={"Content-Disposition": f'attachment; filename="policy-{row.id}.zip"'})


@router.get("/evaluations/{evaluation_id}", responses=ERRORS)
def get_evaluation(evaluation_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    return service.evaluation(session, service.get_row(session, "evaluations", evaluation_id))


@router.get("/synergies/{synergy_id}", responses={200: {"content": {"application/json": {}, "text/csv": {}, "application/octet-stream": {}}}, **ERRORS})
def get_synergies(
    synergy_id: uuid.UUID,
    session: ReadSession,
    n: Annotated[int | None, Query(ge=1, le=64, description="Number of synergies L; JSON default: every L, npy/csv default: the largest.")] = None,
    format: Annotated[Literal["json", "npy", "csv"], Query(description="json: W, H and R^2; npy/csv: one matrix.")] = "json",
    matrix: Annotated[Literal["W", "H", "X"], Query(description="Which matrix for npy/csv.")] = "W",
) -> Any:
    row = service.get_row(session, "synergies", synergy_id)
    if format == "json":
        return service.synergy_set(session, row, n)
    data, media, filename = service.matrix(session, row, matrix, n, format)
    return Response(data, media_type=media, headers={"Content-Disposition": f'attachment; filename="{filename}"'})


@router.get("/generalizations/{generalization_id}", responses=ERRORS)
def get_generalization(generalization_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    return service.generalization(session, service.get_row(session, "generalizations", generalization_id))


@router.get("/sweeps/{sweep_id}", responses=ERRORS)
def get_sweep(sweep_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    return service.sweep(session, service.get_row(session, "sweeps", sweep_id))


@router.get("/experiments/{experiment_id}", responses=ERRORS)
def get_experiment(experiment_id: uuid.UUID, session: ReadSession) -> dict[str, Any]:
    """The table-3 rows, in the shape of the command line's summary.json."""
    return service.experiment(session, service.get_row(session, "experiments", experiment_id))


def _figure_routes(segment: str) -> None:
    owner = service.RESOURCES[segment][0]

    @router.get(f"/{segment}/{{rid}}/figures", name=f"{segment}_figures", responses=ERRORS)
    def list_figures(rid: uuid.UUID, session: ReadSession) -> list[dict[str, str]]:
        row = service.get_row(session, segment, rid)
        return service._common(session, segment, row)["figures"]

    @router.get(f"/{segment}/{{rid}}/figures/{{name}}", name=f"{segment}_figure", response_class=Response, responses={200: {"content": {"image/png": {}}}, **ERRORS})
    def figure(rid: uuid.UUID, name: FigureName, session: ReadSession) -> Response:
        service.get_row(session, segment, rid)
        fig = get_figure(session, owner, rid, name.removesuffix(".png"))
        if fig is None:
            raise not_found(f"figure {name!r} under {segment}", rid)
        return Response(fig.png, media_type="image/png")


for _segment in service.RESOURCES:
    _figure_routes(_segment)
