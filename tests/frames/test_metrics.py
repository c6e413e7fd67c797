"""Swarm metrics: hand-built graphs with known spectra, and brute force on random swarms."""

from __future__ import annotations

import math

import numpy as np
import pytest

import swarmnav as sn
from swarmnav.frames import fiedler, metrics

# --- brute force: every pair, every rule spelled out -------------------------------------------


def brute_adjacency(positions, rho):
    count = len(positions)
    adjacency = np.zeros((count, count))
    for i in range(count):
        for j in range(i + 1, count):
            d = math.dist(positions[i], positions[j])
            reach_i = math.inf if i == 0 else rho[i]  # the leader only needs to be sensed
            reach_j = math.inf if j == 0 else rho[j]
            if d <= reach_i and d <= reach_j:
                adjacency[i, j] = adjacency[j, i] = 1.0
    return adjacency


def brute_components(adjacency):
    unseen, count = set(range(len(adjacency))), 0
    while unseen:
        count += 1
        stack = [unseen.pop()]
        while stack:
            i = stack.pop()
            for j in np.flatnonzero(adjacency[i]):
                if j in unseen:
                    unseen.remove(j)
                    stack.append(j)
    return count


def brute_lambda2(adjacency):
    if brute_components(adjacency) > 1:
        return 0.0
    laplacian = np.diag(adjacency.sum(axis=1)) - adjacency
    return float(np.sort(np.linalg.eigvalsh(laplacian))[1])


def brute_depth(targets):
    best = 0
    for i in range(1, len(targets)):
        hops, j = 0, i
        while j > 0 and targets[j] >= 0 and hops <= len(targets):
            j, hops = targets[j], hops + 1
        if j == 0:
            best = max(best, hops)
    return best


def brute_min_distance(positions):
    return min(
        math.dist(positions[i], positions[j])
        for i in range(len(positions))
        for j in range(i + 1, len(positions))
    )


def brute_frame(positions, rho, targets, t_select, time):
    held = [
        t if (not math.isnan(s) and s <= time) else -1
        for t, s in zip(targets, t_select, strict=True)
    ]
    adjacency = brute_adjacency(positions, rho)
    return {
        "algebraic_connectivity": brute_lambda2(adjacency),
        "components": brute_components(adjacency),
        "tree_depth": brute_depth(held),
        "min_pair_distance": brute_min_distance(positions),
    }


# --- hand-built configurations ------------------------------------------------------------------


def chain(count=5, gap=1.0, rho=1.5):
    positions = np.zeros((count, 3))
    positions[:, 0] = gap * np.arange(count)
    return positions, np.full(count, rho), np.arange(-1, count - 1)


def star():
    directions = np.vstack([np.eye(3), -np.eye(3)])
    positions = np.vstack([np.zeros(3), directions])  # followers 1 m from the leader
    return positions, np.full(7, 1.2), np.array([-1, 0, 0, 0, 0, 0, 0])  # sqrt(2) m apart


def test_chain_is_a_path_graph():
    positions, rho, targets = chain()
    values = metrics.swarm_metrics(positions, rho, targets)
    # path graph P5: eigenvalues 2 - 2 cos(k pi / 5); lambda_2 = 2 - 2 cos(pi / 5)
    assert values["algebraic_connectivity"] == pytest.approx(2 - 2 * math.cos(math.pi / 5))
    assert values["components"] == 1
    assert values["tree_depth"] == 4
    assert values["min_pair_distance"] == pytest.approx(1.0)
    np.testing.assert_array_equal(
        metrics.sensing_pairs(positions, rho), [[0, 1], [1, 2], [2, 3], [3, 4]]
    )


def test_star_around_the_leader():
    positions, rho, targets = star()
    values = metrics.swarm_metrics(positions, rho, targets)
    # star K_{1,6}: Laplacian eigenvalues 0, 1 (five times), 7
    assert values["algebraic_connectivity"] == pytest.approx(1.0)
    assert values["components"] == 1
    assert values["tree_depth"] == 1
    assert values["min_pair_distance"] == pytest.approx(1.0)
    assert len(metrics.sensing_pairs(positions, rho)) == 6  # no follower-follower link


def test_complete_graph():
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    graph = metrics.sensing_graph(positions, np.full(4, 5.0))
    assert metrics.algebraic_connectivity(graph) == pytest.approx(4.0)  # K4: 0, 4, 4, 4


