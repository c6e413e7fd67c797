"""Target selection: sphere crossings within a step (NumPy and Numba), the earliest crossing
wins, only sensed agents count, and simultaneous crossings are broken by a seeded key."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmnav.method import selection_compiled as kernels
from swarmnav.method.parameters import Follower, parameter_table
from swarmnav.method.selection import choose_target, crossing_fractions

SETTINGS = settings(max_examples=200, deadline=None)


def numba_tau(d0, d1, radius: float) -> float:
    return kernels.crossing_fraction(*map(float, d0), *map(float, d1), float(radius))


def numpy_tau(d0, d1, radius: float) -> float:
    return float(
        crossing_fractions(np.array([d0], dtype=float), np.array([d1], dtype=float), radius)[0]
    )


def both_tau(d0, d1, radius: float) -> float:
    a, b = numba_tau(d0, d1, radius), numpy_tau(d0, d1, radius)
    assert a == b or abs(a - b) <= 1e-12, (d0, d1, radius, a, b)
    return a


# --- crossing fractions by hand ----------------------------------------------------------------


def test_entering_along_a_line() -> None:
    # |d| goes 10 -> 4 linearly, crosses 7 half way
    assert both_tau((10, 0, 0), (4, 0, 0), 7.0) == pytest.approx(0.5, abs=1e-15)


def test_leaving_along_a_line() -> None:
    assert both_tau((4, 0, 0), (10, 0, 0), 7.0) == pytest.approx(0.5, abs=1e-15)
    # off-axis: from (0, 3, 0) to (8, 3, 0): |d| = 5 at x = 4, tau = 0.5
    assert both_tau((0, 3, 0), (8, 3, 0), 5.0) == pytest.approx(0.5, abs=1e-15)


def test_chord_entering_and_leaving_counts_at_entry() -> None:
    # (-10, 1, 0) -> (10, 1, 0), R = 7: inside for |x| < sqrt(48); entry x = -sqrt(48)
    # tau = (10 - sqrt(48)) / 20 = 0.1535898
    tau = both_tau((-10, 1, 0), (10, 1, 0), 7.0)
    assert tau == pytest.approx((10 - math.sqrt(48)) / 20, abs=1e-15)
    assert tau == pytest.approx(0.1535898, abs=1e-7)
    # and in 3D, through the centre: (0, 0, -9) -> (0, 0, 9), entry at z = -7: tau = 2/18
    assert both_tau((0, 0, -9), (0, 0, 9), 7.0) == pytest.approx(1 / 9, abs=1e-15)


def test_tangent_and_outside_give_inf() -> None:
    assert both_tau((-10, 7, 0), (10, 7, 0), 7.0) == math.inf  # touches at tau = 0.5
    assert both_tau((-10, 8, 0), (10, 8, 0), 7.0) == math.inf  # misses
    assert both_tau((20, 0, 0), (10, 0, 0), 7.0) == math.inf  # approaches, stops short
    assert both_tau((10, 0, 0), (20, 0, 0), 7.0) == math.inf  # moves away
    assert both_tau((10, 5, 0), (3, 8, 0), 7.0) == math.inf  # closest point beyond the step?
    # closest point of that segment to the origin: check independently that it stays outside
    d0, d1 = np.array([10.0, 5, 0]), np.array([3.0, 8, 0])
    ts = np.linspace(0, 1, 10001)
    assert np.min(np.linalg.norm(d0 + ts[:, None] * (d1 - d0), axis=1)) > 7.0


def test_both_inside_gives_inf() -> None:
    assert both_tau((1, 0, 0), (2, 0, 0), 7.0) == math.inf
    assert both_tau((-3, -3, -3), (3, 3, 3), 7.0) == math.inf  # through the centre, inside


def test_no_motion_gives_inf() -> None:
    for d in ((10, 0, 0), (3, 0, 0), (7, 0, 0), (0, 0, 0)):
        assert both_tau(d, d, 7.0) == math.inf


def test_on_the_sphere_at_an_end() -> None:
    # inside means |d| < R: arriving on the sphere from outside is not yet a crossing,
    # leaving from the sphere inward is one at tau = 0; leaving from inside onto it, at tau = 1
    assert both_tau((10, 0, 0), (7, 0, 0), 7.0) == math.inf
    assert both_tau((7, 0, 0), (4, 0, 0), 7.0) == 0.0
    assert both_tau((4, 0, 0), (7, 0, 0), 7.0) == 1.0
    # from the sphere outward: it never was inside, so nothing is crossed
    assert both_tau((7, 0, 0), (10, 0, 0), 7.0) == math.inf
    assert both_tau((0, 7, 0), (1, 8, 0), 7.0) == math.inf


def test_a_short_chord_through_the_sphere_counts_at_its_entry() -> None:
    # a step of 0.4 m (qb = 2 d0 . delta = -0.16, between -1 and 0) dipping 0.005 m into the
    # sphere of 3 m: it enters at x = -sqrt(9 - 2.995^2), a fraction (0.2 + x) / 0.4 of the step
    tau = both_tau((-0.2, 2.995, 0.0), (0.2, 2.995, 0.0), 3.0)
    assert tau == pytest.approx((0.2 - math.sqrt(9.0 - 2.995**2)) / 0.4, abs=1e-12)


def test_crossing_fractions_vectorised_rows_and_radii() -> None:
    d0 = np.array([[10.0, 0, 0], [4.0, 0, 0], [1.0, 0, 0], [-10.0, 1, 0]])
    d1 = np.array([[4.0, 0, 0], [10.0, 0, 0], [2.0, 0, 0], [10.0, 1, 0]])
    got = crossing_fractions(d0, d1, 7.0)
    assert got[:3].tolist() == pytest.approx([0.5, 0.5, math.inf])
    assert got[3] == pytest.approx((10 - math.sqrt(48)) / 20)
    # per-row radii
    got = crossing_fractions(d0, d1, np.array([7.0, 9.0, 1.5, 1.0]))
    assert got[0] == pytest.approx(0.5)
    assert got[1] == pytest.approx(5 / 6)
    assert got[2] == pytest.approx(0.5)
    assert got[3] == math.inf


# --- crossing fractions: NumPy and Numba agree, and the answer is a real crossing --------------


def status(d0: np.ndarray, d1: np.ndarray, radius: float, ts: np.ndarray) -> np.ndarray:
    """+1 clearly outside, -1 clearly inside, 0 on the sphere (within rounding)."""
    q = np.einsum("ij,ij->i", *(2 * [d0 + ts[:, None] * (d1 - d0)])) / radius**2 - 1.0
    return np.where(q > 1e-9, 1, np.where(q < -1e-9, -1, 0))


def check_crossing(d0: np.ndarray, d1: np.ndarray, radius: float, tau: float) -> None:
    ts = np.linspace(0.0, 1.0, 2001)
    s = status(d0, d1, radius, ts)
    if tau == math.inf:
        # no clear change of side over the step
        assert not (np.any(s == 1) and np.any(s == -1)), (d0, d1, radius)
        return
    assert 0.0 <= tau <= 1.0
    d = d0 + tau * (d1 - d0)
    assert abs(np.linalg.norm(d) - radius) <= 1e-9 * max(1.0, radius), (d0, d1, radius, tau)
    # before tau the agent stays on its starting side
    before = s[ts < tau - 1e-9]
    start = np.linalg.norm(d0) < radius
    if start:
        assert not np.any(before == 1)
    else:
        assert not np.any(before == -1)


def test_numpy_and_numba_agree_on_random_segments() -> None:
    rng = np.random.default_rng(11)
    m = 20000
    d0 = rng.uniform(-10, 10, (m, 3))
    step = rng.normal(size=(m, 3)) * rng.choice([0.01, 0.3, 3.0, 15.0], size=(m, 1))
    step[rng.random(m) < 0.02] = 0.0  # some agents do not move
    d1 = d0 + step
    radius = rng.uniform(0.5, 10.0, m)
    tau_np = crossing_fractions(d0, d1, radius)
    tau_nb = np.array([kernels.crossing_fraction(*d0[j], *d1[j], radius[j]) for j in range(m)])
    finite = np.isfinite(tau_np)
    assert np.array_equal(finite, np.isfinite(tau_nb))
    assert np.all(np.abs(tau_np[finite] - tau_nb[finite]) <= 1e-12)
    # a healthy mix of crossings and non-crossings was tested
    assert 0.05 * m < finite.sum() < 0.95 * m
    for j in range(m):
        if finite[j] or j % 10 == 0:
            check_crossing(d0[j], d1[j], radius[j], float(tau_np[j]))


coordinate = st.floats(-12.0, 12.0, allow_subnormal=False)
vectors = st.tuples(coordinate, coordinate, coordinate).map(np.array)


@SETTINGS
@given(d0=vectors, d1=vectors, radius=st.floats(0.1, 12.0))
def test_crossing_property(d0: np.ndarray, d1: np.ndarray, radius: float) -> None:
    tau = numba_tau(d0, d1, radius)
    tau_np = numpy_tau(d0, d1, radius)
    assert (tau == math.inf) == (tau_np == math.inf)
    if tau != math.inf:
        assert abs(tau - tau_np) <= 1e-12
    check_crossing(d0, d1, radius, tau)


# --- choose_target and select_target -----------------------------------------------------------


def random_follower(rng: np.random.Generator) -> Follower:
    m = rng.uniform(0.3, 2.0)
    i = m + rng.uniform(0.2, 3.0)
    o = i + rng.uniform(0.2, 3.0)
    rho = o + rng.uniform(0.2, 3.0)
    return Follower(rho, o, i, m, 0.6, 2.0, rng.uniform(-1, 1), rng.uniform(-1, 1))


def numpy_choice(
    table: np.ndarray,
    followers: list[Follower],
    prev_pos: np.ndarray,
    pos: np.ndarray,
    i: int,
    seed: int,
) -> tuple[int, float]:
    f = followers[i - 1]
    ids = np.array([j for j in range(len(pos)) if j != i])
    best, tau = choose_target(
        ids,
        prev_pos[ids] - prev_pos[i],
        pos[ids] - pos[i],
        f.sensing_radius,
        f.outer_radius,
        f.inner_radius,
        i,
        seed,
    )
    return (kernels.NO_TARGET if best is None else best), tau


def test_select_target_agrees_with_choose_target_on_random_configurations() -> None:
    rng = np.random.default_rng(5)
    chosen = 0
    compared = 0
    for trial in range(300):
        n = int(rng.integers(2, 12))
        followers = [random_follower(rng) for _ in range(n)]
        table = parameter_table(followers)
        prev_pos = rng.uniform(-6, 6, (n + 1, 3))
        pos = prev_pos + rng.normal(size=(n + 1, 3)) * rng.choice([0.05, 0.5, 2.0])
        resting = rng.random(n + 1) < 0.6
        resting[0] = False
        pos[resting] = prev_pos[resting]
        seed = int(rng.integers(0, 2**31))
        for i in range(1, n + 1):
            j_nb, tau_nb = kernels.select_target(table, prev_pos, pos, i, seed)
            j_np, tau_np = numpy_choice(table, followers, prev_pos, pos, i, seed)
            assert j_nb == j_np, (trial, i)
            compared += 1
            if j_np == kernels.NO_TARGET:
                assert tau_np == math.inf and tau_nb == math.inf
                continue
            chosen += 1
            assert abs(tau_nb - tau_np) <= 1e-11
            # the winner is sensed at both ends and really crosses rho' or rho'' at tau
            f = followers[i - 1]
            d0, d1 = prev_pos[j_np] - prev_pos[i], pos[j_np] - pos[i]
            assert np.linalg.norm(d0) <= f.sensing_radius
            assert np.linalg.norm(d1) <= f.sensing_radius
            dist = np.linalg.norm(d0 + tau_np * (d1 - d0))
            assert min(abs(dist - f.outer_radius), abs(dist - f.inner_radius)) <= 1e-9
            # and no sensed agent crossed earlier
            for k in range(n + 1):
                if k == i:
                    continue
                e0, e1 = prev_pos[k] - prev_pos[i], pos[k] - pos[i]
                if max(np.linalg.norm(e0), np.linalg.norm(e1)) > f.sensing_radius:
                    continue
                t_k = min(numba_tau(e0, e1, f.outer_radius), numba_tau(e0, e1, f.inner_radius))
                assert t_k >= tau_np - 1e-12
    assert compared > 1000
    assert 100 < chosen < compared - 100  # both outcomes exercised


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    config=st.integers(0, 2**32 - 1),
)
def test_select_target_agrees_property(seed: int, config: int) -> None:
    rng = np.random.default_rng(config)
    n = int(rng.integers(1, 8))
    followers = [random_follower(rng) for _ in range(n)]
    table = parameter_table(followers)
    prev_pos = rng.uniform(-5, 5, (n + 1, 3))
    pos = prev_pos + rng.normal(size=(n + 1, 3))
    i = int(rng.integers(1, n + 1))
    pos[i] = prev_pos[i]
    j_nb, tau_nb = kernels.select_target(table, prev_pos, pos, i, seed)
    j_np, tau_np = numpy_choice(table, followers, prev_pos, pos, i, seed)
    assert j_nb == j_np
    assert tau_nb == tau_np or abs(tau_nb - tau_np) <= 1e-11


# A resting follower 1 at the origin with rho = 9, rho' = 7, rho'' = 4.
F1 = Follower(9.0, 7.0, 4.0, 2.0, 0.6, 2.0, 0.5, 1.0)


def scene(*moves: tuple[tuple[float, ...], tuple[float, ...]]) -> tuple[np.ndarray, ...]:
    """Agent 0 (leader) and agents 2.. from ``moves`` (start, end); follower 1 rests at 0."""
    starts = [moves[0][0], (0.0, 0.0, 0.0), *(m[0] for m in moves[1:])]
    ends = [moves[0][1], (0.0, 0.0, 0.0), *(m[1] for m in moves[1:])]
    followers = [F1] + [F1] * (len(moves) - 1)
    return parameter_table(followers), np.array(starts, float), np.array(ends, float), followers


def both_choices(table, prev_pos, pos, followers, i=1, seed=0) -> tuple[int, float]:
    j_nb, tau_nb = kernels.select_target(table, prev_pos, pos, i, seed)
    j_np, tau_np = numpy_choice(table, followers, prev_pos, pos, i, seed)
    assert j_nb == j_np
    assert tau_nb == pytest.approx(tau_np, abs=1e-12)
    return j_nb, tau_nb


def test_earliest_crossing_wins() -> None:
    # leader crosses rho' = 7 at tau = 0.5 (8 -> 6); agent 2 at tau = 0.25 (7.5 -> 5.5)
    t, p0, p1, fs = scene(((8, 0, 0), (6, 0, 0)), ((0, 7.5, 0), (0, 5.5, 0)))
    assert both_choices(t, p0, p1, fs) == (2, pytest.approx(0.25))
    # swap the timing
    t, p0, p1, fs = scene(((7.5, 0, 0), (5.5, 0, 0)), ((0, 8, 0), (0, 6, 0)))
    assert both_choices(t, p0, p1, fs) == (0, pytest.approx(0.25))


def test_inner_sphere_and_either_direction_count() -> None:
    t, p0, p1, fs = scene(((5, 0, 0), (3, 0, 0)))  # crosses rho'' = 4 inward
    assert both_choices(t, p0, p1, fs) == (0, pytest.approx(0.5))
    t, p0, p1, fs = scene(((3, 0, 0), (5, 0, 0)))  # rho'' outward
    assert both_choices(t, p0, p1, fs) == (0, pytest.approx(0.5))
    t, p0, p1, fs = scene(((6, 0, 0), (8, 0, 0)))  # rho' outward, still sensed at 8 < 9
    assert both_choices(t, p0, p1, fs) == (0, pytest.approx(0.5))
    # both spheres in one step: the outer one first
    t, p0, p1, fs = scene(((8, 0, 0), (3, 0, 0)))
    assert both_choices(t, p0, p1, fs) == (0, pytest.approx(0.2))
    # staying in the band crosses nothing
    t, p0, p1, fs = scene(((5, 0, 0), (6, 1, 0)))
    assert both_choices(t, p0, p1, fs) == (kernels.NO_TARGET, math.inf)


def test_only_agents_sensed_at_both_ends_count() -> None:
    # enters from beyond rho = 9 and crosses rho' = 7: not sensed at the start
    t, p0, p1, fs = scene(((10, 0, 0), (6, 0, 0)))
    assert both_choices(t, p0, p1, fs) == (kernels.NO_TARGET, math.inf)
    # crosses rho' outward and ends beyond rho
    t, p0, p1, fs = scene(((6, 0, 0), (9.5, 0, 0)))
    assert both_choices(t, p0, p1, fs) == (kernels.NO_TARGET, math.inf)
    # exactly at rho = 9 at the start counts as sensed
    t, p0, p1, fs = scene(((9, 0, 0), (5, 0, 0)))
    assert both_choices(t, p0, p1, fs) == (0, pytest.approx(0.5))
    # an unsensed early crosser does not hide a later sensed one
    t, p0, p1, fs = scene(((0, 0, 9.5), (0, 0, 1.5)), ((8, 0, 0), (6, 0, 0)))
    assert both_choices(t, p0, p1, fs) == (2, pytest.approx(0.5))


def test_no_candidates() -> None:
    assert choose_target(
        np.array([], dtype=int), np.zeros((0, 3)), np.zeros((0, 3)), 9, 7, 4, 1, 0
    ) == (
        None,
        math.inf,
    )
    t, p0, p1, fs = scene(((20, 0, 0), (20, 0, 0)))
    assert both_choices(t, p0, p1, fs) == (kernels.NO_TARGET, math.inf)


def test_seeded_tie_break_between_mirror_images() -> None:
    # leader (0) and agent 2 mirror images under y -> -y, crossing rho' = 7 at the same instant;
    # agent 3 moves but crosses nothing; agent 4 crosses later.
    t, p0, p1, fs = scene(
        ((8.0, 2.0, 1.0), (5.0, 2.0, 1.0)),
        ((8.0, -2.0, 1.0), (5.0, -2.0, 1.0)),
        ((0.0, 0.0, 5.5), (0.0, 0.5, 5.5)),
        ((-7.5, 0.0, 0.0), (-6.5, 0.0, 0.0)),
    )
    d0, d1 = p0[[0, 2]] - p0[1], p1[[0, 2]] - p1[1]
    taus = crossing_fractions(d0, d1, 7.0)
    assert taus[0] == taus[1] and 0 < taus[0] < 0.5
    picks = []
    for seed in range(200):
        j, tau = both_choices(t, p0, p1, fs, seed=seed)
        assert j in (0, 2)
        assert tau == pytest.approx(taus[0], abs=1e-15)
        # the same seed always picks the same
        assert kernels.select_target(t, p0, p1, 1, seed)[0] == j
        assert numpy_choice(t, fs, p0, p1, 1, seed)[0] == j
        # the winner is the candidate that tie_key(seed, follower, id) ranks first
        keys = {c: int(kernels.tie_key(seed, 1, c)) for c in (0, 2)}
        assert j == min(keys, key=keys.get)
        picks.append(j)
    share = picks.count(0) / len(picks)
    assert 0.3 <= share <= 0.7, share
    # the choice depends on the seed and the ids, not on where the tied agents sit: swap the
    # positions of agents 0 and 2 (still mirror images, still tied) and the same id wins
    order = [2, 1, 0, 3, 4]
    for seed in range(50):
        j, _ = kernels.select_target(t, p0[order], p1[order], 1, seed)
        assert j == numpy_choice(t, fs, p0[order], p1[order], 1, seed)[0]
        assert j == picks[seed]


def test_tie_key_is_deterministic_and_spread() -> None:
    keys = {int(kernels.tie_key(s, 1, c)) for s in range(100) for c in range(10)}
    assert len(keys) == 1000
    assert int(kernels.tie_key(3, 1, 2)) == int(kernels.tie_key(3, 1, 2))
    assert int(kernels.tie_key(3, 1, 2)) != int(kernels.tie_key(3, 2, 1))


def test_near_tie_chain_agrees() -> None:
    # three sensed agents enter rho' = 7 at 1/6 + 1.5e-12 (row 0), 1/6 + 0.7e-12 (row 2) and
    # 1/6 (row 3). choose_target: earliest = 1/6, tied = rows 2 and 3 (within 1e-12), the
    # smaller tie_key wins. Pick a seed with key(0) < key(2) < key(3): choose_target -> 2.
    followers = [F1, F1, F1]
    table = parameter_table(followers)
    x0 = [8 + 6 * 1.5e-12, 0.0, 8 + 6 * 0.7e-12, 8.0]
    prev_pos = np.array([[x0[0], 0, 0], [0, 0, 0], [0, x0[2], 0], [0, 0, x0[3]]])
    pos = np.array([[x0[0] - 6, 0, 0], [0, 0, 0], [0, x0[2] - 6, 0], [0, 0, x0[3] - 6]])
    seed = next(
        s
        for s in range(1000)
        if kernels.tie_key(s, 1, 0) < kernels.tie_key(s, 1, 2) < kernels.tie_key(s, 1, 3)
    )
    j_np, _ = numpy_choice(table, followers, prev_pos, pos, 1, seed)
    assert j_np == 2
    j_nb, _ = kernels.select_target(table, prev_pos, pos, 1, seed)
    assert j_nb == j_np
