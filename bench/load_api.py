"""Load benchmark (not a test): `GET /jobs/{id}` at a fixed rate against a real API.

Starts, on this machine and loopback only:
  * a fresh PostgreSQL database (``--pg``, created and dropped here) holding ``--jobs`` jobs,
    or a SQLite store with ``--store sqlite``;
  * ``synergy worker --queues train`` (Redis ``--redis``) running a long training job, so
    the API shares the CPUs with real work;
  * ``synergy serve --no-worker --workers N`` (``--api-workers``) on a free port;
then holds ``--rate`` requests/s for ``--duration`` s from a bounded async client
(one request scheduled every 1/rate s, at most ``--inflight`` outstanding on as many
keep-alive connections, timeouts 5 s; a plain asyncio HTTP/1.1 client, see ``Conn``)
and prints one JSON report (also written to ``--out``). The same load then runs through
FastAPI's own route (``?wait=0``: no fast path), against the service as it was at
``--before`` (before its hardening: its own source tree from git and its own database,
filled the same way; ``load_before.py``) and against ``baseline_app.py``, a bare ASGI app answering a constant
JSON under the same server settings and client. The report gives our p50 and p99 as
ratios to both (target: p99 at most 1.5 x the service's before the hardening; the bare
app is the floor the server, client and machine set).

Latency is measured from the moment a request was sent, and also from the moment it was
*scheduled* (``from_schedule``: counts the client's own lag, so a stalled server cannot
hide behind a stalled client). Every request carries a ``read`` API key, so the key check
is measured too. The report splits the CPU used among the API, PostgreSQL, the worker and
this client, and gives a sleep probe's view of the machine's own stalls (``start_probe``).

    .venv/bin/python bench/load_api.py --rate 300 --duration 25 --api-workers 2 --out bench/results/load_api.json
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Any

import httpx
from load_before import run_before  # this folder: python bench/load_api.py puts it on the path
from load_client import hammer

ROOT = Path(__file__).resolve().parents[1]
# The service before its hardening (admission control, streamed body caps, the request
# gate, bounded retries): the baseline the hardening's load target is a ratio to.
BEFORE = "7c17624"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def prepare_store(args: argparse.Namespace, data_dir: Path) -> tuple[str, Any]:
    """A migrated store with ``args.jobs`` finished-looking jobs; returns (url, cleanup)."""
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    from synergy_store import migrate

    if args.store == "sqlite":
        url = f"sqlite:///{data_dir / 'synergy.sqlite'}"
        cleanup = lambda: None  # noqa: E731
    else:
        name = f"synergy_bench_{uuid.uuid4().hex[:8]}"
        admin = create_engine(args.pg, isolation_level="AUTOCOMMIT")
        with admin.connect() as c:
            c.execute(text(f'CREATE DATABASE "{name}"'))
        url = make_url(args.pg).set(database=name).render_as_string(hide_password=False)

        def cleanup() -> None:
            from synergy_store.db import dispose_all

            dispose_all()
            with admin.connect() as c:
                c.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
            admin.dispose()

    migrate.upgrade(url)
    return url, cleanup


def seed_jobs(url: str, n: int) -> list[str]:
    from synergy_store import jobs
    from synergy_store.db import session_scope
    from synergy_store.models import utcnow

    ids = []
    with session_scope(url) as s:
        for i in range(n):
            j = jobs.create_job(s, "generalize", {"repertories": [{"source": str(uuid.uuid4()), "n_synergies": 2}], "seed": i})
            if i % 2:
                j.status, j.progress, j.message, j.finished_at = "succeeded", 1.0, "done", utcnow()
                j.metrics = {"target_error_cm": 1.5 + i % 7, "generations": 200}
            ids.append(str(j.id))
    return ids


def make_key(url: str) -> str:
    from synergy_store import keys
    from synergy_store.db import session_scope

    with session_scope(url) as s:
        return keys.create_key(s, ["read"], name="load bench")[1]


def _cpu_s(match: Any) -> float:
    """CPU seconds (user + system) of the live processes ``match(stat_fields, comm)`` picks, from /proc."""
    total, tick = 0.0, os.sysconf("SC_CLK_TCK")
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            raw = (d / "stat").read_text()
        except OSError:
            continue
        comm, rest = raw[raw.index("(") + 1 : raw.rindex(")")], raw[raw.rindex(")") + 2 :].split()
        if match(rest, comm):
            total += (int(rest[11]) + int(rest[12])) / tick
    return total


def cpu_split(api_pgid: int, worker_pgid: int | None) -> dict[str, float]:
    """Where the machine's CPU goes: the API processes, PostgreSQL, the busy worker, this client."""
    me = os.times()
    return {
        "api": _cpu_s(lambda f, c: int(f[2]) == api_pgid),
        "postgres": _cpu_s(lambda f, c: c.startswith("postgres")),
        "worker": _cpu_s(lambda f, c: worker_pgid is not None and int(f[2]) == worker_pgid),
        "client": me.user + me.system,
    }


