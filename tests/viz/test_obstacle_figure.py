"""The figure of a run through ``[[obstacles]]`` (fig9_obstacles): each obstacle's outline
from above and from the side where its geometry puts it, the outline D beyond it, the
trajectories; and the least pair distance of several runs on one axes."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import small_scenario

import swarmnav as sn
from swarmnav.frames.metrics import result_metrics
from swarmnav.scenario.scenario import scenario_from_dict
from swarmnav.viz import figures as plots
from swarmnav.viz.obstacle_figure import plot_obstacles

D = 0.2
OBSTACLES = [
    {"shape": "plane", "point": [0.0, 0.0, -3.0], "normal": [0.0, 0.0, 2.0]},
    {"shape": "sphere", "center": [10.0, 10.0, 0.0], "radius": 1.0},
    {"shape": "box", "min": [-10.0, -10.0, -2.0], "max": [-8.0, -7.0, 1.0]},
    {"shape": "cylinder", "base": [5.0, -6.0, -3.0], "axis": [0, 0, 1], "radius": 0.5, "height": 4},
    {"shape": "cylinder", "base": [0.0, 8.0, 5.0], "axis": [2, 0, 0], "radius": 0.4, "height": 3},
]
# (x range, y range) of each bounded obstacle from above, and (x range, z range) from the side
TOP = {2: ((9, 11), (9, 11)), 3: ((-10, -8), (-10, -7)), 4: ((4.5, 5.5), (-6.5, -5.5))}
TOP[5] = ((0, 3), (7.6, 8.4))
SIDE = {2: ((9, 11), (-1, 1)), 3: ((-10, -8), (-2, 1)), 4: ((4.5, 5.5), (-3, 1))}
SIDE[5] = ((0, 3), (4.6, 5.4))


@pytest.fixture(scope="module")
def result() -> sn.SimulationResult:
    data = {**small_scenario(), "avoidance": {"distance": D}, "obstacles": OBSTACLES}
    return sn.simulate(scenario_from_dict(data, "field"))


def test_a_run_with_obstacles_draws_them_after_the_least_pair_distance(result):
    assert list(plots.figures_of(result))[-2:] == ["min_pair_distance", "obstacles"]
    assert plots.FILE_STEMS["obstacles"] == "fig9_obstacles"


def _outlines(ax, style: str) -> list[np.ndarray]:
    return [p.get_xy() for p in ax.patches if p.get_linestyle() == style]


def _extent(points: np.ndarray) -> list[float]:
    """``[x min, x max, y min, y max]`` of 2-D ``points``."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    return [lo[0], hi[0], lo[1], hi[1]]


@pytest.mark.parametrize("view, expected", [(0, TOP), (1, SIDE)], ids=["above", "side"])
def test_each_obstacle_is_where_its_geometry_puts_it_with_d_beyond(result, view, expected):
    ax = plot_obstacles(result).axes[view]
    solid = _outlines(ax, "solid")
    dashed = _outlines(ax, "--")
    bounded = [solid[k] for k in range(len(expected))]  # the planes come after
    assert len(dashed) == len(expected)
    for (xs, ys), outline, wide in zip(expected.values(), bounded, dashed, strict=True):
        assert _extent(outline) == pytest.approx([*xs, *ys], abs=1e-12)
        widened = [xs[0] - D, xs[1] + D, ys[0] - D, ys[1] + D]
        assert _extent(wide) == pytest.approx(widened, abs=1e-12)
    labels = {t.get_text() for t in ax.texts}
    assert {"2", "3", "4", "5"} <= labels


def test_the_ground_is_drawn_from_the_side_only(result):
    above, side = plot_obstacles(result).axes
    assert len(_outlines(above, "solid")) == 4
    assert "plane 1: spans this whole view, not drawn" in {t.get_text() for t in above.texts}
    ground = _outlines(side, "solid")[4]
    x0, x1, z0, z1 = _extent(ground)
    assert z1 == pytest.approx(-3.0, abs=1e-12)
    assert (x0, x1, z0) == pytest.approx((*side.get_xlim(), side.get_ylim()[0]), abs=1e-12)
    assert "1" in {t.get_text() for t in side.texts}


def test_the_trajectories_are_the_runs(result):
    above, side = plot_obstacles(result).axes
    leader = [line for line in above.get_lines() if line.get_label() == "leader"]
    np.testing.assert_array_equal(leader[0].get_xydata(), result.positions[:, 0, :2])
    leader = [line for line in side.get_lines() if line.get_label() == "leader"]
    np.testing.assert_array_equal(leader[0].get_xydata(), result.positions[:, 0, ::2])
    assert len(above.get_lines()) == result.scenario.n + 1


def test_several_runs_share_the_least_pair_distance_axes(result):
    plain = sn.simulate(sn.load_scenario("paper").with_changes(duration=5.0))
    ax = plots.plot_min_pair_distances({"plain": plain, "field": result}).axes[0]
    lines = {line.get_label(): line for line in ax.get_lines()}
    for label, run in (("plain", plain), ("field", result)):
        gaps = result_metrics(run)["min_pair_distance"]
        np.testing.assert_array_equal(lines[label].get_ydata(), gaps[np.isfinite(gaps)])
    assert list(lines[f"D = {D:g} m"].get_ydata()) == [D, D]
    assert lines["plain"].get_linewidth() > lines["field"].get_linewidth()  # both show