def test_two_separate_groups():
    near = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    far = np.array([[100, 0, 0], [101, 0, 0], [100, 1.5, 0]], dtype=float)
    positions = np.vstack([near, far])
    rho = np.full(6, 2.0)
    targets = np.array([-1, 0, 1, -1, 3, -1])  # the far group never reached the leader
    values = metrics.swarm_metrics(positions, rho, targets)
    assert values["components"] == 2
    assert values["algebraic_connectivity"] == 0.0
    assert values["tree_depth"] == 2  # 2 -> 1 -> leader; 4 -> 3 leads nowhere and is left out
    assert values["min_pair_distance"] == pytest.approx(1.0)


def test_leader_needs_only_the_follower_radius():
    positions = np.array([[0, 0, 0], [3.0, 0, 0]])
    for leader_radius in (0.0, np.nan, 1.0):
        pairs = metrics.sensing_pairs(positions, np.array([leader_radius, 3.0]))
        np.testing.assert_array_equal(pairs, [[0, 1]])
    assert len(metrics.sensing_pairs(positions, np.array([10.0, 2.9]))) == 0


def test_followers_must_sense_each_other():
    positions = np.array([[0, 0, 0], [10.0, 0, 0], [11.5, 0, 0]])
    rho = np.array([np.inf, 10.0, 1.0])  # 1 senses 2 (1.5 <= 10) but 2 does not sense 1
    pairs = metrics.sensing_pairs(positions, rho)
    np.testing.assert_array_equal(pairs, [[0, 1]])
    assert metrics.component_count(metrics.sensing_graph(positions, rho)) == 2


def test_tree_depth_cases():
    assert metrics.tree_depth(np.array([-1])) == 0
    assert metrics.tree_depth(np.array([-1, -1, -1])) == 0
    assert metrics.tree_depth(np.array([-1, 0, 0, 1, 3])) == 3
    assert metrics.tree_depth(np.array([-1, 2, 1])) == 0  # a cycle never reaches the leader


def test_targets_at_frame_time():
    targets = np.array([-1, 0, 1, 1])
    t_select = np.array([np.nan, 1.0, 2.5, np.nan])
    np.testing.assert_array_equal(metrics.targets_at(0.5, targets, t_select), [-1, -1, -1, -1])
    np.testing.assert_array_equal(metrics.targets_at(2.5, targets, t_select), [-1, 0, 1, -1])


def test_frame_metrics_depth_grows_with_selection():
    positions, rho, targets = chain()
    t_select = np.array([np.nan, 1.0, 2.0, 3.0, 4.0])
    times = np.arange(6.0)
    frames = np.repeat(positions[None], len(times), axis=0)
    values = metrics.frame_metrics(times, frames, rho, targets, t_select)
    np.testing.assert_array_equal(values["tree_depth"], [0, 1, 2, 3, 4, 4])
    assert set(values) == set(metrics.METRIC_NAMES)
    assert all(v.shape == (6,) for v in values.values())


def test_followers_only_radii_accepted():
    positions, rho, targets = chain()
    frames = positions[None]
    full = metrics.frame_metrics([0.0], frames, rho, targets, np.zeros(5))
    short = metrics.frame_metrics([0.0], frames, rho[1:], targets, np.zeros(5))
    assert full.keys() == short.keys()
    for name, values in full.items():
        np.testing.assert_allclose(values, short[name])


# --- random swarms against brute force ---------------------------------------------------------


def random_swarm(rng, n, frames):
    side = 3.0 * (n + 1) ** (1 / 3)
    start = rng.uniform(0, side, size=(n + 1, 3))
    drift = rng.normal(scale=0.8, size=(frames, n + 1, 3)).cumsum(axis=0)
    positions = start + drift
    rho = rng.uniform(2.0, 5.0, n + 1)
    targets = np.array([-1] + [int(rng.integers(0, i)) for i in range(1, n + 1)])
    t_select = np.concatenate([[np.nan], rng.uniform(0, frames, n)])
    t_select[rng.random(n + 1) < 0.2] = np.nan
    targets[np.isnan(t_select)] = -1
    return np.arange(float(frames)), positions, rho, targets, t_select


def assert_matches_brute_force(values, times, positions, rho, targets, t_select):
    for frame, time in enumerate(times):
        expected = brute_frame(positions[frame], rho, targets, t_select, time)
        for name, value in expected.items():
            assert values[name][frame] == pytest.approx(value, abs=1e-8), (name, frame)


@pytest.mark.parametrize(("seed", "n"), [(0, 4), (1, 12), (2, 40), (3, 70)])
def test_frame_metrics_match_brute_force(seed, n):
    swarm = random_swarm(np.random.default_rng(seed), n, frames=6)
    values = metrics.frame_metrics(*swarm)
    assert_matches_brute_force(values, *swarm)


