"""API keys (security): bearer keys stored hashed, scopes read/submit/admin,
401 without a (live) key, 403 without the scope, on every mutating endpoint and on reads;
`synergy keys` makes, lists and revokes them; open mode only on localhost; CORS."""

from __future__ import annotations

import logging
import re
import os
import signal
import subprocess
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import text

from synergy_store import keys, migrate
from synergy_store.db import dispose_all, session_scope
from synergy_store.settings import Settings, get_settings

from .conftest import make_settings

ROOT = Path(__file__).resolve().parents[2]
SMOKE = {"kind": "experiment", "params": {"preset": "smoke"}}


@pytest.fixture
def auth_settings(tmp_path: Path) -> Iterator[Settings]:
    s = make_settings(tmp_path, auth="required")
    migrate.upgrade(s.database_url)
    yield s
    dispose_all()


@pytest.fixture
def secured(auth_settings: Settings) -> Iterator[TestClient]:
    """The API with keys required; no worker (jobs just queue)."""
    from synergy_api.main import create_app

    with TestClient(create_app(auth_settings)) as c:
        yield c


def new_key(settings: Settings, *scopes: str) -> str:
    with session_scope(settings.database_url) as s:
        return keys.create_key(s, scopes, name="test")[1]


def bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def a_job(settings: Settings) -> str:
    with session_scope(settings.database_url) as s:
        from synergy_store import jobs

        return str(jobs.create_job(s, "experiment", {"preset": "smoke"}).id)


MUTATING = ("post", "put", "patch", "delete")
OPEN = {"/healthz", "/readyz"}  # probes carry no key


def endpoints(app: Any, job_id: str) -> list[tuple[str, str, str, dict[str, Any] | None]]:
    """(method, path, scope needed, json body) for every operation in the OpenAPI but the
    open probes, so a new endpoint is checked as soon as it exists. Path parameters get the
    given job's id (any id: auth answers before the lookup); POST /jobs gets a valid body."""
    out = []
    for template, ops in app.openapi()["paths"].items():
        if template in OPEN:
            continue
        path = re.sub(r"\{[^}]+\}", job_id, template)
        for method in ops:
            scope = "submit" if method in MUTATING else "read"
            out.append((method.upper(), path, scope, SMOKE if (method, template) == ("post", "/jobs") else None))
    return out


def test_the_openapi_lists_the_mutating_endpoints_and_each_declares_bearer_auth(secured: TestClient) -> None:
    spec = secured.app.openapi()
    mutating = {(m, p) for p, ops in spec["paths"].items() for m in ops if m in MUTATING}
    assert {("post", "/jobs"), ("post", "/jobs/{job_id}/cancel")} <= mutating  # the walk below is not empty
    for p, ops in spec["paths"].items():
        for m, op in ops.items():
            assert (p in OPEN) != bool(op.get("security")), (m, p)


def _assert_401(r: Any) -> None:
    assert r.status_code == 401, r.text
    assert r.headers["www-authenticate"].startswith("Bearer")
    body = r.json()
    assert "message" in body and "detail" in body


def test_401_without_a_key_or_with_a_bad_one_on_every_endpoint(secured: TestClient, auth_settings: Settings) -> None:
    jid = a_job(auth_settings)
    good = new_key(auth_settings, "admin")
    for method, path, _, body in endpoints(secured.app, jid):
        for headers in ({}, bearer("syn_deadbeef_nope"), bearer(good + "x"), bearer("garbage"), {"Authorization": f"Basic {good}"}):
            _assert_401(secured.request(method, path, json=body, headers=headers))
        assert "API key is required" in secured.request(method, path, json=body).json()["message"]


