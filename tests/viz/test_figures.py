"""The Fig. 5 figures: files written atomically, and what the axes actually show."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import swarmnav as sn
from swarmnav.method.imperfections import Imperfections
from swarmnav.viz import figures as plots
from swarmnav.viz import style

PAPER = ["trajectories", "distance_ratio", "speed_ratio", "accel_ratio", "theta"]
NAMES = [*PAPER, "swarm_metrics", "target_tree"]
FILES = [f"fig5{letter}_{name}" for letter, name in zip("abcde", PAPER, strict=True)]
FILES += ["fig6_swarm_metrics", "fig7_target_tree"]


@pytest.fixture(scope="module")
def result() -> sn.SimulationResult:
    sc = sn.load_scenario("paper")
    return sn.simulate(sc.with_changes(duration=30.0))


@pytest.fixture(scope="module")
def big_result() -> sn.SimulationResult:
    """12 followers: more than tab10 has colours, so a colour bar replaces the legend."""
    sc = sn.load_scenario("paper")
    followers = sc.followers + sc.followers[:2]
    positions = sn.generate_placement(followers, seed=1)
    return sn.simulate(sc.with_changes(followers=followers, positions=positions, duration=5.0))


def _manoeuvre_lines(ax):
    return [
        line
        for line in ax.get_lines()
        if line.get_linestyle() == ":"
        and line.get_xdata()[0] == line.get_xdata()[1]
        and line.get_color() == "0.45"
    ]


def _follower_lines(ax):
    return [line for line in ax.get_lines() if line.get_label().startswith("follower ")]


def _bound_lines(ax):
    return [
        line
        for line in ax.get_lines()
        if line.get_linestyle() == "--" and np.allclose(line.get_ydata(), 1.0)
    ]


def test_figures_registry_order():
    assert list(plots.FIGURES) == NAMES
    assert all(callable(f) for f in plots.FIGURES.values())


@pytest.mark.parametrize(
    ("fmt", "magic"), [("png", b"\x89PNG\r\n\x1a\n"), ("svg", b"<?xml"), ("pdf", b"%PDF")]
)
def test_write_figures(result, tmp_path, fmt, magic):
    out = tmp_path / "figs"  # created when missing
    paths = plots.write_figures(result, out, fmt=fmt, dpi=60)
    assert [p.name for p in paths] == [f"{name}.{fmt}" for name in FILES]
    assert sorted(out.iterdir()) == sorted(paths)  # no temporary file left over
    for path in paths:
        data = path.read_bytes()
        assert data.startswith(magic)
        assert len(data) > 5000
    if fmt == "svg":
        assert b"</svg>" in paths[1].read_bytes()


def test_write_figures_rejects_unknown_format(result, tmp_path):
    with pytest.raises(ValueError, match="fmt"):
        plots.write_figures(result, tmp_path, fmt="jpeg")
    assert list(tmp_path.iterdir()) == []


def test_failed_save_leaves_no_file(result, tmp_path, monkeypatch):
    def broken_savefig(self, fname, **kwargs):
        Path(fname).write_bytes(b"half a figure")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    with pytest.raises(OSError, match="disk full"):
        plots.write_figures(result, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_rewrite_replaces_existing_files(result, tmp_path):
    first = plots.write_figures(result, tmp_path, dpi=40)
    second = plots.write_figures(result, tmp_path, dpi=80)
    assert first == second
    assert sorted(tmp_path.iterdir()) == sorted(second)


def test_trajectories_are_3d(result):
    fig = plots.plot_trajectories(result)
    ax = fig.axes[0]
    assert ax.name == "3d"
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x [m]", "y [m]", "z [m]")
    n = result.scenario.n
    assert len(_follower_lines(ax)) == n
    (leader,) = [line for line in ax.get_lines() if line.get_label() == "leader"]
    assert leader.get_color() == "black"
    assert leader.get_linewidth() > max(line.get_linewidth() for line in _follower_lines(ax))
    x, y, z = leader.get_data_3d()
    np.testing.assert_allclose(np.column_stack([x, y, z]), result.positions[:, 0])
    starts = np.concatenate([c._offsets3d[0] for c in ax.collections[:2]])  # followers, leader
    np.testing.assert_allclose(np.sort(starts), np.sort(result.positions[0, :, 0]))


def test_distance_ratio_lines_and_bound(result):
    ax = plots.plot_distance_ratio(result).axes[0]
    n = result.scenario.n
    lines = _follower_lines(ax)
    assert len(lines) == n
    assert len(_bound_lines(ax)) == 1
    # n followers, the bound, n lower bounds and the manoeuvres at 20 s (the run is 30 s)
    assert len(ax.get_lines()) == n + 1 + n + 1
    dotted = [line for line in ax.get_lines() if line.get_linestyle() == ":"]
    lows = [line.get_ydata()[0] for line in dotted if line not in _manoeuvre_lines(ax)]
    expected = [f.min_radius / f.sensing_radius for f in result.scenario.followers]
    assert lows == pytest.approx(expected, rel=1e-12)  # follower order, one line each
    for i, line in enumerate(lines, start=1):
        assert line.get_label() == f"follower {i}"
        np.testing.assert_allclose(line.get_xdata(), result.times)
        np.testing.assert_array_equal(line.get_ydata(), result.distance_ratio[:, i])
    assert ax.get_xlabel() == "t [s]"
    assert r"\rho_i" in ax.get_ylabel()
    assert ax.get_ylim()[1] > 1.0
    assert ax.get_legend() is not None


@pytest.mark.parametrize(
    ("name", "attribute"),
    [("speed_ratio", "speed_ratio"), ("accel_ratio", "accel_peak_ratio")],
)
def test_ratio_figures_show_the_data(result, name, attribute):
    ax = plots.FIGURES[name](result, None).axes[0]
    values = getattr(result, attribute)
    lines = _follower_lines(ax)
    assert len(lines) == result.scenario.n
    assert len(_bound_lines(ax)) == 1
    for i, line in enumerate(lines, start=1):
        np.testing.assert_array_equal(line.get_ydata(), values[:, i])
    if name == "accel_ratio":  # a per-frame envelope: held over the interval it covers
        assert lines[0].get_drawstyle() == "steps-pre"


def test_theta_in_degrees(result):
    ax = plots.plot_theta(result).axes[0]
    lines = _follower_lines(ax)
    assert len(lines) == result.scenario.n
    for i, line in enumerate(lines, start=1):
        np.testing.assert_allclose(line.get_ydata(), np.degrees(result.theta[:, i]))
    assert ax.get_ylim() == (0.0, 180.0)
    assert "deg" in ax.get_ylabel()


def test_follower_colours_consistent(result):
    colours = [
        [line.get_color() for line in _follower_lines(plots.FIGURES[name](result, None).axes[0])]
        for name in PAPER
    ]
    for other in colours[1:]:
        np.testing.assert_allclose(other, colours[0])
    assert len({tuple(c) for c in colours[0]}) == result.scenario.n


def test_many_followers_use_a_colour_bar(big_result):
    n = big_result.scenario.n
    assert n > 10
    for name in PAPER:
        fig = plots.FIGURES[name](big_result, None)
        ax, bar = fig.axes
        assert bar.get_ylabel() == "follower"
        assert len(_follower_lines(ax)) == n
        legend = ax.get_legend()
        labels = [] if legend is None else [t.get_text() for t in legend.get_texts()]
        assert not any(label.startswith("follower") for label in labels)


def test_draws_on_a_given_axes(result):
    fig = Figure()
    ax_line = fig.add_subplot(1, 2, 1)
    ax_3d = fig.add_subplot(1, 2, 2, projection="3d")
    assert plots.plot_speed_ratio(result, ax=ax_line) is fig
    assert plots.plot_trajectories(result, ax=ax_3d) is fig
    assert len(fig.axes) == 2
    assert len(_follower_lines(ax_line)) == result.scenario.n


def test_no_pyplot_needed():
    code = "import sys, swarmnav.viz.figures; sys.exit('matplotlib.pyplot' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


@pytest.fixture(scope="module")
def crowd_result() -> sn.SimulationResult:
    """More than LINES_MAX followers: indicator figures become summary bands."""
    followers = sn.random_followers(style.LINES_MAX + 6, seed=2)
    positions = sn.generate_placement(followers, seed=2)
    sc = sn.load_scenario("paper").with_changes(
        followers=tuple(followers), positions=positions, duration=3.0
    )
    return sn.simulate(sc)


def test_crowds_get_a_summary_band(crowd_result):
    ax = plots.plot_distance_ratio(crowd_result).axes[0]
    assert _follower_lines(ax) == []
    labels = {line.get_label(): line for line in ax.get_lines()}
    ratios = crowd_result.distance_ratio[:, 1:]
    some = np.isfinite(ratios).any(axis=1)
    (worst,) = [label for label in labels if label.startswith("worst: follower ")]
    number = int(worst.split()[2])
    peaks = np.nanmax(np.where(np.isfinite(ratios), ratios, -np.inf), axis=0)
    assert number == int(np.argmax(peaks)) + 1 and peaks[number - 1] == peaks.max()
    np.testing.assert_array_equal(labels[worst].get_ydata(), ratios[:, number - 1])
    np.testing.assert_allclose(
        labels["median"].get_ydata()[some], np.nanmedian(ratios[some], axis=1)
    )
    assert len(_bound_lines(ax)) == 1
    assert len(ax.collections) == 2  # 5-95 % band and min-max envelope
    assert len(ax.patches) == 1  # the range of the lower bounds rho'''/rho
    assert len(ax.figure.axes) == 1  # no colour bar: the band is not by follower
    assert {"median", worst, "bound 1"} <= {t.get_text() for t in ax.get_legend().get_texts()}


def test_crowd_trajectories_draw_a_subset(crowd_result):
    ax = plots.plot_trajectories(crowd_result).axes[0]
    drawn = style.drawn_followers(crowd_result.scenario.n)
    assert len(drawn) == style.LINES_MAX and drawn[0] == 1
    assert drawn[-1] == crowd_result.scenario.n
    assert [line.get_label() for line in _follower_lines(ax)] == [f"follower {i}" for i in drawn]


def test_swarm_metrics_figure(result):
    from swarmnav.frames.metrics import METRIC_NAMES, result_metrics

    fig = plots.plot_swarm_metrics(result)
    panels = fig.axes
    assert len(panels) == len(METRIC_NAMES)
    values = result_metrics(result)
    for panel, name in zip(panels, METRIC_NAMES, strict=True):
        (line, *_) = panel.get_lines()
        np.testing.assert_array_equal(line.get_xdata(), result.times)
        np.testing.assert_array_equal(line.get_ydata(), values[name])
        assert panel.get_ylabel()
    assert panels[-1].get_xlabel() == "t [s]"
    assert "[m]" in panels[-1].get_ylabel()
    smallest = min(f.min_radius for f in result.scenario.followers)
    assert any(np.allclose(line.get_ydata(), smallest) for line in panels[-1].get_lines())


def test_swarm_metrics_in_a_given_axes(result):
    fig = Figure()
    ax = fig.add_subplot(1, 2, 2)
    assert plots.plot_swarm_metrics(result, ax=ax) is fig
    assert len(fig.axes) == 4 and ax not in fig.axes


def test_result_plot_returns_every_figure(result):
    figures = result.plot()
    assert list(figures) == NAMES
    assert all(isinstance(fig, Figure) for fig in figures.values())


def test_plots_from_a_saved_run_match(result, tmp_path):
    sn.save_run(result, tmp_path, figures=False)
    loaded = sn.load_run(tmp_path)
    assert loaded == result
    for name in PAPER:
        ours = _follower_lines(plots.FIGURES[name](result, None).axes[0])
        theirs = _follower_lines(plots.FIGURES[name](loaded, None).axes[0])
        for a, b in zip(ours, theirs, strict=True):
            np.testing.assert_array_equal(
                a.get_data_3d() if name == "trajectories" else a.get_ydata(),
                b.get_data_3d() if name == "trajectories" else b.get_ydata(),
            )


def test_manoeuvres_are_the_leaders_segment_changes():
    from swarmnav.viz.marks import manoeuvres

    leader = sn.load_scenario("paper").leader
    assert manoeuvres(leader, 200.0) == [
        (20.0, "+z"),
        (50.0, "(-0.89, 0.45, 0)"),
        (120.0, "(0.89, -0.45, 0)"),
        (160.0, "-z"),
        (190.0, "stop"),
    ]
    assert [t for t, _ in manoeuvres(leader, 100.0)] == [20.0, 50.0]  # only within the run


@pytest.mark.parametrize("name", ["distance_ratio", "speed_ratio", "accel_ratio", "theta"])
def test_every_time_plot_marks_the_manoeuvres(result, name):
    ax = plots.FIGURES[name](result, None).axes[0]
    assert [line.get_xdata()[0] for line in _manoeuvre_lines(ax)] == [20.0]
    assert "+z" in [t.get_text() for t in ax.texts]


def test_acceleration_axis_is_fitted_and_the_bound_named(result):
    ax = plots.plot_accel_ratio(result).axes[0]
    peak = np.nanmax(result.accel_peak_ratio[:, 1:])
    assert peak < 0.5
    assert ax.get_ylim()[1] == pytest.approx(1.25 * peak)
    assert any("bound 1 is above the axis" in t.get_text() for t in ax.texts)
    # the speed indicator comes near 1: not fitted, the bound is drawn inside the axes
    speed = plots.plot_speed_ratio(result).axes[0]
    assert speed.get_ylim()[1] >= 1.0


def test_trajectories_have_equal_scales_and_end_markers(result):
    ax = plots.plot_trajectories(result).axes[0]
    spans = np.array([np.diff(ax.get_xlim()), np.diff(ax.get_ylim()), np.diff(ax.get_zlim())])
    box = np.asarray(ax.get_box_aspect())
    np.testing.assert_allclose(box / box.max(), (spans / spans.max()).ravel(), rtol=1e-9)
    ends = [c for c in ax.collections if len(c._offsets3d[0]) == result.scenario.n]
    assert any(np.allclose(np.column_stack(c._offsets3d), result.positions[-1, 1:]) for c in ends)
    assert " 20 s" in [t.get_text() for t in ax.texts]


def test_target_tree(result):
    from swarmnav.frames.metrics import target_depths

    ax = plots.FIGURES["target_tree"](result, None).axes[0]
    depth = target_depths(result.targets, result.t_select)
    followers = ax.collections[1]
    points = followers.get_offsets()
    joined = np.flatnonzero(depth[1:] > 0) + 1
    np.testing.assert_allclose(points[:, 0], result.t_select[joined])
    np.testing.assert_array_equal(points[:, 1], depth[joined])
    links = ax.collections[0].get_segments()
    assert len(links) == len(joined)
    for (start, end), i in zip(links, joined, strict=True):
        assert tuple(end) == (result.t_select[i], depth[i])
        assert start[1] == depth[i] - 1  # the target is one link nearer the leader
    assert f"depth {depth.max()}" in ax.get_title()


def test_target_depths_by_hand():
    from swarmnav.frames.metrics import target_depths

    # 1 -> leader, 2 -> 1, 3 -> 2, 4 never selects
    targets = np.array([-1, 0, 1, 2, -1])
    t_select = np.array([np.nan, 1.0, 2.0, 3.0, np.nan])
    assert target_depths(targets, t_select).tolist() == [0, 1, 2, 3, -1]


def test_fig6_explains_the_rho3_line(result):
    panels = plots.plot_swarm_metrics(result).axes
    labels = [t.get_text() for t in panels[-1].get_legend().get_texts()]
    assert any("not any two agents" in label for label in labels)


def test_small_multiples_show_the_followers_nearest_the_bound(crowd_result):
    from swarmnav.viz.multiples import plot_small_multiples, worst_followers

    fig = plot_small_multiples(crowd_result, "distance_ratio", count=5)
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == 5 and len(fig.axes) == 6  # a 3 x 2 grid, one left empty
    ratios = crowd_result.distance_ratio
    peaks = np.nanmax(np.where(np.isfinite(ratios[:, 1:]), ratios[:, 1:], -np.inf), axis=0)
    expected = list(np.argsort(-peaks, kind="stable")[:5] + 1)
    assert list(worst_followers(ratios, 5)) == expected
    for ax, i in zip(panels, expected, strict=True):
        assert ax.get_title().startswith(f"follower {i} (peak ")
        (line, *_) = ax.get_lines()
        np.testing.assert_array_equal(line.get_ydata(), ratios[:, i])
        f = crowd_result.scenario.followers[i - 1]
        lows = [ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_linestyle() == ":"]
        assert f.min_radius / f.sensing_radius in lows
    assert peaks[expected[0] - 1] >= peaks[expected[-1] - 1]


def test_worst_followers_by_hand():
    from swarmnav.viz.multiples import worst_followers

    values = np.array([[0.0, 0.2, np.nan, 0.9], [0.0, 0.5, np.nan, 0.1]])
    assert worst_followers(values, 3).tolist() == [3, 1, 2]  # 0.9, 0.5, never


@pytest.fixture(scope="module")
def imperfect_result() -> sn.SimulationResult:
    """The paper's first three followers for 5 s, commanded at 20 Hz through a 0.3 s lag."""
    sc = sn.load_scenario("paper")
    imperfections = Imperfections(rate=20.0, actuation="first_order", time_constant=0.3)
    followers = sc.followers[:3]
    return sn.simulate(
        sc.with_changes(
            followers=followers,
            positions=sn.generate_placement(followers, seed=1),
            duration=5.0,
            imperfections=imperfections,
        )
    )


