"""The operating envelope of a scenario: how far each imperfection may go before a guarantee
breaks, measured by seeded runs.

From the scenario as given, one imperfection at a time is set to each value of its axis
(:data:`AXES`; every other setting stays as the scenario has it), and each value is run
``runs`` times. The repeats are paired: repeat ``r`` has the same ``simulation.seed`` at every
value of every axis (drawn from the scenario's own seed), so the noise and dropout draws of
repeat ``r`` come from the same stream everywhere, and the seeds differ between repeats.
The grid crosses the ``sensing.noise`` and ``leader.speed_factor`` values.

Sensing noise and dropout are drawn once per control tick, so those two axes and the grid run
at the scenario's ``control.rate``, or at :data:`DEFAULT_RATE` when it sets none. The
``actuation.time_constant`` axis uses the scenario's actuation model, or ``first_order`` when
it is ``ideal``. :mod:`.envelope_result` says what "held" and the safe edges mean.

Each axis and the grid is a sweep (:mod:`swarmnav.studies.sweep`) with its own results folder,
so an envelope resumes as a sweep does::

    DIR/
      plan.json        what the envelope is (a re-run with another plan is refused)
      sweeps/NAME/     one sweep results folder per axis (sensing-noise, ...) and the grid
      envelope.json    the envelope, written once every run is recorded
      held_fraction.png, noise_speed.png, avoidance_distance.png (with that axis)
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..scenario.scenario import Scenario, scenario_dict, scenario_from_dict
from ..util.atomic import atomic_path, write_json
from ..util.errors import ParameterError, ScenarioError, SweepError
from ..util.lock import Busy, acquire, release
from ..util.strict import unknown_key
from .backend import INTEGRATOR, check_backend, check_scenario, flight_settings, not_flown
from .runner import SweepProgress, run_sweep
from .store import load_sweep
from .summary import slug
from .sweep import RunSpec, Sweep
from .sweep_file import AVOIDANCE_DISTANCE, sweep_from_dict


@dataclass(frozen=True)
class Axis:
    """One imperfection to vary: its dotted ``path``, default ``values``, ``unit``, whether a
    larger value is safer (the safe edge is then a minimum), whether its draws happen per
    control tick (it then needs a control rate), and whether it runs when no axis is named
    (``default``; else only when ``--only`` or ``--axis`` names it)."""

    path: str
    values: tuple[float, ...]
    unit: str
    larger_is_safer: bool = False
    per_tick: bool = False
    default: bool = True


AXES: dict[str, Axis] = {
    a.path: a
    for a in (
        Axis("sensing.noise", (0.0, 0.001, 0.003, 0.01, 0.03, 0.05), "m", per_tick=True),
        Axis("sensing.delay", (0.0, 0.01, 0.02, 0.05, 0.1, 0.2), "s"),
        Axis("sensing.dropout", (0.0, 0.001, 0.005, 0.01, 0.02, 0.05), "", per_tick=True),
        Axis("control.rate", (5.0, 10.0, 20.0, 50.0, 100.0), "Hz", larger_is_safer=True),
        Axis("actuation.time_constant", (0.02, 0.05, 0.1, 0.2, 0.5), "s"),
        Axis("leader.speed_factor", (0.5, 0.6, 0.7, 0.8, 0.9, 1.0), "U_leader"),
        Axis(AVOIDANCE_DISTANCE, (0.0, 0.1, 0.2, 0.3, 0.5), "m", default=False),
    )
}
"""The axes, in the order they are run and shown. The avoidance distance D (0: without
``[avoidance]``, see :mod:`.sweep`) runs only when named: a step with the safety filter costs
20 to 35 times one without it."""
GRID = "grid"
GRID_AXES = ("sensing.noise", "leader.speed_factor")
"""The grid's rows and columns: it crosses these two axes' values."""
DEFAULT_RATE = 50.0
"""Hz: the control rate of the per-tick axes when the scenario sets none."""
DEFAULT_RUNS = 10
PLAN, RESULT, SWEEPS = "plan.json", "envelope.json", "sweeps"
SEPARATION_FIGURE = "avoidance_distance.png"
FORMAT = 1
CURVE_POINTS = 201
"""Speed factors at which the figure's Theorem 1 margin curve is evaluated."""


