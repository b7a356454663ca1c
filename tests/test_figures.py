"""Every figure function renders PNG bytes of a sane size from small synthetic inputs."""

from __future__ import annotations

import io

import matplotlib.image as mpimg
import numpy as np
import pytest

from synergy_core import figures
from synergy_core.results import GeneralizationResult, SweepResult
from synergy_core.synergies import decode
from synergy_core.targets import direction_angles

PNG = b"\x89PNG\r\n\x1a\n"
HOME = np.array([0.21, 0.0, 0.24])
N, T, M = 8, 100, 7


def check_png(data: bytes, min_px: int = 200) -> np.ndarray:
    assert isinstance(data, bytes) and data.startswith(PNG)
    img = mpimg.imread(io.BytesIO(data), format="png")
    h, w = img.shape[:2]
    assert min_px <= h <= 4000 and min_px <= w <= 4000, img.shape
    assert img.std() > 0.01  # not blank
    return img


def circle_paths(n: int = N, plane: tuple[int, int] = (0, 1), seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Hand paths out to targets on a 15 cm circle and back, with a little noise."""
    rng = np.random.default_rng(seed)
    th = direction_angles(n)
    d = np.zeros((n, 3))
    d[:, plane[0]], d[:, plane[1]] = np.sin(th), np.cos(th)
    targets = HOME + 0.15 * d
    s = np.sin(np.linspace(0, np.pi, T + 1)) ** 2
    hand = HOME + s[None, :, None] * (targets - HOME)[:, None, :] + 0.003 * rng.standard_normal((n, T + 1, 3))
    return hand, targets


def fake_simulate(W: np.ndarray):
    """A stand-in for the physics: the hand moves with the cumulative torque of 3 joints."""

    def simulate_hand(torques: np.ndarray) -> np.ndarray:
        b = torques.shape[0]
        steps = np.cumsum(torques[..., :3], axis=1) * 0.01
        return HOME + np.concatenate([np.zeros((b, 1, 3)), steps], axis=1)

    return simulate_hand


@pytest.fixture(scope="module")
def sweep() -> SweepResult:
    rng = np.random.default_rng(1)
    vals = list(range(0, 5))
    mean = rng.uniform(0.4, 12.0, (5, 5))
    mean[0, 0] = np.nan
    std = rng.uniform(0.1, 3.0, (5, 5))
    std[0, 0] = np.nan
    cells = rng.uniform(0.1, 15, (5, 5, 3, N))
    cells[0, 0] = np.nan
    return SweepResult(
        lh_values=vals,
        ls_values=vals,
        target_error_mean=mean,
        target_error_std=std,
        home_error_mean=mean * 0.5,
        home_error_std=std * 0.5,
        cell_errors_cm=cells,
        cell_home_errors_cm=cells * 0.5,
    )


def test_hand_trajectories():
    hand, targets = circle_paths()
    check_png(figures.hand_trajectories_png(hand, targets, HOME, "horizontal policy"))
    check_png(figures.hand_trajectories_png(hand, targets, None, "no projections", projections=False, t_target=None))
    sets = {name: circle_paths(n, plane, k) for k, (name, n, plane) in enumerate(
        [("horizontal", 8, (0, 1)), ("sagittal", 8, (0, 2)), ("frontal", 32, (1, 2)), ("upper", 8, (0, 1))])}
    check_png(figures.hand_trajectories_sets_png(sets, HOME))
    with pytest.raises(ValueError):
        figures.hand_trajectories_png(hand, targets[:3], HOME)


def test_learning_curve():
    rng = np.random.default_rng(2)
    curves = {
        name: [
            {"steps": s, "mean_return": -50 + 4 * k + rng.normal(), "target_error_cm": 20 * 0.8**k,
             "home_error_cm": 10 * 0.85**k, "wall_s": 1.0 * k}
            for k, s in enumerate(range(0, 200_000, 10_000))
        ]
        for name in ("horizontal", "sagittal")
    }
    curves["empty"] = []
    check_png(figures.learning_curve_png(curves))
    check_png(figures.learning_curve_png({"none": []}))
    # A curve read back from a progress log has errors but no return: that panel says so.
    check_png(figures.learning_curve_png({"from a log": [{"steps": 6400 * k, "target_error_cm": 20.0 / k, "home_error_cm": 10.0 / k} for k in range(1, 40)]}))


def test_r2_curve():
    curves = {"horizontal": 1 - 0.5 * 0.45 ** np.arange(8), "sagittal": 1 - 0.6 * 0.5 ** np.arange(8)}
    check_png(figures.r2_curve_png(curves))


def test_synergy_waveforms():
    rng = np.random.default_rng(3)
    check_png(figures.synergy_waveforms_png(rng.uniform(0, 1, (2 * T * M, 4)) ** 4, "horizontal, L = 4"))
    check_png(figures.synergy_waveforms_png(np.zeros((2 * T * M, 0))), min_px=100)
    muscles = tuple(f"m{i}" for i in range(2 * M))
    check_png(figures.synergy_waveforms_png(rng.uniform(0, 1, (T * 2 * M, 3)), "excitations", joint_names=muscles, split=False))
    with pytest.raises(ValueError):
        figures.synergy_waveforms_png(np.ones((1399, 2)))


def test_activity_vs_direction():
    rng = np.random.default_rng(4)
    H = rng.uniform(0, 2, (5, N))
    check_png(figures.activity_vs_direction_png(H, "horizontal, L = 5"))
    check_png(figures.activity_vs_direction_png(H, kind="line"))


def test_error_maps(sweep):
    check_png(figures.error_map_png(sweep, "frontal", paper_cell=(3, 2)))
    check_png(figures.error_map_png(sweep, "frontal, linear", None, log=False, show_std=True))
    maps = {name: sweep for name in ("frontal", "upper", "shorter arm", "longer arm")}
    check_png(figures.error_maps_png(maps, paper_cells={"frontal": (3, 2), "upper": (4, 4)}))


def _generalization(L: int = 4, R: int = 2, G: int = 40):
    rng = np.random.default_rng(5)
    W = rng.uniform(0, 0.05, (2 * T * M, L))
    hand, targets = circle_paths(N, (1, 2))
    snapshots = [1, 5, 10, 20, 40]
    h = rng.uniform(0, 1, (R, N, L))
    err = 15 * np.exp(-np.arange(1, G + 1) / 10)[None, :, None] * rng.uniform(0.5, 1.5, (R, 1, N))
    return W, GeneralizationResult(
        targets=targets,
        h=h,
        torques=np.clip(decode(W, h), -1, 1),
        hand=np.broadcast_to(hand, (R, N, T + 1, 3)).copy(),
        target_error_cm=err[:, -1],
        home_error_cm=rng.uniform(0, 2, (R, N)),
        fitness_history=-err * 3,
        error_history_cm=err,
        mean_snapshots=rng.uniform(0, 1, (R, N, len(snapshots), L)) * np.linspace(0.1, 1, len(snapshots))[:, None],
        snapshot_generations=snapshots,
        n_synergies=[L],
        generations=G,
    )


def test_cma_progress():
    W, res = _generalization()
    sim = fake_simulate(W)
    check_png(figures.cma_progress_png(res, W, sim, [0, 3], home=HOME))
    check_png(figures.cma_progress_png(res, W, sim, [2], repeat=1, generations=[1, 10, 40], view="plane"))
    with pytest.raises(ValueError):
        figures.cma_progress_png(res, W[:, :2], sim, [0])


def test_cma_progress_without_history():
    W, res = _generalization()
    res.error_history_cm = np.zeros((2, 0, N))
    res.fitness_history = np.zeros((2, 0, N))
    res.mean_snapshots = np.zeros((2, N, 0, 4))
    res.snapshot_generations = []
    check_png(figures.cma_progress_png(res, W, fake_simulate(W), [0]))


def test_table():
    rows = [
        {"target_set": "frontal", "method": "synergies", "source": "horizontal+sagittal", "L_h": 5, "L_s": 4,
         "target_error_cm": {"mean": 0.621, "std": 0.331}, "initial_error_cm": {"mean": 0.411, "std": 0.164}},
        {"target_set": "frontal", "method": "policy", "source": "horizontal", "L_h": None, "L_s": None,
         "target_error_cm": {"mean": 9.52, "std": 5.69}, "initial_error_cm": {"mean": 0.618, "std": 0.23}},
    ]
    check_png(figures.table_png(rows), min_px=80)
    check_png(figures.table_png([]), min_px=60)


def test_deterministic_and_style_restored(sweep):
    import matplotlib

    a = figures.error_map_png(sweep, "same", (1, 1))
    b = figures.error_map_png(sweep, "same", (1, 1))
    assert a == b
    before = dict(matplotlib.rcParams)
    figures.r2_curve_png({"x": np.linspace(0.5, 1, 8)})
    assert dict(matplotlib.rcParams) == before


def test_never_imports_pyplot():
    import subprocess
    import sys

    code = (
        "import sys; from synergy_core import figures; "
        "figures.r2_curve_png({'a': [0.5, 0.9, 1.0]}); "
        "figures.activity_vs_direction_png([[1.0, 2.0, 3.0]]); "
        "assert 'matplotlib.pyplot' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)

def test_cma_progress_with_the_real_arm():
    """The simulate_hand the service passes: the batched MuJoCo rollout of an Simulators."""
    from synergy_core.bodies import body_of
    from synergy_core.generalize import Simulators
    from synergy_core.params import TaskParams
    from synergy_core.simulate import simulate_controls
    from synergy_core.task import ReachingTask

    arm = body_of(None)
    task = ReachingTask.from_params(TaskParams(target_set="frontal"), arm)
    sims = Simulators.build(arm, task, nthread=1)
    try:
        W, res = _generalization()
        res.targets = task.targets
        check_png(figures.cma_progress_png(
            res, W, lambda a: simulate_controls(sims.sim, sims.kin, a).hand, [1], home=task.home))
    finally:
        sims.sim.close()