def test_403_without_the_scope_and_2xx_with_it(secured: TestClient, auth_settings: Settings) -> None:
    jid = a_job(auth_settings)
    only = {"read": new_key(auth_settings, "read"), "submit": new_key(auth_settings, "submit")}
    admin = new_key(auth_settings, "admin")
    for method, path, scope, body in endpoints(secured.app, jid):
        other = "submit" if scope == "read" else "read"
        r = secured.request(method, path, json=body, headers=bearer(only[other]))
        assert r.status_code == 403, (method, path, r.text)
        assert f"scope '{scope}'" in r.json()["message"] and only[other] not in r.text
        for key in (only[scope], admin):  # the scope, or admin, gets past auth
            r = secured.request(method, path, json=body, headers=bearer(key))
            assert r.status_code not in (401, 403), (method, path, r.text)
    assert secured.get(f"/jobs/{jid}", headers=bearer(only["read"])).status_code == 200


def test_health_and_docs_stay_open(secured: TestClient) -> None:
    assert secured.get("/healthz").status_code == 200
    assert secured.get("/readyz").status_code == 200
    assert secured.get("/docs").status_code == 200
    spec = secured.get("/openapi.json").json()
    assert spec["components"]["securitySchemes"]["HTTPBearer"]["scheme"] == "bearer"


def test_revoked_key_is_401(secured: TestClient, auth_settings: Settings) -> None:
    key = new_key(auth_settings, "read", "submit")
    assert secured.get("/jobs", headers=bearer(key)).status_code == 200
    jid = a_job(auth_settings)
    assert secured.get(f"/jobs/{jid}", headers=bearer(key)).status_code == 200
    with session_scope(auth_settings.database_url) as s:
        assert keys.revoke_key(s, key.split("_")[1]) is not None
    _assert_401(secured.get("/jobs", headers=bearer(key)))
    _assert_401(secured.get(f"/jobs/{jid}", headers=bearer(key)))  # the endpoint that checks its key itself
    _assert_401(secured.post("/jobs", json=SMOKE, headers=bearer(key)))


def test_key_is_stored_hashed_and_names_its_jobs(secured: TestClient, auth_settings: Settings) -> None:
    key = new_key(auth_settings, "submit")
    prefix = key.split("_")[1]
    with session_scope(auth_settings.database_url, write=False) as s:
        rows = [tuple(map(str, r)) for r in s.execute(text("SELECT * FROM api_keys")).all()]
    assert len(rows) == 1 and not any(key in v or key.split("_", 2)[2] in v for v in rows[0])
    assert keys.hash_key(key) in rows[0] and prefix in rows[0]
    r = secured.post("/jobs", json=SMOKE, headers=bearer(key))
    assert r.status_code == 202
    with session_scope(auth_settings.database_url, write=False) as s:
        assert s.execute(text("SELECT submitted_by FROM jobs")).scalar() == prefix


def test_no_key_in_log_lines(secured: TestClient, auth_settings: Settings, caplog: pytest.LogCaptureFixture) -> None:
    key = new_key(auth_settings, "read")
    with caplog.at_level(logging.DEBUG):
        secured.get("/jobs", headers=bearer(key))
        secured.post("/jobs", json=SMOKE, headers=bearer(key))  # 403
        secured.get("/jobs", headers=bearer(key + "x"))  # 401
    assert key not in caplog.text


def test_open_mode_needs_no_key(client: TestClient, settings: Settings) -> None:
    assert not settings.auth_required  # the fixtures' embedded default on localhost
    assert client.post("/jobs", json=SMOKE).status_code == 202 and client.get("/jobs").status_code == 200


@pytest.mark.parametrize(
    ("kw", "required"),
    [
        ({}, False),
        ({"host": "0.0.0.0"}, True),
        ({"host": "::1"}, False),
        ({"database_url": "postgresql+psycopg://u@db/x"}, True),
        ({"broker_url": "redis://r:6379/0"}, True),
        ({"auth": "required"}, True),
        ({"auth": "off", "database_url": "postgresql+psycopg://u@db/x"}, False),
    ],
)
def test_auto_mode_is_open_only_on_the_embedded_default_on_localhost(tmp_path: Path, kw: dict[str, Any], required: bool) -> None:
    s = Settings(data_dir=tmp_path, **kw)
    assert s.auth_required is required
    s.check_auth()  # none of these is open to other machines