@dataclass(frozen=True)
class EnvelopePlan:
    """What an envelope runs: the scenario (``base``, the dict its file parses to, and
    ``base_source``), ``runs`` per value, ``duration`` (s), the ``values`` of each axis run,
    the values of the grid's two axes (``grid``, None when it is not run), the control
    ``rate`` (Hz) of the per-tick axes and whether it is :data:`DEFAULT_RATE`
    (``default_rate``), the default values the scenario refuses (``dropped``, by axis), and
    what every run runs on (``backend``, see :mod:`.backend`)."""

    scenario: str
    base: dict[str, Any]
    base_source: str
    runs: int
    duration: float
    rate: float
    default_rate: bool
    values: dict[str, list[float]] = field(default_factory=dict)
    grid: dict[str, list[float]] | None = None
    dropped: dict[str, list[float]] = field(default_factory=dict)
    backend: str = INTEGRATOR

    @property
    def seed(self) -> int:
        """The master seed of every repeat's simulation seed: the scenario's own."""
        return int(self.base.get("simulation", {}).get("seed", 0))

    @property
    def names(self) -> list[str]:
        """The sweeps run: the axes, then :data:`GRID` when it is run."""
        return [*self.values, *([GRID] if self.grid is not None else [])]

    def fixed(self, name: str) -> dict[str, Any]:
        """The overrides every run of sweep ``name`` shares (its ``[set]``)."""
        fixed: dict[str, Any] = {"simulation.duration": self.duration}
        paths = GRID_AXES if name == GRID else (name,)
        if any(AXES[p].per_tick for p in paths) and self.default_rate:
            fixed["control.rate"] = self.rate
        actuation = self.base.get("actuation", {}).get("model", "ideal")
        if name == "actuation.time_constant" and actuation == "ideal":
            fixed["actuation.model"] = "first_order"
        return fixed

    def sweep(self, name: str, values: dict[str, list[float]] | None = None) -> Sweep:
        """The sweep of axis ``name`` (or the grid), over ``values`` when given."""
        if values is None:
            values = self.grid if name == GRID else {name: self.values[name]}
        data = {
            "name": f"envelope {name}",
            "base": self.scenario,
            "seed": self.seed,
            "repeats": self.runs,
            "paired": True,
            "set": self.fixed(name),
            "axes": values,
        }
        spec = sweep_from_dict(data, self.scenario)
        return Sweep(spec, self.base, self.base_source, self.backend)

    def sweeps(self) -> dict[str, Sweep]:
        """Every sweep of the envelope, by name."""
        return {name: self.sweep(name) for name in self.names}

    def seeds(self) -> list[int]:
        """The simulation seed of each repeat (the same at every value)."""
        sweep = self.sweep(self.names[0])
        return [sweep.seeds(RunSpec("", 0, r, {})).simulation for r in range(self.runs)]

    def as_dict(self) -> dict[str, Any]:
        """What ``plan.json`` holds."""
        return json.loads(
            json.dumps(
                {
                    "format": FORMAT,
                    "scenario": self.scenario,
                    "base": self.base,
                    "runs": self.runs,
                    "duration": self.duration,
                    "values": self.values,
                    "grid": self.grid,
                    "control_rate": self.rate,
                    "backend": self.backend,
                },
                allow_nan=False,
            )
        )


