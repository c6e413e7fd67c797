"""A sweep: the base scenario, the runs (points x repeats) and each run's scenario.

A run is a point of the axes' cartesian product and a repeat number. Its seeds come from
``numpy.random.SeedSequence(seed, spawn_key=(point, repeat))`` (``(repeat,)`` when the sweep
is ``paired``), so they depend neither on the number of workers nor on the order of the runs.
Its id hashes its axis values and repeat, so a resumed sweep knows which runs are done.

A run's scenario is the base scenario's dict, with in order: the generated swarm (if any),
every override of [set], the axes and [random], the generated placement and leader path, and
finally the leader speed from ``leader.speed_factor`` (which replaces a ``leader.margin``);
then it is validated like a scenario file. Unless the sweep sets ``simulation.seed``, the
run's seed replaces it; with a generated swarm the leader goes at the swarm's bound unless
the sweep sets ``leader.speed`` or ``leader.speed_factor``. ``avoidance.distance = 0`` removes
the run's ``[avoidance]`` table: the run is the scenario without the safety filter (a scenario
with ``[[obstacles]]`` then refuses it, as obstacles need a distance).
"""

from __future__ import annotations

import copy
import math
import numbers
import pickle
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ..method.parameters import PARAMETER_NAMES, gain_columns, parameter_problem
from ..scenario.generators import place_followers, random_follower_tables, random_leader_segments
from ..scenario.scenario import Scenario, scenario_dict, scenario_from_dict
from ..util.errors import ParameterError, PlacementError, ScenarioError
from ..util.strict import validation_error
from .backend import INTEGRATOR, check_backend, check_scenario, not_flown
from .sweep_file import (
    AVOIDANCE_DISTANCE,
    GENERATORS,
    SPEED_FACTOR,
    LeaderPathTable,
    SwarmTable,
    SweepSpec,
    follower_ranges,
    read_sweep_file,
)


@dataclass(frozen=True)
class RunSpec:
    """One run: its ``run_id``, ``point`` index, ``repeat`` and axis values ``params``."""

    run_id: str
    point: int
    repeat: int
    params: dict[str, Any]


@dataclass(frozen=True)
class RunSeeds:
    """The independent seeds of one run (each a 32-bit int)."""

    simulation: int
    swarm: int
    placement: int
    leader_path: int
    draws: int


