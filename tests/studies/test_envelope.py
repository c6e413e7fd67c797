"""The envelope's pieces: the safe edges on hand-made outcomes, the per-value counts and
intervals, Theorem 1's margin on Table 1, and the plan (which values, which overrides, which
seeds) checked against the scenario."""

from __future__ import annotations

import math

import pandas as pd
import pytest
from helpers import changed, small_scenario

from swarmnav.scenario.scenario import load_scenario
from swarmnav.studies.envelope import AXES, DEFAULT_RATE, GRID, plan_envelope
from swarmnav.studies.envelope_result import axis_result, safe_edge, theorem1_margin
from swarmnav.studies.summary import wilson_interval
from swarmnav.studies.sweep import RunSpec
from swarmnav.util.errors import ParameterError
from swarmnav.util.toml import dumps


@pytest.mark.parametrize(
    ("held", "edge"),
    [
        ([True, True, True, True], 3.0),
        ([True, True, False, True], 1.0),  # 3.0 held, but 2.0 below it did not
        ([False, True, True, True], None),
        ([True, False, False, False], 0.0),
    ],
)
def test_safe_max_is_the_largest_value_with_every_run_below_it_held(held, edge):
    assert safe_edge([0.0, 1.0, 2.0, 3.0], held, larger_is_safer=False) == edge


@pytest.mark.parametrize(
    ("held", "edge"),
    [
        ([True, True, True, True], 5.0),
        ([False, True, False, True], 50.0),  # 10 Hz held, but 20 Hz above it did not
        ([False, True, True, True], 10.0),
        ([True, True, True, False], None),
    ],
)
def test_safe_min_is_the_smallest_value_with_every_run_above_it_held(held, edge):
    assert safe_edge([5.0, 10.0, 20.0, 50.0], held, larger_is_safer=True) == edge


def outcomes(rows: list[tuple[float, str, bool | None]]) -> pd.DataFrame:
    """A sweep table of (value, status, held) rows for the path ``sensing.noise``."""
    frame = pd.DataFrame(rows, columns=["sensing.noise", "status", "held"])
    frame["held"] = frame["held"].astype("boolean")
    return frame


def test_axis_result_counts_runs_held_and_failed_per_value():
    frame = outcomes(
        [
            (0.0, "done", True),
            (0.0, "done", True),
            (0.01, "done", True),
            (0.01, "done", False),
            (0.01, "failed", None),  # did not finish: not held
            (0.05, "done", False),
        ]
    )
    result = axis_result(frame, "sensing.noise", [0.0, 0.01, 0.05], larger_is_safer=False)
    assert result["runs"] == [2, 3, 1]
    assert result["held"] == [2, 1, 0]
    assert result["failed"] == [0, 1, 0]
    assert result["held_fraction"] == pytest.approx([1.0, 1 / 3, 0.0])
    assert result["interval"][1] == pytest.approx(list(wilson_interval(1, 3)))
    assert result["interval"][0][1] == 1.0 and result["interval"][2][0] == 0.0
    assert result["safe_max"] == 0.0
    assert "safe_min" not in result


def test_theorem1_margin_of_table_1():
    # Follower 10: h = min(9 - 7.5, 4 - 2.5) = 1.5 m with V = U_leader = 0.6 m/s; every other
    # follower has h >= 1.5 and V >= 0.6, so it keeps more: margin(f) = 1.5 (1 - f).
    margin = theorem1_margin(load_scenario("paper"), [0.5, 0.9, 1.0])
    assert margin == pytest.approx([0.75, 0.15, 0.0], abs=1e-12)


def test_default_plan_runs_every_axis_and_the_grid():
    plan = plan_envelope("paper", runs=2)
    assert list(plan.values) == [p for p, a in AXES.items() if a.default]
    assert list(plan.values) == list(AXES)[:6]  # avoidance.distance only when named
    assert plan.values["sensing.noise"] == list(AXES["sensing.noise"].values)
    assert plan.names[-1] == GRID
    assert plan.grid == {p: list(AXES[p].values) for p in ("sensing.noise", "leader.speed_factor")}
    assert plan.duration == 200.0
    assert plan.dropped == {}