PROBE = """
import json, sys, time
gaps, end = [], time.perf_counter() + float(sys.argv[1])
last = time.perf_counter()
while last < end:
    time.sleep(0.001)
    now = time.perf_counter()
    gaps.append(now - last)
    last = now
gaps.sort()
q = lambda p: round(gaps[min(len(gaps) - 1, int(p * len(gaps)))] * 1000, 2)
print(json.dumps({"sleeps": len(gaps), "p50_ms": q(0.5), "p99_ms": q(0.99), "p999_ms": q(0.999), "max_ms": q(1.0),
                  "over_10ms": sum(g > 0.01 for g in gaps), "over_30ms": sum(g > 0.03 for g in gaps)}))
"""


def start_probe(seconds: float) -> subprocess.Popen[str]:
    """How long a 1 ms sleep really takes on this machine meanwhile, at the highest CPU
    priority (so the other processes here cannot be what delays it): the floor under any
    tail latency measured beside it."""
    nice = ["nice", "-n", "-20"] if os.geteuid() == 0 else []
    return subprocess.Popen([*nice, sys.executable, "-c", PROBE, str(seconds)], stdout=subprocess.PIPE, text=True)


def signal_all(pids: list[int], sig: int) -> None:
    """Pause or resume the machine's other work; a process that ended meanwhile is fine."""
    for pid in pids:
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            pass


