"""Every operation once, without I/O: a generator that yields the requests it needs
(``Call``) and the items it streams (``Emit``), and returns its result. ``Client`` and
``AsyncClient`` drive the same generators, so the two cannot behave differently."""

from __future__ import annotations

import io
import json
import time
import uuid
import warnings
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar
from urllib.parse import quote

import httpx
import numpy as np
from pydantic import BaseModel, TypeAdapter

from .errors import Conflict, Forbidden, JobCancelled, JobFailed, NotFound, NoWorkerWarning, WaitTimeout
from .models import FINISHED, Body, BodyPage, BodySummary, Health, Job, JobPage, OutputLink, Readiness, SeriesItem, SeriesPage, Worker, WorkerList
from .results import Evaluation, Experiment, Figure, Generalization, Paper, Policy, Selection, Sweep, Synergies, SynergySet

T = TypeVar("T")
LONG_POLL_S = 25.0  # under the service's default bound on ?wait= (30 s)

# Each route's JSON body, by (method, path with "{}" for each parameter). The models'
# agreement with the OpenAPI is tested route by route.
RESULT_SEGMENTS = {
    "policies": Policy,
    "evaluations": Evaluation,
    "synergies": SynergySet,
    "generalizations": Generalization,
    "sweeps": Sweep,
    "experiments": Experiment,
    "selections": Selection,
}
ROUTES: dict[tuple[str, str], TypeAdapter[Any] | None] = {
    ("GET", "/healthz"): TypeAdapter(Health),
    ("GET", "/readyz"): TypeAdapter(Readiness),
    ("POST", "/jobs"): TypeAdapter(Job),
    ("GET", "/jobs"): TypeAdapter(JobPage),
    ("GET", "/jobs/{}"): TypeAdapter(Job),
    ("POST", "/jobs/{}/cancel"): TypeAdapter(Job),
    ("GET", "/jobs/{}/series"): TypeAdapter(SeriesPage),
    ("GET", "/workers"): TypeAdapter(WorkerList),
    ("POST", "/bodies"): TypeAdapter(Body),
    ("GET", "/bodies"): TypeAdapter(BodyPage),
    ("GET", "/bodies/{}"): TypeAdapter(Body),
    ("GET", "/policies/{}/download"): None,
    ("GET", "/paper"): TypeAdapter(Paper),
    **{("GET", f"/{seg}/{{}}"): TypeAdapter(model) for seg, model in RESULT_SEGMENTS.items()},
    **{("GET", f"/{seg}/{{}}/figures"): TypeAdapter(list[Figure]) for seg in RESULT_SEGMENTS},
    **{("GET", f"/{seg}/{{}}/figures/{{}}"): None for seg in RESULT_SEGMENTS},
}
_OUTPUT_TYPES = {
    "policies": "policy",
    "evaluations": "evaluation",
    "synergies": "synergy_set",
    "generalizations": "generalization",
    "sweeps": "sweep",
    "experiments": "experiment",
    "selections": "selection",
}


@dataclass(frozen=True)
class Call:
    """One request. ``route`` has ``{}`` where ``args`` go (quoted); ``idempotent`` says
    whether sending it twice is safe, which is what the retries go by; ``accept`` lists
    error statuses that are an answer here and not an error."""

    method: str
    route: str
    args: tuple[Any, ...] = ()
    params: dict[str, Any] = field(default_factory=dict)
    body: Any = None
    headers: dict[str, str] = field(default_factory=dict)
    timeout: float | None = None
    idempotent: bool = True
    accept: tuple[int, ...] = ()

    @property
    def path(self) -> str:
        return self.route.format(*(quote(str(a), safe="") for a in self.args))

    def content(self) -> bytes | None:
        return None if self.body is None else json.dumps(self.body, default=str).encode()

    def request_headers(self) -> dict[str, str]:
        return self.headers | ({"Content-Type": "application/json"} if self.body is not None else {})


@dataclass(frozen=True)
class Emit:
    item: Any


Op = Generator[Call | Emit, httpx.Response, T]


def parse(call: Call, response: httpx.Response) -> Any:
    adapter = ROUTES[(call.method, call.route)]
    assert adapter is not None, f"{call.route} answers bytes, not JSON"
    return adapter.validate_json(response.content)


def get(route: str, *args: Any, **params: Any) -> Op[Any]:
    call = Call("GET", route, args, {k: v for k, v in params.items() if v is not None})
    return parse(call, (yield call))


