"""CMA-ES over combined repertories (paper §2.4) and sweeps."""

import numpy as np
import pytest

from synergy_core import constants, generalize, sweep
from synergy_core.bodies import body_of
from synergy_core.experiment.files import read_npz
from synergy_core.experiment.run import resumable_sweep
from synergy_core.params import CMAParams, ExtractParams, GeneralizeParams, RepertoryRef, SweepParams
from synergy_core.progress import Cancelled, Reporter
from synergy_core.synergies import extract_synergies


@pytest.fixture(scope="module")
def extractions():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 100)[None, :, None]
    out = []
    for seed in (1, 2):
        r = np.random.default_rng(seed)
        acts = 0.3 * np.sin(2 * np.pi * r.uniform(0.5, 2, (8, 1, 7)) * t + r.uniform(0, 6, (8, 1, 7)))
        out.append(extract_synergies(acts, ExtractParams(policy="p", max_synergies=4, max_iter_r2=200)))
    del rng
    return out


def params(lh, ls, **cma):
    return GeneralizeParams(
        repertories=[RepertoryRef(source="h", n_synergies=lh), RepertoryRef(source="s", n_synergies=ls)],
        task={"target_set": "frontal"},
        cma=CMAParams(**({"generations": 15} | cma)),
    )


def run(extractions, lh, ls, **cma):
    mats = [extractions[0].repertory(lh), extractions[1].repertory(ls)]
    return generalize.generalize(mats, params(lh, ls, **cma))


def test_population_size_formula():
    assert constants.cma_population_size(9) == 4 + int(np.floor(3 * np.log(9)))
    assert constants.cma_population_size(1) == 4


def test_shapes_and_improvement(extractions):
    r = run(extractions, 2, 2, generations=40, repeats=2)
    assert r.h.shape == (2, 8, 4) and (r.h >= 0).all()
    assert r.torques.shape == (2, 8, 100, 7) and r.hand.shape == (2, 8, 101, 3)
    assert r.target_error_cm.shape == (2, 8)
    assert r.fitness_history.shape == (2, 40, 8)
    # sigma0 = 1e-3 starts at h ~ 0; the best return improves over the search.
    assert (r.fitness_history[:, -1] >= r.fitness_history[:, 0] - 1e-12).all()
    assert r.fitness_history[:, -1].mean() > r.fitness_history[:, 0].mean()


def test_same_seed_same_numbers_other_seed_other(extractions):
    a, b = run(extractions, 1, 2), run(extractions, 1, 2)
    np.testing.assert_array_equal(a.h, b.h)
    c = run(extractions, 1, 2, seed=7)
    assert not np.array_equal(a.h, c.h)


def test_one_synergy_searches_in_two_dimensions(extractions):
    r = run(extractions, 1, 0)
    assert r.h.shape == (1, 8, 1)
    assert np.isfinite(r.target_error_cm).all()


def test_best_seen_answer(extractions):
    r = run(extractions, 2, 1, answer="best")
    assert np.isfinite(r.target_error_cm).all()


def test_cancel_stops_the_search(extractions):
    mats = [extractions[0].repertory(2), extractions[1].repertory(2)]
    calls = []
    reporter = Reporter(should_cancel=lambda: len(calls) > 2 or bool(calls.append(1)))
    with pytest.raises(Cancelled):
        generalize.generalize(mats, params(2, 2, generations=500), reporter)


