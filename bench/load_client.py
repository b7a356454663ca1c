"""The load bench's client: open-loop scheduling over a few keep-alive connections.

Kept apart from ``load_api.py`` (which starts the store, worker and API and writes the
report) so the measuring side reads on its own.
"""

from __future__ import annotations

import asyncio
import json
import random
import time
from collections import Counter
from typing import Any


def pct(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    v = sorted(values)
    return v[min(len(v) - 1, max(0, int(round(q / 100 * len(v) + 0.5)) - 1))]


def ms(x: float) -> float:
    return round(x * 1000, 2)


class Conn:
    """One keep-alive HTTP/1.1 connection that sends a GET and reads the whole answer.
    httpx costs ~4 ms of CPU a request, more than the server it measures on 2 cores; this
    costs a fraction, so the client does not crowd out what it measures."""

    def __init__(self, host: str, port: int, headers: dict[str, str]):
        self.host, self.port, self.reader, self.writer = host, port, None, None
        self.extra = "".join(f"{k}: {v}\r\n" for k, v in headers.items())

    async def get(self, path: str) -> tuple[int, bytes]:
        if self.writer is None:
            self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        self.writer.write(f"GET {path} HTTP/1.1\r\nHost: {self.host}\r\n{self.extra}\r\n".encode())
        head = await self.reader.readuntil(b"\r\n\r\n")
        status = int(head[9:12])
        i = head.lower().find(b"\r\ncontent-length:")
        if i < 0:
            raise RuntimeError("no Content-Length")  # the API always sends one
        length = int(head[i + 17 : head.index(b"\r\n", i + 2)])
        return status, await self.reader.readexactly(length)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
        self.reader = self.writer = None


async def hammer(base: str, ids: list[str], hot: str, rate: float, duration: float, inflight: int, headers: dict[str, str], query: str = "", check_ids: bool = True) -> dict[str, Any]:
    """Open loop: a request is scheduled every 1/rate s whatever the answers do, and
    ``inflight`` connections take them in turn (a request waiting for a free connection
    counts in ``from_schedule``). ``query`` is appended to every path; ``check_ids``
    checks a sample of the answers name the job asked for (not for a baseline)."""
    from urllib.parse import urlsplit

    u = urlsplit(base)
    n = int(rate * duration)
    lat: list[float] = []
    lat_sched: list[float] = []
    sent: list[float] = []
    codes: Counter[str] = Counter()
    rng = random.Random(0)
    queue: asyncio.Queue[tuple[str, float] | None] = asyncio.Queue()
    conns = [Conn(u.hostname or "127.0.0.1", u.port or 80, headers) for _ in range(inflight)]
    for i, jid in enumerate(ids[:50]):  # open the connections and warm the server a little
        assert (await conns[i % inflight].get(f"/jobs/{jid}{query}"))[0] == 200

    async def consume(conn: Conn) -> None:
        k = 0
        while (item := await queue.get()) is not None:
            jid, scheduled = item
            t0 = time.perf_counter()
            try:
                async with asyncio.timeout(5.0):
                    status, body = await conn.get(f"/jobs/{jid}{query}")
                # Check a sample of the answers really are the job asked for.
                if check_ids and status == 200 and k % 50 == 0 and json.loads(body)["id"] != jid:
                    status = 0
                codes[str(status)] += 1
            except Exception as e:  # a timeout or a refused connection is an error too
                codes[type(e).__name__] += 1
                conn.close()
                continue
            finally:
                k += 1
            t1 = time.perf_counter()
            lat.append(t1 - t0)
            lat_sched.append(t1 - scheduled)
            sent.append(t0)

    workers = [asyncio.create_task(consume(c)) for c in conns]
    start = time.perf_counter()
    for i in range(n):
        at = start + i / rate
        delay = at - time.perf_counter()
        if delay > 0:
            await asyncio.sleep(delay)
        queue.put_nowait((hot if rng.random() < 0.1 else rng.choice(ids), at))  # 10%: the job a worker is running
    sent_s = time.perf_counter() - start
    for _ in conns:
        queue.put_nowait(None)
    await asyncio.gather(*workers)
    elapsed = time.perf_counter() - start
    for c in conns:
        c.close()
    ok = codes.get("200", 0)
    # Tails by second of the run: a few stalls and a steady drag look alike in one p99.
    per_s: dict[int, list[float]] = {}
    for t, x in zip(sent, lat):
        per_s.setdefault(int(t - start), []).append(x)
    return {
        "requests": n,
        "ok": ok,
        "errors": n - ok,
        "status_counts": dict(codes),
        "target_rate": rate,
        "achieved_rate": round(ok / elapsed, 1),
        "send_window_s": round(sent_s, 2),
        "elapsed_s": round(elapsed, 2),
        "latency_ms": {"p50": ms(pct(lat, 50)), "p95": ms(pct(lat, 95)), "p99": ms(pct(lat, 99)), "max": ms(max(lat) if lat else float("nan"))},
        "latency_from_schedule_ms": {"p50": ms(pct(lat_sched, 50)), "p95": ms(pct(lat_sched, 95)), "p99": ms(pct(lat_sched, 99))},
        "p99_by_second_ms": [ms(pct(per_s[k], 99)) for k in sorted(per_s)],
    }
