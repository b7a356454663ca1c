"""GET /jobs/{id}/series: gapless seq, since/next, ETag and 304, 404/422, auth; and what
the worker appends while real jobs run (PPO updates, CMA-ES generations, sweep cells)."""

from __future__ import annotations

import threading
import uuid
from typing import Any

import pytest
from fastapi.testclient import TestClient

from synergy_store import jobs, series
from synergy_store.db import session_scope
from synergy_store.settings import Settings

from .conftest import wait_for
from .fakes import add_synergy_set
from .test_auth import a_job, auth_settings, bearer, new_key, secured  # noqa: F401  (fixtures)

CMA = {"generations": 6, "repeats": 1}


def _job(settings: Settings, kind: str = "train") -> uuid.UUID:
    with session_scope(settings.database_url) as s:
        return jobs.create_job(s, kind, {}).id


def test_appends_are_gapless_even_when_writers_race(settings: Settings) -> None:
    jid = _job(settings)

    def writer(k: int) -> None:
        for i in range(10):
            with session_scope(settings.database_url) as s:
                series.append(s, jid, [{"writer": k, "i": i}])

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    with session_scope(settings.database_url, write=False) as s:
        items = series.read(s, jid, 0, 100)
    assert [p["seq"] for p in items] == list(range(1, 31))
    assert sorted((p["writer"], p["i"]) for p in items) == [(k, i) for k in range(3) for i in range(10)]


def test_since_next_etag_and_304(client: TestClient, settings: Settings) -> None:
    jid = _job(settings)
    url = f"/jobs/{jid}/series"
    empty = client.get(url)
    assert empty.status_code == 200 and empty.json() == {"items": [], "next": 0}
    with session_scope(settings.database_url) as s:
        series.append(s, jid, [{"steps": 100, "return": -1.0, "target_error_cm": 5.0, "home_error_cm": float("nan")}, {"steps": 200}])
    first = client.get(url)
    body = first.json()
    assert [p["seq"] for p in body["items"]] == [1, 2] and body["next"] == 2
    assert body["items"][0]["home_error_cm"] is None  # NaN is stored as null
    tag = first.headers["etag"]
    again = client.get(url, headers={"If-None-Match": tag})
    assert again.status_code == 304 and again.content == b""
    assert client.get(url, params={"since": 2}).json() == {"items": [], "next": 2}
    with session_scope(settings.database_url) as s:
        series.append(s, jid, [{"steps": 300}])
    changed = client.get(url, headers={"If-None-Match": tag})
    assert changed.status_code == 200 and changed.headers["etag"] != tag and changed.json()["next"] == 3
    tail = client.get(url, params={"since": 2}).json()
    assert [p["steps"] for p in tail["items"]] == [300]
    page = client.get(url, params={"limit": 2}).json()
    assert page["next"] == 2 and len(page["items"]) == 2


@pytest.mark.parametrize("params", [{"since": -1}, {"limit": 0}, {"limit": 10**6}, {"since": "x"}])
def test_bad_queries_are_422(client: TestClient, settings: Settings, params: dict) -> None:
    r = client.get(f"/jobs/{_job(settings)}/series", params=params)
    assert r.status_code == 422 and list(params)[0] in r.json()["message"]


def test_unknown_job_404_malformed_422(client: TestClient) -> None:
    assert client.get(f"/jobs/{uuid.uuid4()}/series").status_code == 404
    assert client.get("/jobs/nope/series").status_code == 422


def test_a_real_ppo_job_appends_one_point_per_update(client: TestClient, celery_worker: Any) -> None:
    body = {"kind": "train", "params": {"preset": "smoke", "total_steps": 12800, "task": {"target_set": "horizontal"}}}
    job = wait_for(client, client.post("/jobs", json=body).json()["id"], timeout=300)
    assert job["status"] == "succeeded", job["error"]
    items = client.get(f"/jobs/{job['id']}/series").json()["items"]
    policy = client.get(job["outputs"][0]["url"]).json()
    curve = policy["learning_curve"]
    assert len(items) == len(curve) >= 2
    for point, row in zip(items, curve):
        assert point["steps"] == row["steps"] and point["return"] == pytest.approx(row["mean_return"])
        assert point["target_error_cm"] == pytest.approx(row["target_error_cm"]) and point["home_error_cm"] == pytest.approx(row["home_error_cm"])
    assert [p["steps"] for p in items] == sorted(p["steps"] for p in items)


