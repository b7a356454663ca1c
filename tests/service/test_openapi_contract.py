"""The OpenAPI tells the truth: schemathesis with every check, in every phase (examples,
coverage, fuzzing, and stateful runs that follow the OpenAPI links from POST /jobs and
GET /jobs/{id} into the results), against `synergy serve --no-worker` as a user runs it,
with keys off and with keys required (with a key and without one). The store holds real
finished jobs of every output type (shipped policies, rollouts, NMF, CMA-ES, a sweep and
an experiment on tiny budgets), so the results operations answer with real bodies that
schemathesis checks against their response schemas; their ids also go to the fuzzing
phases as dictionaries. Every run must end with 0 failures and 0 errors."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from synergy_api.links import OUTPUT_PATHS
from synergy_store import keys, migrate
from synergy_store.db import dispose_all, session_scope
from synergy_store.settings import Settings

from .conftest import LOCAL, make_settings, wait_for
from .test_serve import free_port

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
SCHEMATHESIS = Path(sys.executable).with_name("schemathesis")
MAX_EXAMPLES = 8
# Shipped policies, tiny budgets: outputs of every type in about a minute on 2 cores.
EXPERIMENT = {"preset": "smoke", "shipped_policies": True, "generations": 2, "repeats": 1, "grid_max": 1,
              "arm_transfer": False, "sweep_sets": ["frontal"]}
SEGMENTS = {kind: path.split("/")[1] for kind, (path, _) in OUTPUT_PATHS.items()}  # output type -> url segment
PATH_PARAMS = {path.split("/")[1]: param for path, param in OUTPUT_PATHS.values()}


@dataclass
class Store:
    data_dir: Path
    jobs: list[str] = field(default_factory=list)
    outputs: dict[str, list[str]] = field(default_factory=dict)  # url segment -> ids
    figures: set[str] = field(default_factory=set)


def _finish(client: TestClient, body: dict[str, Any]) -> dict[str, Any]:
    r = client.post("/jobs", json=body)
    assert r.status_code == 202, r.text
    job = wait_for(client, r.json()["id"], timeout=900)
    assert job["status"] == "succeeded", (job["status"], job["error"])
    return job


def _collect(client: TestClient, store: Store) -> None:
    page: dict[str, Any] = {"next_cursor": None}
    while True:
        params = {"limit": 200, **({"cursor": page["next_cursor"]} if page["next_cursor"] else {})}
        page = client.get("/jobs", params=params).json()
        for item in page["items"]:
            store.jobs.append(item["id"])
            for out in client.get(item["url"]).json()["outputs"]:
                store.outputs.setdefault(SEGMENTS[out["type"]], []).append(str(out["id"]))
        if not page["next_cursor"]:
            break
    for segment, ids in store.outputs.items():
        for rid in ids:
            store.figures |= {f["name"] for f in client.get(f"/{segment}/{rid}/figures").json()}


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Store]:
    from celery.contrib.testing.worker import start_worker

    from synergy_api.main import create_app
    from synergy_worker import app as worker

    settings = make_settings(tmp_path_factory.mktemp("contract"))
    migrate.upgrade(settings.database_url)
    worker.configure(settings)
    found = Store(settings.data_dir)
    with start_worker(worker.app, pool="solo", perform_ping_check=False, queues=["train", "compute"], shutdown_timeout=120.0), \
            TestClient(create_app(settings, celery=worker.app), base_url=LOCAL) as client:
        _finish(client, {"kind": "experiment", "params": EXPERIMENT})  # its children make every other type
        _collect(client, found)
    dispose_all()
    assert set(found.outputs) == set(SEGMENTS.values()), found.outputs
    yield found


@pytest.fixture(scope="module")
def key(store: Store) -> str:
    with session_scope(Settings(data_dir=store.data_dir).database_url) as s:
        _, made = keys.create_key(s, ["admin"], name="contract")
    dispose_all()
    return made


def _config(store: Store, out: Path) -> Path:
    """The repository's schemathesis.toml plus the real ids, drawn half the time."""
    lines = [(ROOT / "schemathesis.toml").read_text(), ""]

    def dictionary(name: str, values: list[str] | set[str]) -> None:
        quoted = ", ".join(f'"{v}"' for v in sorted(values))
        lines.insert(1, f"[dictionaries.{name}]\nvalues = [{quoted}]\n")

    bindings = {"path.job_id": "jobs", "query.cursor": "jobs", "path.rid": "results", "path.name": "figures"}
    dictionary("jobs", store.jobs)
    dictionary("results", [rid for ids in store.outputs.values() for rid in ids])
    dictionary("figures", store.figures)
    for segment, ids in store.outputs.items():
        dictionary(segment, ids)
        bindings[f"path.{PATH_PARAMS[segment]}"] = segment
    params = "[parameters]\n" + "".join(f'"{k}" = {{ dictionary = "{v}", probability = 0.5 }}\n' for k, v in bindings.items())
    lines.insert(1, params)
    path = out / "schemathesis.toml"
    path.write_text("\n".join(lines))
    return path


