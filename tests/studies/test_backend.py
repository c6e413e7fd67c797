"""Studies on a backend, through the command line: a tiny sweep and a tiny envelope flown on
crazyflow (recorded as such, with flight results beside the ideal robots'), the integrator
left as it was, and what a flight cannot do refused with exit 2 before anything is written."""

from __future__ import annotations

import importlib.util
import json
import os

import pytest
from helpers import run_cli, small_scenario

from swarmnav.studies.envelope import AXES, plan_envelope
from swarmnav.studies.store import TIMING_COLUMNS, load_sweep
from swarmnav.util.toml import dumps

needs_crazyflow = pytest.mark.skipif(
    importlib.util.find_spec("crazyflow") is None,
    reason="the extra swarmnav[flight] is not installed (make test installs it)",
)
SWEEP = 'base = "three.toml"\nseed = 1\nrepeats = 1\n[axes]\n"leader.speed_factor" = [0.9]\n'


def three(**tables) -> dict:
    """Followers 1-3 of Table 1 for 4 s at 50 Hz (follower 2 selects the leader at 2.2 s and
    moves), frames every 0.1 s; ``tables`` are added."""
    data = small_scenario()
    data["simulation"].update(duration=4.0, record_every=10)
    data["leader"]["segments"][-1]["until"] = 4.0
    data["control"] = {"rate": 50}
    return {**data, **tables}


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    path = tmp_path_factory.mktemp("study")
    (path / "three.toml").write_text(dumps(three()))
    (path / "sweep.toml").write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def sweeps(folder):
    """The sweep on the integrator (default and named) and, with the extra, on crazyflow."""
    done = {}
    for name, backend in (("default", ()), ("integrator", ("--backend", "integrator"))):
        done[name] = run_cli("sweep", "sweep.toml", "--out", name, "--workers", "1", *backend,
                             cwd=folder)  # fmt: skip
    if importlib.util.find_spec("crazyflow") is not None:
        done["crazyflow"] = run_cli(
            "sweep", "sweep.toml", "--out", "crazyflow", "--workers", "1", "--backend",
            "crazyflow", cwd=folder,
        )  # fmt: skip
    return done


def test_the_integrator_is_the_default_and_unchanged(folder, sweeps):
    assert sweeps["default"].returncode == 0 and sweeps["integrator"].returncode == 0
    default, named = (load_sweep(folder / n) for n in ("default", "integrator"))
    keep = [c for c in default.columns if c not in TIMING_COLUMNS]
    assert default[keep].equals(named[keep])
    assert not [c for c in default.columns if c.startswith("flight.")]
    assert default.attrs["sweep"]["backend"] == "integrator"
    assert default.attrs["sweep"]["flight"] is None


@needs_crazyflow
def test_a_sweep_flown_on_crazyflow(folder, sweeps):
    done = sweeps["crazyflow"]
    assert done.returncode == 0, done.stderr
    flown, ideal = load_sweep(folder / "crazyflow"), load_sweep(folder / "default")
    manifest = json.loads((folder / "crazyflow" / "sweep.json").read_text())
    assert manifest["backend"] == "crazyflow" and manifest["flight"]["drone"] == "cf21B_500"
    row, robots = flown.iloc[0], ideal.iloc[0]
    assert row["status"] == "done" and row["held"] and row["connected_always"]
    assert row["flight.targets_agree"] and row["flight.rate_hz"] == 50.0
    assert row["flight.max_t_select_difference_s"] < 0.1
    # the flight's ideal run is the integrator's run of the same scenario (it sets 50 Hz) ...
    for name in ("speed_max_ratio", "acceleration_max_ratio"):
        assert abs(row[f"flight.ideal_{name}"] - robots[name]) < 1e-9
    assert robots["speed_max_ratio"] > 0.2  # follower 2 moved
    # ... and the figures of the row are the drones': close to it, not equal
    for name in ("speed_max_ratio", "acceleration_max_ratio", "distance_max_ratio"):
        assert row[name] != pytest.approx(robots[name], abs=1e-4)
        assert row[name] == pytest.approx(robots[name], rel=0.5)


@needs_crazyflow
def test_a_folder_of_one_backend_is_not_resumed_on_the_other(folder, sweeps):
    assert sweeps["crazyflow"].returncode == 0
    done = run_cli("sweep", "sweep.toml", "--out", "crazyflow", cwd=folder)
    assert done.returncode == 2
    assert "holds the runs of this sweep on --backend crazyflow" in done.stderr
    assert len(done.stderr.splitlines()) == 1


