"""The client against the real app in-process: ``httpx.ASGITransport`` (an event loop in
a thread drives it for the blocking ``Client``), the SQLite store, Celery's in-memory
broker and a worker thread (the service tests' fixtures). ``Faults`` sits in front of the
app and loses answers, refuses connections or answers 503, as a network or a proxy would."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import httpx
import pytest

from service.conftest import celery_app, celery_worker, celery_worker_parameters, settings  # noqa: F401  (fixtures)
from synergy_client import Client, Retry
from synergy_store.settings import Settings

BASE = "http://testserver"
FAST_RETRY = Retry(attempts=4, backoff=0.01, max_backoff=0.05)


@pytest.fixture(scope="session")
def loop() -> Iterator[asyncio.AbstractEventLoop]:
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    yield loop
    loop.call_soon_threadsafe(loop.stop)
    thread.join(5)


class SyncASGITransport(httpx.BaseTransport):
    """``httpx.ASGITransport`` for a blocking client: each request runs on ``loop``."""

    def __init__(self, app: Any, loop: asyncio.AbstractEventLoop):
        self.inner, self.loop = httpx.ASGITransport(app=app), loop

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        async def exchange() -> tuple[int, httpx.Headers, bytes]:
            response = await self.inner.handle_async_request(request)
            return response.status_code, response.headers, await response.aread()

        status, headers, body = asyncio.run_coroutine_threadsafe(exchange(), self.loop).result()
        return httpx.Response(status, headers=headers, content=body, request=request)


@dataclass
class Faults(httpx.BaseTransport):
    """Scripted trouble for the next matching requests, then the app; ``seen`` records
    every request that reached the app (method, path)."""

    app: httpx.BaseTransport
    plan: list[tuple[str, str, str]] = field(default_factory=list)  # (method, path prefix, what)
    seen: list[tuple[str, str]] = field(default_factory=list)
    tries: list[tuple[str, str]] = field(default_factory=list)

    def add(self, method: str, path: str, what: str, times: int = 1) -> None:
        self.plan.extend([(method, path, what)] * times)

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        key = (request.method, request.url.path)
        self.tries.append(key)
        fault = next((f for f in self.plan if f[0] == key[0] and key[1].startswith(f[1])), None)
        if fault is not None:
            self.plan.remove(fault)
            what = fault[2]
            if what == "refuse":
                raise httpx.ConnectError("connection refused", request=request)
            if what.startswith("status "):
                _, code, after = (what.split() + [""])[:3]
                headers = {"Retry-After": after} if after else {}
                return httpx.Response(int(code), headers=headers, json={"detail": "busy", "message": "try again"}, request=request)
        request.read()
        self.seen.append(key)
        response = self.app.handle_request(request)
        if fault is not None and fault[2] == "drop":  # the app did the work; its answer is lost
            raise httpx.RemoteProtocolError("server disconnected without sending a response", request=request)
        return response


@pytest.fixture
def app(settings: Settings, celery_app: Any) -> Any:  # noqa: F811
    from synergy_api.main import create_app

    # BASE's Host is "testserver": listed, since an open API answers loopback names only.
    return create_app(settings.model_copy(update={"allowed_hosts": ["testserver"]}), celery=celery_app)


@pytest.fixture
def faults(app: Any, loop: asyncio.AbstractEventLoop) -> Faults:
    return Faults(SyncASGITransport(app, loop))


@pytest.fixture
def api(faults: Faults) -> Iterator[Client]:
    with Client(BASE, transport=faults, retry=FAST_RETRY) as c:
        yield c
