"""What a request passes before a handler (synergy_api.middleware): bodies capped as they
stream, auth before the body is read, JSON-only POSTs, a Host allow-list and open mode
only on a loopback socket. The big-body and bound-socket checks run a real uvicorn."""

from __future__ import annotations

import asyncio
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from synergy_store import keys, migrate
from synergy_store.db import dispose_all, session_scope
from synergy_store.settings import Settings

from .conftest import LOCAL, make_settings
from .test_serve import free_port

ROOT = Path(__file__).resolve().parents[2]
SMOKE = {"kind": "experiment", "params": {"preset": "smoke"}}
MB = 1 << 20
ANSWER_WITHIN_S = 60  # a server that reads the whole body first takes longer (or runs out of memory)


def _jobs(client: TestClient) -> int:
    return len(client.get("/jobs").json()["items"])


# --- in process ---------------------------------------------------------------------------


def test_an_unlisted_host_gets_400_and_the_setting_extends_the_list(tmp_path: Path, client: TestClient) -> None:
    assert client.get("/jobs").status_code == 200  # Host: 127.0.0.1
    assert client.get("/jobs", headers={"Host": "localhost:8000"}).status_code == 200
    assert client.get("/jobs", headers={"Host": "rebound.attacker.example"}).status_code == 400
    assert client.post("/jobs", json=SMOKE, headers={"Host": "rebound.attacker.example"}).status_code == 400
    assert _jobs(client) == 0

    from synergy_api.main import create_app

    s = make_settings(tmp_path / "lan", allowed_hosts=["synergy.lan"])
    migrate.upgrade(s.database_url)
    with TestClient(create_app(s), base_url="http://synergy.lan") as lan:
        assert lan.get("/jobs").status_code == 200
        assert lan.get("/jobs", headers={"Host": "other.lan"}).status_code == 400


def test_cross_origin_posts_without_json_are_refused(client: TestClient) -> None:
    evil = {"Origin": "https://evil.example"}
    # What a cross-site form or sendBeacon can send without a preflight:
    for ctype, body in [("text/plain", b'{"kind":"experiment","params":{"preset":"smoke"}}'),
                        ("application/x-www-form-urlencoded", b"kind=experiment"),
                        ("multipart/form-data; boundary=x", b"--x--")]:
        r = client.post("/jobs", content=body, headers={**evil, "Content-Type": ctype})
        assert r.status_code in (403, 415), (ctype, r.text)
        r = client.post("/jobs", content=body, headers={"Content-Type": ctype})  # same origin: still not JSON
        assert r.status_code == 415 and "application/json" in r.json()["message"]
    jid = client.post("/jobs", json=SMOKE).json()["id"]
    # A no-cors fetch() without a body needs no Content-Type: its Origin refuses it.
    r = client.post(f"/jobs/{jid}/cancel", headers=evil)
    assert r.status_code == 403 and "SYNERGY_CORS_ORIGINS" in r.json()["message"]
    assert client.get(f"/jobs/{jid}").json()["status"] == "queued"
    assert client.post(f"/jobs/{jid}/cancel", headers={"Origin": LOCAL}).status_code == 202
    assert _jobs(client) == 1


def test_a_non_json_post_is_415_with_or_without_keys(tmp_path: Path) -> None:
    from synergy_api.main import create_app

    s = make_settings(tmp_path, auth="required")
    migrate.upgrade(s.database_url)
    with session_scope(s.database_url) as db:
        key = keys.create_key(db, ["submit", "read"])[1]
    try:
        with TestClient(create_app(s)) as c:
            r = c.post("/jobs", content=b"kind=train", headers={"Authorization": f"Bearer {key}", "Content-Type": "text/plain"})
            assert r.status_code == 415
            r = c.post("/jobs", json=SMOKE, headers={"Authorization": f"Bearer {key}", "Content-Type": "application/json; charset=utf-8"})
            assert r.status_code == 202
    finally:
        dispose_all()


def _gate(settings: Settings) -> tuple[Any, list[str]]:
    from synergy_api.middleware import RequestGate
    from synergy_store.db import get_engine

    reached: list[str] = []

    async def app(scope: dict[str, Any], receive: Any, send: Any) -> None:
        reached.append(scope["path"])

    return RequestGate(app, settings, get_engine(settings.database_url)), reached


def _call(gate: Any, headers: list[tuple[bytes, bytes]]) -> tuple[int, bool]:
    """(status, whether receive() was called) for a POST /jobs through the gate alone."""
    sent: list[dict[str, Any]] = []
    read: list[bool] = []

    async def receive() -> dict[str, Any]:
        read.append(True)
        return {"type": "http.request", "body": b"{}", "more_body": False}

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    scope = {"type": "http", "method": "POST", "path": "/jobs", "headers": headers, "query_string": b""}
    asyncio.run(gate(scope, receive, send))
    return (sent[0]["status"] if sent else 0), bool(read)


