"""GET /jobs?parent= (a job's children, or `none` for top-level jobs) and the list's ETag."""

from __future__ import annotations

from fastapi.testclient import TestClient

from synergy_store import jobs
from synergy_store.db import session_scope
from synergy_store.settings import Settings


def test_parent_filter_and_list_etag(client: TestClient, settings: Settings) -> None:
    with session_scope(settings.database_url) as s:
        top = jobs.create_job(s, "sweep", {})
        kids = {str(jobs.create_job(s, "sweep_cell", {}, parent_id=top.id, role=f"cell:{i}:1").id) for i in range(3)}
        other = jobs.create_job(s, "train", {})
    assert {j["id"] for j in client.get("/jobs", params={"parent": str(top.id)}).json()["items"]} == kids
    assert {j["id"] for j in client.get("/jobs", params={"parent": "none"}).json()["items"]} == {str(top.id), str(other.id)}
    r = client.get("/jobs", params={"parent": "neither"})
    assert r.status_code == 422 and "parent" in r.json()["message"]

    first = client.get("/jobs")
    tag = first.headers["etag"]
    assert client.get("/jobs", headers={"If-None-Match": tag}).status_code == 304
    with session_scope(settings.database_url) as s:
        s.get(type(other), other.id).progress = 0.5
    changed = client.get("/jobs", headers={"If-None-Match": tag})
    assert changed.status_code == 200 and changed.headers["etag"] != tag