@pytest.mark.parametrize("seed", [4, 5])
def test_dense_batch_and_kd_tree_agree(seed, monkeypatch):
    swarm = random_swarm(np.random.default_rng(seed), 20, frames=8)
    batched = metrics.frame_metrics(*swarm)
    monkeypatch.setattr(metrics, "BATCH_MAX_AGENTS", 0)  # force the per-frame KD-tree path
    per_frame = metrics.frame_metrics(*swarm)
    for name in metrics.METRIC_NAMES:
        np.testing.assert_allclose(batched[name], per_frame[name], atol=1e-9)
    assert_matches_brute_force(per_frame, *swarm)


def laplacian_spectrum(adjacency):
    return np.sort(np.linalg.eigvalsh(np.diag(adjacency.sum(axis=1)) - adjacency))


def assert_within_kato_temple(value, adjacency):
    """A Ritz value over vectors orthogonal to the constant is at least lambda_2; LOBPCG stops
    at a residual of at most ``TOLERANCE * value``, and then (Kato-Temple, the interval up to
    lambda_3 holding only lambda_2) ``value - lambda_2 <= residual^2 / (lambda_3 - value)``."""
    spectrum = laplacian_spectrum(adjacency)
    second, third = spectrum[1], spectrum[2]
    assert value >= second - 1e-12
    assert value < third
    assert value - second <= (fiedler.TOLERANCE * value) ** 2 / (third - value) + 1e-12


@pytest.mark.parametrize(("dense", "direct"), [(5, 10_000), (5, 10)])
def test_sparse_eigensolvers_match_dense(dense, direct, monkeypatch):
    """Shift-invert Lanczos (``direct``) and LOBPCG (beyond it) against the dense spectrum."""
    rng = np.random.default_rng(7)
    positions = rng.uniform(0, 12, size=(80, 3))
    rho = np.full(80, 6.0)
    adjacency = brute_adjacency(positions, rho)
    assert brute_components(adjacency) == 1  # dense enough to be connected
    monkeypatch.setattr(metrics, "DENSE_MAX_AGENTS", dense)
    monkeypatch.setattr(metrics, "DIRECT_MAX_AGENTS", direct)
    graph = metrics.sensing_graph(positions, rho)
    cold = metrics.algebraic_connectivity(graph)
    if direct > 80:  # shift-invert: converged to 1e-10
        assert cold == pytest.approx(brute_lambda2(adjacency), rel=1e-9)
    else:
        assert_within_kato_temple(cold, adjacency)
    block = metrics.fiedler_block(graph)  # from shift-invert or LOBPCG: lambda_2, lambda_3
    assert block is not None and block.shape == (80, 2)
    moved = metrics.sensing_graph(positions + rng.normal(scale=0.05, size=positions.shape), rho)
    assert brute_lambda2(moved.toarray()) > 0
    warm = metrics.algebraic_connectivity(moved, guess=block)  # LOBPCG from the previous frame
    assert_within_kato_temple(warm, moved.toarray())
    assert warm == pytest.approx(brute_lambda2(moved.toarray()), rel=1e-3)


def test_lobpcg_from_the_principal_axes_of_a_large_swarm(monkeypatch):
    """The cold start of large swarms: a 1,200-agent cloud stretched along x, connected."""
    monkeypatch.setattr(metrics, "DIRECT_MAX_AGENTS", 1000)  # the tracker uses LOBPCG too
    rng = np.random.default_rng(11)
    positions = rng.uniform(0, 1, size=(1200, 3)) * [45.0, 18.0, 9.0]
    rho = np.full(1200, 5.0)
    graph = metrics.sensing_graph(positions, rho)
    assert metrics.component_count(graph) == 1
    dense = graph.toarray()
    value, third, vectors, converged, _ = fiedler.fiedler_pair(
        graph.indptr, graph.indices, fiedler.principal_start(positions)
    )
    assert converged
    assert_within_kato_temple(value, dense)
    assert value <= third
    # the Fiedler vector of a cloud this elongated varies along x, its longest extent
    assert abs(np.corrcoef(vectors[:, 0], positions[:, 0])[0, 1]) > 0.9
    tracker = metrics.MetricsTracker(np.r_[np.inf, rho[1:]])
    assert tracker.frame(positions)[0] == pytest.approx(value, rel=1e-12)
    assert tracker.frame(positions)[1:] == (1, pytest.approx(metrics.min_pair_distance(positions)))