def _maxima_markers(ax) -> list[np.ndarray]:
    """The y offsets of the scatter collections drawn at the right edge of a ratio figure."""
    end = ax.get_xlim()[1]
    return [
        c.get_offsets()[:, 1]
        for c in ax.collections
        if len(c.get_offsets()) and np.all(np.asarray(c.get_offsets())[:, 0] == end)
    ]


@pytest.mark.parametrize(
    ("name", "actual", "command"),
    [
        ("speed_ratio", "max_speed_ratio", "max_command_speed_ratio"),
        ("accel_ratio", "max_accel_ratio", "max_command_accel_ratio"),
    ],
)
def test_imperfect_ratio_figures_mark_both_maxima(imperfect_result, result, name, actual, command):
    ax = plots.FIGURES[name](imperfect_result, None).axes[0]
    rings, crosses = _maxima_markers(ax)
    np.testing.assert_array_equal(rings, getattr(imperfect_result, actual)[1:])
    np.testing.assert_array_equal(crosses, getattr(imperfect_result, command)[1:])
    assert not np.array_equal(rings, crosses)  # the lag: the robot does not do what it is told
    assert ax.get_ylim()[1] >= crosses.max()
    labels = {t.get_text() for t in ax.get_legend().get_texts()}
    assert {"max, actual", "max, commanded"} <= labels
    ideal = plots.FIGURES[name](result, None).axes[0]  # ideal robots: the paper's figure
    assert _maxima_markers(ideal) == []
    assert "max, commanded" not in {t.get_text() for t in ideal.get_legend().get_texts()}


def test_the_least_pair_distance_figure_shows_the_metric_and_the_distance_d():
    from swarmnav.frames.metrics import result_metrics
    from swarmnav.scenario.scenario import scenario_dict, scenario_from_dict

    data, _ = scenario_dict("paper")
    data["simulation"]["duration"] = 5.0
    data["avoidance"] = {"distance": 0.3}
    result = sn.simulate(scenario_from_dict(data, "paper"))
    assert list(plots.figures_of(result)) == [*NAMES, "min_pair_distance"]
    ax = plots.plot_min_pair_distance(result).axes[0]
    curve, bound = ax.get_lines()[:2]
    gaps = result_metrics(result)["min_pair_distance"]
    np.testing.assert_array_equal(curve.get_ydata(), gaps[np.isfinite(gaps)])
    assert bound.get_linestyle() == "--" and list(bound.get_ydata()) == [0.3, 0.3]
    assert "D = 0.3 m" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_a_run_without_avoidance_has_no_least_pair_distance_figure(result):
    assert plots.figures_of(result) is plots.FIGURES
