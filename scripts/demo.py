"""`make demo`: the whole product on the embedded default, as a user meets it.

Starts `synergy serve` (API + worker, SQLite store, SQLite-backed broker) on a free local
port, submits an experiment over HTTP, follows its progress, prints the table-3 rows read
back from the API and saves the figures it serves, all through the Python client
(``synergy_client``), and prints the dashboard's URL (the experiment's page: table 3 and the
error maps fill in as it runs). At the end, run from a terminal, it keeps the server and the
dashboard up until Ctrl-C and says so; otherwise (or with `--no-keep-serving`) it stops the
server and prints the one command that serves the same store on the same port again, so the
printed links answer either way. The default
preset, demo, starts from the policies shipped in assets/policies and searches the paper's
cells of the two new planes (500 CMA-ES generations, one repeat); smoke trains tiny
policies from scratch instead.

    python scripts/demo.py [--preset demo] [--data-dir runs/demo] [--keep-serving | --no-keep-serving]
"""

from __future__ import annotations

import argparse
import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
from tqdm import tqdm

from synergy_client import Client, Job, JobError, ServerError
from synergy_cli.science import print_table

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(port: int, data_dir: Path, log) -> subprocess.Popen:
    env = os.environ | {"SYNERGY_DATA_DIR": str(data_dir)}
    for key in ("SYNERGY_DATABASE_URL", "SYNERGY_BROKER_URL"):  # the demo is the embedded default
        env.pop(key, None)
    cmd = [sys.executable, "-m", "synergy_cli", "serve", "--host", "127.0.0.1", "--port", str(port)]
    return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def serve_again_command(data_dir: Path, port: int) -> str:
    """The one command that serves ``data_dir``'s store on ``port`` again (run from the
    repository root), so the demo's printed links answer after it stopped."""
    path = data_dir.resolve()
    try:
        path = path.relative_to(Path.cwd())
    except ValueError:
        pass
    synergy = Path(sys.executable).with_name("synergy")
    exe = synergy if synergy.is_file() else Path(sys.executable)
    try:
        exe = exe.relative_to(Path.cwd())
    except ValueError:
        pass
    cmd = f"{exe} serve" if exe.name == "synergy" else f"{exe} -m synergy_cli serve"
    return f"SYNERGY_DATA_DIR={shlex.quote(str(path))} {cmd} --host 127.0.0.1 --port {port}"


def wait_ready(client: Client, server: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise SystemExit(f"synergy serve exited with {server.returncode}; see the log")
        try:
            if client.ready().status == "ready":
                return
        except (httpx.TransportError, ServerError):
            pass
        time.sleep(0.5)
    raise SystemExit("synergy serve did not become ready in time")


def follow(client: Client, job_id: str) -> Job:
    shown = None
    with tqdm(total=1000, desc="experiment", bar_format="{l_bar}{bar}| {elapsed} {postfix}") as bar:

        def show(job: Job) -> None:
            nonlocal shown
            if (job.progress, job.message) != shown:  # redraw only on news
                shown = (job.progress, job.message)
                bar.n = int(1000 * job.progress)
                bar.set_postfix_str(job.message[:60])

        return client.wait(job_id, timeout=24 * 3600, on_change=show)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", default="demo", choices=["demo", "smoke", "fast", "paper"])
    parser.add_argument("--data-dir", type=Path, default=ROOT / "runs" / "demo")
    parser.add_argument(
        "--keep-serving",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="keep the server up at the end until Ctrl-C (default: when run from a terminal)",
    )
    args = parser.parse_args()
    keep_serving = args.keep_serving if args.keep_serving is not None else sys.stdin.isatty() and sys.stdout.isatty()
    args.data_dir.mkdir(parents=True, exist_ok=True)
    port = free_port()
    log_path = args.data_dir / "serve.log"
    with open(log_path, "ab") as log:
        server = start_server(port, args.data_dir, log)
    base = f"http://127.0.0.1:{port}"
    print(f"synergy serve on {base} (log: {log_path}, store and broker under {args.data_dir})")
    try:
        with Client(base) as client:
            wait_ready(client, server)
            t0 = time.monotonic()
            job = client.submit("experiment", {"preset": args.preset})
            print(f"POST /jobs -> 202, Location: {job.url}")
            print(f"dashboard: {base}/ui/jobs/{job.id} (all jobs: {base}/ui/)")
            try:
                job = follow(client, str(job.id))
            except JobError as e:
                print(f"experiment {e.job.status}: {e.job.error}", file=sys.stderr)
                return 1
            exp = job.output("experiment")
            result = client.experiment(exp)
            print(f"\nTable 3 from GET {exp.url} ({time.monotonic() - t0:.0f} s):\n")
            print_table([row.model_dump() for row in result.rows])
            figures_dir = args.data_dir / "figures" / str(exp.id)
            for fig in result.figures:
                client.figure(fig.url, figures_dir / f"{fig.name}.png")
            print(f"\nfigures: {figures_dir} ({len(result.figures)} PNG), also at {base}{exp.url}/figures")
            print(f"API docs: {base}/docs")
            print(f"dashboard: {base}/ui/jobs/{job.id}")
        again = serve_again_command(args.data_dir, port)
        if keep_serving:
            print(f"serving {base} until Ctrl-C (later, the same store again: {again})", flush=True)
            try:
                server.wait()
            except KeyboardInterrupt:
                print(f"\nstopped; to serve the same store again: {again}")
            return 0
        print(f"server stopped; to open the links above again, serve the same store: {again}")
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
