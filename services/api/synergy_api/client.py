"""A small Python client for the job service, and ``python -m synergy_api.client``, which
submits an experiment, follows it and prints the table-3 rows and where the figures are.

    from synergy_api.client import Client
    c = Client("http://127.0.0.1:8000")   # api_key=..., or SYNERGY_API_KEY when keys are required
    job = c.wait(c.submit("experiment", {"preset": "smoke"})["id"])
    rows = c.get(job["outputs"][0]["url"])["rows"]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

import httpx

FINISHED = ("succeeded", "failed", "cancelled")


class Client:
    def __init__(self, base_url: str = "http://127.0.0.1:8000", timeout: float = 60.0, api_key: str | None = None):
        key = api_key if api_key is not None else os.environ.get("SYNERGY_API_KEY")
        headers = {"Authorization": f"Bearer {key}"} if key else {}
        self.http = httpx.Client(base_url=base_url, timeout=timeout, headers=headers)

    def submit(self, kind: str, params: dict[str, Any], idempotency_key: str | None = None) -> dict[str, Any]:
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else {}
        r = self.http.post("/jobs", json={"kind": kind, "params": params}, headers=headers)
        if r.status_code >= 400:
            raise RuntimeError(f"{r.status_code}: {r.json().get('message', r.text)}")
        return r.json()

    def get(self, url: str, **params: Any) -> Any:
        r = self.http.get(url, params=params)
        r.raise_for_status()
        return r.json()

    def cancel(self, job_id: str) -> dict[str, Any]:
        return self.http.post(f"/jobs/{job_id}/cancel").json()

    def wait(self, job_id: str, timeout: float = 3600.0, on_change: Any = None) -> dict[str, Any]:
        """Long-poll until the job finishes; ``on_change(job)`` sees every new state."""
        deadline = time.monotonic() + timeout
        etag = None
        while True:
            headers = {"If-None-Match": etag} if etag else {}
            r = self.http.get(f"/jobs/{job_id}", params={"wait": 25}, headers=headers, timeout=40)
            if r.status_code == 200:
                etag, job = r.headers.get("etag"), r.json()
                if on_change:
                    on_change(job)
                if job["status"] in FINISHED:
                    return job
            if time.monotonic() > deadline:
                raise TimeoutError(f"job {job_id} still not finished after {timeout} s")


def _fmt(v: Any) -> str:
    return f"{v['mean']:.3f} ± {v['std']:.3f}" if isinstance(v, dict) else "–"


def print_rows(rows: list[dict[str, Any]], out: Any = sys.stdout) -> None:
    print(f"{'target set':<11} {'method':<10} {'source':<20} {'L_h':>3} {'L_s':>3}  {'error at target (cm)':>20}  {'error at home (cm)':>19}", file=out)
    for r in rows:
        lh = "" if r.get("L_h") is None else r["L_h"]
        ls = "" if r.get("L_s") is None else r["L_s"]
        print(f"{r['target_set']:<11} {r['method']:<10} {r['source']:<20} {lh!s:>3} {ls!s:>3}  {_fmt(r['target_error_cm']):>20}  {_fmt(r['initial_error_cm']):>19}", file=out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m synergy_api.client", description="Run an experiment through the job service.")
    p.add_argument("--url", default="http://127.0.0.1:8000")
    p.add_argument("--params", default='{"preset": "smoke"}', help="ExperimentParams as JSON")
    p.add_argument("--json", action="store_true", help="print the rows as JSON instead of a table")
    args = p.parse_args(argv)
    c = Client(args.url)
    job = c.submit("experiment", json.loads(args.params))
    print(f"submitted {args.url}/jobs/{job['id']}", flush=True)
    last = [""]

    def show(j: dict[str, Any]) -> None:
        line = f"  {j['status']:<9} {j['progress'] * 100:5.1f}%  {j['message']}"
        if line != last[0]:
            print(line, flush=True)
            last[0] = line

    job = c.wait(job["id"], on_change=show)
    if job["status"] != "succeeded":
        print(f"experiment {job['status']}: {job.get('error') or job['message']}", file=sys.stderr)
        return 1
    exp = c.get(job["outputs"][0]["url"])
    if args.json:
        print(json.dumps(exp["rows"], indent=1))
    else:
        print_rows(exp["rows"])
    print(f"\nresult: {args.url}{exp['url']}")
    print("figures:")
    for f in exp["figures"]:
        print(f"  {args.url}{f['url']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
