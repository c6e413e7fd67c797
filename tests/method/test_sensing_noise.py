"""The draws of imperfect sensing: standard normal noise, dropouts at their probability, each
draw a function of (seed, tick, follower, agent) alone, and the quiet test's strict bound."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from swarmnav.method.sensing_noise import (
    gaussian,
    is_quiet,
    missed,
    noisy,
    quiet_threshold,
    uniform,
)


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


def _splitmix_finalise(x: int) -> int:
    mask = (1 << 64) - 1
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & mask
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & mask
    return x ^ (x >> 31)


def _uniform_by_hand(seed: int, tick: int, follower: int, agent: int, stream: int) -> float:
    """The documented hash chain in Python integers, independent of the compiled one."""
    mask = (1 << 64) - 1
    x = _splitmix_finalise((seed * 0x9E3779B97F4A7C15 + tick) & mask)
    x = _splitmix_finalise(x ^ ((follower * 0xBF58476D1CE4E5B9) & mask))
    x = _splitmix_finalise(x ^ ((agent * 0x94D049BB133111EB) & mask))
    x = _splitmix_finalise(x ^ ((stream * 0xD6E8FEB86659FD93 + 0x9E3779B97F4A7C15) & mask))
    return ((x >> 11) + 0.5) / 2.0**53


@pytest.mark.parametrize("draw", [(0, 0, 0, 0, 0), (7, 12345, 3, 9, 4), (2**31, 1, 2, 1, 6)])
def test_each_uniform_is_the_documented_hash_chain_bit_for_bit(draw):
    assert uniform(*draw) == _uniform_by_hand(*draw)


@pytest.mark.parametrize("draw", [(0, 0, 0, 0), (7, 12345, 3, 9), (2**31, 1, 2, 1)])
def test_a_detection_is_missed_when_the_uniform_of_stream_6_is_below_the_dropout(draw):
    # stream 6, apart from the noise's 0-5: missed just above its draw, kept just below
    u = _uniform_by_hand(*draw, 6)
    assert missed(*draw, math.nextafter(u, 1.0)) and not missed(*draw, u)


def test_a_quiet_draw_is_smaller_than_its_size_and_most_draws_are_quiet_at_four_deviations():
    noise, quiet_count = 0.01, 0
    for size in (0.005, 0.02, 0.04):
        threshold = quiet_threshold(size, noise)
        for tick in range(3000):
            x, y, z = noisy(5, tick, 1, 2, 0.0, 0.0, 0.0, noise)
            quiet = is_quiet(5, tick, 1, 2, threshold)
            assert not quiet or np.sqrt(x * x + y * y + z * z) < size
            quiet_count += quiet and size == 0.04
    assert quiet_count > 0.95 * 3000  # a bound that is not needlessly loose


@pytest.mark.parametrize("draw", [(0, 0, 0, 0), (7, 12345, 3, 9), (2**31, 1, 2, 1)])
def test_each_gaussian_is_box_muller_of_its_two_uniforms(draw):
    # component c takes the uniforms of streams 2c and 2c + 1
    for c in range(3):
        u1, u2 = uniform(*draw, 2 * c), uniform(*draw, 2 * c + 1)
        expected = math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
        assert gaussian(*draw, c) == pytest.approx(expected, rel=1e-15, abs=1e-300)


@pytest.mark.parametrize("draw", [(0, 0, 0, 0), (7, 12345, 3, 9)])
def test_a_draw_is_quiet_only_when_its_bound_is_strictly_below_the_size(draw):
    # the bound is below the size when u1_x u1_y u1_z (streams 0, 2, 4) exceeds the threshold:
    # at a threshold equal to that product the bound equals the size, not certainly below it
    product = uniform(*draw, 0) * uniform(*draw, 2) * uniform(*draw, 4)
    assert is_quiet(*draw, math.nextafter(product, 0.0)) and not is_quiet(*draw, product)