@dataclass(frozen=True)
class Sweep:
    """A checked sweep file and its base scenario (``base``: the dict a scenario file parses
    to, ``base_source``: its file or built-in name), and what its runs run on (``backend``,
    one of :data:`~.backend.BACKENDS`)."""

    spec: SweepSpec
    base: dict[str, Any]
    base_source: str
    backend: str = INTEGRATOR

    def runs(self) -> list[RunSpec]:
        """Every run, point by point (the last axis fastest), repeats innermost."""
        points, repeats = self.spec.points, self.spec.repeats
        return [
            RunSpec(run_id(point, repeat, points, repeats), point, repeat, params)
            for point, params in enumerate(self.spec.point_values())
            for repeat in range(repeats)
        ]

    def find(self, run_id_: str) -> RunSpec:
        """The run with this id (a unique prefix will do); raises ScenarioError."""
        runs = self.runs()
        found = [r for r in runs if r.run_id == run_id_]
        found = found or [r for r in runs if r.run_id.startswith(run_id_)]
        if len(found) != 1:
            rule = "no such run" if not found else "more than one run has this prefix"
            raise ScenarioError(self.spec.source, f"run {run_id_}", rule)
        return found[0]

    def seeds(self, run: RunSpec) -> RunSeeds:
        """The run's seeds, from the master seed and (point, repeat)."""
        key = (run.repeat,) if self.spec.paired else (run.point, run.repeat)
        words = np.random.SeedSequence(self.spec.seed, spawn_key=key).generate_state(5)
        return RunSeeds(*(int(w) for w in words))

    def draws(self, run: RunSpec) -> dict[str, Any]:
        """The run's values of the [random] paths."""
        if not self.spec.random:
            return {}
        rng = np.random.default_rng(self.seeds(run).draws)
        return {path: dist.draw(rng) for path, dist in self.spec.random.items()}

    def scenario_dict(
        self, run: RunSpec, seeds: RunSeeds | None = None, drawn: dict[str, Any] | None = None
    ) -> dict[str, Any]:
        """The run's scenario as a plain dict (what ``swarmnav run`` would read); ``seeds``
        and ``drawn`` are :meth:`seeds` and :meth:`draws` when already known."""
        seeds = seeds or self.seeds(run)
        drawn = self.draws(run) if drawn is None else drawn
        values = {**self.spec.fixed, **run.params, **drawn}
        data = pickle.loads(self._base_bytes)  # a deep copy, several times faster
        data.setdefault("simulation", {})["seed"] = seeds.simulation
        leader = data.setdefault("leader", {})
        swarm = self._generator("swarm", SwarmTable, values)
        if swarm is not None:
            data["followers"] = self._random_followers(swarm, seeds.swarm)
            if "leader.speed" not in values:
                leader.pop("speed", None)
        for path, value in values.items():
            if path != SPEED_FACTOR and path.split(".", 1)[0] not in GENERATORS:
                assign(data, path, value, self.base_source)
        if swarm is not None:
            self._place(data, seeds.placement, swarm.get("planar", False))
        path_table = self._generator("leader_path", LeaderPathTable, values)
        if path_table is not None:
            _set_leader_path(data, path_table, seeds.leader_path)
        if SPEED_FACTOR in values:
            self._set_speed(data, values[SPEED_FACTOR])
        if _is_zero(values.get(AVOIDANCE_DISTANCE)):
            data.pop("avoidance", None)
        return data

    def scenario(
        self, run: RunSpec, seeds: RunSeeds | None = None, drawn: dict[str, Any] | None = None
    ) -> Scenario:
        """The run's validated scenario; raises ScenarioError for a bad point."""
        return scenario_from_dict(self.scenario_dict(run, seeds, drawn), self.base_source)

    def check_values(self) -> None:
        """Check, before any run, that the first run (``[set]`` and every axis at its first
        value), every value of every axis (the others at their first) and both ends of every
        ``[random]`` range give valid scenarios; raises :class:`ScenarioError` naming the
        table, the path and the value. A run can still fail for a combination of values.
        On a backend other than the integrator, the base scenario, every path and every
        value checked must be one it can run too."""
        self._check_backend()
        first = {path: values[0] for path, values in self.spec.axes.items()}
        where = "set" if not first else "the first run ([set], every axis at its first value)"
        self._check(where, first, "")
        for path, values in self.spec.axes.items():
            for value in values[1:]:
                self._check(f'axes."{path}"', {**first, path: value}, f"value {value!r}: ")
        for path, dist in self.spec.random.items():
            for value in _bounds(dist):
                self._check(f'random."{path}"', {**first, path: value}, f"value {value!r}: ")

    def _check(self, where: str, params: dict[str, Any], what: str) -> None:
        run = RunSpec("", 0, 0, params)
        try:
            check_scenario(self.scenario(run, drawn={}), self.backend, self.spec.source)
        except ScenarioError as error:
            inner = f"{error.field}: {error.rule}" if error.field else error.rule
            raise ScenarioError(self.spec.source, where, what + inner) from None

    def _check_backend(self) -> None:
        """The base scenario and the paths of the sweep, on a backend other than the
        integrator."""
        check_backend(self.backend)
        if self.backend == INTEGRATOR:
            return
        base = scenario_from_dict(self.base, self.base_source)
        check_scenario(base, self.backend, self.base_source)
        tables = {"set": self.spec.fixed, "axes": self.spec.axes, "random": self.spec.random}
        for table, paths in tables.items():
            for path in paths:
                rule = not_flown(path)
                if rule is not None:
                    raise ScenarioError(self.spec.source, f'{table}."{path}"', rule)

    @cached_property
    def _base_bytes(self) -> bytes:
        return pickle.dumps(self.base)

    def _generator(self, name: str, model: Any, values: dict[str, Any]) -> dict[str, Any] | None:
        table = getattr(self.spec, name)
        if table is None:
            return None
        prefix = name + "."
        changed = {p[len(prefix) :]: v for p, v in values.items() if p.startswith(prefix)}
        merged = {**table, **changed}
        try:
            return model.model_validate(merged).model_dump(exclude_none=True)
        except ValidationError as error:
            raise validation_error(error, self.spec.source, model, (name,)) from None

    def _random_followers(self, swarm: dict[str, Any], seed: int) -> list[dict[str, Any]]:
        try:
            return random_follower_tables(swarm["n"], seed, follower_ranges(swarm))
        except ParameterError as error:
            raise ScenarioError(self.spec.source, f"swarm.{error.field}", error.rule) from None

    def _place(self, data: dict[str, Any], seed: int, planar: bool) -> None:
        position = data["leader"].get("position", [0.0, 0.0, 0.0])
        follower_columns(data, self.base_source)  # every table valid, or a ScenarioError
        try:
            place_followers(data["followers"], position, seed, planar)
        except PlacementError as error:
            raise ScenarioError(self.base_source, "followers", str(error)) from None

    def _set_speed(self, data: dict[str, Any], factor: Any) -> None:
        if not isinstance(factor, numbers.Real) or isinstance(factor, bool) or not factor > 0:
            rule = f"must be a number > 0 (got {factor!r})"
            raise ScenarioError(self.spec.source, SPEED_FACTOR, rule)
        gains = data.get("method", {}).get("gains", "paper")
        bound = float(gain_columns(follower_columns(data, self.base_source), gains)["V"].min())
        data["leader"]["speed"] = float(factor) * bound
        data["leader"].pop("margin", None)  # the speed it would set is replaced
        if factor > 1.0:
            data["leader"]["allow_unsafe"] = True


