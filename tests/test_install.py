"""``pip install .``, not editable, gives a working ``synergy``: the arm's MJCF, the shipped
policies and the migrations travel as package data, so the demo experiment runs and the
store migrates from a folder with no source tree in it.

The venv borrows the third-party packages of the one running the tests (a ``.pth`` line:
the project's editable finder there is not loaded), so only the project is installed."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow
BARE_ENV = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    venv = tmp_path_factory.mktemp("venv")
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, env=BARE_ENV)
    site = Path(subprocess.run([str(venv / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "borrowed.pth").write_text(sysconfig.get_path("purelib") + "\n")
    subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", str(ROOT)],
                   check=True, env=BARE_ENV, cwd=venv)
    return venv


def test_the_installed_packages_are_the_copies_in_the_venv(installed: Path) -> None:
    probe = "import json, synergy_core, synergy_cli, synergy_api; from synergy_core.arm import ASSET_PATH; " \
            "print(json.dumps([synergy_core.__file__, synergy_cli.__file__, synergy_api.__file__, str(ASSET_PATH)]))"
    files = json.loads(subprocess.run([str(installed / "bin" / "python"), "-c", probe], capture_output=True, text=True,
                                      check=True, cwd="/", env=BARE_ENV).stdout)
    assert all(f.startswith(str(installed)) for f in files), files
    assert Path(files[-1]).is_file()


def test_the_demo_runs_and_the_store_migrates_outside_the_source_tree(installed: Path, tmp_path: Path) -> None:
    synergy = str(installed / "bin" / "synergy")
    env = BARE_ENV | {"OPENBLAS_NUM_THREADS": "1", "SYNERGY_DATABASE_URL": f"sqlite:///{tmp_path / 'store.sqlite'}"}
    db = subprocess.run([synergy, "db", "upgrade"], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120)
    assert db.returncode == 0, db.stderr
    small = json.dumps({"generations": 3, "sweep_sets": ["frontal"], "arm_transfer": False})
    run = subprocess.run([synergy, "experiment", "run", "--preset", "demo", "--out", "out", "--params", small],
                         capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["preset"] == "demo" and summary["generations"] == 3
    assert {r["target_set"] for r in summary["rows"]} >= {"frontal"}