def plan_envelope(
    scenario: str | Path,
    runs: int = DEFAULT_RUNS,
    duration: float | None = None,
    values: dict[str, Sequence[float]] | None = None,
    only: Sequence[str] | None = None,
    backend: str = INTEGRATOR,
) -> EnvelopePlan:
    """Check the inputs of an envelope and choose what it runs.

    ``scenario``: a scenario file or built-in name (it must be valid as given). ``runs``:
    seeded runs per value. ``duration`` (s): each run's (default: the scenario's).
    ``values``: the values of some axes, replacing :data:`AXES`' defaults (each must be a
    value the scenario accepts). ``only``: the axes (and :data:`GRID`) to run; default every
    axis whose ``default`` is true, the grid, and the axes given in ``values``.
    Default values the scenario refuses (a control rate above ``1 / dt``, say) are left out
    and listed in ``dropped``. ``backend``: what every run runs on; on ``crazyflow`` the
    axes a flight cannot vary (:func:`~.backend.not_flown`: actuation.time_constant) are
    left out of the default axes and refused when named. Raises :class:`ScenarioError` or
    :class:`ParameterError`.
    """
    check_backend(backend)
    if runs < 1:
        raise ParameterError("--runs", f"must be at least 1 (got {runs})")
    if duration is not None and not (math.isfinite(duration) and duration > 0.0):
        raise ParameterError("--duration", f"must be a number of seconds > 0 (got {duration})")
    given = {name: _checked_values(name, v, backend) for name, v in (values or {}).items()}
    chosen = _chosen(only, backend, list(given))
    name = str(Path(scenario).resolve()) if Path(scenario).is_file() else str(scenario)
    base, source = scenario_dict(name)
    sc = scenario_from_dict(base, source)
    check_scenario(sc, backend, source)
    if duration is not None:
        _check_duration(base, source, duration)
    rate = sc.imperfections.rate
    plan = EnvelopePlan(
        scenario=name,
        base=base,
        base_source=source,
        runs=runs,
        duration=float(duration if duration is not None else sc.duration),
        rate=DEFAULT_RATE if rate is None else rate,
        default_rate=rate is None,
        backend=backend,
    )
    kept, dropped = {}, {}
    for path in AXES:
        if path in given:
            _check_given(plan, path, given[path])
            kept[path] = given[path]
        elif path in chosen or (GRID in chosen and path in GRID_AXES):
            kept[path], dropped[path] = _usable(plan, path, list(AXES[path].values))
    axes = {p: kept[p] for p in AXES if p in chosen and kept.get(p)}
    run_grid = GRID in chosen and all(kept.get(p) for p in GRID_AXES)
    grid = {p: kept[p] for p in GRID_AXES} if run_grid else None
    dropped = {k: v for k, v in dropped.items() if v}
    plan = replace(plan, values=axes, grid=grid, dropped=dropped)
    if not plan.names:
        raise ParameterError("--only", "every value of the axes chosen is refused by the scenario")
    return plan


def _check_duration(base: dict[str, Any], source: str, duration: float) -> None:
    data = {**base, "simulation": {**base.get("simulation", {}), "duration": duration}}
    try:
        scenario_from_dict(data, source)
    except ScenarioError as error:
        raise ParameterError(f"--duration {duration:g}", error.rule) from None


def _chosen(only: Sequence[str] | None, backend: str, given: Sequence[str]) -> list[str]:
    names = [*AXES, GRID]
    if only is None:
        run = [n for n in names if n == GRID or AXES[n].default or n in given]
        return [n for n in run if backend == INTEGRATOR or not_flown(n) is None]
    for name in only:
        if name not in names:
            raise ParameterError(f"--only {name}", unknown_key(name, names))
        if backend != INTEGRATOR and not_flown(name) is not None:
            raise ParameterError(f"--only {name}", not_flown(name))
    return list(only)


def _checked_values(name: str, values: Sequence[float], backend: str) -> list[float]:
    """``values`` of axis ``name`` as ascending floats; ParameterError naming the axis."""
    where = f"--axis {name}"
    if name not in AXES:
        raise ParameterError(where, unknown_key(name, list(AXES)))
    if backend != INTEGRATOR and not_flown(name) is not None:
        raise ParameterError(where, not_flown(name))
    numbers = [float(v) for v in values]
    if not numbers:
        raise ParameterError(where, "give at least one value")
    if not all(math.isfinite(v) for v in numbers):
        raise ParameterError(where, "every value must be a finite number")
    if len(set(numbers)) != len(numbers):
        raise ParameterError(where, "a value is given twice")
    return sorted(numbers)


def _check_given(plan: EnvelopePlan, path: str, values: list[float]) -> None:
    for value in values:
        problem = _problem(plan, path, value)
        if problem:
            raise ParameterError(f"--axis {path}", f"value {value:g}: {problem}")