def load_sweep_file(path: str | Path) -> Sweep:
    """Read a sweep file and its base scenario (a path relative to the sweep file, a path
    relative to the working folder, or a built-in name). The base must be valid on its own."""
    spec = read_sweep_file(path)
    nearby = Path(path).parent / spec.base
    try:
        base, source = scenario_dict(nearby if nearby.is_file() else spec.base)
        scenario_from_dict(base, source)
    except ScenarioError as error:
        raise ScenarioError(spec.source, "base", str(error)) from None
    return Sweep(spec, base, source)


def _bounds(dist: Any) -> list[Any]:
    """The values a distribution can reach at its ends (none for ``normal``)."""
    for name in ("uniform", "loguniform", "integers"):
        if getattr(dist, name) is not None:
            return list(getattr(dist, name))
    return list(dist.choice or [])


def run_id(point: int, repeat: int, points: int, repeats: int) -> str:
    """The id of a run, to read and type: ``p003-r1`` is point 3 (from 0), repeat 1 (from 0),
    zero-padded to the sweep's size (at least 3 digits for the point) so ids sort in run
    order and none is a prefix of another. Ids are stable: a results folder holds one sweep
    file only (``sweep.json``), so a point's index never changes under it."""
    wide = max(3, len(str(max(points - 1, 0))))
    deep = len(str(max(repeats - 1, 0)))
    return f"p{point:0{wide}d}-r{repeat:0{deep}d}"


def assign(data: dict[str, Any], path: str, value: Any, source: str) -> None:
    """Set ``path`` (dotted; list indices 1-based, ``*`` for every element) in ``data``."""
    _assign(data, path.split("."), value, source, path)


def _assign(node: Any, parts: list[str], value: Any, source: str, path: str) -> None:
    key, rest = parts[0], parts[1:]
    if isinstance(node, list):
        if key != "*" and not 1 <= int(key) <= len(node):
            rule = f"there is no element {key} (the list has {len(node)})"
            raise ScenarioError(source, path, rule)
        targets: list[Any] = list(range(len(node))) if key == "*" else [int(key) - 1]
    elif isinstance(node, dict):
        targets = [key]
    else:
        raise ScenarioError(source, path, f"'{key}' goes below a value")
    for target in targets:
        if not rest:
            node[target] = copy.deepcopy(value)
            continue
        if isinstance(node, dict) and target not in node:
            if rest[0] == "*" or rest[0].isdigit():
                raise ScenarioError(source, path, "the base scenario has no such list")
            node[target] = {}
        _assign(node[target], rest, value, source, path)


def follower_columns(data: dict[str, Any], source: str) -> dict[str, np.ndarray]:
    """The follower tables of a scenario dict as checked parameter columns (see
    :func:`swarmnav.method.parameters.parameter_problem`); raises ScenarioError naming the
    follower."""
    tables = data.get("followers") or []
    if not tables:
        raise ScenarioError(source, "followers", "at least one follower is needed")
    columns = {}
    for name in PARAMETER_NAMES:
        values = []
        for number, table in enumerate(tables, start=1):
            value = table.get(name) if isinstance(table, dict) else None
            if not _finite_number(value):
                rule = f"must be a finite number (got {value!r})"
                raise ScenarioError(source, f"follower {number}: {name}", rule)
            values.append(value)
        columns[name] = np.array(values, dtype=float)
    problem = parameter_problem(columns)
    if problem is not None:
        row, name, rule = problem
        raise ScenarioError(source, f"follower {row + 1}: {name}", rule)
    return columns


def _is_zero(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and value == 0


def _finite_number(value: Any) -> bool:
    real = isinstance(value, numbers.Real) and not isinstance(value, bool)
    return real and math.isfinite(value)


def _set_leader_path(data: dict[str, Any], table: dict[str, Any], seed: int) -> None:
    turns = table["turns"]
    segment_time = table.get("segment_time") or data["simulation"]["duration"] / (turns + 1)
    planar = table["planar"]
    leader = data["leader"]
    leader["segments"] = random_leader_segments(
        turns, table["sharpness"], segment_time, seed, planar
    )
    leader.pop("waypoints", None)
