"""The dashboard's numbers, measured in a real headless Chromium against `synergy serve`
on the embedded default (SQLite store, SQLite broker, a worker process):

    .venv/bin/python bench/dashboard.py [--minutes 10] [--port 18200] [--worker-nice 19] | tee bench/results/dashboard.txt

1. The JavaScript the jobs list loads: the bytes of every script it fetches.
2. Seconds from a job's row changing in the store to the change on screen: on the list
   page (polled every second with If-None-Match) and on the job page (long-poll), over
   20 changes each.
3. A soak: the experiment's page left open on a running demo experiment (the shipped
   policies, 500 CMA-ES generations per cell) for --minutes: the API process's resident
   memory and the TCP connections from the browser to the API, sampled every 5 s, while
   the experiment runs and after it has finished. With --worker-nice N the worker is a
   process of its own at that niceness (``serve --no-worker`` beside it), so other work on
   the machine slows the experiment and not the API: an hour's soak then watches an
   experiment that is still running at its end.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
from playwright.sync_api import sync_playwright

from synergy_store import jobs
from synergy_store.db import session_scope
from synergy_store.settings import Settings

CHROMIUM = os.environ.get("SYNERGY_CHROMIUM") or shutil.which("chromium")
CHANGES = 20


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def connections(port: int) -> int:
    """Established TCP connections to the API's port, counted at the client's end."""
    out = subprocess.run(["ss", "-Htn", "state", "established", f"( dport = :{port} )"], capture_output=True, text=True, check=True).stdout
    return len([line for line in out.splitlines() if line.strip()])


def start(port: int, data: Path, worker_nice: int | None) -> list[subprocess.Popen]:
    """The server, and with ``worker_nice`` a worker process of its own beside it."""
    env = os.environ | {"SYNERGY_DATA_DIR": str(data)}
    for key in ("SYNERGY_DATABASE_URL", "SYNERGY_BROKER_URL"):
        env.pop(key, None)
    cmd = [sys.executable, "-m", "synergy_cli", "serve", "--host", "127.0.0.1", "--port", str(port)]
    if worker_nice is not None:
        cmd.append("--no-worker")
    server = subprocess.Popen(cmd, env=env, stdout=open(data / "serve.log", "ab"), stderr=subprocess.STDOUT, start_new_session=True)
    for _ in range(240):
        try:
            if httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=2).status_code == 200:
                if worker_nice is None:
                    return [server]
                worker = subprocess.Popen(  # once the store is migrated
                    ["nice", "-n", str(worker_nice), sys.executable, "-m", "synergy_cli", "worker", "--concurrency", "1"],
                    env=env,
                    stdout=open(data / "worker.log", "ab"),
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                )
                return [server, worker]
        except httpx.TransportError:
            time.sleep(0.5)
    raise SystemExit("synergy serve did not become ready")


def script_bytes(page, base: str) -> tuple[int, list[str]]:
    responses: list = []
    page.on("response", lambda r: responses.append(r) if r.request.resource_type == "script" else None)
    page.goto(f"{base}/ui/")
    page.wait_for_load_state("networkidle")
    sizes = [(r.url.removeprefix(base), len(r.body())) for r in responses]
    page.close()
    return sum(n for _, n in sizes), [f"{u} {n} B" for u, n in sizes]


def latencies(page, settings: Settings, base: str) -> dict[str, list[float]]:
    with session_scope(settings.database_url) as s:
        job = jobs.create_job(s, "train", {})
        jobs.claim(s, job.id, "bench", 3600)
    out: dict[str, list[float]] = {}
    for name, path, selector in (("list", "/ui/?status=running", f'tr.job[data-job-id="{job.id}"] progress'), ("job page", f"/ui/jobs/{job.id}", "#progress")):
        page.goto(base + path)
        page.wait_for_selector(selector)
        out[name] = []
        for i in range(1, CHANGES + 1):
            value = i / (CHANGES + 1)
            time.sleep(0.37 * (i % 3))  # changes land at different points of the poll cycle
            with session_scope(settings.database_url) as s:
                jobs.heartbeat(s, job.id, "bench", 3600, progress=value, message=f"change {i}")
            t0 = time.monotonic()
            page.wait_for_function(f"() => Math.abs(document.querySelector('{selector}').value - {value}) < 1e-9", timeout=10000, polling=20)
            out[name].append(time.monotonic() - t0)
    with session_scope(settings.database_url) as s:
        jobs.finish(s, job.id, "bench", "succeeded")
    page.close()
    return out


def soak(page, server: subprocess.Popen, port: int, base: str, minutes: float) -> None:
    job = httpx.post(f"{base}/jobs", json={"kind": "experiment", "params": {"preset": "demo"}}, timeout=30).json()
    page.goto(f"{base}/ui/jobs/{job['id']}")
    print(f"\nsoak: {base}/ui/jobs/{job['id']} open for {minutes} min (demo experiment)")
    print("   t_s  status     api_rss_MiB  browser_conns")
    samples: list[tuple[float, str, float, int]] = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < minutes * 60:
        page.wait_for_timeout(5000)  # the page keeps running its own polling meanwhile
        status = page.locator("#job").get_attribute("data-status") or "?"
        sample = (time.monotonic() - t0, status, rss_kib(server.pid) / 1024, connections(port))
        samples.append(sample)
        if len(samples) % 6 == 1 or len(samples) <= 3:
            print(f"{sample[0]:6.0f}  {sample[1]:<10} {sample[2]:11.1f}  {sample[3]:13d}")
    for phase in ("queued", "running", "finished"):
        rows = [s for s in samples if (s[1] if s[1] in ("queued", "running") else "finished") == phase]
        if rows:
            rss = [r[2] for r in rows]
            print(
                f"{phase}: {len(rows)} samples over {rows[-1][0] - rows[0][0]:.0f} s; API RSS first {rss[0]:.1f} MiB, last {rss[-1]:.1f}, max {max(rss):.1f}; "
                f"browser connections max {max(r[3] for r in rows)}, mean {statistics.mean(r[3] for r in rows):.2f}"
            )
    first_min = [s[2] for s in samples if s[0] <= 60]
    print(f"API RSS after the first minute {max(first_min):.1f} MiB, at the end {samples[-1][2]:.1f} MiB, overall max {max(s[2] for s in samples):.1f} MiB")
    settled = [s[3] for s in samples if s[0] > 30]
    print(
        f"browser connections: max {max(s[3] for s in samples)} over {len(samples)} samples, of which the first "
        f"{len(samples) - len(settled)} cover the page's load (its modules fetched in parallel); "
        f"after the first 30 s: max {max(settled)}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--port", type=int, default=18200)
    parser.add_argument("--worker-nice", type=int, default=None, help="run the worker apart, at this niceness")
    args = parser.parse_args()
    data = Path(tempfile.mkdtemp(prefix="synergy-dashboard-"))
    processes = start(args.port, data, args.worker_nice)
    server = processes[0]
    base = f"http://127.0.0.1:{args.port}"
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
            page = browser.new_page()
            total, files = script_bytes(page, base)
            print(f"jobs list JavaScript: {total} B = {total / 1024:.1f} KiB ({len(files)} scripts)")
            for f in files:
                print(f"  {f}")
            for name, xs in latencies(browser.new_page(), Settings(data_dir=data), base).items():
                xs = sorted(xs)
                print(f"update on screen after the row changed, {name}: median {statistics.median(xs):.3f} s, max {xs[-1]:.3f} s ({len(xs)} changes)")
            soak(browser.new_page(), server, args.port, base, args.minutes)
            browser.close()
    finally:
        for proc in processes:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:  # a niced worker busy in a step: stop it
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(30)


if __name__ == "__main__":
    main()