def output_id(ref: Any, segment: str) -> str:
    """An output's id from its id, its link, or the Job that made it."""
    if isinstance(ref, Job):
        return str(ref.output(_OUTPUT_TYPES[segment]).id)
    if isinstance(ref, OutputLink):
        return str(ref.id)
    return str(ref)


def health() -> Op[Health]:
    return (yield from get("/healthz"))


def ready() -> Op[Readiness]:
    call = Call("GET", "/readyz", accept=(503,))
    return parse(call, (yield call))


def submit(kind: str, params: dict[str, Any] | None, idempotency_key: str | None) -> Op[Job]:
    # The key makes the POST safe to repeat: the service answers a repeat with the same job.
    key = idempotency_key or f"synergy-client-{uuid.uuid4()}"
    body: dict[str, Any] = {"kind": kind} if params is None else {"kind": kind, "params": params}
    call = Call("POST", "/jobs", body=body, headers={"Idempotency-Key": key})
    return parse(call, (yield call))


def job(job_id: Any) -> Op[Job]:
    return (yield from get("/jobs/{}", job_id))


def jobs(filters: dict[str, Any]) -> Op[None]:
    cursor = None
    while True:
        page: JobPage = yield from get("/jobs", **filters, cursor=cursor)
        for item in page.items:
            yield Emit(item)
        if page.next_cursor is None:
            return
        cursor = str(page.next_cursor)


def cancel(job_id: Any) -> Op[Job]:
    """A retried cancel may find the job already cancelled by the first try (409): that
    is the answer asked for."""
    call = Call("POST", "/jobs/{}/cancel", (job_id,))
    try:
        return parse(call, (yield call))
    except Conflict:
        current: Job = yield from job(job_id)
        if current.status != "cancelled":
            raise
        return current


def poll_job(job_id: Any, wait: float, etag: str | None) -> Op[tuple[Job | None, str | None]]:
    """One long-poll: the job when it differs from ``etag`` (None on 304), and its ETag."""
    headers = {"If-None-Match": etag} if etag else {}
    call = Call("GET", "/jobs/{}", (job_id,), params={"wait": round(wait, 3)}, headers=headers, timeout=wait + 30.0)
    response = yield call
    if response.status_code == 304:
        return None, etag
    return parse(call, response), response.headers.get("etag")


def workers() -> Op[list[Worker]]:
    listed: WorkerList = yield from get("/workers")
    return list(listed.items)


def upload_body(declaration: dict[str, Any]) -> Op[Body]:
    # Not repeated after a lost answer: a second upload would store a second body.
    call = Call("POST", "/bodies", body=declaration, idempotent=False)
    return parse(call, (yield call))


def body(body_id: Any) -> Op[Body]:
    return (yield from get("/bodies/{}", body_id.id if isinstance(body_id, BodySummary) else body_id))


def bodies(limit: int | None) -> Op[None]:
    cursor = None
    while True:
        page: BodyPage = yield from get("/bodies", limit=limit, cursor=cursor)
        for item in page.items:
            yield Emit(item)
        if page.next_cursor is None:
            return
        cursor = str(page.next_cursor)


def body_declaration(declaration: Any, fields: dict[str, Any]) -> dict[str, Any]:
    """The JSON of ``POST /bodies`` from a declaration (a dict or a ``BodyDeclaration``), an
    MJCF text, or the path of an MJCF file; ``fields`` (``name``, ``effector``, ...) add
    to it or override it. A file's name (without ``.xml``) is the body's name by default."""
    given = {k: v for k, v in fields.items() if v is not None}
    if isinstance(declaration, BaseModel):
        declaration = declaration.model_dump(exclude_none=True)
    if isinstance(declaration, dict):
        return {**declaration, **given}
    if isinstance(declaration, str) and declaration.lstrip().startswith("<"):
        return {"mjcf": declaration, **given}
    path = Path(declaration)
    return {"name": path.stem, "mjcf": path.read_text(encoding="utf-8"), **given}


def unserved(job: Job) -> Op[bool]:
    """Whether no live worker consumes the job's queue (False where the service cannot say)."""
    try:
        live = yield from workers()
    except (NotFound, Forbidden):  # a service without the list, or a key that may not read it
        return False
    return not any(job.queue in w.queues for w in live)


