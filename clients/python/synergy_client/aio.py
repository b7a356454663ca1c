"""``AsyncClient``: ``Client``'s methods, awaitable; ``jobs`` and ``series`` are async
iterators. Both clients drive the same operations (``_ops``)."""

from __future__ import annotations

import asyncio
import os
from collections.abc import AsyncIterator, Callable
from pathlib import Path
from typing import Any, TypeVar

import httpx
import numpy as np

from . import _ops
from ._driver import DEFAULT_TIMEOUT, default_headers, not_a_stream, outcome, request_kwargs, retry_after, step
from ._ops import Call, Emit
from .client import _write
from .errors import ApiError
from .models import Body, BodyDeclaration, BodySummary, Health, Job, JobSummary, Readiness, SeriesItem, Worker
from .results import Evaluation, Experiment, Figure, Generalization, Paper, Policy, Selection, Sweep, Synergies, SynergySet
from .retry import Retry

T = TypeVar("T")


class AsyncClient:
    """As ``Client``; ``transport`` is an async httpx transport (``httpx.ASGITransport(app)``
    runs the app in-process). ``on_change`` of ``wait`` is a plain function."""

    def __init__(
        self,
        base_url: str,
        api_key: str | None = None,
        timeout: float = DEFAULT_TIMEOUT,
        transport: httpx.AsyncBaseTransport | None = None,
        retry: Retry = Retry(),
    ):
        self.base_url, self.retry = base_url.rstrip("/"), retry
        self._http = httpx.AsyncClient(base_url=self.base_url, timeout=timeout, transport=transport, headers=default_headers(api_key))

    async def __aenter__(self) -> "AsyncClient":
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def close(self) -> None:
        await self._http.aclose()

    async def health(self) -> Health:
        return await self._run(_ops.health())

    async def ready(self) -> Readiness:
        return await self._run(_ops.ready())

    async def workers(self) -> list[Worker]:
        return await self._run(_ops.workers())

    async def upload_body(
        self,
        declaration: dict[str, Any] | BodyDeclaration | str | os.PathLike[str],
        *,
        name: str | None = None,
        effector: str | None = None,
        actuators: list[str] | None = None,
        joints: list[str] | None = None,
        home: list[float] | None = None,
        control: str | None = None,
    ) -> Body:
        fields = {"name": name, "effector": effector, "actuators": actuators, "joints": joints, "home": home, "control": control}
        return await self._run(_ops.upload_body(_ops.body_declaration(declaration, fields)))

    async def body(self, body_id: Any) -> Body:
        return await self._run(_ops.body(body_id))

    def bodies(self, limit: int | None = None) -> AsyncIterator[BodySummary]:
        return self._stream(_ops.bodies(limit))

    async def submit(self, kind: str, params: dict[str, Any] | None = None, idempotency_key: str | None = None) -> Job:
        return await self._run(_ops.submit(kind, params, idempotency_key))

    async def job(self, job_id: Any) -> Job:
        return await self._run(_ops.job(job_id))

    def jobs(self, **filters: Any) -> AsyncIterator[JobSummary]:
        return self._stream(_ops.jobs(filters))

    async def cancel(self, job_id: Any) -> Job:
        return await self._run(_ops.cancel(job_id))

    async def wait(self, job_id: Any, timeout: float = 3600.0, on_change: Callable[[Job], None] | None = None) -> Job:
        return await self._run(_ops.wait(job_id, timeout, on_change))

    def series(self, job_id: Any, poll: float = 5.0) -> AsyncIterator[SeriesItem]:
        return self._stream(_ops.series(job_id, poll))

    async def policy(self, ref: Any) -> Policy:
        return await self._run(_ops.policy(ref))

    async def download_policy(self, ref: Any, path: str | Path) -> Path:
        data = await self._run(_ops.download("/policies/{}/download", _ops.output_id(ref, "policies")))
        return _write(path, data)

    async def evaluation(self, ref: Any) -> Evaluation:
        return await self._run(_ops.evaluation(ref))

    async def synergy_set(self, ref: Any, n: int | None = None) -> SynergySet:
        return await self._run(_ops.synergy_set(ref, n))

    async def synergy_matrix(self, ref: Any, matrix: str = "W", n: int | None = None) -> np.ndarray:
        return await self._run(_ops.matrix(ref, matrix, n))

    async def synergies(self, ref: Any) -> Synergies:
        return await self._run(_ops.synergies(ref))

    async def generalization(self, ref: Any) -> Generalization:
        return await self._run(_ops.generalization(ref))

    async def sweep(self, ref: Any) -> Sweep:
        return await self._run(_ops.sweep(ref))

    async def experiment(self, ref: Any) -> Experiment:
        return await self._run(_ops.experiment(ref))

    async def selection(self, ref: Any) -> Selection:
        """A ``select`` job's result: the chosen pair, every candidate and every scored pair."""
        return await self._run(_ops.selection(ref))

    async def paper(self) -> Paper:
        """The paper's own figures (table 3 and §3.3), to set ours beside."""
        return await self._run(_ops.paper())

    async def figures(self, resource_url: str) -> list[Figure]:
        return await self._run(_ops.figures(resource_url))

    async def figure(self, url: str, path: str | Path) -> Path:
        return _write(path, await self._run(_ops.figure_bytes(url)))

    async def _run(self, op: _ops.Op[T]) -> T:
        value, error = None, None
        while True:
            try:
                call = not_a_stream(step(op, value, error))
            except StopIteration as stop:
                return stop.value
            value, error = await self._exchange(call)

    async def _stream(self, op: _ops.Op[None]) -> AsyncIterator[Any]:
        value, error = None, None
        while True:
            try:
                out = step(op, value, error)
            except StopIteration:
                return
            if isinstance(out, Emit):
                value, error = None, None
                yield out.item
            else:
                value, error = await self._exchange(out)

    async def _exchange(self, call: Call) -> tuple[httpx.Response | None, ApiError | None]:
        attempt = 0
        while True:
            try:
                response = await self._http.request(call.method, call.path, **request_kwargs(call))
            except httpx.TransportError as e:
                if not self.retry.retries_error(e, call.idempotent, attempt):
                    raise
                await asyncio.sleep(self.retry.delay(attempt))
            else:
                pause = retry_after(self.retry, call, response, attempt)
                if pause is None:
                    return outcome(call, response)
                await asyncio.sleep(pause)
            attempt += 1
