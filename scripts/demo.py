"""`make demo`: the whole product on the embedded default, as a user meets it.

Starts `synergy serve` (API + worker, SQLite store, SQLite-backed broker) on a free local
port, submits an experiment over HTTP, follows its progress, prints the table-3 rows read
back from the API and saves the figures it serves. Stops the server at the end. The default
preset, demo, starts from the policies shipped in assets/policies and searches the paper's
cells of the two new planes (500 CMA-ES generations, one repeat); smoke trains tiny
policies from scratch instead.

    python scripts/demo.py [--preset demo] [--data-dir runs/demo] [--keep-serving]
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
from tqdm import tqdm

from synergy_core.cli import print_table

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(port: int, data_dir: Path, log) -> subprocess.Popen:
    env = os.environ | {"SYNERGY_DATA_DIR": str(data_dir)}
    for key in ("SYNERGY_DATABASE_URL", "SYNERGY_BROKER_URL"):  # the demo is the embedded default
        env.pop(key, None)
    cmd = [sys.executable, "-m", "synergy_core.cli", "serve", "--host", "127.0.0.1", "--port", str(port)]
    return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def wait_ready(client: httpx.Client, server: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise SystemExit(f"synergy serve exited with {server.returncode}; see the log")
        try:
            if client.get("/readyz").status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.5)
    raise SystemExit("synergy serve did not become ready in time")


def follow(client: httpx.Client, job_id: str) -> dict:
    shown = None
    with tqdm(total=1000, desc="experiment", bar_format="{l_bar}{bar}| {elapsed} {postfix}") as bar:
        while True:
            job = client.get(f"/jobs/{job_id}", params={"wait": 5}).raise_for_status().json()
            if (job["progress"], job["message"]) != shown:  # redraw only on news
                shown = (job["progress"], job["message"])
                bar.n = int(1000 * job["progress"])
                bar.set_postfix_str(job["message"][:60])
            if job["status"] in ("succeeded", "failed", "cancelled"):
                return job


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", default="demo", choices=["demo", "smoke", "fast", "paper"])
    parser.add_argument("--data-dir", type=Path, default=ROOT / "runs" / "demo")
    parser.add_argument("--keep-serving", action="store_true", help="leave the server running at the end")
    args = parser.parse_args()
    args.data_dir.mkdir(parents=True, exist_ok=True)
    port = free_port()
    log_path = args.data_dir / "serve.log"
    with open(log_path, "ab") as log:
        server = start_server(port, args.data_dir, log)
    base = f"http://127.0.0.1:{port}"
    print(f"synergy serve on {base} (log: {log_path}, store and broker under {args.data_dir})")
    try:
        with httpx.Client(base_url=base, timeout=30) as client:
            wait_ready(client, server)
            t0 = time.monotonic()
            resp = client.post("/jobs", json={"kind": "experiment", "params": {"preset": args.preset}}).raise_for_status()
            job = resp.json()
            print(f"POST /jobs -> {resp.status_code}, Location: {resp.headers['location']}")
            job = follow(client, job["id"])
            if job["status"] != "succeeded":
                print(f"experiment {job['status']}: {job.get('error')}", file=sys.stderr)
                return 1
            exp = next(o for o in job["outputs"] if o["type"] == "experiment")
            result = client.get(exp["url"]).raise_for_status().json()
            print(f"\nTable 3 from GET {exp['url']} ({time.monotonic() - t0:.0f} s):\n")
            print_table(result["rows"])
            figures_dir = args.data_dir / "figures" / str(exp["id"])
            figures_dir.mkdir(parents=True, exist_ok=True)
            for fig in result.get("figures", []):
                (figures_dir / f"{fig['name']}.png").write_bytes(client.get(fig["url"]).raise_for_status().content)
            print(f"\nfigures: {figures_dir} ({len(result.get('figures', []))} PNG), also at {base}{exp['url']}/figures")
            print(f"API docs: {base}/docs")
        if args.keep_serving:
            print("serving until Ctrl-C")
            server.wait()
        return 0
    finally:
        if server.poll() is None:
            os.killpg(server.pid, signal.SIGTERM)
            try:
                server.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, signal.SIGKILL)


if __name__ == "__main__":
    sys.exit(main())
