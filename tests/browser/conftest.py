"""Browser tests: the dashboard in a real headless Chromium (Debian's `chromium`, driven
by Playwright through ``executable_path``; no browser is ever downloaded), against the
real app served by uvicorn on a loopback port, a SQLite store and a Celery worker thread
on the in-memory broker. Without chromium or playwright the tests skip, except under CI
(``CI`` set), where they fail: CI installs both."""

from __future__ import annotations

import os
import shutil
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest

from synergy_store import migrate
from synergy_store.db import dispose_all
from synergy_store.settings import Settings

CHROMIUM = os.environ.get("SYNERGY_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
FINISHED = ("succeeded", "failed", "cancelled")
# A small real experiment: PPO, NMF, CMA-ES and the maps at the smallest budgets.
TINY = {"kind": "experiment", "params": {"preset": "smoke", "train_steps": 2000, "generations": 3, "seed": 0}}


def _unavailable(reason: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"browser tests cannot run under CI: {reason}")
    pytest.skip(reason)


# Module scope, not session: Playwright's sync API runs an event loop in this thread while
# it is open, and tests after these that call asyncio.run() would find it running.
@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("the playwright package is not installed (pip install -e '.[test]')")
    if CHROMIUM is None:
        _unavailable("no chromium on PATH (apt-get install chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


@contextmanager
def serve(settings: Settings, celery: Any) -> Iterator[str]:
    """The app under uvicorn in a thread, on a free loopback port; yields its base URL."""
    import uvicorn

    from synergy_api.main import create_app

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    server = uvicorn.Server(uvicorn.Config(create_app(settings, celery=celery), log_level="warning", lifespan="off"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started and time.monotonic() < deadline:
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{sock.getsockname()[1]}"
    finally:
        server.should_exit = True
        thread.join(10)
        sock.close()


@contextmanager
def service(tmp: Path, **settings_kw: Any) -> Iterator[tuple[str, Settings]]:
    """A store, a worker thread and the API; yields (base URL, settings)."""
    from celery.contrib.testing.worker import start_worker

    from synergy_worker import app as worker

    settings = Settings(data_dir=tmp, broker_url="memory://", heartbeat_seconds=0.2, lease_seconds=30.0, **settings_kw)
    migrate.upgrade(settings.database_url)
    worker.configure(settings)
    try:
        with start_worker(worker.app, pool="solo", perform_ping_check=False, queues=["train", "compute"], shutdown_timeout=30.0):
            with serve(settings, worker.app) as base:
                yield base, settings
    finally:
        dispose_all()


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Settings]]:
    with service(tmp_path_factory.mktemp("dashboard")) as s:
        yield s


def wait_job(base: str, job_id: str, timeout: float = 900.0) -> dict:
    deadline = time.monotonic() + timeout
    with httpx.Client(base_url=base, timeout=60) as c:
        while time.monotonic() < deadline:
            job = c.get(f"/jobs/{job_id}", params={"wait": 5}).json()
            if job["status"] in FINISHED:
                return job
    raise AssertionError(f"job {job_id} did not finish in {timeout} s")


@pytest.fixture(scope="module")
def experiment(site: tuple[str, Settings]) -> dict:
    """A finished tiny experiment (about two minutes on two cores)."""
    base, _ = site
    job = wait_job(base, httpx.post(f"{base}/jobs", json=TINY, timeout=30).json()["id"])
    assert job["status"] == "succeeded", job["error"]
    return job


class Watch:
    """What a page did: console errors, page errors, requests to any other origin."""

    def __init__(self, page: Any, base: str):
        self.errors: list[str] = []
        self.foreign: list[str] = []
        self.requests: list[str] = []
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(str(e)))
        page.on("request", self._request)
        self.base = base

    def _request(self, req: Any) -> None:
        self.requests.append(req.url)
        if not (req.url.startswith(self.base + "/") or req.url.startswith(("blob:" + self.base, "data:"))):
            self.foreign.append(req.url)


@pytest.fixture
def page(browser: Any) -> Iterator[Any]:
    context = browser.new_context(viewport={"width": 1280, "height": 900}, accept_downloads=True)
    p = context.new_page()
    p.set_default_timeout(20000)
    yield p
    context.close()
