"""The repertories of every pair an arm's selection scored, in select.sh's cache: each one
missing there is prepared from its run's snapshot in the store, as ``synergy select``
prepares it (``cached_candidate``), and its own-plane errors must equal the ones the
selection recorded, float for float, or it stops. So the scored pairs can be tested from
the runs they use alone, without the arm's other runs or select.sh's searches.

    .venv/bin/python results/selection/scored_repertories.py ARM STORE

Prints a line per pair scored: the two repertories' cache file stems (``h_seed2_at_8000000``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from synergy_core.experiment.candidates import cache_stem, cached_candidate, policy_file_loader

DIR = Path(__file__).resolve().parent


def ensure_in_cache(record: dict, arm_store: Path) -> None:
    """Prepare candidate ``record`` (a ``selection.json`` candidate) into ``<arm_store>/cache``
    when it is not there, from ``<arm_store>/<run>/snapshots``, and check it against the record."""
    cache = arm_store / "cache"
    name = record["name"]
    if (cache / f"{cache_stem(name)}.json").is_file():
        return
    run = name.split("@")[0]
    source = arm_store / run / "snapshots" / Path(record["source"]).name
    if not source.is_file():
        raise SystemExit(f"{name}: {source} is missing: train its run (train_candidates.sh) first")
    print(f"{name}: preparing from {source}", file=sys.stderr)
    candidate = cached_candidate(name, policy_file_loader(source), {"source": str(source), "steps": record["steps"]}, cache)
    found = (candidate.own_error_cm, candidate.own_home_cm)
    recorded = (record["own_error_cm"], record["own_home_cm"])
    if found != recorded:
        (cache / f"{cache_stem(name)}.json").unlink()
        (cache / f"{cache_stem(name)}.npz").unlink()
        raise SystemExit(f"{name}: own-plane errors {found} differ from the selection's {recorded}")


def main(arm: str, store: Path) -> None:
    selection = json.loads((DIR / arm / "selection.json").read_text())
    candidates = {c["name"]: c for c in selection["candidates"]}
    for pair in selection["pairs"]:
        for name in (pair["horizontal"], pair["sagittal"]):
            ensure_in_cache(candidates[name], store / arm)
        print(cache_stem(pair["horizontal"]), cache_stem(pair["sagittal"]))


if __name__ == "__main__":
    main(sys.argv[1], Path(sys.argv[2]))
