"""``synergy jobs ...`` (and ``synergy-client jobs ...``): the job service from a shell,
through ``Client``. The service is ``SYNERGY_URL`` (default http://127.0.0.1:8000) and the
key ``SYNERGY_API_KEY``."""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

import httpx
import numpy as np

from .client import Client
from .errors import ApiError, InvalidRequest, JobError, NoWorkerWarning, WaitTimeout
from .models import Job, JobSummary

STATUSES = ["queued", "running", "succeeded", "failed", "cancelled"]
OUTPUT_READERS = {"policy": "policy", "evaluation": "evaluation", "synergy_set": "synergy_set", "generalization": "generalization", "sweep": "sweep", "experiment": "experiment"}
KINDS = ["train", "evaluate", "extract", "generalize", "sweep", "experiment"]


class ProgressBar:
    """One line redrawn in place on a terminal; a line per change elsewhere (logs, CI)."""

    def __init__(self, out: TextIO, width: int = 30):
        self.out, self.width, self.last = out, width, ""
        self.tty = out.isatty()

    def __call__(self, job: Job) -> None:
        filled = int(round(job.progress * self.width))
        line = f"[{'#' * filled}{'.' * (self.width - filled)}] {job.progress * 100:5.1f}% {job.status:<9} {job.message[:60]}"
        if line == self.last:
            return
        self.last = line
        self.out.write(("\r\033[K" if self.tty else "") + line + ("" if self.tty else "\n"))
        self.out.flush()

    def close(self) -> None:
        if self.tty and self.last:
            self.out.write("\n")


def _summary_line(j: JobSummary) -> str:
    return f"{j.id}  {j.kind:<10} {j.status:<9} {j.progress * 100:5.1f}%  {j.created_at:%Y-%m-%d %H:%M:%S}  {j.message[:50]}"


def cmd_ls(c: Client, a: argparse.Namespace) -> int:
    for j in c.jobs(status=a.status, kind=a.kind):
        print(_summary_line(j))
    return 0


def cmd_get(c: Client, a: argparse.Namespace) -> int:
    print(c.job(a.id).model_dump_json(indent=2))
    return 0


def cmd_submit(c: Client, a: argparse.Namespace) -> int:
    job = c.submit(a.kind, json.loads(a.params) if a.params else None, idempotency_key=a.idempotency_key)
    print(job.id)
    return 0


def cmd_cancel(c: Client, a: argparse.Namespace) -> int:
    job = c.cancel(a.id)
    print(f"{job.id} {job.status}")
    return 0


def cmd_wait(c: Client, a: argparse.Namespace) -> int:
    bar = ProgressBar(sys.stderr)
    try:
        with _warnings_as_lines(sys.stderr):
            job = c.wait(a.id, timeout=a.timeout, on_change=bar)
    finally:
        bar.close()
    print(f"{job.id} {job.status}")
    for o in job.outputs:
        print(f"  {o.type}: {c.base_url}{o.url}")
    return 0


@contextmanager
def _warnings_as_lines(out: TextIO) -> Iterator[None]:
    """A ``NoWorkerWarning`` as one plain line where the progress bar is, not Python's
    file-and-line-number form."""

    def show(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        out.write(f"\nwarning: {message}\n" if getattr(out, "isatty", lambda: False)() else f"warning: {message}\n")
        out.flush()

    with warnings.catch_warnings():
        warnings.simplefilter("always", NoWorkerWarning)
        warnings.showwarning = show
        yield


def cmd_download(c: Client, a: argparse.Namespace) -> int:
    """Every output of the job as JSON, with its figures, the policy zip and the synergy
    matrices as .npy."""
    job = c.job(a.id)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    written = [_write_json(out / "job.json", job.model_dump(mode="json"))]
    for o in job.outputs:
        name = f"{o.type}-{o.id}"
        result = getattr(c, OUTPUT_READERS[o.type])(o.id)
        written.append(_write_json(out / f"{name}.json", result.model_dump(mode="json")))
        written += [c.figure(fig.url, out / f"{name}-{fig.name}.png") for fig in result.figures]
        if o.type == "policy":
            written.append(c.download_policy(o.id, out / f"{name}.zip"))
        if o.type == "synergy_set":
            syn = c.synergies(o.id)
            for n in syn.W:
                written += [_save_npy(out / f"{name}-W{n}.npy", syn.W[n]), _save_npy(out / f"{name}-H{n}.npy", syn.H[n])]
    for path in written:
        print(path)
    return 0


def _write_json(path: Path, data: Any) -> Path:
    path.write_text(json.dumps(data, indent=1))
    return path


def _save_npy(path: Path, a: np.ndarray) -> Path:
    np.save(path, a, allow_pickle=False)
    return path


def build_parser(prog: str = "synergy") -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description="The synergy job service from a shell (SYNERGY_URL, SYNERGY_API_KEY).")
    top = parser.add_subparsers(dest="group", required=True, metavar="jobs")
    jobs = top.add_parser("jobs", help="list, inspect, submit, follow, cancel and download jobs")
    sub = jobs.add_subparsers(dest="action", required=True, metavar="ACTION")

    p = sub.add_parser("ls", help="jobs, newest first (every page)")
    p.add_argument("--status", choices=STATUSES)
    p.add_argument("--kind", choices=KINDS)
    p.set_defaults(fn=cmd_ls)
    p = sub.add_parser("get", help="one job as JSON")
    p.add_argument("id")
    p.set_defaults(fn=cmd_get)
    p = sub.add_parser("wait", help="follow a job with a progress bar until it finishes (exit 1 unless it succeeded)")
    p.add_argument("id")
    p.add_argument("--timeout", type=float, default=24 * 3600.0, help="seconds (default a day)")
    p.set_defaults(fn=cmd_wait)
    p = sub.add_parser("submit", help="submit a job; prints its id")
    p.add_argument("kind", choices=KINDS)
    p.add_argument("--params", help='the job\'s parameters as JSON, e.g. \'{"preset": "smoke"}\'')
    p.add_argument("--idempotency-key", help="the same key and body give the same job (default: a new key)")
    p.set_defaults(fn=cmd_submit)
    p = sub.add_parser("cancel", help="cancel a job and its children")
    p.add_argument("id")
    p.set_defaults(fn=cmd_cancel)
    p = sub.add_parser("download", help="a job's outputs: JSON, figures, the policy zip, synergy matrices as .npy")
    p.add_argument("id")
    p.add_argument("--out", required=True, help="folder to write into")
    p.set_defaults(fn=cmd_download)
    return parser


def main(argv: Sequence[str] | None = None, prog: str = "synergy-client") -> int:
    args = build_parser(prog).parse_args(argv)
    url = os.environ.get("SYNERGY_URL", "http://127.0.0.1:8000")
    try:
        with Client(url) as client:
            return int(args.fn(client, args))
    except InvalidRequest as e:
        print(f"{prog}: invalid request: {e.message}", file=sys.stderr)
        return 2
    except json.JSONDecodeError as e:
        print(f"{prog}: --params is not JSON: {e}", file=sys.stderr)
        return 2
    except (JobError, WaitTimeout) as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 1
    except ApiError as e:
        print(f"{prog}: {e.status_code}: {e.message}", file=sys.stderr)
        return 1
    except httpx.TransportError as e:
        print(f"{prog}: cannot reach {url}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