def test_open_mode_refused_off_localhost(tmp_path: Path) -> None:
    from synergy_api.main import create_app

    s = Settings(data_dir=tmp_path, host="0.0.0.0", auth="off", broker_url="memory://")
    with pytest.raises(ValueError, match="refusing"):
        s.check_auth()
    with pytest.raises(ValueError, match="refusing"):
        create_app(s)


def _serve(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, *argv: str, **env: str) -> tuple[int, list[Any]]:
    """`synergy serve --no-worker` in this process, up to the point it would start uvicorn."""
    import uvicorn

    from synergy_cli import service as commands

    for k in [k for k in os.environ if k.startswith("SYNERGY_")]:
        monkeypatch.delenv(k)
    monkeypatch.setenv("SYNERGY_DATA_DIR", str(tmp_path))
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    ran: list[Any] = []
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: ran.append(kw))
    get_settings.cache_clear()
    old = signal.getsignal(signal.SIGTERM)
    try:
        rc = commands.main(["serve", "--no-worker", *argv])
    finally:
        signal.signal(signal.SIGTERM, old)
        get_settings.cache_clear()
        dispose_all()
    return rc, ran


def test_serve_says_it_runs_open_on_the_embedded_default(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, ran = _serve(monkeypatch, tmp_path)
    assert rc == 0 and ran and ran[0]["host"] == "127.0.0.1"
    assert "auth: off (embedded default, bound to localhost only)" in capsys.readouterr().out


def test_serve_on_all_interfaces_requires_keys_and_refuses_open_mode(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, ran = _serve(monkeypatch, tmp_path, "--host", "0.0.0.0")
    out = capsys.readouterr().out
    assert rc == 0 and ran and "auth: required" in out and "auth: off" not in out
    rc, ran = _serve(monkeypatch, tmp_path, "--host", "0.0.0.0", SYNERGY_AUTH="off")
    captured = capsys.readouterr()
    assert rc == 2 and not ran
    assert "refusing to run without API keys on 0.0.0.0" in captured.err


def synergy(*args: str, data: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("SYNERGY_")} | {"SYNERGY_DATA_DIR": str(data)}
    return subprocess.run([sys.executable, "-m", "synergy_cli", *args], env=env, cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_keys_create_prints_a_working_key_last_then_list_and_revoke(tmp_path: Path) -> None:
    from synergy_api.main import create_app

    r = synergy("keys", "create", "--scope", "read", "--scope", "submit", "--name", "dash", data=tmp_path)
    assert r.returncode == 0, r.stderr
    key = r.stdout.strip().splitlines()[-1]
    assert key.startswith("syn_") and len(key) > 40 and key not in r.stderr
    prefix = key.split("_")[1]

    s = Settings(data_dir=tmp_path, broker_url="memory://", auth="required")  # the same store
    try:
        with TestClient(create_app(s)) as c:
            assert c.post("/jobs", json=SMOKE, headers=bearer(key)).status_code == 202
            assert c.get("/jobs", headers=bearer(key)).json()["items"][0]["kind"] == "experiment"
            _assert_401(c.get("/jobs"))

            listed = synergy("keys", "list", data=tmp_path)
            assert listed.returncode == 0 and prefix in listed.stdout and "dash" in listed.stdout and "read,submit" in listed.stdout
            assert key not in listed.stdout and key.split("_", 2)[2] not in listed.stdout

            assert synergy("keys", "revoke", prefix, data=tmp_path).returncode == 0
            _assert_401(c.get("/jobs", headers=bearer(key)))
            assert synergy("keys", "revoke", "nope", data=tmp_path).returncode == 1
    finally:
        dispose_all()
    assert synergy("keys", "create", data=tmp_path).returncode == 2  # a key needs a scope


def test_cors_origins_are_applied(tmp_path: Path) -> None:
    from synergy_api.main import create_app

    s = make_settings(tmp_path, auth="required", cors_origins=["https://dash.example"])
    migrate.upgrade(s.database_url)
    try:
        with TestClient(create_app(s)) as c:
            pre = {"Access-Control-Request-Method": "POST", "Access-Control-Request-Headers": "authorization,content-type"}
            r = c.options("/jobs", headers={"Origin": "https://dash.example", **pre})
            assert r.status_code == 200 and r.headers["access-control-allow-origin"] == "https://dash.example"
            assert "authorization" in r.headers["access-control-allow-headers"].lower()
            assert c.options("/jobs", headers={"Origin": "https://evil.example", **pre}).status_code == 400
            r = c.get("/jobs", headers={"Origin": "https://dash.example"})  # a 401 a browser can read
            assert r.status_code == 401 and r.headers["access-control-allow-origin"] == "https://dash.example"
    finally:
        dispose_all()


def test_python_client_sends_its_key(secured: TestClient, auth_settings: Settings, monkeypatch: pytest.MonkeyPatch) -> None:
    from synergy_client import Client, Unauthorized

    key = new_key(auth_settings, "read", "submit")
    app = secured._transport  # the test client's in-process transport
    assert Client("http://testserver", api_key=key, transport=app).submit("experiment", {"preset": "smoke"}).status == "queued"
    monkeypatch.setenv("SYNERGY_API_KEY", key)
    assert Client("http://testserver", transport=app).submit("experiment", {"preset": "smoke"}).status == "queued"
    with pytest.raises(Unauthorized, match="401"):
        Client("http://testserver", api_key="", transport=app).submit("experiment", {"preset": "smoke"})


def test_the_fast_job_read_answers_as_the_route_does(secured: TestClient, auth_settings: Settings, monkeypatch: pytest.MonkeyPatch) -> None:
    """GET /jobs/{id} without a query is answered in front of FastAPI (jobs.reads); with
    one (`?wait=0`) by the route. Same status, body and headers that matter, every case."""
    jid = a_job(auth_settings)
    read, submit = new_key(auth_settings, "read"), new_key(auth_settings, "submit")
    tag = secured.get(f"/jobs/{jid}", headers=bearer(read)).headers["etag"]
    cases = [
        (jid, bearer(read)), (str(uuid.uuid4()), bearer(read)), (jid.replace("-", ""), bearer(read)),
        (jid, {}), (jid, bearer(read + "x")), (jid, bearer("garbage")), (jid, {"Authorization": f"Basic {read}"}),
        (jid, {"Authorization": "Bearer "}), (jid, bearer(submit)), (jid, {**bearer(read), "If-None-Match": tag}),
        (jid, {**bearer(read), "If-None-Match": '"other", ' + tag}), (jid, {**bearer(read), "If-None-Match": '"other"'}),
    ]
    for ident, headers in cases:
        fast, route = secured.get(f"/jobs/{ident}", headers=headers), secured.get(f"/jobs/{ident}?wait=0", headers=headers)
        assert (fast.status_code, fast.content) == (route.status_code, route.content), (ident, headers, fast.text, route.text)
        for h in ("etag", "www-authenticate", "content-type", "cache-control"):
            assert fast.headers.get(h) == route.headers.get(h), (h, ident, headers)
    assert {secured.get(f"/jobs/{jid}", headers=h).status_code for _, h in cases[:1] + cases[8:10]} == {200, 403, 304}
    from synergy_api import auth

    routed: list[int] = []
    real = auth.presented
    monkeypatch.setattr(auth, "presented", lambda request: routed.append(1) or real(request))
    secured.get(f"/jobs/{jid}", headers=bearer(read))
    assert routed == []  # the plain read never reached the route
    secured.get(f"/jobs/{jid}?wait=0", headers=bearer(read))
    assert routed == [1]
