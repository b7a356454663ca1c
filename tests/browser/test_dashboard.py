"""The dashboard in headless Chromium: every view of a real tiny experiment, live updates
driven through the store, 304s, 503s and a 401."""

from __future__ import annotations

import os
import re
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from service.fakes import generalization_result
from synergy_store import jobs, keys, outputs, series
from synergy_store.db import session_scope
from synergy_store.settings import Settings

from .conftest import Watch, service

pytestmark = pytest.mark.slow
SHOTS = os.environ.get("SYNERGY_DASHBOARD_SHOTS")  # a folder: save a screenshot of each view


def shot(page: Any, name: str) -> None:
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(SHOTS) / f"{name}.png"), full_page=True)


def api(base: str, path: str, **kw: Any) -> Any:
    return httpx.get(f"{base}{path}", timeout=30, **kw).json()


def child(exp_job: dict, prefix: str) -> dict:
    return next(c for c in exp_job["children"] if (c["role"] or "").startswith(prefix))


def settle(page: Any) -> None:
    page.wait_for_load_state("networkidle")
    page.wait_for_timeout(300)


def test_every_view_loads_without_console_errors_or_other_origins(page: Any, site: tuple[str, Settings], experiment: dict) -> None:
    base, _ = site
    watch = Watch(page, base)
    sweep = child(experiment, "sweep:")
    sweep_job = api(base, f"/jobs/{sweep['id']}")
    views = {
        "jobs": "/ui/",
        "experiment": f"/ui/jobs/{experiment['id']}",
        "train": f"/ui/jobs/{child(experiment, 'train:')['id']}",
        "extract": f"/ui/jobs/{child(experiment, 'extract:')['id']}",
        "generalize": f"/ui/jobs/{child(experiment, 'progress')['id']}",
        "sweep": f"/ui/jobs/{sweep['id']}",
        "sweep_cell": f"/ui/jobs/{sweep_job['children'][0]['id']}",
        "evaluate": f"/ui/jobs/{child(experiment, 'evaluate:')['id']}",
    }
    for name, path in views.items():
        page.goto(base + path)
        settle(page)
        root = page.locator("[data-job-id]").first
        assert root.count() == 1, name
        if name != "jobs":
            assert page.locator("#job").get_attribute("data-status") == "succeeded", name
        shot(page, name)
    assert watch.errors == [] and watch.foreign == []
    assert any("/series" in u for u in watch.requests)


def test_list_rows_badges_and_progress_match_the_api(page: Any, site: tuple[str, Settings], experiment: dict) -> None:
    base, settings = site
    with session_scope(settings.database_url) as s:
        running = jobs.create_job(s, "train", {})
        jobs.claim(s, running.id, "test", 60)
        jobs.heartbeat(s, running.id, "test", 60, progress=0.25, message="a quarter")
    page.goto(f"{base}/ui/")
    page.wait_for_selector(f'tr.job[data-job-id="{running.id}"]')
    listed = api(base, "/jobs", params={"parent": "none", "limit": 50})["items"]
    rows = page.locator("tr.job:not(.child)")
    assert rows.count() == len(listed)
    for i, job in enumerate(listed):
        row = rows.nth(i)
        assert row.get_attribute("data-job-id") == job["id"] and row.get_attribute("data-status") == job["status"]
        assert row.locator(".badge").inner_text() == job["status"]
        assert float(row.locator("progress").get_attribute("value")) == pytest.approx(job["progress"])
        assert row.locator("td.message").inner_text() == job["message"]
    # Children nest under their parent on request.
    page.locator(f'tr.job[data-job-id="{experiment["id"]}"] button.kids').click()
    page.wait_for_selector("tr.job.child")
    kids = {r.get_attribute("data-job-id") for r in page.locator("tr.job.child").all()}
    assert kids == {c["id"] for c in experiment["children"]}
    # Filters live in the URL.
    page.select_option("select[name=kind]", "train")
    page.wait_for_function("() => [...document.querySelectorAll('tr.job')].every(r => r.querySelector('a').textContent === 'train')")
    assert "kind=train" in page.url


def test_a_progress_change_shows_without_a_reload(page: Any, site: tuple[str, Settings]) -> None:
    base, settings = site
    with session_scope(settings.database_url) as s:
        job = jobs.create_job(s, "train", {})
        jobs.claim(s, job.id, "test", 60)
    rendered = (f'tr.job[data-job-id="{job.id}"]', '#job[data-status="running"]')
    for path, selector, shown in zip(("/ui/?kind=train&status=running", f"/ui/jobs/{job.id}"), (f'tr.job[data-job-id="{job.id}"] progress', "#progress"), rendered):
        page.goto(base + path)
        page.wait_for_selector(shown)
        page.evaluate("window.__same_document = true")
        for value in (0.4, 0.7):
            with session_scope(settings.database_url) as s:
                jobs.heartbeat(s, job.id, "test", 60, progress=value, message=f"at {value}")
            t0 = time.monotonic()
            page.wait_for_function(f"() => Math.abs(document.querySelector('{selector}').value - {value}) < 1e-9", timeout=5000)
            assert time.monotonic() - t0 < 5
        assert page.evaluate("window.__same_document") is True