def test_generalize_and_sweep_append_generations_and_cells(client: TestClient, celery_worker: Any, settings: Settings) -> None:
    with session_scope(settings.database_url) as s:
        sources = [str(add_synergy_set(s, seed=i, max_l=2)) for i in range(2)]
    reps = [{"source": sources[0], "n_synergies": 2}, {"source": sources[1], "n_synergies": 1}]
    gen = wait_for(client, client.post("/jobs", json={"kind": "generalize", "params": {"repertories": reps, "cma": CMA}}).json()["id"])
    assert gen["status"] == "succeeded", gen["error"]
    points = client.get(f"/jobs/{gen['id']}/series").json()["items"]
    gens = [p["generation"] for p in points]  # what the search reported: at most every 5th, and the last
    assert gens == sorted(set(gens)) and gens[-1] == 6
    assert all(p["error_cm"] > 0 and {"best", "mean"} <= set(p) for p in points)
    # G is minus a cost, so negative; the best sample's is at least the population's mean.
    assert all(p["mean"] <= p["best"] < 0 for p in points)

    body = {"kind": "sweep", "params": {"sources": sources, "lh_values": [0, 1, 2], "ls_values": [0, 1], "cma": {"generations": 2, "repeats": 2}}}
    sw = wait_for(client, client.post("/jobs", json=body).json()["id"])
    assert sw["status"] == "succeeded", sw["error"]
    cells = client.get(f"/jobs/{sw['id']}/series").json()["items"]
    assert [c["seq"] for c in cells] == list(range(1, 6))
    assert sorted((c["L_h"], c["L_s"]) for c in cells) == [(0, 1), (1, 0), (1, 1), (2, 0), (2, 1)]
    result = client.get(sw["outputs"][0]["url"]).json()
    for c in cells:
        i, j = result["lh_values"].index(c["L_h"]), result["ls_values"].index(c["L_s"])
        assert c["target_error_cm"]["mean"] == pytest.approx(result["target_error_mean"][i][j])
        assert c["target_error_cm"]["std"] == pytest.approx(result["target_error_std"][i][j])
        assert c["home_error_cm"]["mean"] == pytest.approx(result["home_error_mean"][i][j])
        g = client.get(f"/generalizations/{c['generalization_id']}").json()
        assert g["job_id"] == c["job_id"] and g["n_synergies"] == [c["L_h"], c["L_s"]]


def test_series_needs_the_same_key_as_the_job_and_the_pages_need_none(secured: TestClient, auth_settings: Settings) -> None:  # noqa: F811  (pytest fixtures)
    jid = a_job(auth_settings)
    assert secured.get(f"/jobs/{jid}/series").status_code == 401
    assert secured.get(f"/jobs/{jid}/series", headers=bearer("syn_nope_nope")).status_code == 401
    assert secured.get(f"/jobs/{jid}/series", headers=bearer(new_key(auth_settings, "submit"))).status_code == 403
    read = bearer(new_key(auth_settings, "read"))
    assert secured.get(f"/jobs/{jid}", headers=read).status_code == secured.get(f"/jobs/{jid}/series", headers=read).status_code == 200
    # The dashboard's shells hold no data; their scripts call the API with the key.
    assert secured.get("/", follow_redirects=False).headers["location"] == "/ui/"
    page = secured.get(f"/ui/jobs/{jid}")
    assert page.status_code == 200 and f'data-job-id="{jid}"' in page.text
    assert secured.get("/ui/static/js/api.js").status_code == 200