def _usable(plan: EnvelopePlan, path: str, values: list[float]) -> tuple[list, list]:
    """``values`` split into those the scenario accepts and those it refuses."""
    problems = [_problem(plan, path, v) for v in values]
    kept = [v for v, p in zip(values, problems, strict=True) if not p]
    return kept, [v for v, p in zip(values, problems, strict=True) if p]


def _problem(plan: EnvelopePlan, path: str, value: float) -> str:
    """Why the scenario refuses ``path = value`` in its axis's sweep ('' when it does not)."""
    try:
        plan.sweep(path, {path: [value]}).check_values()
    except ScenarioError as error:
        return error.rule
    return ""


Progress = Callable[["EnvelopeProgress"], None]


@dataclass
class EnvelopeProgress:
    """Where an envelope stands: ``total`` runs, ``skipped`` (recorded before this call),
    ``done`` and ``failed`` (by this call), the sweep running now (``current``), the
    :class:`SweepProgress` of the sweeps finished by this call (``finished``) and
    ``started`` (``time.perf_counter()`` at the start)."""

    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    current: str = ""
    finished: list[tuple[str, SweepProgress]] = field(default_factory=list)
    started: float = field(default_factory=time.perf_counter)

    @property
    def wall_seconds(self) -> float:
        """Seconds since the start of this call."""
        return time.perf_counter() - self.started