def wait(job_id: Any, timeout: float, on_change: Callable[[Job], None] | None) -> Op[Job]:
    deadline = time.monotonic() + timeout
    etag, last, warned = None, None, False
    while True:
        # The first read answers at once, so on_change sees the state as it is now.
        left = max(0.0, deadline - time.monotonic()) if etag else 0.0
        seen, etag = yield from poll_job(job_id, min(LONG_POLL_S, left), etag)
        if seen is not None:
            last = seen
            if on_change is not None:
                on_change(seen)
            if seen.status == "succeeded":
                return seen
            if seen.status == "failed":
                raise JobFailed(seen)
            if seen.status == "cancelled":
                raise JobCancelled(seen)
            # A wait nobody can end should say so, once, instead of long-polling in silence.
            if not warned and seen.status == "queued" and (yield from unserved(seen)):
                warnings.warn(NoWorkerWarning(no_worker_message(seen)), stacklevel=2)
                warned = True
        if time.monotonic() >= deadline:
            raise WaitTimeout(str(job_id), timeout, last)


def no_worker_message(job: Job) -> str:
    return f"no live worker serves queue {job.queue}: job {job.id} stays queued until one starts (`synergy worker --queues {job.queue}`)"


def series(job_id: Any, poll: float) -> Op[None]:
    """Every item of the job's series once, in order, as it grows; ends after the job
    finished and its last items were read. Between pages that bring nothing new, a
    long-poll on the job itself is the pause, so the end is seen at once."""
    since: int | None = None
    page_etag: str | None = None
    job_etag: str | None = None
    last_seq, finished = -1, False
    while True:
        headers = {"If-None-Match": page_etag} if page_etag else {}
        call = Call("GET", "/jobs/{}/series", (job_id,), params={} if since is None else {"since": since}, headers=headers)
        response = yield call
        fresh: list[SeriesItem] = []
        if response.status_code != 304:
            page: SeriesPage = parse(call, response)
            fresh = [item for item in page.items if item.seq > last_seq]
            for item in fresh:
                last_seq = item.seq
                yield Emit(item)
            # An ETag belongs to one URL: a new ?since= starts without one.
            page_etag = response.headers.get("etag") if page.next == since else None
            since = page.next
        if fresh:
            continue
        if finished:
            return
        seen, job_etag = yield from poll_job(job_id, poll, job_etag)
        finished = seen is not None and seen.status in FINISHED


def policy(ref: Any) -> Op[Policy]:
    return (yield from get("/policies/{}", output_id(ref, "policies")))


def download(route: str, *args: Any, **params: Any) -> Op[bytes]:
    response = yield Call("GET", route, args, {k: v for k, v in params.items() if v is not None})
    return response.content


def evaluation(ref: Any) -> Op[Evaluation]:
    return (yield from get("/evaluations/{}", output_id(ref, "evaluations")))


def synergy_set(ref: Any, n: int | None = None) -> Op[SynergySet]:
    return (yield from get("/synergies/{}", output_id(ref, "synergies"), n=n))


def matrix(ref: Any, name: str, n: int | None) -> Op[np.ndarray]:
    data = yield from download("/synergies/{}", output_id(ref, "synergies"), format="npy", matrix=name, n=n)
    return np.load(io.BytesIO(data), allow_pickle=False)


def synergies(ref: Any) -> Op[Synergies]:
    sid = output_id(ref, "synergies")
    info: SynergySet = yield from synergy_set(sid, n=1)  # the metadata; the matrices come as .npy
    W, H = {}, {}
    for n in range(1, info.max_synergies + 1):
        W[n] = yield from matrix(sid, "W", n)
        H[n] = yield from matrix(sid, "H", n)
    return Synergies(info=info, W=W, H=H, r2=np.asarray(info.r2_curve, dtype=float))


def generalization(ref: Any) -> Op[Generalization]:
    return (yield from get("/generalizations/{}", output_id(ref, "generalizations")))


def sweep(ref: Any) -> Op[Sweep]:
    return (yield from get("/sweeps/{}", output_id(ref, "sweeps")))


def experiment(ref: Any) -> Op[Experiment]:
    return (yield from get("/experiments/{}", output_id(ref, "experiments")))


def selection(ref: Any) -> Op[Selection]:
    return (yield from get("/selections/{}", output_id(ref, "selections")))


def paper() -> Op[Paper]:
    return (yield from get("/paper"))


def figures(resource_url: str) -> Op[list[Figure]]:
    """The figures listed under a result (``/experiments/<id>``, or any result's ``url``)."""
    segment, rid = resource_url.strip("/").split("/")[-2:]
    return (yield from get(f"/{segment}/{{}}/figures", rid))


def figure_bytes(url: str) -> Op[bytes]:
    response = yield Call("GET", url)
    return response.content
