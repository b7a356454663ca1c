"""``pip install ./clients/python`` in a bare venv pulls none of the server's weight, and
``import synergy_client`` loads none of it. The venv is kept in clients/python/.test-venv
(ignored by git) and rebuilt when the client's pyproject.toml changes; the client itself
is reinstalled from the working tree on every run."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CLIENT = ROOT / "clients" / "python"
VENV = CLIENT / ".test-venv"
HEAVY = ("torch", "mujoco", "fastapi", "celery", "sqlalchemy")
pytestmark = pytest.mark.slow
BARE_ENV = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}


def bare_venv() -> Path:
    python = VENV / "bin" / "python"
    stamp = VENV / ".built-from"
    want = hashlib.sha256((CLIENT / "pyproject.toml").read_bytes()).hexdigest()
    if not (python.exists() and stamp.exists() and stamp.read_text() == want):
        shutil.rmtree(VENV, ignore_errors=True)
        subprocess.run([shutil.which("python3") or sys.executable, "-m", "venv", str(VENV)], check=True, env=BARE_ENV)
        subprocess.run([str(python), "-m", "pip", "install", "--quiet", str(CLIENT)], check=True, env=BARE_ENV)
        stamp.write_text(want)  # last: an interrupted build is rebuilt next time
    else:
        subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--force-reinstall", str(CLIENT)], check=True, env=BARE_ENV)
    return python


def test_the_client_installs_and_imports_without_the_server() -> None:
    python = bare_venv()
    probe = (
        "import json, sys, importlib.metadata as md; import synergy_client; "
        "print(json.dumps({'modules': sorted(sys.modules), 'dists': sorted(d.metadata['Name'].lower() for d in md.distributions()),"
        " 'file': synergy_client.__file__}))"
    )
    out = json.loads(subprocess.run([str(python), "-c", probe], check=True, capture_output=True, text=True, cwd="/", env=BARE_ENV).stdout)
    loaded = {m.split(".")[0] for m in out["modules"]}
    assert loaded.isdisjoint(HEAVY), loaded & set(HEAVY)
    assert set(out["dists"]).isdisjoint(HEAVY) and {"synergy-client", "httpx", "pydantic", "numpy"} <= set(out["dists"])
    assert str(VENV) in out["file"]  # the installed copy, not the working tree
    cli = subprocess.run([str(VENV / "bin" / "synergy-client"), "jobs", "--help"], capture_output=True, text=True, env=BARE_ENV)
    assert cli.returncode == 0 and "download" in cli.stdout
