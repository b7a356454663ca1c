"""The dashboard: page shells under ``/ui/`` and their static files. No build step: the
shells are Jinja2 templates holding no data; ES modules fetch everything from the public
JSON API with the key the browser keeps in session storage, so the pages themselves need
no key and every number on screen is one the API gives any other client."""

from __future__ import annotations

import uuid
from pathlib import Path

from fastapi import APIRouter, FastAPI, Request
from fastapi.responses import HTMLResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles
from fastapi.templating import Jinja2Templates

HERE = Path(__file__).parent
STATIC = "/ui/static"

router = APIRouter(include_in_schema=False)
templates = Jinja2Templates(directory=HERE / "templates")


@router.get("/", response_class=RedirectResponse)
def root() -> RedirectResponse:
    return RedirectResponse("/ui/", status_code=307)


@router.get("/ui", response_class=RedirectResponse)
def ui_without_slash() -> RedirectResponse:
    return RedirectResponse("/ui/", status_code=307)


@router.get("/ui/", response_class=HTMLResponse)
def jobs_page(request: Request) -> HTMLResponse:
    return templates.TemplateResponse(request, "list.html", {"static": STATIC, "title": "jobs", "auth_required": _auth_required(request)})


@router.get("/ui/jobs/{job_id}", response_class=HTMLResponse)
def job_page(request: Request, job_id: uuid.UUID) -> HTMLResponse:
    return templates.TemplateResponse(request, "job.html", {"static": STATIC, "title": f"job {str(job_id)[:8]}", "job_id": str(job_id), "auth_required": _auth_required(request)})


@router.get("/ui/bodies", response_class=HTMLResponse)
def bodies_page(request: Request) -> HTMLResponse:
    return templates.TemplateResponse(request, "bodies.html", {"static": STATIC, "title": "bodies", "auth_required": _auth_required(request)})


@router.get("/ui/bodies/{body_id}", response_class=HTMLResponse)
def body_page(request: Request, body_id: uuid.UUID) -> HTMLResponse:
    return templates.TemplateResponse(request, "body.html", {"static": STATIC, "title": f"body {str(body_id)[:8]}", "body_id": str(body_id), "auth_required": _auth_required(request)})


def _auth_required(request: Request) -> bool:
    """Whether the API asks for keys: the pages' copyable snippets carry the header only then."""
    return bool(request.app.state.settings.auth_required)


def install(app: FastAPI) -> None:
    """Serve the dashboard from ``app``: pages open (they hold no data), static files."""
    app.include_router(router)
    app.mount(STATIC, StaticFiles(directory=HERE / "static"), name="ui-static")