@pytest.mark.parametrize("cores", [1, 3])
def test_lanes_change_no_number(extractions, cores):
    """Searches split over any number of cores (uneven parts too) give the numbers of one core."""
    mats = [extractions[0].repertory(2), extractions[1].repertory(1)]
    p = params(2, 1, generations=12, repeats=2)
    arm = body_of(None)
    task = generalize.ReachingTask.from_params(p.task, arm)
    results = []
    for n in (2, cores):
        sims = generalize.Simulators.build(arm, task, nthread=n)
        try:
            assert len(sims.cores) == n
            results.append(generalize.generalize(mats, p, sims=sims))
        finally:
            sims.close()
    a, b = results
    for field in ("h", "torques", "target_error_cm", "fitness_history", "error_history_cm", "mean_snapshots"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_a_lane_that_diverges_fails_the_search(extractions):
    from synergy_core.simulate import PhysicsError

    mats = [extractions[0].repertory(2) * np.nan, extractions[1].repertory(2)]
    with pytest.raises(PhysicsError):
        generalize.generalize(mats, params(2, 2))


def test_errors_recomputed_from_torques(extractions):
    from synergy_core.simulate import BatchSimulator, reach_errors_cm, simulate_controls

    r = run(extractions, 2, 2)
    sims = generalize.Simulators.build(body_of(None), generalize.ReachingTask.from_params(params(2, 2).task, body_of(None)))
    traj = simulate_controls(sims.sim, sims.kin, r.torques[0])
    err, home = reach_errors_cm(traj.hand, r.targets, sims.task)
    np.testing.assert_allclose(err, r.target_error_cm[0], atol=1e-9)
    np.testing.assert_allclose(home, r.home_error_cm[0], atol=1e-9)
    assert isinstance(sims.sim, BatchSimulator)


def test_sweep_cells_match_alone(extractions):
    p = SweepParams(sources=["h", "s"], lh_values=[0, 1, 2], ls_values=[0, 2], cma=CMAParams(generations=8, repeats=2))
    result, cells = sweep.sweep(extractions, p)
    assert result.target_error_mean.shape == (3, 2)
    assert np.isnan(result.target_error_mean[0, 0])
    assert np.isfinite(result.target_error_mean.ravel()[1:]).all()
    alone = sweep.sweep_cell(extractions, 2, 2, p)
    np.testing.assert_array_equal(alone.target_error_cm, cells[(2, 2)].target_error_cm)
    assert result.cell_errors_cm.shape == (3, 2, 2, 8)
    assert result.best_cell() in [(lh, ls) for lh in (0, 1, 2) for ls in (0, 2)]


def test_an_interrupted_sweep_resumes_from_saved_activations(extractions):
    p = SweepParams(sources=["h", "s"], lh_values=[0, 1, 2], ls_values=[0, 1], cma=CMAParams(generations=6, repeats=2))
    saved: list[dict] = []
    whole, cells = sweep.sweep(extractions, p, on_chunk=lambda results: saved.append(dict(results)))
    assert saved and set(saved[-1]) == set(cells)
    done = {c: cells[c].h for c in [(1, 0), (2, 1)]}  # as if the run stopped after these
    searched: list[int] = []
    resumed, again = sweep.sweep(extractions, p, done=done, on_chunk=lambda results: searched.append(len(results)))
    np.testing.assert_array_equal(resumed.cell_errors_cm, whole.cell_errors_cm)
    for c in cells:
        np.testing.assert_array_equal(again[c].torques, cells[c].torques)
        assert again[c].n_synergies == list(c)
    assert searched == [len(cells)]  # one chunk searched, the two replayed cells included


def test_bounds_reject_a_year_of_compute():
    with pytest.raises(ValueError):
        CMAParams(generations=10**6)
    with pytest.raises(ValueError):
        GeneralizeParams(repertories=[RepertoryRef(source="h", n_synergies=0)])
    with pytest.raises(ValueError):
        RepertoryRef(source="h", n_synergies=9)


def test_a_resumed_experiment_map_reuses_cells_saved_by_any_grid(extractions, tmp_path):
    path, cma = tmp_path / "frontal_activations.npz", CMAParams(generations=4, repeats=1)
    first = SweepParams(sources=["h", "s"], lh_values=[0, 1], ls_values=[0, 1], cma=cma)
    _, cells_a = resumable_sweep(extractions, first, path, Reporter())
    messages: list[str] = []
    other = first.model_copy(update={"lh_values": [1, 2], "cma": cma.model_copy(update={"engine": "pycma"})})
    _, cells_b = resumable_sweep(extractions, other, path, Reporter(lambda f, m, x=None: messages.append(m)))
    assert messages[0] == "resuming the frontal map: 2 cells saved"  # (1, 0) and (1, 1)
    np.testing.assert_array_equal(cells_b[(1, 1)].torques, cells_a[(1, 1)].torques)
    assert len(read_npz(path)) == 2 + 5  # params, W signature and every cell of both grids


def test_saved_cells_only_replays_and_leaves_the_rest_blank(extractions, tmp_path):
    path, cma = tmp_path / "upper_activations.npz", CMAParams(generations=3, repeats=1)
    small = SweepParams(sources=["h", "s"], lh_values=[1], ls_values=[0, 1], cma=cma)
    _, saved = resumable_sweep(extractions, small, path, Reporter())
    wide = small.model_copy(update={"lh_values": [0, 1, 2]})
    result, cells = resumable_sweep(extractions, wide, path, Reporter(), search=False)
    assert set(cells) == {(1, 0), (1, 1)}
    assert np.isnan(result.target_error_mean[2]).all() and np.isfinite(result.target_error_mean[1]).all()
    np.testing.assert_array_equal(cells[(1, 1)].h, saved[(1, 1)].h)


def test_a_partial_map_without_the_paper_cell_still_reports(extractions, tmp_path):
    """Report mode (`saved_cells_only`) part-way: the frontal map's paper cell, clipped to the
    smoke grid's (2, 2), is not saved yet, so the figures get no path for it (and no KeyError)."""
    from synergy_core.experiment.plan import plan_experiment
    from synergy_core.experiment.report import _best_synergy_paths
    from synergy_core.params import ExperimentParams

    plan = plan_experiment(ExperimentParams(preset="smoke"))
    sweep = SweepParams(sources=["h", "s"], lh_values=[0, 1, 2], ls_values=[0, 1, 2], cma=CMAParams(generations=3, repeats=1))
    path = tmp_path / "frontal_activations.npz"
    resumable_sweep(extractions, sweep.model_copy(update={"lh_values": [1]}), path, Reporter())
    partial = resumable_sweep(extractions, sweep, path, Reporter(), search=False)
    assert (2, 2) not in partial[1] and _best_synergy_paths(plan, {"frontal": partial}) == {}
    whole = resumable_sweep(extractions, sweep, path, Reporter())
    assert list(_best_synergy_paths(plan, {"frontal": whole})) == ["frontal (synergies L_h=2, L_s=2)"]
