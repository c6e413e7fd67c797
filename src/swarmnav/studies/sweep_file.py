"""Sweep files: a base scenario, fixed overrides and the parameters to vary.

A sweep file is TOML, checked against a strict schema (unknown keys are errors); any failure
raises :class:`~swarmnav.util.errors.ScenarioError` naming the file, the field and the rule::

    base = "paper"          # a scenario file (relative to this file) or a built-in name
    seed = 1                # master seed: every run's seeds derive from it
    repeats = 4             # independent seeds per point
    paired = false          # true: repeat r uses the same seeds at every point

    [set]                   # fixed overrides, any scenario field by dotted path
    "simulation.duration" = 30.0

    [axes]                  # the cartesian product of these (the last varies fastest)
    "leader.speed_factor" = [0.5, 1.0, 1.5, 2.0]               # a list of values
    "followers.*.sigma" = { range = [-1.0, 1.0], num = 5 }     # linspace, or step = 0.5
    "followers.*.k" = { uniform = [-1.0, 1.0], num = 3 }       # 3 values drawn once

    [random]                # drawn afresh for every run, from the run's seed
    "leader_path.sharpness" = { uniform = [0.0, 1.0] }

    [swarm]                 # random followers (swarmnav.random_followers), placed by
    n = 10                  # generate_placement; parameters: a range [lo, hi] or a value
    sigma = [-1.0, 1.0]

    [leader_path]           # random headings: `turns` turns of sharpness x 180 degrees
    turns = 3
    sharpness = 0.5
    segment_time = 7.5      # s per segment (default: duration / (turns + 1))

Paths: ``simulation.dt``, ``leader.speed``, ``leader.position``, ``followers.*.sigma`` (every
follower), ``followers.3.k`` (follower 3; list indices are 1-based), ``swarm.n``,
``leader_path.turns``... and ``leader.speed_factor``: the leader speed as a multiple of the
bound ``U_leader = min_i V_i`` of the run's followers; above 1 the run is allowed outside the
guarantees (its row records ``guarantees_apply = false``). Distributions: ``uniform``,
``loguniform`` and ``integers`` (inclusive) take ``[lo, hi]``, ``normal`` takes
``[mean, std]``, ``choice`` a list of values.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, Field, ValidationError, create_model, model_validator

from ..method.parameters import PARAMETER_NAMES
from ..scenario.schema import ScenarioFile
from ..util.errors import ScenarioError
from ..util.strict import Strict, inner_model, unknown_key, validated, validation_error
from ..util.toml import parse_toml, read_text

SPEED_FACTOR = "leader.speed_factor"
AVOIDANCE_DISTANCE = "avoidance.distance"
"""A run whose value of this path is 0 runs without ``[avoidance]`` (and its horizon)."""
DISTRIBUTIONS = ("uniform", "loguniform", "normal", "integers", "choice")
MAX_AXIS_VALUES = 100_000
"""Most values one axis may have."""
Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
IntPair = Annotated[list[int], Field(min_length=2, max_length=2)]
RangeOrValue = Pair | float


class RangeAxis(Strict):
    """``{ range = [lo, hi], num = N }`` (``log = true``: geometric) or ``step = s``."""

    range: Pair
    num: Annotated[int, Field(gt=0, le=MAX_AXIS_VALUES)] | None = None
    step: Annotated[float, Field(gt=0.0)] | None = None
    log: bool = False

    @model_validator(mode="after")
    def _one_spacing(self) -> RangeAxis:
        if (self.num is None) == (self.step is None):
            raise ValueError("give exactly one of 'num' or 'step'")
        if self.log and (self.step is not None or min(self.range) <= 0.0):
            raise ValueError("log = true needs 'num' and a range above 0")
        if self.step is not None and not (self.range[1] - self.range[0]) / self.step < (
            MAX_AXIS_VALUES
        ):
            raise ValueError(f"step gives more than {MAX_AXIS_VALUES} values")
        return self

    def values(self) -> list[float]:
        lo, hi = self.range
        if self.step is not None:
            count = math.floor((hi - lo) / self.step + 1e-9) + 1
            return [lo + k * self.step for k in range(max(count, 0))]
        if self.log:
            return [float(v) for v in np.geomspace(lo, hi, self.num)]
        return [float(v) for v in np.linspace(lo, hi, self.num)]


class Distribution(Strict):
    """One of ``uniform``, ``loguniform``, ``normal``, ``integers`` or ``choice``; on an axis
    also ``num``, the number of values drawn once from the master seed."""

    uniform: Pair | None = None
    loguniform: Pair | None = None
    normal: Pair | None = None
    integers: IntPair | None = None
    choice: Annotated[list[Any], Field(min_length=1)] | None = None
    num: Annotated[int, Field(gt=0, le=MAX_AXIS_VALUES)] | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> Distribution:
        given = [name for name in DISTRIBUTIONS if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of {', '.join(DISTRIBUTIONS)}")
        lo, hi = getattr(self, given[0]) if given[0] != "choice" else (0, 0)
        if given[0] == "normal" and hi < 0:
            raise ValueError(f"normal = [mean, std] needs std >= 0 (got {hi:g})")
        if given[0] != "normal" and lo > hi:
            raise ValueError(f"range must have low <= high (got {lo:g} > {hi:g})")
        if given[0] == "loguniform" and lo <= 0:
            raise ValueError(f"loguniform needs a range above 0 (got {lo:g})")
        return self

    def draw(self, rng: np.random.Generator, size: int | None = None) -> Any:
        """One value (``size`` None) or a list of ``size`` values, drawn with ``rng``."""
        count = 1 if size is None else size
        if self.uniform is not None:
            values = rng.uniform(*self.uniform, size=count).tolist()
        elif self.loguniform is not None:
            lo, hi = np.log(self.loguniform)
            values = np.exp(rng.uniform(lo, hi, size=count)).tolist()
        elif self.normal is not None:
            values = rng.normal(*self.normal, size=count).tolist()
        elif self.integers is not None:
            lo, hi = self.integers
            values = rng.integers(lo, hi, size=count, endpoint=True).tolist()
        else:
            assert self.choice is not None
            values = [self.choice[int(k)] for k in rng.integers(0, len(self.choice), count)]
        return values[0] if size is None else values


class SwarmTable(Strict):
    """Random followers: ``n`` and, per parameter, a range ``[lo, hi]`` or a fixed value
    (the three inner radii as fractions of the next larger one, see
    :func:`swarmnav.random_followers`); ``planar`` puts them in the leader's plane."""

    n: Annotated[int, Field(gt=0)] | None = None
    planar: bool = False