class Server:
    def __init__(self, store: Store, auth: str, log: Path):
        self.port, self.log = free_port(), log
        env = {k: v for k, v in os.environ.items() if not k.startswith("SYNERGY_")}
        # Admission limits refuse schema-valid requests by price, which no schema can say
        # (test_admission covers them): set beyond any request the bounds allow.
        env |= {"SYNERGY_DATA_DIR": str(store.data_dir), "SYNERGY_AUTH": auth, "SYNERGY_MAX_WAIT_SECONDS": "1",
                "SYNERGY_MAX_JOB_COST": str(10**16), "SYNERGY_MAX_JOB_MEMORY": str(2**50)}
        self.proc = subprocess.Popen([sys.executable, "-m", "synergy_cli", "serve", "--no-worker", "--port", str(self.port)],
                                     env=env, cwd=ROOT, stdout=log.open("wb"), stderr=subprocess.STDOUT, start_new_session=True)
        self.url = f"http://127.0.0.1:{self.port}"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{self.url}/healthz", timeout=2).status_code == 200:
                    return
            except httpx.HTTPError:
                time.sleep(0.3)
        self.stop()
        raise AssertionError(f"synergy serve did not answer:\n{log.read_text()[-2000:]}")

    def stop(self) -> None:
        os.killpg(self.proc.pid, signal.SIGTERM)
        self.proc.wait(timeout=30)


def _schemathesis(server: Server, config: Path, *extra: str) -> subprocess.Popen[str]:
    cmd = [str(SCHEMATHESIS), "--config-file", str(config), "run", f"{server.url}/openapi.json", "--checks", "all",
           "--max-examples", str(MAX_EXAMPLES), "--no-color", *extra]
    return subprocess.Popen(cmd, cwd=config.parent, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _passed(run: subprocess.Popen[str]) -> tuple[bool, str]:
    """0 failures and 0 errors: schemathesis's exit status and its summary line."""
    out, _ = run.communicate(timeout=600)
    summary = out.strip().splitlines()[-1]
    return run.returncode == 0 and not re.search(r"\d+ (failure|error)", summary), out[-6000:]


def _reached_with_real_ids(log: Path, store: Store) -> set[str]:
    """The results paths the server answered 200 for a real id (from its access log)."""
    lines = [line for line in log.read_text().splitlines() if '" 200' in line]
    return {segment for segment, ids in store.outputs.items() if any(f"GET /{segment}/{rid}" in line for rid in ids for line in lines)}


def _assert_declares_auth(spec: dict[str, Any], required: bool) -> None:
    assert ("securitySchemes" in spec.get("components", {})) == required
    if required:
        assert list(spec["components"]["securitySchemes"]) == ["HTTPBearer"]
    for path, ops in spec["paths"].items():
        guarded = required and path not in ("/healthz", "/readyz")
        for method, op in ops.items():
            assert bool(op.get("security")) == guarded and ({"401", "403"} <= set(op["responses"])) == guarded, (method, path)
            assert not guarded or op["responses"]["401"]["content"]["application/json"]["schema"] == {"$ref": "#/components/schemas/ErrorBody"}
            assert not any(p["in"] == "header" and p["name"].lower() == "authorization" for p in op.get("parameters", []))


def test_the_openapi_is_true_in_both_auth_modes(store: Store, key: str, tmp_path: Path) -> None:
    """Three runs at once (their servers mostly wait on each other): keys off; keys
    required with an admin key; keys required without one (every answer a 401)."""
    config = _config(store, tmp_path)
    logs = {"open": tmp_path / "open.log", "required": tmp_path / "required.log"}
    servers = {mode: Server(store, "auto" if mode == "open" else "required", log) for mode, log in logs.items()}
    try:
        specs = {mode: httpx.get(f"{server.url}/openapi.json").json() for mode, server in servers.items()}
        runs = {
            "keys off": _schemathesis(servers["open"], config),
            "keys required, with a key": _schemathesis(servers["required"], config, "-H", f"Authorization: Bearer {key}"),
            "keys required, no key": _schemathesis(servers["required"], config),
        }
        results = {name: _passed(run) for name, run in runs.items()}
    finally:
        for server in servers.values():
            server.stop()
    for name, (ok, out) in results.items():
        assert ok, f"{name}:\n{out}"
    _assert_declares_auth(specs["open"], required=False)
    _assert_declares_auth(specs["required"], required=True)
    for log in logs.values():
        assert _reached_with_real_ids(log, store) == set(SEGMENTS.values())