def test_min_pair_distance_sees_every_pair():
    positions = np.array([[0, 0, 0], [10, 0, 0], [10.3, 0.4, 0], [30, 0, 0.0]])
    assert metrics.min_pair_distance(positions) == pytest.approx(0.5)


def test_result_metrics_on_a_run():
    sc = sn.load_scenario("paper")
    result = sn.simulate(sc.with_changes(duration=20.0))
    values = metrics.result_metrics(result)
    assert all(v.shape == result.times.shape for v in values.values())
    rho = np.array([np.inf] + [f.sensing_radius for f in sc.followers])
    for frame in (0, 57, len(result.times) - 1):
        held = metrics.targets_at(result.times[frame], result.targets, result.t_select)
        expected = metrics.swarm_metrics(result.positions[frame], rho, held)
        for name, value in expected.items():
            assert values[name][frame] == pytest.approx(value)
    assert values["components"][0] == 1  # Assumption 1 placement: connected at the start
    assert values["tree_depth"][0] == 0 and values["tree_depth"][-1] >= 1
    some = metrics.result_metrics(result, frames=np.array([0, 57]))
    assert some["min_pair_distance"] == pytest.approx(values["min_pair_distance"][[0, 57]])


def test_schedule_of_the_metrics_and_of_lambda_2():
    chosen, spectrum = metrics.scheduled(first=38, count=45, every=4, spectrum_every=8)
    np.testing.assert_array_equal(chosen, [2, 6, 10, 14, 18, 22, 26, 30, 34, 38, 42])  # 40 .. 80
    np.testing.assert_array_equal(spectrum, [True, False] * 5 + [True])  # 40, 48, ..., 80
    chosen, spectrum = metrics.scheduled(first=0, count=5, every=1, spectrum_every=0)
    np.testing.assert_array_equal(chosen, range(5))
    assert not spectrum.any()
    chosen, spectrum = metrics.scheduled(first=0, count=5, every=0, spectrum_every=0)
    assert len(chosen) == 0 and len(spectrum) == 0


def test_tracker_reuses_an_unchanged_graph_and_warm_starts_a_changed_one(monkeypatch):
    rng = np.random.default_rng(3)
    positions = rng.uniform(0, 1, size=(400, 3)) * [30.0, 14.0, 8.0]
    rho = np.r_[np.inf, np.full(399, 5.0)]
    tracker = metrics.MetricsTracker(rho)
    first = tracker.frame(positions)
    calls = []
    spectrum = metrics._spectrum
    monkeypatch.setattr(
        metrics, "_spectrum", lambda *a: calls.append(a[4] is not None) or spectrum(*a)
    )
    assert tracker.frame(positions) == first and calls == []  # the same graph: no solve
    skipped = tracker.frame(positions + 0.3, spectrum=False)
    assert math.isnan(skipped[0]) and skipped[1:] == first[1:] and calls == []
    moved = positions + rng.normal(scale=0.2, size=positions.shape)
    value, components, closest = tracker.frame(moved)
    assert calls == [True]  # warm-started from the previous Fiedler vectors
    graph = metrics.sensing_graph(moved, rho)
    assert components == 1 == metrics.component_count(graph)
    assert_within_kato_temple(value, graph.toarray())
    assert closest == pytest.approx(brute_min_distance(moved))


@pytest.mark.parametrize("spacing_n", [3, 60], ids=["dense", "tracked"])
def test_a_vanished_agent_leaves_the_graph_and_the_pairs_at_its_time(spacing_n):
    """Agents on a line 1 m apart (sensing 1.5 m), one more 0.1 m beyond the last and one
    50 m away; those two vanish at 0.5 s. Before, the closest pair is 0.1 m apart and there
    are two components; after, 1 m and one."""
    n_line = spacing_n
    line = np.array([[float(k), 0.0, 0.0] for k in range(n_line)])
    extra = line[-1] + [0.1, 0.0, 0.0]
    far = [[0.0, 50.0, 0.0]]  # a second component while it exists too
    frame = np.vstack([line, [extra], far])
    positions = np.stack([frame, frame])
    rho = np.full(len(frame), 1.5)
    gone_at = np.full(len(frame), np.inf)
    gone_at[n_line] = gone_at[n_line + 1] = 0.5
    targets, t_select = np.full(len(frame), -1), np.full(len(frame), np.nan)
    times = np.array([0.0, 1.0])
    out = metrics.frame_metrics(times, positions, rho, targets, t_select, gone_at=gone_at)
    assert out["min_pair_distance"] == pytest.approx([0.1, 1.0])
    assert list(out["components"]) == [2.0, 1.0]
