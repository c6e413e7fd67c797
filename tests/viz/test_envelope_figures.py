"""The envelope's figures: the scale of each axis, cells centred on their values, and the
Theorem 1 margin curve drawn where the margin is three noise standard deviations."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from swarmnav.viz.envelope_figures import _edges, axis_scale, plot_axes, plot_grid


@pytest.mark.parametrize(
    ("values", "scale"),
    [
        ([0.0, 0.001, 0.01, 0.05], ("symlog", {"linthresh": 0.001, "linscale": 0.5})),
        ([5.0, 10.0, 100.0], ("log", {})),
        ([0.5, 0.75, 1.0], ("linear", {})),
        ([0.0, 0.5, 1.0], ("linear", {})),  # positive values span less than a factor of 10
    ],
)
def test_axis_scale(values, scale):
    assert axis_scale(values) == scale


def test_cell_edges_are_midway_in_the_axis_scale():
    ax = Figure().add_subplot()
    ax.set_xscale("log")
    assert _edges(np.array([1.0, 100.0]), ax, "x") == pytest.approx([0.1, 10.0, 1000.0])
    ax.set_yscale("linear")
    assert _edges(np.array([0.5, 1.0]), ax, "y") == pytest.approx([0.25, 0.75, 1.25])
    assert _edges(np.array([2.0]), ax, "y") == pytest.approx([1.5, 2.5])


def envelope() -> dict:
    axis = {
        "values": [0.0, 0.01],
        "unit": "m",
        "set": {"simulation.duration": 2.0, "control.rate": 50.0},
        "runs": [2, 2],
        "held": [2, 1],
        "held_fraction": [1.0, 0.5],
        "interval": [[0.34, 1.0], [0.09, 0.91]],
        "safe_max": 0.0,
    }
    grid = {
        "noise": [0.0, 0.01],
        "speed_factor": [0.5, 1.0],
        "runs": [[2, 2], [2, 2]],
        "held": [[2, 2], [2, 0]],
        "held_fraction": [[1.0, 1.0], [1.0, 0.0]],
    }
    return {
        "scenario": "s",
        "runs_per_value": 2,
        "duration": 2.0,
        "axes": {"sensing.noise": axis},
        "grid": grid,
    }


def test_the_margin_curve_is_the_margin_over_three_where_it_is_not_negative():
    factors = np.array([0.5, 1.0, 1.5])
    margin = np.array([0.06, 0.0, -0.06])
    fig = plot_grid(envelope(), factors, margin)
    (line,) = fig.axes[0].get_lines()
    assert line.get_xdata().tolist() == [0.5, 1.0]
    assert line.get_ydata() == pytest.approx([0.02, 0.0])
    labels = [t.get_text() for t in fig.axes[0].texts]
    assert labels == ["2/2", "2/2", "2/2", "0/2"]


def test_the_axis_panel_marks_the_safe_edge():
    fig = plot_axes(envelope())
    ax = fig.axes[0]
    edge = [line for line in ax.get_lines() if line.get_linestyle() == ":"]
    assert len(edge) == 1 and edge[0].get_xdata()[0] == 0.0
    assert ax.get_xlabel() == "sensing.noise [m]"
    assert ax.get_title() == "control.rate = 50.0"
