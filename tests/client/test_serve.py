"""The client and ``synergy jobs`` against ``synergy serve`` on the embedded default, over
a real socket: the README's Python example as written (only the port differs), then the
command line on the jobs it made."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parents[2]
PORTS = range(18300, 18400)
pytestmark = pytest.mark.slow


def free_port() -> int:
    for port in PORTS:
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
            return port
    raise RuntimeError(f"no free port in {PORTS}")


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    data = tmp_path_factory.mktemp("serve")
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("SYNERGY_")} | {"SYNERGY_DATA_DIR": str(data), "SYNERGY_PORT": str(port)}
    log = data / "serve.log"
    proc = subprocess.Popen([sys.executable, "-m", "synergy_cli", "serve"], env=env, cwd=ROOT, stdout=log.open("wb"),
                            stderr=subprocess.STDOUT, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{base}/readyz", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.3)
        else:
            raise AssertionError(log.read_text())
        yield base
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=60)


def readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    blocks = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "synergy_client" in b]
    assert len(blocks) == 1, "the README has one Python example of the client"
    return blocks[0]


def synergy(base: str, *args: str) -> subprocess.CompletedProcess[str]:
    env = os.environ | {"SYNERGY_URL": base}
    return subprocess.run([sys.executable, "-m", "synergy_cli", *args], env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)


def test_readme_example_and_the_jobs_command(served: str, tmp_path: Path) -> None:
    code = readme_example()
    assert "http://127.0.0.1:8000" in code
    run = subprocess.run([sys.executable, "-c", code.replace("http://127.0.0.1:8000", served)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert "(1400, 5) (5, 8)" in run.stdout

    listed = synergy(served, "jobs", "ls", "--kind", "extract")
    assert listed.returncode == 0 and len(listed.stdout.splitlines()) == 1 and "succeeded" in listed.stdout
    extract_id = listed.stdout.split()[0]
    got = json.loads(synergy(served, "jobs", "get", extract_id).stdout)
    synergy_set = next(o["id"] for o in got["outputs"] if o["type"] == "synergy_set")
    assert got["status"] == "succeeded"

    sub = synergy(served, "jobs", "submit", "train", "--params", '{"shipped": true, "task": {"target_set": "sagittal"}}')
    assert sub.returncode == 0, sub.stderr
    job_id = sub.stdout.strip()
    waited = synergy(served, "jobs", "wait", job_id)
    assert waited.returncode == 0 and f"{job_id} succeeded" in waited.stdout and "100.0%" in waited.stderr
    out = tmp_path / "dl"
    dl = synergy(served, "jobs", "download", extract_id, "--out", str(out))
    assert dl.returncode == 0, dl.stderr
    names = {p.name for p in out.iterdir()}
    assert "job.json" in names and any(n.endswith("-W5.npy") for n in names) and any(n.startswith("synergy_set-") and n.endswith(".json") for n in names)
    pol = synergy(served, "jobs", "download", job_id, "--out", str(tmp_path / "pol"))
    assert pol.returncode == 0 and any(p.suffix == ".zip" for p in (tmp_path / "pol").iterdir())

    bad = synergy(served, "jobs", "submit", "train", "--params", '{"total_steps": 1000000000000}')
    assert bad.returncode == 2 and "body.train.params.total_steps" in bad.stderr
    long = synergy(served, "jobs", "submit", "generalize", "--params",
                   json.dumps({"repertories": [{"source": synergy_set, "n_synergies": 2}], "cma": {"generations": 400}})).stdout.strip()
    cancelled = synergy(served, "jobs", "cancel", long)
    assert cancelled.returncode == 0 and long in cancelled.stdout
    after = synergy(served, "jobs", "wait", long)
    assert after.returncode == 1 and "cancelled" in after.stderr
    assert long in synergy(served, "jobs", "ls", "--status", "cancelled").stdout
