"""`synergy db | worker | serve` through the core's front door."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from .test_migrations import HEAD

ROOT = Path(__file__).resolve().parents[2]


def synergy(*args: str, data: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("SYNERGY_")} | {"SYNERGY_DATA_DIR": str(data)}
    return subprocess.run([sys.executable, "-m", "synergy_cli", *args], env=env, cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_db_upgrade_prints_store_broker_and_revision(tmp_path: Path) -> None:
    r = synergy("db", "upgrade", data=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"store: sqlite:///{tmp_path}/synergy.sqlite" in r.stdout and "broker: sqla+sqlite:///" in r.stdout and f"revision: {HEAD}" in r.stdout
    r = synergy("db", "downgrade", "base", data=tmp_path)
    assert r.returncode == 0 and "revision: (empty)" in r.stdout
    assert synergy("db", "downgrade", data=tmp_path).returncode == 2


def test_help_for_every_service_command(tmp_path: Path) -> None:
    for cmd in ("serve", "worker", "db", "keys"):
        r = synergy(cmd, "--help", data=tmp_path)
        assert r.returncode == 0 and "usage: synergy" in r.stdout, (cmd, r.stderr)
    assert "--queues" in synergy("worker", "--help", data=tmp_path).stdout
    assert "--port" in synergy("serve", "--help", data=tmp_path).stdout
