"""``Client``: the job service from Python, blocking."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import httpx
import numpy as np

from . import _ops
from ._driver import DEFAULT_TIMEOUT, default_headers, not_a_stream, outcome, request_kwargs, retry_after, step
from ._ops import Call, Emit
from .errors import ApiError
from .models import Body, BodyDeclaration, BodySummary, Health, Job, JobSummary, Readiness, SeriesItem, Worker
from .results import Evaluation, Experiment, Figure, Generalization, Paper, Policy, Selection, Sweep, Synergies, SynergySet
from .retry import Retry

T = TypeVar("T")


class Client:
    """``Client("http://127.0.0.1:8000", api_key=...)``; without ``api_key`` it sends
    ``SYNERGY_API_KEY`` if that is set. ``transport`` is any httpx transport (tests pass
    the app's own). Requests that are safe to repeat are retried per ``retry``."""

    def __init__(
        self,
        base_url: str,
        api_key: str | None = None,
        timeout: float = DEFAULT_TIMEOUT,
        transport: httpx.BaseTransport | None = None,
        retry: Retry = Retry(),
    ):
        self.base_url, self.retry = base_url.rstrip("/"), retry
        self._http = httpx.Client(base_url=self.base_url, timeout=timeout, transport=transport, headers=default_headers(api_key))

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    # --- the service ---------------------------------------------------------------------

    def health(self) -> Health:
        return self._run(_ops.health())

    def ready(self) -> Readiness:
        """``status`` is ``"ready"`` or ``"not ready"`` (the service answered 503), with each check."""
        return self._run(_ops.ready())

    def workers(self) -> list[Worker]:
        """The live workers (``GET /workers``): each one's queues, concurrency and the job it runs."""
        return self._run(_ops.workers())

    # --- bodies ---------------------------------------------------------------------------

    def upload_body(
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
        """Check a body of one's own and store it (``POST /bodies``); returns what the check
        found (its actuators, joints, effector, ``home_point``). ``declaration`` is a
        declaration (a dict with ``name``, ``mjcf``, ``effector``, ...), an MJCF text, or the
        path of an MJCF file (its name is the body's unless ``name`` is given); the keyword
        arguments add to it. A model the service refuses raises ``InvalidRequest`` with
        its message. Not retried after a lost answer (it would store the body twice).
        Jobs name the body by id: ``client.submit("train", {"arm": {"body": str(body.id)}})``."""
        fields = {"name": name, "effector": effector, "actuators": actuators, "joints": joints, "home": home, "control": control}
        return self._run(_ops.upload_body(_ops.body_declaration(declaration, fields)))

    def body(self, body_id: Any) -> Body:
        """A stored body: what its check found, and its declaration (the MJCF text with it)."""
        return self._run(_ops.body(body_id))

    def bodies(self, limit: int | None = None) -> Iterator[BodySummary]:
        """Every stored body, newest first, page after page (``limit`` is the page size)."""
        return self._stream(_ops.bodies(limit))

    # --- jobs -----------------------------------------------------------------------------

    def submit(self, kind: str, params: dict[str, Any] | None = None, idempotency_key: str | None = None) -> Job:
        """Submit a job (202). Without ``idempotency_key`` one is made up, so a retry after a
        lost answer gives the same job, never a second one."""
        return self._run(_ops.submit(kind, params, idempotency_key))

    def job(self, job_id: Any) -> Job:
        return self._run(_ops.job(job_id))

    def jobs(self, **filters: Any) -> Iterator[JobSummary]:
        """Every job matching ``status=``, ``kind=`` (and any other filter of ``GET /jobs``),
        newest first, page after page (``limit=`` is the page size)."""
        return self._stream(_ops.jobs(filters))

    def cancel(self, job_id: Any) -> Job:
        return self._run(_ops.cancel(job_id))

    def wait(self, job_id: Any, timeout: float = 3600.0, on_change: Callable[[Job], None] | None = None) -> Job:
        """Follow the job by long-poll (``?wait=`` with its ETag) until it finishes; returns it
        when it succeeded, raises ``JobFailed`` or ``JobCancelled`` (with ``.job``) otherwise,
        ``WaitTimeout`` after ``timeout`` s. ``on_change(job)`` sees every new state. While the
        job is queued where no live worker serves its queue, it warns once (``NoWorkerWarning``)."""
        return self._run(_ops.wait(job_id, timeout, on_change))

    def series(self, job_id: Any, poll: float = 5.0) -> Iterator[SeriesItem]:
        """The job's series (PPO updates, CMA-ES generations, sweep cells, stages) item by
        item as the job writes it, from the start; the iterator ends once the job finished."""
        return self._stream(_ops.series(job_id, poll))

    # --- results --------------------------------------------------------------------------
    # Each takes an output's id, its OutputLink, or the finished Job that made it.

    def policy(self, ref: Any) -> Policy:
        return self._run(_ops.policy(ref))

    def download_policy(self, ref: Any, path: str | Path) -> Path:
        """The stable-baselines3 zip, written to ``path``."""
        data = self._run(_ops.download("/policies/{}/download", _ops.output_id(ref, "policies")))
        return _write(path, data)

    def evaluation(self, ref: Any) -> Evaluation:
        return self._run(_ops.evaluation(ref))

    def synergy_set(self, ref: Any, n: int | None = None) -> SynergySet:
        """The synergy set as JSON (every L, or only ``n``)."""
        return self._run(_ops.synergy_set(ref, n))

    def synergy_matrix(self, ref: Any, matrix: str = "W", n: int | None = None) -> np.ndarray:
        """One matrix (``W``, ``H`` for ``n`` synergies, default the most, or ``X``) as .npy."""
        return self._run(_ops.matrix(ref, matrix, n))

    def synergies(self, ref: Any) -> Synergies:
        """``W[L]``, ``H[L]`` for every L and ``r2``, as numpy arrays (downloaded as .npy)."""
        return self._run(_ops.synergies(ref))

    def generalization(self, ref: Any) -> Generalization:
        return self._run(_ops.generalization(ref))

    def sweep(self, ref: Any) -> Sweep:
        return self._run(_ops.sweep(ref))

    def experiment(self, ref: Any) -> Experiment:
        return self._run(_ops.experiment(ref))

    def selection(self, ref: Any) -> Selection:
        """A ``select`` job's result: the chosen pair, every candidate and every scored pair."""
        return self._run(_ops.selection(ref))

    def paper(self) -> Paper:
        """The paper's own figures (table 3 and §3.3), to set ours beside."""
        return self._run(_ops.paper())

    def figures(self, resource_url: str) -> list[Figure]:
        return self._run(_ops.figures(resource_url))

    def figure(self, url: str, path: str | Path) -> Path:
        """A figure's PNG (a ``Figure.url``), written to ``path``."""
        return _write(path, self._run(_ops.figure_bytes(url)))

    # --- driving the operations -----------------------------------------------------------

    def _run(self, op: _ops.Op[T]) -> T:
        value, error = None, None
        while True:
            try:
                call = not_a_stream(step(op, value, error))
            except StopIteration as stop:
                return stop.value
            value, error = self._exchange(call)

    def _stream(self, op: _ops.Op[None]) -> Iterator[Any]:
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
                value, error = self._exchange(out)

    def _exchange(self, call: Call) -> tuple[httpx.Response | None, ApiError | None]:
        attempt = 0
        while True:
            try:
                response = self._http.request(call.method, call.path, **request_kwargs(call))
            except httpx.TransportError as e:
                if not self.retry.retries_error(e, call.idempotent, attempt):
                    raise
                time.sleep(self.retry.delay(attempt))
            else:
                pause = retry_after(self.retry, call, response, attempt)
                if pause is None:
                    return outcome(call, response)
                time.sleep(pause)
            attempt += 1


def _write(path: str | Path, data: bytes) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path