def run_envelope(
    plan: EnvelopePlan,
    out: str | Path,
    workers: int | None = None,
    scheduler: Any = None,
    force: bool = False,
    progress: Progress | None = None,
    figures: bool = True,
) -> dict[str, Any]:
    """Run every run of ``plan`` not yet recorded in ``out``, then write ``envelope.json``
    (and, with ``figures``, the figures) there; returns the envelope.

    ``out`` must be new, empty or hold this same envelope (which is resumed); with ``force``
    a folder holding anything else is emptied first. ``workers`` and ``scheduler`` are as
    for :func:`swarmnav.studies.runner.run_sweep`. A lock beside ``out`` keeps a second
    envelope from writing there at the same time.
    """
    out = Path(os.path.abspath(out))
    sweeps = plan.sweeps()
    for sweep in sweeps.values():
        sweep.check_values()
    _check_out(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with _locked(out):
        _prepare(out, plan, force)
        if not (out / PLAN).is_file():
            write_json(plan.as_dict(), out / PLAN)
        tables = _run_sweeps(plan, sweeps, out, workers, scheduler, progress)
        envelope = build_envelope(plan, tables)
        write_json(envelope, out / RESULT)
        if figures:
            write_figures(plan, envelope, out)
    return envelope


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    path = out.parent / f".{out.name}.lock"
    try:
        lock = acquire(path)
    except Busy as error:
        who = f"process {error.pid}" if error.pid else "another process"
        raise SweepError(f"--out {out}", f"{who} is writing here (wait for it)") from None
    try:
        yield
    finally:
        release(lock, path)


def sweep_folder(out: Path, name: str) -> Path:
    """The results folder of sweep ``name`` of the envelope in ``out``."""
    return out / SWEEPS / slug(name)


def _run_sweeps(
    plan: EnvelopePlan,
    sweeps: dict[str, Sweep],
    out: Path,
    workers: int | None,
    scheduler: Any,
    progress: Progress | None,
) -> dict[str, Any]:
    state = EnvelopeProgress(total=sum(s.spec.points * s.spec.repeats for s in sweeps.values()))
    tables = {}
    for name, sweep in sweeps.items():
        before = (state.skipped, state.done, state.failed)
        state.current = name

        def update(now: SweepProgress, before: tuple[int, int, int] = before) -> None:
            state.skipped = before[0] + now.skipped
            state.done, state.failed = before[1] + now.done, before[2] + now.failed
            if progress is not None:
                progress(state)

        folder = sweep_folder(out, name)
        finished = run_sweep(sweep, folder, workers, scheduler, progress=update, max_runs=None)
        state.finished.append((name, finished))
        state.current = ""
        if progress is not None:  # between two sweeps: no run in flight, no worker started
            progress(state)
        tables[name] = load_sweep(folder)
    return tables


def _check_out(out: Path) -> None:
    where = f"--out {out}"
    if out.exists() and not out.is_dir():
        raise SweepError(where, "is a file, not a folder")
    if Path.cwd().resolve().is_relative_to(out.resolve()):
        raise SweepError(where, "is the working folder or holds it (give a new folder)")


def _prepare(out: Path, plan: EnvelopePlan, force: bool) -> None:
    """Refuse (or with ``force`` empty) a folder that cannot take this envelope."""
    problem = _folder_problem(out, plan)
    if problem and not force:
        raise SweepError(f"--out {out}", f"{problem} (use another folder, or --force to empty it)")
    if problem:
        shutil.rmtree(out)
    out.mkdir(exist_ok=True)


def _folder_problem(out: Path, plan: EnvelopePlan) -> str:
    if not out.is_dir() or not any(out.iterdir()):
        return ""
    if not (out / PLAN).is_file():
        return "holds files that are not a swarmnav envelope"
    try:
        old = json.loads((out / PLAN).read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError):
        return f"has a damaged {PLAN}"
    new = plan.as_dict()
    if isinstance(old, dict):
        old.setdefault("backend", INTEGRATOR)  # envelopes begun before there were backends
    if old == new:
        return ""
    differ = [k for k in new if not isinstance(old, dict) or old.get(k) != new[k]]
    return f"holds a different envelope: its {PLAN} differs in {', '.join(differ) or 'format'}"


def build_envelope(plan: EnvelopePlan, tables: dict[str, Any]) -> dict[str, Any]:
    """The envelope (what ``envelope.json`` holds) from each sweep's table."""
    from .envelope_result import axis_result, grid_result, theorem1_margin

    axes = {}
    for path, values in plan.values.items():
        axis = AXES[path]
        result = axis_result(tables[path], path, values, axis.larger_is_safer)
        axes[path] = {"unit": axis.unit, "set": plan.fixed(path), **result}
    envelope: dict[str, Any] = {
        "scenario": plan.scenario,
        "runs_per_value": plan.runs,
        "duration": plan.duration,
        "seeds": plan.seeds(),
        "control_rate": plan.rate,
        "control_rate_is_default": plan.default_rate,
        "backend": plan.backend,
        "flight": flight_settings(plan.backend),
        "held": "finished, and every guarantee held over the run (swarmnav run exits 0)",
        "interval": "95 % Wilson score interval of the held fraction",
        "dropped": plan.dropped,
        "axes": axes,
    }
    if plan.grid is not None:
        noise, speed = (plan.grid[p] for p in GRID_AXES)
        grid = grid_result(tables[GRID], (GRID_AXES[0], noise), (GRID_AXES[1], speed))
        margin = theorem1_margin(_scenario(plan), speed)
        envelope["grid"] = {
            "noise": noise,
            "speed_factor": speed,
            "set": plan.fixed(GRID),
            **grid,
            "theorem1_margin": [float(m) for m in margin],
        }
    return _plain(envelope)


def _plain(data: Any) -> Any:
    return json.loads(json.dumps(data, allow_nan=False))


def _scenario(plan: EnvelopePlan) -> Scenario:
    return scenario_from_dict(plan.base, plan.base_source)


def write_figures(plan: EnvelopePlan, envelope: dict[str, Any], out: Path) -> list[Path]:
    """``held_fraction.png`` (every axis), with the grid ``noise_speed.png``, and with the
    avoidance distance axis ``avoidance_distance.png``."""
    from ..viz.envelope_figures import MARGIN_SIGMAS, plot_axes, plot_grid, plot_separation
    from .envelope_result import theorem1_margin

    figures = {"held_fraction.png": plot_axes(envelope)}
    if AVOIDANCE_DISTANCE in envelope["axes"]:
        figures[SEPARATION_FIGURE] = plot_separation(envelope, AVOIDANCE_DISTANCE)
    if "grid" in envelope:
        factors = envelope["grid"]["speed_factor"]
        fine = np.linspace(min(factors), max(factors), CURVE_POINTS)
        curve = theorem1_margin(_scenario(plan), fine)
        figures["noise_speed.png"] = plot_grid(envelope, fine, curve, MARGIN_SIGMAS)
    written = []
    for name, fig in figures.items():
        with atomic_path(out / name) as temporary:
            fig.savefig(temporary, format="png", dpi=130)
        written.append(out / name)
    return written