@needs_crazyflow
def test_an_envelope_flown_on_crazyflow(folder, tmp_path):
    out = tmp_path / "envelope"
    args = ("--runs", "1", "--duration", "4", "--only", "sensing.delay")
    done = run_cli(
        "envelope", folder / "three.toml", "--out", out, "--backend", "crazyflow",
        "--axis", "sensing.delay=0,0.05", "--workers", "1", *args,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "every run flown on crazyflow (cf21B_500, first_principles)" in done.stdout
    envelope = json.loads((out / "envelope.json").read_text())
    assert envelope["backend"] == "crazyflow" and envelope["flight"]["physics_hz"] == 500
    assert list(envelope["axes"]) == ["sensing.delay"]
    assert envelope["axes"]["sensing.delay"]["held"] == [1, 1]
    assert json.loads((out / "plan.json").read_text())["backend"] == "crazyflow"
    runs = load_sweep(out / "sweeps" / "sensing-delay")
    assert runs.attrs["sweep"]["backend"] == "crazyflow"
    assert runs["flight.targets_agree"].all()
    assert (runs["speed_max_ratio"] != runs["flight.ideal_speed_max_ratio"]).all()


def test_an_envelope_on_crazyflow_leaves_the_actuation_axis_out(folder):
    plan = plan_envelope(folder / "three.toml", runs=1, backend="crazyflow")
    flown = [p for p, a in AXES.items() if a.default and p != "actuation.time_constant"]
    assert plan.names == [*flown, "grid"]
    assert plan.sweep("sensing.delay").backend == "crazyflow"
    assert "actuation.time_constant" in plan_envelope(folder / "three.toml", runs=1).names


FAULTS = {"faults": [{"follower": 1, "time": 0.5, "mode": "stop"}]}
LAG = {"actuation": {"model": "first_order", "time_constant": 0.1}}
REFUSED = [
    (("sweep", "axis.toml"), 'axis.toml: axes."actuation.time_constant": a flight\'s actuation'),
    (("sweep", "dt.toml"), 'dt.toml: set."simulation.dt": a flight steps in its control period'),
    (("sweep", "faulty.toml"), 'faulty.toml: random."faults.1.time": a flight does not model'),
    (("sweep", "on-faults.toml"), "faults.toml: faults: a flight does not model [[faults]]"),
    (("sweep", "sweep.toml", "--backend", "magic"), "--backend: must be one of integrator, craz"),
    (("envelope", "faults.toml"), "faults.toml: faults: a flight does not model [[faults]]"),
    (("envelope", "lag.toml"), "lag.toml: actuation.model: a flight's actuation is the quadr"),
    (("envelope", "three.toml", "--only", "actuation.time_constant"), "--only actuation.time_c"),
    (("envelope", "three.toml", "--axis", "actuation.time_constant=0.1"), "--axis actuation.t"),
    (("envelope", "three.toml", "--backend", "magic"), "--backend: must be one of integrator"),
]


@pytest.mark.parametrize(("args", "message"), REFUSED)
def test_what_a_flight_cannot_do_exits_2_and_writes_nothing(folder, tmp_path, args, message):
    (tmp_path / "three.toml").write_text((folder / "three.toml").read_text())
    (tmp_path / "sweep.toml").write_text(SWEEP)
    (tmp_path / "faults.toml").write_text(dumps(three(**FAULTS)))
    (tmp_path / "lag.toml").write_text(dumps(three(**LAG)))
    for name, base, table in (
        ("axis", "three", '[axes]\n"actuation.time_constant" = [0.1]\n'),
        ("dt", "three", '[set]\n"simulation.dt" = 0.02\n'),
        ("faulty", "three", '[random]\n"faults.1.time" = { uniform = [0.5, 1.0] }\n'),
        ("on-faults", "faults", ""),
    ):
        (tmp_path / f"{name}.toml").write_text(f'base = "{base}.toml"\nseed = 1\n{table}')
    command, *rest = args
    backend = () if "--backend" in rest else ("--backend", "crazyflow")
    done = run_cli(command, *rest, "--out", "out", *backend, cwd=tmp_path)
    assert done.returncode == 2
    assert message in done.stderr, done.stderr
    assert len(done.stderr.splitlines()) == 1 and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()


def test_a_sweep_on_crazyflow_without_the_extra_says_how_to_install_it(folder, tmp_path):
    # a crazyflow that cannot be imported, first on the path: as if the extra were missing
    fake = tmp_path / "site" / "crazyflow"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('No module named crazyflow')\n")
    env = {"PYTHONPATH": f"{tmp_path / 'site'}:{os.environ.get('PYTHONPATH', '')}"}
    done = run_cli(
        "sweep", folder / "sweep.toml", "--out", tmp_path / "out", "--backend", "crazyflow",
        env=env,
    )  # fmt: skip
    assert done.returncode == 2
    assert "pip install 'swarmnav[flight]'" in done.stderr
    assert len(done.stderr.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def _forget_scipy_array_api() -> None:
    """In a worker: as if its SciPy had been imported without SCIPY_ARRAY_API=1."""
    import scipy  # noqa: F401

    os.environ.pop("SCIPY_ARRAY_API", None)


@needs_crazyflow
def test_dask_workers_fly_and_one_that_cannot_is_refused(folder, sweeps, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster, distributed.Client(cluster) as client:  # fmt: skip
        # a fresh worker has not loaded SciPy: the sweep sets SCIPY_ARRAY_API=1 there first
        address = cluster.scheduler_address
        args = ("sweep", "sweep.toml", "--backend", "crazyflow", "--scheduler", address)
        flown = run_cli(*args, "--out", tmp_path / "flown", cwd=folder)
        client.run(_forget_scipy_array_api)
        refused = run_cli(*args, "--out", tmp_path / "refused", cwd=folder)
    assert flown.returncode == 0, flown.stderr
    frame, local = load_sweep(tmp_path / "flown"), load_sweep(folder / "crazyflow")
    assert frame["flight.targets_agree"].all()
    assert frame["speed_max_ratio"].iloc[0] == pytest.approx(local["speed_max_ratio"].iloc[0])
    assert refused.returncode == 2
    assert f"--scheduler {address}: worker tcp://127.0.0.1:" in refused.stderr
    assert "cannot fly: crazyflow needs the environment variable SCIPY_ARRAY_API=1" in (
        refused.stderr
    )
    assert len(refused.stderr.splitlines()) == 1
    assert not (tmp_path / "refused").exists()
