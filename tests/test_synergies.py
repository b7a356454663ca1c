"""Split, X, NMF, R^2 and decoding (paper §2.3, eqs 2.11-2.14)."""

import numpy as np
import pytest

from synergy_core import synergies
from synergy_core.params import ExtractParams
from synergy_core.results import ExtractionResult


@pytest.fixture(scope="module")
def actions():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 100)[None, :, None]
    return np.clip(0.4 * np.sin(2 * np.pi * rng.uniform(0.5, 2, (8, 1, 7)) * t + rng.uniform(0, 6, (8, 1, 7))), -1, 1)


def test_split_is_non_negative_and_recombines(actions):
    pos, neg = synergies.split_actions(actions)
    assert (pos >= 0).all() and (neg >= 0).all()
    np.testing.assert_array_equal(pos - neg, actions)


def test_x_shape_and_layout(actions):
    X = synergies.synergy_matrix(actions)
    assert X.shape == (1400, 8)
    pos, neg = synergies.split_actions(actions)
    np.testing.assert_array_equal(X[:700, 3], pos[3].ravel())
    np.testing.assert_array_equal(X[700:, 3], neg[3].ravel())
    assert X[3 * 7 + 2, 5] == pos[5, 3, 2]  # row t*M + m


def test_decode_inverts_the_stacking(actions):
    X = synergies.synergy_matrix(actions)
    # With W = X and H = I, W h_n is exactly column n.
    np.testing.assert_allclose(synergies.decode(X, np.eye(8)), actions)


def test_extraction_r2_and_shapes(actions):
    result = synergies.extract_synergies(actions, ExtractParams(policy="p"))
    assert sorted(result.synergies) == list(range(1, 9))
    for n, s in result.synergies.items():
        assert s.W.shape == (1400, n) and s.H.shape == (n, 8)
        assert (s.W >= 0).all() and (s.H >= 0).all()
    assert result.r2_curve.shape == (8,)
    assert np.all(np.diff(result.r2_curve) > -1e-3)  # more synergies never explain much less
    assert result.r2_curve[-1] > 0.999  # L = N reconstructs X
    assert result.synergies[8].r2 > 0.999


def test_r2_definition():
    a = np.array([[[1.0, -1.0]], [[3.0, 1.0]]])
    assert synergies.reconstruction_r2(a, a) == 1.0
    assert synergies.reconstruction_r2(a, np.full_like(a, a.mean())) == pytest.approx(0.0)


def test_round_trip_through_arrays(actions):
    result = synergies.extract_synergies(actions, ExtractParams(policy="p", max_synergies=3))
    back = ExtractionResult.from_arrays(result.arrays())
    np.testing.assert_array_equal(back.repertory(2), result.repertory(2))
    assert back.repertory(0).shape == (1400, 0)
    with pytest.raises(ValueError):
        back.repertory(5)
