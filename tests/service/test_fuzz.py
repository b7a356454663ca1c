"""Schemathesis over the whole OpenAPI: no input, valid or not, makes the API answer 5xx.
Bounded in examples so it stays a few seconds; no worker runs (jobs just queue)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from synergy_store import migrate
from synergy_store.settings import Settings

pytestmark = pytest.mark.slow


def _app():  # type: ignore[no-untyped-def]
    from synergy_api.main import create_app

    s = Settings(data_dir=Path(tempfile.mkdtemp(prefix="synergy-fuzz-")), broker_url="memory://")
    migrate.upgrade(s.database_url)
    return create_app(s)


schema = schemathesis.openapi.from_asgi("/openapi.json", _app())


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_errors(case: schemathesis.Case) -> None:
    if case.path == "/jobs/{job_id}" and case.method == "GET" and case.query:
        case.query["wait"] = 0  # long-polls would only make this slow
    response = case.call()
    assert response.status_code < 500, (case.method, case.path, response.status_code, response.text[:500])
