"""Policies without pickles: a stored policy is rebuilt from its JSON config and given the
weights (``torch.load(weights_only=True)``); ``PPO.load`` and every pickle loader are never
called, and the actions equal SB3's own load. Shipped files are weights and a JSON sidecar,
checked against ``assets/policies/SHA256SUMS`` on every load."""

from __future__ import annotations

import io
import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from synergy_core.experiment import files
from synergy_core.training.shipped import SHIPPED_POLICY_DIR, load_shipped_policy, write_sums

NAME = "original_horizontal"


def _refuse(*_a: object, **_k: object) -> None:
    raise AssertionError("a pickle was loaded")


def test_a_stored_policy_is_loaded_with_no_pickle(monkeypatch: pytest.MonkeyPatch) -> None:
    import cloudpickle
    from stable_baselines3 import PPO

    from synergy_core.training.policy import load_policy, load_policy_weights, sb3_custom_objects

    shipped = load_shipped_policy(SHIPPED_POLICY_DIR / f"{NAME}.pt")
    obs = np.random.default_rng(0).normal(size=(256, 18)).astype(np.float32)
    sb3 = PPO.load(io.BytesIO(shipped.policy_zip), device="cpu", custom_objects=sb3_custom_objects())
    expected = np.clip(sb3.predict(obs, deterministic=True)[0], -1.0, 1.0)

    for target, name in [(pickle, "loads"), (pickle, "load"), (pickle, "Unpickler"), (cloudpickle, "loads"), (cloudpickle, "load")]:
        monkeypatch.setattr(target, name, _refuse)
    monkeypatch.setattr(PPO, "load", _refuse)
    handle = load_policy(shipped.policy_zip, shipped.config)
    np.testing.assert_array_equal(handle.predict(obs), expected)
    weights, config, _ = files.load_policy_file(SHIPPED_POLICY_DIR / f"{NAME}.pt")  # as an experiment reads it
    np.testing.assert_array_equal(load_policy_weights(weights, config).predict(obs), expected)


def test_shipped_files_are_checked_against_their_sha256_sums(tmp_path: Path) -> None:
    for suffix in (".pt", ".json"):
        shutil.copy(SHIPPED_POLICY_DIR / f"{NAME}{suffix}", tmp_path / f"{NAME}{suffix}")
    with pytest.raises(ValueError, match="not listed"):
        load_shipped_policy(tmp_path / f"{NAME}.pt")
    write_sums(tmp_path)
    assert load_shipped_policy(tmp_path / f"{NAME}.pt").steps > 0
    sidecar = json.loads((tmp_path / f"{NAME}.json").read_text())
    (tmp_path / f"{NAME}.json").write_text(json.dumps(sidecar | {"steps": 1}))
    with pytest.raises(ValueError, match="does not match"):
        load_shipped_policy(tmp_path / f"{NAME}.pt")
    with pytest.raises(ValueError, match="does not match"):
        files.load_policy_file(tmp_path / f"{NAME}.pt")


def test_the_shipped_sums_are_current() -> None:
    listed = (SHIPPED_POLICY_DIR / "SHA256SUMS").read_text()
    for path in sorted(SHIPPED_POLICY_DIR.glob("*.pt")) + sorted(SHIPPED_POLICY_DIR.glob("*.json")):
        load_shipped_policy(path.with_suffix(".pt"))  # raises on a stale or missing line
        assert path.name in listed


def test_the_store_keeps_weights_and_the_download_is_made_on_demand(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A policy row holds the network's state_dict (no pickle) beside its JSON config; the
    worker's handle acts like the trained policy without a pickle, and the SB3 zip made
    for a download loads with ``PPO.load`` and acts the same."""
    from stable_baselines3 import PPO

    from synergy_core.results import weights_of
    from synergy_core.training.policy import load_policy, sb3_zip
    from synergy_store import migrate, outputs
    from synergy_store.db import dispose_all, session_scope
    from synergy_store.models import Policy
    from synergy_worker.steps import policy_handle

    shipped = load_shipped_policy(SHIPPED_POLICY_DIR / f"{NAME}.pt")
    obs = np.random.default_rng(1).normal(size=(64, 18)).astype(np.float32)
    expected = load_policy(shipped.policy_zip, shipped.config).predict(obs)
    url = f"sqlite:///{tmp_path / 's.sqlite'}"
    try:
        migrate.upgrade(url)
        with session_scope(url) as s:
            from synergy_store import jobs

            job = jobs.create_job(s, "train", {})
            pid = outputs.save_policy(s, job.id, shipped, {"name": "original"}, "horizontal").id
        with session_scope(url) as s:
            row = s.get(Policy, pid)
            assert row.weights == weights_of(shipped.policy_zip) and not hasattr(row, "policy_zip")
            weights, config = row.weights, row.config
            for target, name in [(pickle, "loads"), (pickle, "load"), (pickle, "Unpickler")]:
                monkeypatch.setattr(target, name, _refuse)
            np.testing.assert_array_equal(policy_handle(row).predict(obs), expected)
        monkeypatch.undo()
        downloaded = PPO.load(io.BytesIO(sb3_zip(weights, config)), device="cpu")
        np.testing.assert_array_equal(np.clip(downloaded.predict(obs, deterministic=True)[0], -1.0, 1.0), expected)
    finally:
        dispose_all()
