"""U and p_ep against hand-computed values; λ and σ behave as the paper says."""

from __future__ import annotations

import math

import numpy as np
import pytest

from metanav.planning.utility import (
    episodic_penalty,
    episodic_penalty_loop,
    euclidean_distances,
    minmax_normalize,
    utility,
)


def test_penalty_matches_hand_computation() -> None:
    # frontier at (x=1, z=0); visits at (0,0) step 1 and (1,1) step 3; t = 4, λ = 0.5, σ = 1
    frontier = np.array([[1.0, 0.0, 0.0]])
    visited = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 1.0]])
    got = episodic_penalty(frontier, visited, [1, 3], t=4, lam=0.5, sigma=1.0)
    expected = 0.5**3 * math.exp(-1.0 / 2.0) + 0.5**1 * math.exp(-1.0 / 2.0)
    assert got.shape == (1,)
    assert got[0] == pytest.approx(expected, rel=1e-12)


def test_penalty_uses_floor_coordinates_only() -> None:
    # a height difference (y) must not change the penalty: the floor is x–z
    a = episodic_penalty([[2.0, 0.0, 1.0]], [[0.0, 0.0, 0.0]], [0], t=1, lam=0.9, sigma=1.5)
    b = episodic_penalty([[2.0, 3.0, 1.0]], [[0.0, -1.0, 0.0]], [0], t=1, lam=0.9, sigma=1.5)
    c = episodic_penalty([[2.0, 1.0]], [[0.0, 0.0]], [0], t=1, lam=0.9, sigma=1.5)
    assert a[0] == pytest.approx(b[0]) == pytest.approx(c[0])
    assert a[0] == pytest.approx(0.9 * math.exp(-5.0 / (2 * 1.5**2)))


def test_only_past_visits_count() -> None:
    got = episodic_penalty([[0.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]], [2, 5], t=5, lam=0.8, sigma=1.0)
    assert got[0] == pytest.approx(0.8**3)  # the visit at τ = t is not in Σ_{τ<t}
    assert episodic_penalty([[0.0, 0.0]], [[0.0, 0.0]], [7], t=5, lam=0.8, sigma=1.0)[0] == 0.0


def test_decay_lambda_weighs_older_visits_less() -> None:
    point = [[0.0, 0.0]]
    recent = episodic_penalty(point, [[0.0, 0.0]], [9], t=10, lam=0.9, sigma=1.0)[0]
    old = episodic_penalty(point, [[0.0, 0.0]], [0], t=10, lam=0.9, sigma=1.0)[0]
    assert recent == pytest.approx(0.9) and old == pytest.approx(0.9**10)
    # λ = 1 is no decay: age does not matter
    assert episodic_penalty(point, [[0.0, 0.0]], [0], t=10, lam=1.0, sigma=1.0)[0] == pytest.approx(1.0)


def test_sigma_sets_the_repulsion_radius() -> None:
    visit = [[0.0, 0.0]]
    at_sigma = episodic_penalty([[1.0, 0.0]], visit, [0], t=1, lam=1.0, sigma=1.0)[0]
    far = episodic_penalty([[3.0, 0.0]], visit, [0], t=1, lam=1.0, sigma=1.0)[0]
    wide = episodic_penalty([[3.0, 0.0]], visit, [0], t=1, lam=1.0, sigma=3.0)[0]
    assert at_sigma == pytest.approx(math.exp(-0.5))  # one σ away: e^{-1/2}
    assert far == pytest.approx(math.exp(-4.5)) and far < 0.02
    assert wide == pytest.approx(math.exp(-0.5))  # the same distance in units of a 3× larger σ


def test_vectorized_equals_the_double_sum() -> None:
    rng = np.random.default_rng(3)
    frontiers = rng.uniform(-5, 5, size=(17, 3))
    visited = rng.uniform(-5, 5, size=(40, 3))
    steps = rng.integers(0, 45, size=40)
    fast = episodic_penalty(frontiers, visited, steps, t=30, lam=0.95, sigma=1.2)
    slow = episodic_penalty_loop(frontiers, visited, steps, t=30, lam=0.95, sigma=1.2)
    np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-15)


def test_empty_inputs() -> None:
    assert episodic_penalty(np.zeros((0, 3)), [[0, 0, 0]], [0], 3, 0.9, 1.0).shape == (0,)
    np.testing.assert_array_equal(episodic_penalty([[1, 0, 2]], np.zeros((0, 3)), [], 3, 0.9, 1.0), [0.0])


@pytest.mark.parametrize("lam,sigma", [(0.0, 1.0), (1.5, 1.0), (0.9, 0.0), (0.9, -1.0)])
def test_bad_parameters_are_rejected(lam: float, sigma: float) -> None:
    with pytest.raises(ValueError):
        episodic_penalty([[0.0, 0.0]], [[0.0, 0.0]], [0], 1, lam, sigma)


def test_bad_shapes_are_rejected() -> None:
    with pytest.raises(ValueError, match="visit steps"):
        episodic_penalty([[0.0, 0.0]], [[0.0, 0.0], [1.0, 1.0]], [0], 1, 0.9, 1.0)
    with pytest.raises(ValueError, match="frontier points"):
        episodic_penalty(np.zeros((2, 4)), [[0.0, 0.0]], [0], 1, 0.9, 1.0)
    with pytest.raises(ValueError, match="one value per frontier"):
        utility([0.1, 0.2], [0.0], [0.0, 0.0], 1, 1, 1)


def test_utility_and_minmax_by_hand() -> None:
    c = minmax_normalize([2.0, 4.0, 6.0])
    np.testing.assert_allclose(c, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(minmax_normalize([3.0, 3.0]), [0.0, 0.0])
    u = utility([0.9, 0.5, 0.2], c, [1.0, 0.0, 0.1], alpha=1.0, beta=0.3, gamma=0.5)
    np.testing.assert_allclose(u, [0.9 - 0.0 - 0.5, 0.5 - 0.15 - 0.0, 0.2 - 0.3 - 0.05])
    assert int(np.argmax(u)) == 0  # 0.40 > 0.35 > −0.15


def test_penalty_flips_the_choice_away_from_a_visited_dead_end() -> None:
    # Two frontiers, the first semantically better but where the agent has just been.
    frontiers = np.array([[0.0, 0.0, 0.0], [6.0, 0.0, 0.0]])
    visited = np.array([[0.2, 0.0, 0.0], [0.0, 0.0, 0.3], [0.1, 0.0, 0.1]])
    p = episodic_penalty(frontiers, visited, [5, 6, 7], t=8, lam=0.95, sigma=1.0)
    c = minmax_normalize(euclidean_distances([1.0, 0.0, 0.0], frontiers))
    greedy = int(np.argmax([0.8, 0.6]))
    u = utility([0.8, 0.6], c, p, 1.0, 0.3, 0.5)
    assert greedy == 0 and int(np.argmax(u)) == 1
