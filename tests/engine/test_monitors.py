"""Every guarantee's monitor, both ways: runs built to break distance (above rho, below rho'''),
speed, acceleration and connectivity are flagged at the step a hand calculation gives, by the
compiled engine and by the reference alike; a ratio of 1 + 1e-6 is flagged and 1 + 1e-10 is not.

The runs use a static leader (a segment with direction [0, 0, 0]) or one on a straight line,
and followers with sigma = 0, for which the law outside rho' is purely radial,
u_r = a (r - rho'), inside rho'' u_r = a' (r - rho''), and zero in the band. Followers start
already following their target (``targets=``), so one can start exactly at a chosen distance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import grid_selection

import swarmnav as sn
from swarmnav.engine.reference import simulate_reference
from swarmnav.method import selection_compiled as kernels
from swarmnav.method.guarantees import LIMIT
from swarmnav.method.law_compiled import law_row
from swarmnav.method.selection import choose_target, tie_key
from swarmnav.results.result import Violation

C_V = math.sqrt(5.0) * (2.0 + math.sqrt(3.0))
"""The constant of eq. (9): V = min(U, sqrt(A h / (sqrt(5) (2 + sqrt(3)))))."""

FLAGGED, KEPT = 1.0 + 1e-6, 1.0 + 1e-10


def follower(**changes: float) -> sn.Follower:
    """rho = 9, rho' = 7, rho'' = 4, rho''' = 2, U = 0.6, A = 2, k = 0, sigma = 0."""
    values = dict(
        sensing_radius=9.0,
        outer_radius=7.0,
        inner_radius=4.0,
        min_radius=2.0,
        max_speed=0.6,
        max_accel=2.0,
        k=0.0,
        sigma=0.0,
    )
    return sn.Follower(**{**values, **changes})


def hand_gains(f: sn.Follower) -> tuple[float, float, float]:
    """``(V, a, a')`` of eq. (9), written out."""
    h = min(f.sensing_radius - f.outer_radius, f.inner_radius - f.min_radius)
    v = min(f.max_speed, math.sqrt(f.max_accel * h / C_V))
    return v, v / (f.sensing_radius - f.outer_radius), v / (f.inner_radius - f.min_radius)


def scenario(
    followers: list[sn.Follower],
    positions: list[tuple[float, float, float]],
    duration: float,
    dt: float = 0.01,
    leader_speed: float = 0.0,
    leader_direction: tuple[float, float, float] = (0.0, 0.0, 0.0),
    seed: int = 0,
    graph_every: int | None = None,
    record_every: int = 1000,
) -> sn.Scenario:
    pos = np.array(positions, dtype=float)
    leader = sn.from_segments(pos[0], leader_speed, [(1e6, leader_direction)])
    return sn.Scenario(
        followers=tuple(followers),
        positions=pos,
        leader=leader,
        dt=dt,
        duration=duration,
        seed=seed,
        record_every=record_every,
        graph_every=graph_every,
        allow_unsafe=True,
    )


def both(sc: sn.Scenario, targets: list[int]) -> tuple[sn.SimulationResult, ...]:
    """The compiled run and the reference run; their violations agree."""
    t = np.array(targets, dtype=np.int64)
    compiled, reference = sn.simulate(sc, targets=t), simulate_reference(sc, targets=t)
    for result in (compiled, reference):
        np.testing.assert_array_equal(result.t_select[t >= 0], 0.0)  # selected at t = 0
    for kind, v in compiled.violations.items():
        w = reference.violations[kind]
        assert (v is None) == (w is None), (kind, v, w)
        if v is not None:
            assert (v.time, v.follower) == pytest.approx((w.time, w.follower), abs=1e-12)
            assert v.value == pytest.approx(w.value, rel=1e-12)
    return compiled, reference


def only(result: sn.SimulationResult, *kinds: str) -> None:
    broken = {k for k, v in result.violations.items() if v is not None}
    assert broken == set(kinds), result.violations


# --- a ratio of 1 + 1e-6 is flagged, 1 + 1e-10 is not ------------------------------------------


@pytest.mark.parametrize("ratio", [FLAGGED, KEPT])
def test_distance_above_rho_at_the_start(ratio: float) -> None:
    r0 = 9.0 * ratio
    compiled, reference = both(
        scenario([follower()], [(0, 0, 0), (r0, 0, 0)], duration=0.05), [-1, 0]
    )
    for result in (compiled, reference):
        assert result.max_distance_ratio[1] == pytest.approx(ratio, rel=1e-13)
        if ratio == FLAGGED:
            assert result.violations["distance"] == Violation(0.0, 1, r0)
        else:
            assert result.violations["distance"] is None
            only(result)


@pytest.mark.parametrize("ratio", [FLAGGED, KEPT])
def test_distance_below_min_radius_at_the_start(ratio: float) -> None:
    r0 = 2.0 / ratio  # rho''' / r = ratio
    compiled, reference = both(
        scenario([follower()], [(0, 0, 0), (0, -r0, 0)], duration=0.05), [-1, 0]
    )
    for result in (compiled, reference):
        assert result.min_distance[1] == r0  # inside rho'' the follower backs away at once
        if ratio == FLAGGED:
            assert result.violations["distance"] == Violation(0.0, 1, r0)
        else:
            only(result)


@pytest.mark.parametrize("ratio", [FLAGGED, KEPT])
def test_speed_above_the_leader_bound_at_the_start(ratio: float) -> None:
    # Follower 2 (U = 0.3) sets U_leader = 0.3 and rests in its band; follower 1 (V = 0.6,
    # a = 0.3) starts where a (r - rho') = ratio * U_leader, inside its rho.
    slow = follower(max_speed=0.3)
    fast = follower()
    bound = hand_gains(slow)[0]
    _, a, _ = hand_gains(fast)
    assert bound == 0.3 and a == pytest.approx(0.3)
    r0 = 7.0 + ratio * bound / a
    compiled, reference = both(
        scenario([fast, slow], [(0, 0, 0), (r0, 0, 0), (0, 0, 5.5)], duration=0.05),
        [-1, 0, 0],
    )
    for result in (compiled, reference):
        assert result.max_speed_ratio[1] == pytest.approx(ratio, rel=1e-12)
        assert result.max_speed_ratio[2] == 0.0
        if ratio == FLAGGED:
            only(result, "speed")
            v = result.violations["speed"]
            assert (v.time, v.follower) == (0.0, 1)
            assert v.value == pytest.approx(ratio, rel=1e-12)
        else:
            only(result)


@pytest.mark.parametrize("ratio", [FLAGGED, KEPT])
def test_acceleration_above_max_accel_at_the_first_step(ratio: float) -> None:
    # With U large, V = sqrt(A h / C_V); toward a static target the first Euler step changes
    # u_r by -a dt u_r, so |du/dt| / A = a u_r(0) / A: start where that equals the ratio (far
    # beyond rho, so distance, speed and connectivity break too, at t = 0; acceleration is
    # checked from the first step on, and then falls as u_r does).
    f = follower(max_speed=100.0)
    _, a, _ = hand_gains(f)
    r0 = 7.0 + ratio * f.max_accel / (a * a)
    dt = 0.01
    compiled, reference = both(scenario([f], [(0, 0, 0), (0, 0, r0)], 0.1, dt=dt), [-1, 0])
    for result in (compiled, reference):
        assert result.max_accel_ratio[1] == pytest.approx(ratio, rel=1e-11)
        if ratio == FLAGGED:
            only(result, "distance", "speed", "acceleration", "connectivity")
            v = result.violations["acceleration"]
            assert (v.time, v.follower) == (pytest.approx(dt, abs=1e-15), 1)
            assert v.value == pytest.approx(ratio, rel=1e-11)
        else:
            only(result, "distance", "speed", "connectivity")


@pytest.mark.parametrize("ratio", [FLAGGED, KEPT])
def test_connectivity_lost_at_the_start(ratio: float) -> None:
    # Follower 2 rests (no target) beside the leader, so the sensing graph is checked at once;
    # follower 1 senses only the leader, at ratio * rho_1.
    r0 = 9.0 * ratio
    compiled, reference = both(
        scenario(
            [follower(), follower()],
            [(0, 0, 0), (r0, 0, 0), (-3.0, 0, 0)],
            duration=0.05,
            graph_every=1,
        ),
        [-1, 0, -1],
    )
    for result in (compiled, reference):
        if ratio == FLAGGED:
            only(result, "distance", "speed", "connectivity")
            assert result.violations["connectivity"] == Violation(0.0, None, 0.0)
        else:
            only(result)
            assert result.targets[2] == -1


# --- broken later, at the step a recurrence gives ----------------------------------------------


def recurrence(f: sn.Follower, x_follower: float, speed: float, dt: float, steps: int):
    """Distance r_s from a leader at 0 moving at ``speed`` along +x to a follower at
    ``x_follower`` on the x axis that follows it, step by step as explicit Euler moves them:
    the follower's velocity is u_r (eqs. 3-4, sigma = 0) toward the leader."""
    _, a, a_inner = hand_gains(f)
    x_leader, x, out = 0.0, x_follower, []
    for _ in range(steps + 1):
        r = abs(x_leader - x)
        if r >= f.outer_radius:
            u = a * (r - f.outer_radius)
        elif r <= f.inner_radius:
            u = a_inner * (r - f.inner_radius)
        else:
            u = 0.0
        out.append(r)
        toward_leader = math.copysign(1.0, x_leader - x)
        x_leader += dt * speed
        x += dt * u * toward_leader
    return np.array(out)


def first_step(condition: np.ndarray) -> int:
    hits = np.flatnonzero(condition)
    assert len(hits), "the hand calculation never breaks the bound"
    return int(hits[0])


@pytest.mark.parametrize("graph_every", [1, 7])
def test_leader_outrunning_a_follower_breaks_distance_speed_and_connectivity(graph_every):
    # The leader moves off at 1 m/s > V = 0.6; the follower behind it settles towards
    # r = rho' + 1/a = 10.3 m > rho, so it crosses rho near t = 4.55 s.
    f, dt, steps = follower(), 0.01, 600
    r = recurrence(f, -5.5, 1.0, dt, steps)
    s_far = first_step(r / 9.0 > 1.0 + 1e-9)
    s_fast = first_step(hand_gains(f)[1] * (r - 7.0) / 0.6 > 1.0 + 1e-9)
    s_graph = -(-s_far // graph_every) * graph_every
    assert 400 < s_far < 500 and s_fast == s_far
    sc = scenario(
        [f],
        [(0, 0, 0), (-5.5, 0, 0)],
        steps * dt,
        leader_speed=1.0,
        leader_direction=(1, 0, 0),
        graph_every=graph_every,
    )
    compiled, _ = both(sc, [-1, 0])
    only(compiled, "distance", "speed", "connectivity")
    v = compiled.violations
    assert v["distance"].time == pytest.approx(s_far * dt, abs=1e-9)
    assert v["distance"].value == pytest.approx(r[s_far], rel=1e-9)
    assert v["speed"].time == pytest.approx(s_fast * dt, abs=1e-9)
    assert v["connectivity"].time == pytest.approx(s_graph * dt, abs=1e-9)
    assert compiled.max_distance_ratio[1] == pytest.approx(r.max() / 9.0, rel=1e-9)


def test_leader_running_into_a_follower_breaks_min_radius():
    # The leader drives at 1 m/s into a follower ahead of it, which backs away at most at
    # a' (rho'' - r): it settles towards rho'' - 1/a' = 0.67 m < rho''' = 2 m.
    f, dt, steps = follower(), 0.01, 600
    r = recurrence(f, 5.5, 1.0, dt, steps)
    s_close = first_step(r < 2.0 * (1.0 - 1e-9))
    assert 100 < s_close < 600
    sc = scenario([f], [(0, 0, 0), (5.5, 0, 0)], steps * dt, dt, 1.0, (1, 0, 0))
    compiled, _ = both(sc, [-1, 0])
    v = compiled.violations["distance"]
    assert (v.time, v.follower) == (pytest.approx(s_close * dt, abs=1e-9), 1)
    assert v.value == pytest.approx(r[s_close], rel=1e-9)
    assert compiled.min_distance[1] == pytest.approx(r.min(), rel=1e-9)
    assert compiled.violations["connectivity"] is None


def test_guarantees_hold_when_the_hand_calculation_keeps_them():
    # The same follower behind a leader at 0.5 m/s settles at rho' + 0.5/a = 8.67 m < rho.
    f, dt, steps = follower(), 0.01, 600
    r = recurrence(f, -5.5, 0.5, dt, steps)
    assert r.max() < 9.0
    sc = scenario([f], [(0, 0, 0), (-5.5, 0, 0)], steps * dt, dt, 0.5, (1, 0, 0), graph_every=1)
    compiled, _ = both(sc, [-1, 0])
    only(compiled)
    assert compiled.max_distance_ratio[1] == pytest.approx(r.max() / 9.0, rel=1e-9)
    assert compiled.min_distance[1] == pytest.approx(r.min(), rel=1e-9)


# --- an exact mirror-image tie -----------------------------------------------------------------


def mirror_tie(seed: int) -> sn.Scenario:
    """Followers 1 and 2, mirror images under x -> -x, head for the leader at (0, 0, 1) and
    cross resting follower 3's sphere rho'_3 = 5 (around the origin) at the same instant."""
    mover = follower(outer_radius=3.0, inner_radius=2.0, min_radius=1.0)
    rest = follower(outer_radius=5.0, inner_radius=4.0, min_radius=1.0)
    positions = [(0, 0, 1.0), (5.5, 0, 0), (-5.5, 0, 0), (0, 0, 0)]
    return scenario([mover, mover, rest], positions, duration=3.0, seed=seed)


def test_mirror_image_tie_is_broken_by_the_seeded_key_in_engine_and_reference():
    keys = {s: {j: tie_key(s, 3, j) for j in (1, 2)} for s in range(40)}
    winners = {s: min(k, key=k.get) for s, k in keys.items()}
    seeds = [next(s for s, w in winners.items() if w == want) for want in (1, 2)]
    times = set()
    for seed in seeds:
        compiled, reference = both(mirror_tie(seed), [-1, 0, 0, -1])
        assert compiled.targets[3] == reference.targets[3] == winners[seed]
        assert compiled.t_select[3] == pytest.approx(reference.t_select[3], abs=1e-12)
        np.testing.assert_allclose(compiled.positions, reference.positions, atol=1e-9)
        times.add(compiled.t_select[3])
    assert len(times) == 1 and 1.0 < times.pop() < 3.0


def test_the_tie_break_does_not_depend_on_the_order_the_movers_are_tested_in():
    # one step of mirror_tie: followers 1 and 2 move in from x = +-5.5 to +-4.9 and cross
    # follower 3's rho'_3 = 5 at the same instant; the seeded key picks the winner whether
    # 1 or 2 is tested first
    keys = {s: {j: tie_key(s, 3, j) for j in (1, 2)} for s in range(40)}
    winners = {s: min(k, key=k.get) for s, k in keys.items()}
    prev_pos = np.array([(0, 0, 1.0), (5.5, 0, 0), (-5.5, 0, 0), (0, 0, 0)])
    pos = prev_pos.copy()
    pos[1:3, 0] = (4.9, -4.9)
    target = np.array([-1, 0, 0, -1])
    for want in (1, 2):
        seed = next(s for s, w in winners.items() if w == want)
        for order in ([0, 1, 2], [0, 2, 1]):
            got, t_select = grid_selection(
                mirror_tie(seed).table, prev_pos, pos, target, seed, lambda n, o=order: o
            )
            assert got[3] == want
            assert t_select[3] == pytest.approx(0.5 / 0.6)


def test_the_earliest_of_two_crossings_in_a_step_wins_whatever_the_keys():
    # as above, but follower 2 moves in from x = -5.3 and crosses rho'_3 = 5 at 0.5 of the
    # step, before follower 1 (at 0.5 / 0.6): the earlier wins, whichever key is smaller
    keys = {s: {j: tie_key(s, 3, j) for j in (1, 2)} for s in range(40)}
    winners = {s: min(k, key=k.get) for s, k in keys.items()}
    prev_pos = np.array([(0, 0, 1.0), (5.5, 0, 0), (-5.3, 0, 0), (0, 0, 0)])
    pos = prev_pos.copy()
    pos[1:3, 0] = (4.9, -4.7)
    for favoured in (1, 2):
        seed = next(s for s, w in winners.items() if w == favoured)
        got, t_select = grid_selection(
            mirror_tie(seed).table, prev_pos, pos, np.array([-1, 0, 0, -1]), seed
        )
        assert got[3] == 2
        assert t_select[3] == pytest.approx(0.5)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_leader_passing_its_start_within_a_step_is_seen_crossing(axis):
    # The leader goes 1 s at 1 m/s along 0.95 e + 0.31 e' (e' the next axis) and then back
    # along -e, 0.1 m a step: from 0.95 m to 0.05 m and -0.05 m, across its start, in the
    # step it crosses the rho' = 7 sphere of resting follower 1 (7 m beyond the start along
    # -e, level with the leader): at x = 0, t = 1.95 s. A travel measured as |x + x_prev|
    # would come out 0 in that step and skip it.
    e, side = np.eye(3)[axis], np.eye(3)[(axis + 1) % 3]
    out = 0.95 * e + math.sqrt(1.0 - 0.95**2) * side
    path = sn.from_segments((0.0, 0.0, 0.0), 1.0, [(1.0, out), (10.0, -e)])

    def along(follower_at: np.ndarray, duration: float) -> sn.Scenario:
        return sn.Scenario(
            followers=(follower(),), positions=np.array([np.zeros(3), follower_at]),
            leader=path, dt=0.1, duration=duration, record_every=1, allow_unsafe=True,
        )  # fmt: skip

    level = sn.simulate(along(-7.0 * e, 1.0)).positions[-1, 0] @ side
    run = along(-7.0 * e + level * side, 3.0)
    for result in (sn.simulate(run), simulate_reference(run)):
        assert result.targets[1] == 0
        assert result.t_select[1] == pytest.approx(1.95, abs=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sphere", [-0.05, -0.15, -0.25, -0.35])
def test_a_leader_coming_back_past_its_start_is_seen_crossing(sphere, axis):
    # The leader goes 1 m along +axis at 1 m/s (0.1 m a step), then back along -axis past
    # its start towards resting follower 1, whose rho' = 7 sphere is at `sphere` on the axis
    # (the follower 7 m beyond it): the crossing is near the leader's start, where a wrong
    # travel distance (say, |x| for |dx|) would come out small and skip the step it is
    # crossed in.
    e = np.eye(3)[axis]
    path = sn.from_segments((0.0, 0.0, 0.0), 1.0, [(1.0, e), (10.0, -e)])
    run = sn.Scenario(
        followers=(follower(),), positions=np.array([np.zeros(3), (sphere - 7.0) * e]),
        leader=path, dt=0.1, duration=3.0, record_every=1000, allow_unsafe=True,
    )  # fmt: skip
    for result in (sn.simulate(run), simulate_reference(run)):
        assert result.targets[1] == 0
        assert result.t_select[1] == pytest.approx(2.0 - sphere, abs=1e-9)


def test_crossings_exactly_the_tie_tolerance_apart_are_simultaneous():
    # Follower 1 moves from x = 7.5 to 6.5 and crosses follower 3's rho'_3 = 7 at 0.5 of the
    # step; follower 2 from y = 7.500000000001 to 6.500000000001 at 0.500000000001, which is
    # 0.5 + TIE_TOLERANCE in floating point: a tie, broken by the seeded key either way
    assert kernels.TIE_TOLERANCE == 1e-12
    prev_pos = np.array([(50.0, 50.0, 50.0), (7.5, 0, 0), (0, 7.500000000001, 0), (0, 0, 0)])
    pos = prev_pos - [(0, 0, 0), (1.0, 0, 0), (0, 1.0, 0), (0, 0, 0)]
    keys = {s: {j: tie_key(s, 3, j) for j in (1, 2)} for s in range(40)}
    winners = {s: min(k, key=k.get) for s, k in keys.items()}
    table = scenario([follower()] * 3, list(map(tuple, prev_pos)), duration=1.0).table
    for want in (1, 2):
        seed = next(s for s, w in winners.items() if w == want)
        got, t_select = grid_selection(table, prev_pos, pos, np.array([-1, 0, 0, -1]), seed)
        assert got[3] == want and t_select[3] == 0.5
        assert kernels.select_target(table, prev_pos, pos, 3, seed) == (want, 0.5)
        d0, d1 = prev_pos[1:3] - prev_pos[3], pos[1:3] - pos[3]
        assert choose_target(np.array([1, 2]), d0, d1, 9.0, 7.0, 4.0, 3, seed) == (want, 0.5)


AT_LIMIT = (-1.0, -2.0, -7.6811457562007)
"""A follower of rho = 8 at this position (the leader at the origin) is at r / rho = LIMIT
exactly as the law computes r; the squared distance is one rounding above (rho LIMIT)^2."""


def test_a_link_exactly_at_the_tolerated_ratio_is_kept():
    # r / rho = LIMIT is kept by the distance monitor; the swarm is whole, so the sensing
    # graph is not searched, as in the reference (r <= rho LIMIT there too). Only the speed,
    # a (r - rho') = V (1 + 8e-9), is beyond its bound.
    f = follower(sensing_radius=8.0)
    sc = scenario([f], [(0, 0, 0), AT_LIMIT], duration=0.02)
    r = math.sqrt(sum(x * x for x in AT_LIMIT))
    assert r / 8.0 == LIMIT and r == 8.0 * LIMIT
    compiled, reference = both(sc, [-1, 0])
    for result in (compiled, reference):
        assert result.max_distance_ratio[1] == LIMIT
        only(result, "speed")


def test_a_link_exactly_at_the_tolerated_ratio_is_kept_when_the_graph_is_searched():
    # as above, with follower 2 at rest beside the leader, so the graph is searched at once
    f = follower(sensing_radius=8.0)
    sc = scenario([f, follower()], [(0, 0, 0), AT_LIMIT, (-3.0, 0, 0)], duration=0.02)
    compiled, _ = both(sc, [-1, 0, -1])
    only(compiled, "speed")


def test_an_acceleration_exactly_at_the_tolerated_ratio_is_kept():
    # Toward a static target from here (found by a search), the first step's (|du/dt| / A)^2,
    # computed as the engine computes it, is LIMIT^2 exactly: kept, as by the reference
    f = follower(max_speed=100.0)
    start, dt = (0.125, 0.125, 23.689579055569556), 0.01
    sc = scenario([f], [(0, 0, 0), start], 0.1, dt=dt)
    v0 = law_row(sc.table, 1, *(-np.array(start)), 0.0)
    moved = np.array(start) + dt * np.array(v0[:3])
    v1 = law_row(sc.table, 1, *(-moved), v0[3])
    du = [v1[c] - v0[c] for c in range(3)]
    change2 = du[0] * du[0] + du[1] * du[1] + du[2] * du[2]
    assert change2 * (1.0 / (dt * dt)) / (f.max_accel * f.max_accel) == LIMIT * LIMIT
    compiled, _ = both(sc, [-1, 0])
    assert compiled.max_accel_ratio[1] == pytest.approx(1.0, rel=2e-9)
    only(compiled, "distance", "speed", "connectivity")


def test_distance_exactly_at_the_tolerated_min_radius_is_kept():
    # r = rho''' (1 - 1e-9) exactly (on an axis r is exact): the rule is r < that, so it holds
    r0 = 2.0 * (1.0 - 1e-9)
    compiled, _ = both(scenario([follower()], [(0, 0, 0), (0, 0, r0)], duration=0.02), [-1, 0])
    assert compiled.min_distance[1] == r0
    assert compiled.violations["distance"] is None


def test_theta_stays_pi_when_the_distance_underflows():
    # 1e-160 m straight above its target: r**2 = 1e-320 is subnormal, so the computed r is
    # a little below |dz| and dz / r a little below -1; theta is still pi, the bottom pole
    above = scenario([follower()], [(0, 0, 0), (0, 0, 1e-160)], duration=0.02)
    compiled = sn.simulate(above, targets=np.array([-1, 0]))
    assert compiled.theta[0, 1] == math.pi


def test_a_follower_on_its_target_has_theta_of_the_horizontal():
    # r = 0: the law gives no direction (e_r = 0, so cos(theta) = 0, theta = pi/2) and no
    # velocity; the distance bound rho''' is broken at once
    compiled, reference = both(
        scenario([follower()], [(1.0, 2.0, 3.0), (1.0, 2.0, 3.0)], duration=0.02), [-1, 0]
    )
    for result in (compiled, reference):
        assert result.distances[0, 1] == 0.0 and result.theta[0, 1] == pytest.approx(math.pi / 2)
        np.testing.assert_array_equal(result.velocities[0, 1], 0.0)
        assert result.violations["distance"] == Violation(0.0, 1, 0.0)
