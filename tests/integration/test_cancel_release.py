"""Cancelling an orchestrating job while it hands out a stage's children cancels them all,
on PostgreSQL too: the cancel waits on the job's row lock for the release in flight, then
sees the children it committed."""

from __future__ import annotations

import threading
import time

from synergy_store import jobs
from synergy_store.db import session_factory, session_scope
from synergy_store.settings import Settings


def test_a_cancel_during_a_stage_release_cancels_the_children(settings: Settings) -> None:
    with session_scope(settings.database_url) as s:
        parent = jobs.create_job(s, "sweep", {}).id
        assert jobs.claim(s, parent, "orch", 30)
    writes = session_factory(settings.database_url, write=True)
    with writes() as release:
        release.begin()
        kids = [jobs.create_job(release, "sweep_cell", {}, parent_id=parent, role=f"cell:{i}").id for i in range(3)]
        assert jobs.release_to_parent(release, parent, "orch", "cells", {"_stage_children": [str(k) for k in kids]}, "cells")

        def cancel() -> None:
            with session_scope(settings.database_url) as s:
                jobs.request_cancel(s, parent)

        t = threading.Thread(target=cancel)
        t.start()
        time.sleep(0.5)
        assert t.is_alive()  # waiting for the release's transaction
        release.commit()
    t.join(timeout=30)
    with session_scope(settings.database_url, write=False) as s:
        assert jobs.get_job(s, parent).status == "cancelled"  # type: ignore[union-attr]
        assert [jobs.get_job(s, k).status for k in kids] == ["cancelled"] * 3  # type: ignore[union-attr]