def test_304s_leave_the_dom_alone(page: Any, site: tuple[str, Settings], experiment: dict) -> None:
    base, _ = site
    statuses: list[int] = []
    page.on("response", lambda r: statuses.append(r.status) if "/jobs?" in r.url else None)
    page.goto(f"{base}/ui/?kind=experiment&status=succeeded")
    page.wait_for_selector("tr.job")
    page.evaluate("""() => { window.__mutations = 0;
        new MutationObserver((m) => { window.__mutations += m.length; })
          .observe(document.getElementById('rows'), {subtree: true, childList: true, attributes: true, characterData: true}); }""")
    page.wait_for_timeout(3500)
    assert statuses.count(304) >= 2 and page.evaluate("window.__mutations") == 0


def test_sweep_cells_turn_from_pending_to_done_as_the_series_grows(page: Any, site: tuple[str, Settings]) -> None:
    base, settings = site
    params = {"sources": ["a", "b"], "lh_values": [0, 1, 2], "ls_values": [0, 1, 2], "task": {"target_set": "frontal"}}
    with session_scope(settings.database_url) as s:
        sw = jobs.create_job(s, "sweep", params)
        jobs.claim(s, sw.id, "test", 60)
        cells = {(lh, ls): jobs.create_job(s, "sweep_cell", {}, parent_id=sw.id, role=f"cell:{lh}:{ls}").id for lh in range(3) for ls in range(3) if lh + ls}
    page.goto(f"{base}/ui/jobs/{sw.id}")
    page.wait_for_selector("td[data-state]")
    state = lambda lh, ls: page.locator(f'td[data-lh="{lh}"][data-ls="{ls}"]').get_attribute("data-state")  # noqa: E731
    assert state(0, 0) == "na" and page.locator('td[data-lh="0"][data-ls="0"]').inner_text() == "n/a"
    assert all(state(lh, ls) == "pending" for lh, ls in cells)
    errors = {(1, 0): 6.5, (0, 1): 9.2, (1, 1): 2.0, (2, 1): 0.7}
    for (lh, ls), err in errors.items():
        with session_scope(settings.database_url) as s:
            series.append(s, sw.id, [{"L_h": lh, "L_s": ls, "target_error_cm": {"mean": err, "std": 0.1}, "home_error_cm": {"mean": 0.5, "std": None},
                                      "job_id": str(cells[(lh, ls)]), "generalization_id": str(cells[(lh, ls)])}])
        page.wait_for_function(f"""() => document.querySelector('td[data-lh="{lh}"][data-ls="{ls}"]').dataset.state === 'done'""", timeout=6000)
        assert page.locator(f'td[data-lh="{lh}"][data-ls="{ls}"] a').inner_text() == f"{err:.2g}"
    assert [(lh, ls) for lh, ls in cells if state(lh, ls) == "pending"] == [(0, 2), (1, 2), (2, 0), (2, 2)]
    best = page.locator("td.best")
    assert best.count() == 1 and (best.get_attribute("data-lh"), best.get_attribute("data-ls")) == ("2", "1")
    assert page.locator('td[data-lh="1"][data-ls="1"] a').get_attribute("href") == f"/ui/jobs/{cells[(1, 1)]}"
    shot(page, "sweep_filling")


def test_a_cell_of_a_chunk_job_links_to_its_own_result(page: Any, site: tuple[str, Settings]) -> None:
    """A chunk job stores several cells: the map's link names the cell, and the job's page
    shows that cell's errors, not the chunk's first."""
    base, settings = site
    params = {"sources": ["a", "b"], "lh_values": [0, 1], "ls_values": [0, 1], "task": {"target_set": "frontal"}}
    with session_scope(settings.database_url) as s:
        sw = jobs.create_job(s, "sweep", params)
        jobs.claim(s, sw.id, "test", 60)
        chunk = jobs.create_job(s, "sweep_chunk", {}, parent_id=sw.id, role="chunk:0")
        rows = {tuple(c): outputs.save_generalization(s, chunk.id, generalization_result(c, seed=i)).id for i, c in enumerate(([1, 0], [1, 1]))}
        for (lh, ls), gid in rows.items():
            series.append(s, sw.id, [{"L_h": lh, "L_s": ls, "target_error_cm": {"mean": 1.0 + lh + ls, "std": 0.1}, "home_error_cm": {"mean": 0.5, "std": 0.1},
                                      "job_id": str(chunk.id), "generalization_id": str(gid), "chunk": True}])
    page.goto(f"{base}/ui/jobs/{sw.id}")
    link = page.locator('td[data-lh="1"][data-ls="1"] a')
    link.wait_for(timeout=6000)
    assert link.get_attribute("href") == f"/ui/jobs/{chunk.id}?generalization={rows[(1, 1)]}"
    link.click()
    page.wait_for_selector("table.errors")
    assert "L = 1 + 1" in page.locator("h2", has_text="errors per target").inner_text()


