"""The service's flows on PostgreSQL + Redis: migrations round trip, claim races, API and
worker (fan-out, failure, cancel, duplicates) with the broker the production stack uses."""

from __future__ import annotations

import threading

from fastapi.testclient import TestClient

from synergy_store import jobs
from synergy_store.broker import broker_reachable, make_celery
from synergy_store.db import dispose_all, session_scope
from synergy_store.settings import Settings

from service.test_api_jobs import (  # noqa: F401  (the same tests, on these servers)
    test_cancel_queued_then_again_is_409,
    test_etag_304_and_change,
    test_idempotency_key_same_body_same_job_other_body_409,
    test_list_filters_newest_first_and_cursor,
    test_unknown_references_are_404_naming_the_field,
)
from service.test_e2e import test_small_experiment_end_to_end  # noqa: F401
from service.test_migrations import check_round_trip
from service.test_results_api import stored, test_experiment_rows_and_figures, test_sweep_nan_cells_are_null, test_synergies_npy_and_csv  # noqa: F401
from service.test_worker import (  # noqa: F401
    synergies,
    test_a_duplicate_message_runs_the_job_once,
    test_a_failing_cell_fails_the_sweep_with_the_reason,
    test_a_failing_job_is_readable_and_the_worker_lives_on,
    test_cancel_stops_a_running_job_within_seconds,
    test_generalize_runs_and_reads_back,
    test_sweep_fans_cells_out_as_child_jobs,
)


def test_postgres_upgrade_downgrade_upgrade(pg_url: str) -> None:
    migrate_url = pg_url
    from synergy_store import migrate

    migrate.downgrade(migrate_url, "base") if migrate.current(migrate_url) else None
    try:
        check_round_trip(migrate_url)
    finally:
        dispose_all()


def test_claim_race_on_postgres(settings: Settings) -> None:
    with session_scope(settings.database_url) as s:
        jid = jobs.create_job(s, "train", {}).id
    wins: list[int] = []
    barrier = threading.Barrier(8)

    def claimer(i: int) -> None:
        barrier.wait()
        with session_scope(settings.database_url) as s:
            if jobs.claim(s, jid, f"w{i}", 30):
                wins.append(i)

    threads = [threading.Thread(target=claimer, args=(i,)) for i in range(8)]
    [t.start() for t in threads]
    [t.join() for t in threads]
    assert len(wins) == 1


def test_redis_broker_settings_and_readiness(settings: Settings, client: TestClient) -> None:
    app = make_celery(settings)
    assert app.conf.broker_transport_options["visibility_timeout"] >= 24 * 3600
    assert app.conf.task_acks_late and app.conf.task_reject_on_worker_lost and app.conf.worker_prefetch_multiplier == 1
    assert broker_reachable(app)[0]
    assert client.get("/readyz").json()["checks"] == {"database": "ok", "broker": "ok"}


def test_job_reads_survive_the_server_dropping_their_connections(client: TestClient, settings: Settings) -> None:
    """GET /jobs/{id} reads on connections it does not ping first: when PostgreSQL drops
    them (a restart, an idle timeout) the first read on each fails, is replaced and retried,
    and the client sees 200, never a 500."""
    from sqlalchemy import text

    with session_scope(settings.database_url) as s:
        jid = str(jobs.create_job(s, "experiment", {"preset": "smoke"}).id)
    assert all(client.get(f"/jobs/{jid}").status_code == 200 for _ in range(5))  # the read pool holds connections now
    with session_scope(settings.database_url) as s:
        dropped = s.execute(text("SELECT count(pg_terminate_backend(pid)) FROM pg_stat_activity "
                                 "WHERE datname = current_database() AND pid <> pg_backend_pid()")).scalar()
    assert dropped >= 1
    for _ in range(5):
        r = client.get(f"/jobs/{jid}")
        assert r.status_code == 200 and r.json()["id"] == jid, r.text
