"""Policies without pickles: a stored policy is rebuilt from its JSON config and given the
weights out of its zip (``torch.load(weights_only=True)``); ``PPO.load`` and every pickle
loader are never called, and the actions equal SB3's own load. Shipped files are checked
against ``assets/policies/SHA256SUMS`` on load."""

from __future__ import annotations

import io
import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from synergy_core.training.shipped import SHIPPED_POLICY_DIR, load_shipped_policy, write_sums

NAME = "original_horizontal"


def _refuse(*_a: object, **_k: object) -> None:
    raise AssertionError("a pickle was loaded")


def test_a_stored_policy_is_loaded_with_no_pickle(monkeypatch: pytest.MonkeyPatch) -> None:
    import cloudpickle
    from stable_baselines3 import PPO

    from synergy_core.training.policy import load_policy, sb3_custom_objects

    shipped = load_shipped_policy(SHIPPED_POLICY_DIR / f"{NAME}.zip")
    obs = np.random.default_rng(0).normal(size=(256, 18)).astype(np.float32)
    sb3 = PPO.load(io.BytesIO(shipped.policy_zip), device="cpu", custom_objects=sb3_custom_objects())
    expected = np.clip(sb3.predict(obs, deterministic=True)[0], -1.0, 1.0)

    for target, name in [(pickle, "loads"), (pickle, "load"), (pickle, "Unpickler"), (cloudpickle, "loads"), (cloudpickle, "load")]:
        monkeypatch.setattr(target, name, _refuse)
    monkeypatch.setattr(PPO, "load", _refuse)
    handle = load_policy(shipped.policy_zip, shipped.config)
    np.testing.assert_array_equal(handle.predict(obs), expected)


def test_shipped_files_are_checked_against_their_sha256_sums(tmp_path: Path) -> None:
    for suffix in (".zip", ".json"):
        shutil.copy(SHIPPED_POLICY_DIR / f"{NAME}{suffix}", tmp_path / f"{NAME}{suffix}")
    with pytest.raises(ValueError, match="not listed"):
        load_shipped_policy(tmp_path / f"{NAME}.zip")
    write_sums(tmp_path)
    assert load_shipped_policy(tmp_path / f"{NAME}.zip").steps > 0
    sidecar = json.loads((tmp_path / f"{NAME}.json").read_text())
    (tmp_path / f"{NAME}.json").write_text(json.dumps(sidecar | {"steps": 1}))
    with pytest.raises(ValueError, match="does not match"):
        load_shipped_policy(tmp_path / f"{NAME}.zip")


def test_the_shipped_sums_are_current() -> None:
    listed = (SHIPPED_POLICY_DIR / "SHA256SUMS").read_text()
    for path in sorted(SHIPPED_POLICY_DIR.glob("*.zip")) + sorted(SHIPPED_POLICY_DIR.glob("*.json")):
        load_shipped_policy(path.with_suffix(".zip"))  # raises on a stale or missing line
        assert path.name in listed
