"""``series(id)`` follows ``GET /jobs/{id}/series?since=<seq>`` (``{"items": [...], "next":
<seq>}``, each item with its ``seq``; ETag and 304): against the real route when the
service has it, and against that contract played step by step, which pins down the
paging, the ETags and the end."""

from __future__ import annotations

import json
from typing import Any

import httpx
import pytest

from synergy_client import Client, SeriesItem
from synergy_store.settings import Settings

from .conftest import BASE, FAST_RETRY
from .test_jobs import GENERALIZE, synergy_set


class SeriesService:
    """The contract, with a job that writes two points, then two more, then finishes."""

    def __init__(self) -> None:
        self.points: list[dict[str, Any]] = []
        self.status = "running"
        self.log: list[tuple[str, dict[str, str], str | None]] = []
        self.job_polls = 0

    def handle(self, request: httpx.Request) -> httpx.Response:
        query = dict(request.url.params)
        self.log.append((request.url.path, query, request.headers.get("if-none-match")))
        if request.url.path.endswith("/series"):
            since = int(query.get("since", 0))
            items = [p for p in self.points if p["seq"] > since][:2]  # pages of two
            nxt = items[-1]["seq"] if items else since
            tag = f'"series-{since}-{nxt}"'
            if request.headers.get("if-none-match") == tag:
                return httpx.Response(304, headers={"ETag": tag})
            return httpx.Response(200, headers={"ETag": tag}, content=json.dumps({"items": items, "next": nxt}))
        self.job_polls += 1  # the long-poll between pages: the job moves on
        if self.job_polls == 1:
            self.points += [{"seq": 1, "generation": 1, "best": -3.0}, {"seq": 2, "generation": 2, "best": -2.0}, {"seq": 3, "generation": 3, "best": -1.5}]
        elif self.job_polls == 3:
            self.points.append({"seq": 4, "generation": 4, "best": -1.0})
            self.status = "succeeded"
        return httpx.Response(200, headers={"ETag": f'"job-{self.job_polls}"'}, json=job_body(self.status))


def job_body(status: str) -> dict[str, Any]:
    t = "2026-01-01T00:00:00Z"
    return {"id": "00000000-0000-0000-0000-000000000001", "url": "/jobs/00000000-0000-0000-0000-000000000001", "kind": "generalize",
            "status": status, "progress": 0.5, "message": "", "created_at": t, "started_at": t, "finished_at": None,
            "parent_id": None, "params": {}, "role": None, "queue": "compute", "metrics": None, "error": None, "updated_at": t, "attempts": 1,
            "cancel_requested": False, "parent": None, "children": [], "outputs": []}


def test_series_follows_the_contract_to_the_end() -> None:
    service = SeriesService()
    client = Client(BASE, transport=httpx.MockTransport(service.handle), retry=FAST_RETRY)
    items = list(client.series("00000000-0000-0000-0000-000000000001", poll=0.1))
    assert [i.seq for i in items] == [1, 2, 3, 4] and all(isinstance(i, SeriesItem) for i in items)
    assert items[3].model_extra == {"generation": 4, "best": -1.0}
    series = [(q.get("since"), tag) for path, q, tag in service.log if path.endswith("/series")]
    assert series[0] == (None, None)  # from the start
    assert ("2", None) in series and ("3", None) in series  # a page of two, then the rest, each by ?since=
    assert ("3", '"series-3-3"') in series  # nothing new since: asked with its ETag (answered 304)
    assert series[-1][0] == "4" and service.status == "succeeded"  # read once more after the end, then stopped
    job_polls = [q for path, q, _ in service.log if not path.endswith("/series")]
    assert all(float(q["wait"]) == 0.1 for q in job_polls)


@pytest.mark.slow
def test_series_of_a_real_generalize_job(app: Any, api: Client, settings: Settings, celery_worker: Any) -> None:
    if "/jobs/{job_id}/series" not in app.openapi()["paths"]:
        pytest.skip("this service has no GET /jobs/{id}/series yet")
    params = {"repertories": [{"source": synergy_set(settings), "n_synergies": 2}], **GENERALIZE, "cma": {"generations": 6, "repeats": 1}}
    job = api.submit("generalize", params)
    live = list(api.series(job.id, poll=0.5))
    assert api.job(job.id).status == "succeeded"
    seqs = [i.seq for i in live]
    assert seqs == sorted(set(seqs)) and seqs[0] == 1 and len(seqs) >= 1
    again = list(api.series(job.id))  # a late reader sees the whole history
    assert [i.model_dump() for i in again] == [i.model_dump() for i in live]
    assert all("generation" in (i.model_extra or {}) for i in live)
