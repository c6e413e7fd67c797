"""The draws of imperfect sensing: standard normal noise, dropouts at their probability, and
each draw a function of (seed, tick, follower, agent) alone."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from swarmnav.method.sensing_noise import gaussian, missed, noisy, uniform


def test_the_noise_is_standard_normal_and_its_components_independent():
    draws = np.array([[gaussian(7, tick, 3, 5, c) for c in range(3)] for tick in range(20000)])
    for c in range(3):
        assert stats.kstest(draws[:, c], "norm").pvalue > 1e-3
    assert abs(np.corrcoef(draws.T)[0, 1]) < 0.03
    assert abs(np.corrcoef(draws.T)[1, 2]) < 0.03


def test_dropouts_happen_at_their_probability():
    misses = sum(missed(1, tick, 2, 0, 0.05) for tick in range(40000))
    assert stats.binomtest(misses, 40000, 0.05).pvalue > 1e-3
    assert not any(missed(1, tick, 2, 0, 0.0) for tick in range(1000))


def test_each_draw_depends_on_seed_tick_follower_and_agent():
    base = uniform(0, 10, 1, 2, 0)
    assert uniform(0, 10, 1, 2, 0) == base
    for other in [(1, 10, 1, 2, 0), (0, 11, 1, 2, 0), (0, 10, 2, 2, 0), (0, 10, 1, 3, 0)]:
        assert uniform(*other) != base
    assert uniform(0, 10, 1, 2, 0) != uniform(0, 10, 2, 1, 0)  # i senses j, not j senses i


def test_noisy_adds_noise_scaled_by_its_deviation_and_nothing_without():
    assert noisy(0, 4, 1, 2, 1.0, 2.0, 3.0, 0.0) == (1.0, 2.0, 3.0)
    x, y, z = noisy(0, 4, 1, 2, 1.0, 2.0, 3.0, 0.5)
    assert (y - 2.0) == pytest.approx(0.5 * gaussian(0, 4, 1, 2, 1))
    assert (x - 1.0) == pytest.approx(0.5 * gaussian(0, 4, 1, 2, 0))
    assert (z - 3.0) == pytest.approx(0.5 * gaussian(0, 4, 1, 2, 2))