def _has(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


def wait_http(url: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if httpx.get(url, timeout=1.0).status_code == 200:
                return
        except Exception:
            pass
        time.sleep(0.2)
    raise RuntimeError(f"{url} did not answer in {timeout} s")


def ratio(a: dict[str, Any], b: dict[str, Any], q: str) -> float:
    return round(a["latency_ms"][q] / max(b["latency_ms"][q], 1e-3), 2)


def run_baseline(args: argparse.Namespace, ids: list[str], hot: str, headers: dict[str, str], run: Any, data_dir: Path) -> dict[str, Any]:
    """The same load on ``baseline_app.py``, served as ``synergy serve`` serves the API."""
    port = free_port()
    log = (data_dir / "baseline.log").open("wb")
    proc = subprocess.Popen([sys.executable, "baseline_app.py", str(port), str(args.api_workers)], cwd=ROOT / "bench", stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        wait_http(f"http://127.0.0.1:{port}/", 60)
        return run(hammer(f"http://127.0.0.1:{port}", ids, hot, args.rate, args.duration, args.inflight, headers, check_ids=False))
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rate", type=float, default=300.0)
    ap.add_argument("--duration", type=float, default=25.0)
    ap.add_argument("--jobs", type=int, default=1000, help="jobs in the store")
    ap.add_argument("--inflight", type=int, default=64, help="most outstanding requests")
    ap.add_argument("--store", choices=["postgres", "sqlite"], default="postgres")
    ap.add_argument("--pg", default=os.environ.get("SYNERGY_TEST_POSTGRES_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test"))
    ap.add_argument("--redis", default="redis://127.0.0.1:6379/12")
    ap.add_argument("--no-busy-worker", action="store_true", help="no training job running meanwhile")
    ap.add_argument("--api-workers", type=int, default=1, help="API processes (synergy serve --workers)")
    ap.add_argument("--pause", type=int, nargs="*", default=[], metavar="PID", help="on a shared machine: SIGSTOP these processes for the measured window only (SIGCONT after, always)")
    ap.add_argument("--before", default=BEFORE, metavar="REV", help="also serve the same load from the service as it was at REV (its own tree and database); '' to skip")
    ap.add_argument("--before-serve", default="synergy_api.commands", help="the module whose 'serve' command REV runs")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    assert 0 < args.rate <= 2000 and 0 < args.duration <= 120 and 0 < args.jobs <= 100_000, "bounded runs only"

    import tempfile

    data_dir = Path(tempfile.mkdtemp(prefix="synergy-bench-"))
    url, cleanup = prepare_store(args, data_dir)
    procs: list[subprocess.Popen[bytes]] = []
    port = free_port()
    env = {**os.environ, "SYNERGY_DATABASE_URL": url, "SYNERGY_BROKER_URL": args.redis, "SYNERGY_DATA_DIR": str(data_dir), "SYNERGY_HOST": "127.0.0.1", "SYNERGY_PORT": str(port)}
    try:
        ids = seed_jobs(url, args.jobs)
        headers = {"Authorization": f"Bearer {make_key(url)}"}  # keys are required on a server broker: the check is measured too
        hot = ids[0]
        if not args.no_busy_worker:
            from synergy_store import jobs
            from synergy_store.broker import make_celery, send_run
            from synergy_store.db import session_scope
            from synergy_store.settings import Settings

            with session_scope(url) as s:
                t = jobs.create_job(s, "train", {"preset": "smoke", "total_steps": 400_000, "n_envs": 4, "torch_threads": 1})
                hot = str(t.id)
            wlog = (data_dir / "worker.log").open("wb")
            procs.append(
                subprocess.Popen(
                    [sys.executable, "-m", "synergy_cli", "worker", "--queues", "train", "--loglevel", "WARNING"], env=env, cwd=ROOT, stdout=wlog, stderr=subprocess.STDOUT, start_new_session=True
                )
            )
            send_run(make_celery(Settings(database_url=url, broker_url=args.redis)), uuid.UUID(hot), "train")
        slog = (data_dir / "serve.log").open("wb")
        procs.append(
            subprocess.Popen(
                [sys.executable, "-m", "synergy_cli", "serve", "--no-worker", "--loglevel", "warning", "--workers", str(args.api_workers)],
                env=env,
                cwd=ROOT,
                stdout=slog,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        )
        base = f"http://127.0.0.1:{port}"
        wait_http(base + "/healthz", 60)
        if not args.no_busy_worker:  # measure while the worker is really training
            deadline = time.monotonic() + 90
            while time.monotonic() < deadline and httpx.get(f"{base}/jobs/{hot}", headers=headers).json().get("status") != "running":
                time.sleep(0.5)
        load_before = os.getloadavg()
        worker_pgid = procs[0].pid if not args.no_busy_worker else None
        run = asyncio.run
        if _has("uvloop"):
            import uvloop

            run = uvloop.run
        paused_at = time.monotonic()
        try:
            signal_all(args.pause, signal.SIGSTOP)
            cpu0 = cpu_split(procs[-1].pid, worker_pgid)
            probe = start_probe(args.duration)
            result = run(hammer(base, ids, hot, args.rate, args.duration, args.inflight, headers))
            cpu1 = cpu_split(procs[-1].pid, worker_pgid)
            # The same requests through FastAPI's route (a query string skips the fast path),
            # then the bare baseline under the same server settings and client.
            route = run(hammer(base, ids, hot, args.rate, args.duration, args.inflight, headers, query="?wait=0"))
            before = run_before(args, run, data_dir, env) if args.before else None
            baseline = run_baseline(args, ids, hot, headers, run, data_dir)
        finally:
            signal_all(args.pause, signal.SIGCONT)
        result["sleep_probe"] = json.loads(probe.communicate(timeout=60)[0])
        if args.pause:
            result["other_work_paused"] = {"pids": args.pause, "seconds": round(time.monotonic() - paused_at, 1)}
        done = max(result["ok"], 1)
        result["cpu_ms_per_request"] = {k: round(1000 * (cpu1[k] - cpu0[k]) / done, 3) for k in cpu0}
        result["cpu_share_of_one_core"] = {k: round((cpu1[k] - cpu0[k]) / result["elapsed_s"], 2) for k in cpu0}
        hot_status = httpx.get(f"{base}/jobs/{hot}", headers=headers).json().get("status")
        report = {
            "command": "python bench/load_api.py " + " ".join(sys.argv[1:]),
            "endpoint": "GET /jobs/{id}",
            "store": "postgresql" if args.store == "postgres" else "sqlite",
            "broker": args.redis,
            "server": f"synergy serve --no-worker --workers {args.api_workers} (uvicorn, {args.api_workers} process{'es' if args.api_workers > 1 else ''}, "
            f"{'httptools' if _has('httptools') else 'h11'} + {'uvloop' if _has('uvloop') else 'asyncio'})",
            "auth": "bearer key (scope read)",
            "jobs_in_store": args.jobs,
            "busy_worker": None if args.no_busy_worker else f"train job {hot}: {hot_status}",
            "machine": {"cpus": os.cpu_count(), "loadavg_before": [round(x, 2) for x in load_before], "loadavg_after": [round(x, 2) for x in os.getloadavg()], "python": platform.python_version()},
            **result,
            "plain_route": {"path": "GET /jobs/{id}?wait=0 (FastAPI routing, dependencies, validation)", **route},
            "baseline": {"app": "bench/baseline_app.py: bare ASGI, one constant JSON", **baseline},
            **(
                {"before": {"rev": args.before, "server": f"python -m {args.before_serve} serve --no-worker --workers {args.api_workers}, from that revision's own tree and database", **before}}
                if before
                else {}
            ),
            "ratios": {
                **({"p50_vs_before": ratio(result, before, "p50"), "p99_vs_before": ratio(result, before, "p99")} if before else {}),
                "p50_vs_baseline": ratio(result, baseline, "p50"),
                "p99_vs_baseline": ratio(result, baseline, "p99"),
                "route_p50_vs_baseline": ratio(route, baseline, "p50"),
                "route_p99_vs_baseline": ratio(route, baseline, "p99"),
                "route_p50_vs_fast": ratio(route, result, "p50"),
                "route_p99_vs_fast": ratio(route, result, "p99"),
            },
            "target": {"rate": args.rate, "errors": 0, "p99_vs_before_at_most": 1.5},
            "meets_target": result["errors"] == 0 and result["achieved_rate"] >= 0.95 * args.rate and before is not None and ratio(result, before, "p99") <= 1.5,
            "meets_target_vs_bare_baseline": result["errors"] == 0 and ratio(result, baseline, "p99") <= 1.5,
        }
        text = json.dumps(report, indent=2)
        print(text)
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(text + "\n")
        return 0
    finally:
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(timeout=20)
            except Exception:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except Exception:
                    pass
        try:
            import redis

            r = redis.Redis.from_url(args.redis)
            r.delete("train", "compute", "unacked", "unacked_index")
        except Exception:
            pass
        cleanup()
        import shutil

        shutil.rmtree(data_dir, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