def test_per_tick_axes_run_at_50_hz_when_the_scenario_sets_no_rate():
    plan = plan_envelope("paper", runs=1, duration=1.0)
    assert (plan.rate, plan.default_rate) == (DEFAULT_RATE, True)
    for name in ("sensing.noise", "sensing.dropout", GRID):
        assert plan.fixed(name)["control.rate"] == 50.0
        run = plan.sweep(name).runs()[1]
        assert plan.sweep(name).scenario(run).imperfections.rate == 50.0
    for name in ("sensing.delay", "actuation.time_constant", "leader.speed_factor"):
        assert "control.rate" not in plan.fixed(name)
        assert plan.sweep(name).scenario(plan.sweep(name).runs()[0]).imperfections.rate is None


def test_a_scenario_rate_is_kept_and_reported(tmp_path):
    path = tmp_path / "rated.toml"
    path.write_text(dumps({**small_scenario(), "control": {"rate": 20.0}}))
    plan = plan_envelope(path, runs=1, only=["sensing.noise"])
    assert (plan.rate, plan.default_rate) == (20.0, False)
    assert "control.rate" not in plan.fixed("sensing.noise")
    sweep = plan.sweep("sensing.noise")
    assert sweep.scenario(sweep.runs()[0]).imperfections.rate == 20.0


def test_time_constant_axis_uses_first_order_unless_the_scenario_has_a_model(tmp_path):
    plan = plan_envelope("paper", runs=1, only=["actuation.time_constant"])
    sweep = plan.sweep("actuation.time_constant")
    assert sweep.scenario(sweep.runs()[0]).imperfections.actuation == "first_order"
    path = tmp_path / "second.toml"
    path.write_text(dumps({**small_scenario(), "actuation": {"model": "second_order"}}))
    plan = plan_envelope(path, runs=1, only=["actuation.time_constant"])
    assert "actuation.model" not in plan.fixed("actuation.time_constant")
    sweep = plan.sweep("actuation.time_constant")
    assert sweep.scenario(sweep.runs()[0]).imperfections.actuation == "second_order"


def test_default_values_the_scenario_refuses_are_dropped(tmp_path):
    data = changed(small_scenario(), ("simulation", "dt"), 0.02)  # 1 / dt = 50 Hz
    path = tmp_path / "coarse.toml"
    path.write_text(dumps(data))
    plan = plan_envelope(path, runs=1, only=["control.rate"])
    assert plan.values == {"control.rate": [5.0, 10.0, 20.0, 50.0]}
    assert plan.dropped == {"control.rate": [100.0]}


def test_given_values_are_sorted_and_one_the_scenario_refuses_is_an_error():
    plan = plan_envelope("paper", runs=1, values={"sensing.delay": [0.1, 0.0]})
    assert plan.values["sensing.delay"] == [0.0, 0.1]
    with pytest.raises(ParameterError, match=r"--axis control.rate: value 2000: .*1 / dt"):
        plan_envelope("paper", runs=1, values={"control.rate": [10.0, 2000.0]})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"runs": 0}, "--runs: must be at least 1"),
        ({"duration": -1.0}, "--duration: must be"),
        ({"duration": math.nan}, "--duration: must be"),
        ({"values": {"sensing.nois": [0.0]}}, "did you mean 'sensing.noise'"),
        ({"values": {"sensing.noise": []}}, "give at least one value"),
        ({"values": {"sensing.noise": [0.0, 0.0]}}, "given twice"),
        ({"only": ["gird"]}, "did you mean 'grid'"),
    ],
)
def test_bad_plans_are_refused_by_name(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        plan_envelope("paper", **{"runs": 1, **kwargs})


def test_repeats_share_seeds_across_values_and_axes_and_differ_between_repeats():
    plan = plan_envelope("paper", runs=3, values={"sensing.noise": [0.0, 0.01]})
    seeds = plan.seeds()
    assert len(set(seeds)) == 3
    for name in plan.names:
        sweep = plan.sweep(name)
        for run in sweep.runs():
            assert sweep.seeds(run).simulation == seeds[run.repeat]
            assert sweep.scenario(run).seed == seeds[run.repeat]


def test_speed_factor_replaces_a_scenario_leader_margin(tmp_path):
    path = tmp_path / "margin.toml"
    data = small_scenario()
    del data["leader"]["speed"]
    data["leader"]["margin"] = 0.5
    path.write_text(dumps(data))
    plan = plan_envelope(path, runs=1, only=["leader.speed_factor"])
    sweep = plan.sweep("leader.speed_factor")
    run = RunSpec("", 0, 0, {"leader.speed_factor": 0.5})
    scenario = sweep.scenario(run)
    assert scenario.leader_speed == pytest.approx(0.5 * scenario.leader_speed_bound)
