"""The load bench's other side: ``synergy serve`` as it was at an earlier revision (the
service before its hardening), from that revision's own tree (``git archive``) and its own
PostgreSQL database, migrated, filled and keyed by its own code, under the same load."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import uuid
from pathlib import Path
from typing import Any

from load_client import hammer

ROOT = Path(__file__).resolve().parents[1]

# The service as it was before a change, served from its own source tree beside this one
# (``--before REV``): its own database, migrated, filled and keyed by its own code.
SEED_BEFORE = """
import json, sys
sys.path.insert(0, sys.argv[3])
from load_api import make_key, seed_jobs
from synergy_store import migrate
migrate.upgrade(sys.argv[1])
ids = seed_jobs(sys.argv[1], int(sys.argv[2]))
print(json.dumps({"ids": ids, "key": make_key(sys.argv[1])}))
"""


def tree_of(rev: str, into: Path) -> tuple[Path, str]:
    """``rev``'s files (git archive) under ``into``, and the PYTHONPATH that imports its
    packages instead of this checkout's."""
    into.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into, os.pathsep.join(str(into / d) for d in ("shared", "services/api", "services/worker", "cli"))


def run_before(args: argparse.Namespace, run: Any, data_dir: Path, env: dict[str, str]) -> dict[str, Any]:
    """The same load on ``synergy serve`` as it was at ``args.before``, in the same run."""
    from load_api import free_port, wait_http
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    tree, path = tree_of(args.before, data_dir / "before")
    name = f"synergy_bench_before_{uuid.uuid4().hex[:8]}"
    admin = create_engine(args.pg, isolation_level="AUTOCOMMIT")
    with admin.connect() as c:
        c.execute(text(f'CREATE DATABASE "{name}"'))
    url = make_url(args.pg).set(database=name).render_as_string(hide_password=False)
    port = free_port()
    old_env = {**env, "PYTHONPATH": path, "SYNERGY_DATABASE_URL": url, "SYNERGY_PORT": str(port), "SYNERGY_DATA_DIR": str(data_dir / "before-data")}
    proc = None
    try:
        seeded = json.loads(
            subprocess.run([sys.executable, "-c", SEED_BEFORE, url, str(args.jobs), str(ROOT / "bench")], env=old_env, cwd=tree, check=True, capture_output=True, text=True).stdout.splitlines()[-1]
        )
        log = (data_dir / "before.log").open("wb")
        proc = subprocess.Popen(
            [sys.executable, "-m", args.before_serve, "serve", "--no-worker", "--loglevel", "warning", "--workers", str(args.api_workers)],
            env=old_env,
            cwd=tree,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        wait_http(f"http://127.0.0.1:{port}/healthz", 60)
        headers = {"Authorization": f"Bearer {seeded['key']}"}
        return run(hammer(f"http://127.0.0.1:{port}", seeded["ids"], seeded["ids"][0], args.rate, args.duration, args.inflight, headers))
    finally:
        if proc is not None:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=20)
        with admin.connect() as c:
            c.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()
