"""`synergy bench --json` prints every figure docs/performance.md quotes (no timing is asserted)."""

import json
import subprocess
import sys

KEYS = {
    "closed_loop_env_steps_per_s",
    "gym_dummyvecenv_steps_per_s",
    "open_loop_control_steps_per_s",
    "python_loop_control_steps_per_s",
    "raw_mj_step_per_s_per_core",
    "generalize_seconds",
    "cpu_count",
}


def test_bench_json_has_every_figure():
    proc = subprocess.run(
        [sys.executable, "-m", "synergy_cli", "bench", "--json", "--quick"], capture_output=True, text=True, check=True, timeout=600
    )
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert KEYS <= set(result)
    assert all(result[k] > 0 for k in KEYS)
    assert result["generalize_control_steps"] == 8 * 100 * 10 * 100  # 8 targets x 100 gens x 10 candidates x 100 steps
