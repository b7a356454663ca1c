"""Schemathesis over the whole OpenAPI: no input, valid or not, makes the API answer 5xx,
with keys off (the embedded default) and with keys required and a key holding every scope
(so requests get past auth and reach the handlers). Bounded in examples so each run stays
a few seconds; no worker runs (jobs just queue)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from synergy_store import keys, migrate
from synergy_store.db import session_scope
from synergy_store.settings import Settings

pytestmark = pytest.mark.slow


def _app(auth: str = "auto"):  # type: ignore[no-untyped-def]
    from synergy_api.main import create_app

    # The ASGI client's Host is "testserver": listed, since an open API answers loopback names only.
    s = Settings(data_dir=Path(tempfile.mkdtemp(prefix="synergy-fuzz-")), broker_url="memory://", auth=auth, allowed_hosts=["testserver"])
    migrate.upgrade(s.database_url)
    return create_app(s), s


def _secured():  # type: ignore[no-untyped-def]
    app, s = _app("required")
    with session_scope(s.database_url) as db:
        _, key = keys.create_key(db, keys.SCOPES, name="fuzz")
    return app, key


schema = schemathesis.openapi.from_asgi("/openapi.json", _app()[0])
_secured_app, KEY = _secured()
secured_schema = schemathesis.openapi.from_asgi("/openapi.json", _secured_app)


def _call(case: schemathesis.Case, headers: dict[str, str] | None = None) -> None:
    if case.path == "/jobs/{job_id}" and case.method == "GET" and case.query:
        case.query["wait"] = 0  # long-polls would only make this slow
    if headers is not None:
        # Ours replace whatever was generated, in any letter case.
        kept = {k: v for k, v in (case.headers or {}).items() if k.lower() not in {h.lower() for h in headers}}
        case.headers = {**kept, **headers}
    response = case.call()
    assert response.status_code < 500, (case.method, case.path, response.status_code, response.text[:500])
    if headers is not None and case.path not in ("/healthz", "/readyz"):
        # Every request here carries a key with every scope, so it reached the handler.
        assert response.status_code not in (401, 403), (case.method, case.path, response.text[:300])


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_errors(case: schemathesis.Case) -> None:
    _call(case)


@secured_schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_errors_with_keys_required(case: schemathesis.Case) -> None:
    _call(case, {"Authorization": f"Bearer {KEY}"})