SwarmTable = create_model(
    "SwarmTable",
    __base__=SwarmTable,
    __doc__=SwarmTable.__doc__,
    **{name: (RangeOrValue | None, None) for name in PARAMETER_NAMES},
)


class LeaderPathTable(Strict):
    """Random leader headings: ``turns`` heading changes of ``sharpness`` x 180 degrees
    (0 straight on, 1 reversals), one every ``segment_time`` s (default: the run's duration
    split evenly); ``planar`` keeps the headings horizontal."""

    turns: Annotated[int, Field(ge=0)] = 3
    sharpness: Annotated[float, Field(ge=0.0, le=1.0)] = 0.5
    segment_time: Annotated[float, Field(gt=0.0)] | None = None
    planar: bool = False


class SweepFile(Strict):
    base: str
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 0
    repeats: Annotated[int, Field(gt=0)] = 1
    paired: bool = False
    name: str | None = None
    description: str | None = None
    set: dict[str, Any] = Field(default_factory=dict)
    axes: dict[str, Any] = Field(default_factory=dict)
    random: dict[str, Distribution] = Field(default_factory=dict)
    swarm: SwarmTable | None = None
    leader_path: LeaderPathTable | None = None


GENERATORS: dict[str, type[Strict]] = {"swarm": SwarmTable, "leader_path": LeaderPathTable}


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep file with every axis expanded to its list of values.

    ``fixed`` ([set]), ``axes`` and ``random`` map dotted paths to values, value lists and
    :class:`Distribution` objects. ``swarm`` and ``leader_path`` are the generator tables
    (dicts) or None when the sweep does not use them. ``raw`` is the file as parsed.
    """

    source: str
    base: str
    seed: int
    repeats: int
    paired: bool
    fixed: dict[str, Any]
    axes: dict[str, list[Any]]
    random: dict[str, Distribution]
    swarm: dict[str, Any] | None
    leader_path: dict[str, Any] | None
    name: str
    description: str = ""
    raw: dict[str, Any] = field(default_factory=dict)

    @property
    def points(self) -> int:
        """Number of points (the size of the cartesian product of the axes)."""
        return math.prod(len(v) for v in self.axes.values())

    def point_values(self) -> list[dict[str, Any]]:
        """Every point as ``{path: value}``, the last axis varying fastest."""
        names = list(self.axes)
        return [dict(zip(names, combo, strict=True)) for combo in _product(self.axes)]


def _product(axes: dict[str, list[Any]]) -> list[tuple[Any, ...]]:
    return list(itertools.product(*axes.values()))


def read_sweep_file(path: str | Path) -> SweepSpec:
    """Read and check a sweep file; raises :class:`ScenarioError` on any problem."""
    source = str(path)
    return sweep_from_dict(parse_toml(read_text(path), source), source)


def sweep_from_dict(data: dict[str, Any], source: str = "<sweep>") -> SweepSpec:
    """Check a sweep given as the dict a TOML file parses to."""
    try:
        spec = SweepFile.model_validate(data)
    except ValidationError as error:
        raise validation_error(error, source, SweepFile) from None
    for table in ("set", "axes", "random"):
        for path in getattr(spec, table):
            _check_path(path, source, table)
    _check_conflicts(spec, source)
    axes = {path: _axis_values(spec, path, value, source) for path, value in spec.axes.items()}
    swarm = _generator(spec, "swarm", source)
    return SweepSpec(
        source=source,
        base=spec.base,
        seed=spec.seed,
        repeats=spec.repeats,
        paired=spec.paired,
        fixed=dict(spec.set),
        axes=axes,
        random=dict(spec.random),
        swarm=swarm,
        leader_path=_generator(spec, "leader_path", source),
        name=spec.name or Path(source).stem,
        description=spec.description or "",
        raw=data,
    )


def _axis_values(spec: SweepFile, path: str, value: Any, source: str) -> list[Any]:
    where = f'axes."{path}"'
    if isinstance(value, list):
        values = list(value)
    elif isinstance(value, dict) and "range" in value:
        values = validated(RangeAxis, value, source, ("axes", path)).values()
    elif isinstance(value, dict) and any(k in value for k in DISTRIBUTIONS):
        dist = validated(Distribution, value, source, ("axes", path))
        if dist.num is None:
            raise ScenarioError(source, f"{where}.num", "required key is missing")
        rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=_key(path)))
        values = sorted(dist.draw(rng, dist.num), key=_sort_key)
    else:
        raise ScenarioError(
            source,
            where,
            "give a list of values, { range = [lo, hi], num = N } or a distribution such as "
            "{ uniform = [lo, hi], num = N }",
        )
    if not values:
        raise ScenarioError(source, where, "has no values")
    if len(values) > MAX_AXIS_VALUES:
        raise ScenarioError(source, where, f"has {len(values)} values, at most {MAX_AXIS_VALUES}")
    return _unique(_as_floats(values), source, where)


def _key(path: str) -> tuple[int, ...]:
    """A spawn key from a path, so each drawn axis has its own stream."""
    return tuple(path.encode())


def _sort_key(value: Any) -> Any:
    return (0, value, "") if isinstance(value, (int, float)) else (1, 0, repr(value))


def _as_floats(values: list[Any]) -> list[Any]:
    """Ints become floats when the axis mixes both, so a column has one type."""
    numbers = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if len(numbers) == len(values) and any(isinstance(v, float) for v in values):
        return [float(v) for v in values]
    return values


def _unique(values: list[Any], source: str, where: str) -> list[Any]:
    hashed: set[Any] = set()
    others: list[Any] = []  # lists and tables, which cannot be hashed
    for value in values:
        try:
            seen = value in hashed
            hashed.add(value)
        except TypeError:
            seen = value in others
            others.append(value)
        if seen:
            raise ScenarioError(source, where, f"value {value!r} is given twice")
    return values


def _generator(spec: SweepFile, name: str, source: str) -> dict[str, Any] | None:
    table = getattr(spec, name)
    used = [p for t in ("set", "axes", "random") for p in getattr(spec, t) if _head(p) == name]
    if table is None and not used:
        return None
    values = table.model_dump(exclude_none=True) if table is not None else {}
    if name == "swarm" and "n" not in values and "swarm.n" not in used:
        raise ScenarioError(source, "swarm.n", "required key is missing")
    return values


def _head(path: str) -> str:
    return path.split(".", 1)[0]


def _check_conflicts(spec: SweepFile, source: str) -> None:
    tables = ("set", "axes", "random")
    seen: dict[str, str] = {}
    for table in tables:
        for path in getattr(spec, table):
            if path in seen:
                raise ScenarioError(source, f'{table}."{path}"', f"also given in [{seen[path]}]")
            seen[path] = table
    if SPEED_FACTOR in seen and "leader.speed" in seen:
        raise ScenarioError(
            source,
            f'{seen[SPEED_FACTOR]}."{SPEED_FACTOR}"',
            "give leader.speed or leader.speed_factor, not both",
        )
    uses_path = spec.leader_path is not None or any(_head(p) == "leader_path" for p in seen)
    for path in ("leader.segments", "leader.waypoints"):
        clash = [p for p in seen if p == path or p.startswith(path + ".")]
        if uses_path and clash:
            rule = "conflicts with [leader_path], which makes the segments"
            raise ScenarioError(source, f'{seen[clash[0]]}."{clash[0]}"', rule)


def _check_path(path: str, source: str, table: str) -> None:
    where = f'{table}."{path}"'
    parts = path.split(".")
    if path == SPEED_FACTOR:
        return
    if parts[0] in GENERATORS:
        model = GENERATORS[parts[0]]
        if len(parts) != 2 or parts[1] not in model.model_fields:
            raise ScenarioError(source, where, unknown_key(parts[-1], list(model.model_fields)))
        return
    rule = _scenario_path_problem(parts)
    if rule:
        raise ScenarioError(source, where, rule)


def _scenario_path_problem(parts: list[str]) -> str:
    """Why ``parts`` is not a path into a scenario file ('' when it is one)."""
    model: type[BaseModel] | None = ScenarioFile
    k = 0
    while k < len(parts):
        name = parts[k]
        if model is None:
            return f"'{name}' goes below a value"
        names = list(model.model_fields)
        if k == 1 and parts[0] == "leader":
            names.append("speed_factor")
        if name not in model.model_fields:
            return unknown_key(name, names)
        model, is_list = inner_model(model.model_fields[name].annotation)
        k += 1
        if is_list and k < len(parts):
            index = parts[k]
            if index != "*" and not (index.isdigit() and int(index) >= 1):
                return f"'{index}' is not a 1-based index or '*'"
            k += 1
    return ""


def follower_ranges(swarm: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """The ``random_followers`` keyword ranges of a swarm table (a value ``x`` is ``(x, x)``)."""
    ranges = {}
    for name in PARAMETER_NAMES:
        if name in swarm:
            value = swarm[name]
            ranges[name] = (value, value) if not isinstance(value, list) else tuple(value)
    return ranges
