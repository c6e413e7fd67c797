"""The Fig. 5 figures: files written atomically, and what the axes actually show."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import swarmnav as sn
from swarmnav.viz import figures as plots
from swarmnav.viz import style

PAPER = ["trajectories", "distance_ratio", "speed_ratio", "accel_ratio", "theta"]
NAMES = [*PAPER, "swarm_metrics"]
FILES = [f"fig5{letter}_{name}" for letter, name in zip("abcde", PAPER, strict=True)]
FILES.append("fig6_swarm_metrics")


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
    starts = np.concatenate([c._offsets3d[0] for c in ax.collections if len(c._offsets3d[0])])
    np.testing.assert_allclose(np.sort(starts), np.sort(result.positions[0, :, 0]))


def test_distance_ratio_lines_and_bound(result):
    ax = plots.plot_distance_ratio(result).axes[0]
    n = result.scenario.n
    lines = _follower_lines(ax)
    assert len(lines) == n
    assert len(_bound_lines(ax)) == 1
    assert len(ax.get_lines()) == n + 1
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
    np.testing.assert_allclose(labels["max"].get_ydata()[some], np.nanmax(ratios[some], axis=1))
    np.testing.assert_allclose(
        labels["median"].get_ydata()[some], np.nanmedian(ratios[some], axis=1)
    )
    assert len(_bound_lines(ax)) == 1
    assert len(ax.collections) == 2  # 5-95 % band and min-max envelope
    assert len(ax.figure.axes) == 1  # no colour bar: the band is not by follower
    assert {"median", "max", "bound 1"} <= {t.get_text() for t in ax.get_legend().get_texts()}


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