def test_auth_runs_before_the_body_is_read(tmp_path: Path) -> None:
    s = make_settings(tmp_path, auth="required")
    migrate.upgrade(s.database_url)
    with session_scope(s.database_url) as db:
        reader, submitter = keys.create_key(db, ["read"])[1], keys.create_key(db, ["submit"])[1]
    try:
        gate, reached = _gate(s)
        chunked = [(b"content-type", b"application/json"), (b"transfer-encoding", b"chunked")]
        assert _call(gate, chunked) == (401, False)
        assert _call(gate, [*chunked, (b"authorization", b"Bearer syn_00000000_nope")]) == (401, False)
        assert _call(gate, [*chunked, (b"authorization", f"Bearer {reader}".encode())]) == (403, False)
        assert reached == []
        assert _call(gate, [*chunked, (b"authorization", f"Bearer {submitter}".encode())]) == (0, False)
        assert reached == ["/jobs"]  # handed on; the app, not the gate, reads the body
    finally:
        dispose_all()


# --- a real server ------------------------------------------------------------------------


@contextmanager
def _uvicorn(tmp_path: Path, host: str, env: dict[str, str]) -> Iterator[tuple[subprocess.Popen[bytes], int]]:
    port = free_port()
    base = {k: v for k, v in os.environ.items() if not k.startswith("SYNERGY_")}
    base |= {"SYNERGY_DATA_DIR": str(tmp_path), "SYNERGY_BROKER_URL": "memory://", **env}
    log = tmp_path / "uvicorn.log"
    cmd = [sys.executable, "-m", "uvicorn", "--factory", "synergy_api.main:create_app", "--host", host, "--port", str(port), "--no-access-log"]
    proc = subprocess.Popen(cmd, env=base, cwd=ROOT, stdout=log.open("wb"), stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=2)
                break
            except httpx.HTTPError:
                assert proc.poll() is None, log.read_text()
                time.sleep(0.2)
        yield proc, port
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def _peak_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmHWM")


def _post_chunked(port: int, total: int, key: str | None) -> tuple[int, int]:
    """POST /jobs with a chunked JSON body of ``total`` bytes, made chunk by chunk (never
    held whole). Stops sending once the server answers. Returns (status, bytes sent)."""
    head = [b"POST /jobs HTTP/1.1", f"Host: 127.0.0.1:{port}".encode(), b"Content-Type: application/json", b"Transfer-Encoding: chunked"]
    if key:
        head.append(f"Authorization: Bearer {key}".encode())
    chunk = b"[" + b"0," * (MB // 2 - 1) + b"0"
    frame = f"{len(chunk):x}\r\n".encode() + chunk + b"\r\n"
    sent, deadline = 0, time.monotonic() + ANSWER_WITHIN_S
    with socket.create_connection(("127.0.0.1", port), timeout=ANSWER_WITHIN_S) as sock:
        sock.sendall(b"\r\n".join(head) + b"\r\n\r\n")
        sock.setblocking(False)
        answer = b""
        while sent < total and b"\r\n" not in answer:
            assert time.monotonic() < deadline, f"no answer after {sent / MB:.0f} MB in {ANSWER_WITHIN_S} s"
            try:
                answer += sock.recv(4096)
                continue
            except BlockingIOError:
                pass
            except ConnectionError:
                break
            try:
                sock.send(frame)
                sent += len(chunk)
            except BlockingIOError:
                time.sleep(0.001)
            except ConnectionError:
                break
        sock.setblocking(True)
        while b"\r\n" not in answer:
            more = sock.recv(4096)
            if not more:
                break
            answer += more
    return int(answer.split(b" ", 2)[1]), sent


@pytest.mark.slow
def test_a_chunked_600_mb_body_gets_401_or_413_and_the_api_memory_stays_flat(tmp_path: Path) -> None:
    s = Settings(data_dir=tmp_path, broker_url="memory://", auth="required")
    migrate.upgrade(s.database_url)
    with session_scope(s.database_url) as db:
        key = keys.create_key(db, ["submit", "read"])[1]
    dispose_all()
    with _uvicorn(tmp_path, "127.0.0.1", {"SYNERGY_AUTH": "required"}) as (proc, port):
        assert _post_chunked(port, 2 * MB, None)[0] == 401  # warm up: imports, first requests
        assert _post_chunked(port, 2 * MB, key)[0] == 413
        before = _peak_rss_mb(proc.pid)
        status, sent = _post_chunked(port, 600 * MB, None)
        assert status in (401, 413)
        status_keyed, sent_keyed = _post_chunked(port, 600 * MB, key)
        assert status_keyed == 413
        growth = _peak_rss_mb(proc.pid) - before
        assert growth < 40, f"peak RSS grew by {growth:.0f} MB"
        assert sent < 600 * MB and sent_keyed < 600 * MB  # answered before the body was all sent


@pytest.mark.slow
def test_uvicorn_factory_on_all_interfaces_does_not_serve_open(tmp_path: Path) -> None:
    with _uvicorn(tmp_path, "0.0.0.0", {}) as (_, port):  # the embedded default: keys off by the settings
        base = f"http://127.0.0.1:{port}"
        r = httpx.get(f"{base}/jobs")
        assert r.status_code == 403 and "SYNERGY_AUTH=required" in r.json()["message"], r.text
        assert httpx.post(f"{base}/jobs", json=SMOKE).status_code == 403
        assert httpx.get(f"{base}/healthz").status_code == 200
    migrate.upgrade(Settings(data_dir=tmp_path / "lo").database_url)
    dispose_all()
    with _uvicorn(tmp_path / "lo", "127.0.0.1", {}) as (_, port):
        assert httpx.get(f"http://127.0.0.1:{port}/jobs").status_code == 200