def test_nulls_show_as_na_never_zero(page: Any, site: tuple[str, Settings], experiment: dict) -> None:
    base, settings = site
    with session_scope(settings.database_url) as s:
        job = jobs.create_job(s, "train", {"task": {"target_set": "horizontal"}})
        jobs.claim(s, job.id, "test", 60)
        jobs.heartbeat(s, job.id, "test", 60, progress=0.1, metrics={"steps": 100, "home_error_cm": None, "approx_kl": 0.0})
    page.goto(f"{base}/ui/jobs/{job.id}")
    page.wait_for_selector("#metrics th")
    cells = dict(zip(page.locator("#metrics th").all_inner_texts(), page.locator("#metrics td").all_inner_texts()))
    assert cells["home_error_cm"] == "n/a" and cells["approx_kl"] == "0" and cells["steps"] == "100"
    # The experiment's sweeps: L' = 0 is n/a in the map, and nowhere a 0.
    page.goto(f"{base}/ui/jobs/{experiment['id']}")
    page.wait_for_selector('table.map td[data-state="done"]')
    for cell in page.locator('table.map td[data-state="na"]').all():
        assert cell.inner_text() == "n/a"
    exp = api(base, experiment["outputs"][0]["url"])
    nulls = [r for r in exp["rows"] if r["initial_error_cm"]["mean"] is None]
    for r in nulls:
        assert page.locator(f'tr[data-key="{key(r)}"] td[data-col="home"]').inner_text() == "n/a"


def key(r: dict) -> str:
    return "|".join("" if v is None else str(v) for v in (r["target_set"], r["method"], r["source"], r["L_h"], r["L_s"], r.get("arm") or "original"))


def mean_std(text: str) -> tuple[float, float] | None:
    if text == "n/a":
        return None
    m = re.fullmatch(r"(\S+) ± (\S+)", text)
    assert m, text
    return float(m[1]), float(m[2])


def test_table3_equals_the_experiment_and_every_figure_loads(page: Any, site: tuple[str, Settings], experiment: dict) -> None:
    base, _ = site
    exp = api(base, experiment["outputs"][0]["url"])
    page.goto(f"{base}/ui/jobs/{experiment['id']}")
    table = page.locator('table[data-testid="table3"]')
    page.wait_for_function("() => document.querySelector('table[data-testid=table3] td[data-col=target]')?.textContent.includes('±')")
    rows = table.locator("tbody tr")
    assert rows.count() == len(exp["rows"])
    for i, r in enumerate(exp["rows"]):
        row = rows.nth(i)
        col = lambda c: row.locator(f'td[data-col="{c}"]').inner_text()  # noqa: E731
        assert (col("target_set"), col("method"), col("source")) == (r["target_set"], r["method"], r["source"])
        for c, field in (("target", "target_error_cm"), ("home", "initial_error_cm")):
            shown, want = mean_std(col(c)), r[field]
            if want["mean"] is None:
                assert shown is None
            else:
                assert shown is not None and shown[0] == pytest.approx(want["mean"], rel=5e-3) and shown[1] == pytest.approx(want["std"], rel=5e-2, abs=1e-3)
    page.wait_for_function("() => { const i = [...document.querySelectorAll('.gallery img')]; return i.length > 0 && i.every(x => x.complete && x.naturalWidth > 0); }")
    assert page.locator(".gallery img").count() == len(exp["figures"]) > 0
    assert page.locator("table.map").count() >= 2


def test_a_downloaded_npy_equals_the_json(page: Any, site: tuple[str, Settings], experiment: dict, tmp_path: Path) -> None:
    base, _ = site
    extract = api(base, f"/jobs/{child(experiment, 'extract:')['id']}")
    syn_url = extract["outputs"][-1]["url"] if extract["outputs"][-1]["type"] == "synergy_set" else next(o["url"] for o in extract["outputs"] if o["type"] == "synergy_set")
    page.goto(f"{base}/ui/jobs/{extract['id']}")
    link = page.locator('a.dl[data-file^="W"][data-file$=".npy"]').first
    link.wait_for()
    L = int(re.match(r"W(\d+)-", link.get_attribute("data-file"))[1])  # type: ignore[index]
    with page.expect_download() as dl:
        link.click()
    path = tmp_path / "W.npy"
    dl.value.save_as(path)
    W = np.load(path, allow_pickle=False)
    want = np.array(api(base, syn_url, params={"n": L})["synergies"][str(L)]["W"])
    assert W.shape == want.shape == (1400, L) and np.allclose(W, want)
    size = page.locator("a.dl[data-file='" + link.get_attribute("data-file") + "'] + .size").inner_text()
    assert size.endswith("KB") and float(size.split()[0]) == pytest.approx(path.stat().st_size / 1024, abs=0.1)


def test_two_503s_show_reconnecting_then_it_recovers(page: Any, site: tuple[str, Settings]) -> None:
    base, _ = site
    failed: list[str] = []

    def flaky(route: Any) -> None:
        if len(failed) < 3:
            failed.append(route.request.url)
            route.fulfill(status=503, body='{"detail":"down","message":"down"}', content_type="application/json")
        else:
            route.continue_()

    page.route(re.compile(r".*/jobs\?.*"), flaky)
    page.goto(f"{base}/ui/")
    page.wait_for_selector("#banner:not([hidden])")
    page.wait_for_selector("#banner[hidden]", state="attached", timeout=10000)
    page.wait_for_selector("tr.job")
    assert len(failed) == 3


def test_a_401_shows_the_key_prompt_and_the_key_never_enters_a_url(page: Any, tmp_path: Path) -> None:
    with service(tmp_path, auth="required") as (base, settings):
        with session_scope(settings.database_url) as s:
            _, key = keys.create_key(s, ["read"])
            jobs.create_job(s, "train", {})
        watch = Watch(page, base)
        page.goto(f"{base}/ui/")
        page.wait_for_selector("#key-prompt[open]")
        shot(page, "key_prompt")
        page.fill("#key-input", key)
        page.click("#key-form button")
        page.wait_for_selector("tr.job")
        assert page.evaluate("sessionStorage.getItem('synergy.apiKey')") == key
        assert not any(key in u for u in watch.requests) and key not in page.url
        assert watch.foreign == []


def snippet_texts(page: Any) -> list[str]:
    page.wait_for_selector("#snippets .snippet pre")
    return page.locator("#snippets .snippet pre").all_inner_texts()


def test_snippets_send_the_key_only_where_the_server_asks_for_one(page: Any, site: tuple[str, Settings], tmp_path: Path) -> None:
    """Open (the embedded default on localhost): the copyable curl and Python carry no
    Authorization header and run as copied. With keys required: both send SYNERGY_API_KEY."""
    base, settings = site
    with session_scope(settings.database_url) as s:
        job = jobs.create_job(s, "train", {})
    page.goto(f"{base}/ui/jobs/{job.id}")
    curl, py = snippet_texts(page)
    assert "Authorization" not in curl + py and "SYNERGY_API_KEY" not in curl + py
    assert curl == f"curl -s '{base}/jobs/{job.id}'"
    assert py == f'import httpx\ndata = httpx.get("{base}/jobs/{job.id}").json()'
    with service(tmp_path, auth="required") as (keyed_base, keyed_settings):
        with session_scope(keyed_settings.database_url) as s:
            _, key = keys.create_key(s, ["read"])
            keyed_job = jobs.create_job(s, "train", {})
        page.goto(f"{keyed_base}/ui/jobs/{keyed_job.id}")
        page.wait_for_selector("#key-prompt[open]")
        page.fill("#key-input", key)
        page.click("#key-form button")
        curl, py = snippet_texts(page)
        assert curl == f"curl -s -H \"Authorization: Bearer $SYNERGY_API_KEY\" '{keyed_base}/jobs/{keyed_job.id}'"
        assert "import os, httpx" in py and "Bearer {os.environ['SYNERGY_API_KEY']}" in py and key not in curl + py


def test_cancel_of_a_job_that_just_finished_shows_the_409(page: Any, site: tuple[str, Settings]) -> None:
    base, settings = site
    with session_scope(settings.database_url) as s:
        job = jobs.create_job(s, "train", {})
        jobs.claim(s, job.id, "test", 60)
    held: list[Any] = []
    pattern = re.compile(rf".*/jobs/{job.id}\?wait=.*")
    page.route(pattern, held.append)  # the page does not learn of the finish before the click
    page.goto(f"{base}/ui/jobs/{job.id}")
    page.wait_for_selector("#cancel:visible")
    with session_scope(settings.database_url) as s:
        jobs.finish(s, job.id, "test", "succeeded")
    page.click("#cancel")
    page.wait_for_selector("#notice:not([hidden])")
    text = page.locator("#notice").inner_text()
    assert text.startswith("cannot cancel") and "already succeeded" in text
    for route in held:
        route.continue_()
    page.unroute(pattern)
    page.wait_for_selector('#job[data-status="succeeded"]')
    assert page.locator("#cancel").is_hidden()
