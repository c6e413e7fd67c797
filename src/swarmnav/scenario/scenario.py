"""Scenarios: the swarm, its placement, the leader's motion and the simulation settings.

A scenario comes from a TOML file or a built-in (by name). Files are checked against a strict
schema (unknown keys are errors), then against the method's rules; any failure raises
:class:`ScenarioError` naming the file, the field and the rule.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..method.avoidance import SHAPE_KEYS, Avoidance, Obstacle
from ..method.guarantees import LIMIT
from ..method.imperfections import (
    MAX_DELAY_STEPS,
    PER_FOLLOWER_KEYS,
    Fault,
    Imperfections,
)
from ..method.leader import LeaderPath, from_segments, from_waypoints
from ..method.margins import robust_leader_speed
from ..method.parameters import (
    RHO,
    Follower,
    U,
    parameter_table,
    table_accel_sup,
    table_leader_speed_bound,
)
from ..method.placement import (
    assumption1_problems,
    band_unreachable,
    describe_unreachable,
    generate_placement,
)
from ..util.compare import dataclass_equal
from ..util.errors import ParameterError, PlacementError, ScenarioError
from ..util.strict import validated
from ..util.toml import parse_toml, read_text
from .random_swarm import random_followers
from .schema import (
    MAX_COORDINATE,
    MAX_STEPS,
    SPEED_TOLERANCE,
    FollowerSource,
    FollowerTable,
    LeaderTable,
    ScenarioFile,
    TablesOnly,
)
from .swarm_table import Overrides, read_swarm

SMALL_SWARM = 48
"""Swarms up to this many followers get their metrics at every recorded frame by default."""
SPECTRUM_EVERY_METRICS_FROM = 2000
"""Up to this many followers ``lambda_2`` is evaluated wherever the other metrics are."""


@dataclass(frozen=True, eq=False)
class Scenario:
    """A complete, validated scenario.

    ``positions`` (m, shape (n + 1, 3)) has the leader in row 0.     ``leader_speed`` (m/s) is the
    leader's fastest segment. ``gains`` is ``"paper"`` or ``"corrected"`` (``[method] gains``).
    ``unsafe`` is true when the guarantees do not apply (:attr:`unsafe_reasons`: the leader
    above the bound, a follower outside Theorem 4, a follower the leader cannot reach) and the
    scenario allowed it.
    """

    __eq__ = dataclass_equal

    followers: tuple[Follower, ...]
    positions: np.ndarray
    leader: LeaderPath
    dt: float
    duration: float
    seed: int = 0
    record_every: int = 100
    graph_every: int | None = None
    metrics_every: int | None = None
    allow_unsafe: bool = False
    source: str = "<scenario>"
    description: str = ""
    placement_generated: bool = False
    gains: str = "paper"
    placement_source: str = field(default="", compare=False)
    """The file the positions came from when it is not ``source`` (a swarm table), for
    messages about the placement."""
    imperfections: Imperfections = field(default_factory=Imperfections)
    """How the robots differ from the paper's ideal ones (``[sensing]``, ``[control]``,
    ``[actuation]``, ``[[faults]]``)."""
    leader_margin: float | None = None
    """``leader.margin`` (m) when it set the leader's speed (:func:`_leader_speed`)."""
    avoidance: Avoidance | None = None
    """``[avoidance]`` and ``[[obstacles]]`` (None: no safety filter, the paper's law)."""

    @property
    def n(self) -> int:
        """Number of followers."""
        return len(self.followers)

    @property
    def steps(self) -> int:
        """Number of Euler steps: ``duration / dt``, rounded up past rounding noise."""
        return max(1, math.ceil(self.duration / self.dt - 1e-9))

    @cached_property
    def table(self) -> np.ndarray:
        """The followers as a parameter table
        (:func:`swarmnav.method.parameters.parameter_table`)."""
        return parameter_table(self.followers, self.gains)

    @property
    def leader_speed_bound(self) -> float:
        """``U_leader = min_i V_i`` (m/s)."""
        return table_leader_speed_bound(self.table)

    @property
    def leader_speed(self) -> float:
        """The leader's top speed (m/s)."""
        return self.leader.max_speed

    @property
    def metrics_period(self) -> int:
        """Recorded frames between evaluations of the swarm metrics (0: never).

        ``metrics_every`` if given; else every frame for small swarms, and for large ones a
        period that keeps the metrics' cost (O(n log n) per evaluation) near a tenth of the
        simulation's (O(n) per step): ``ceil(4000 / record_every)`` frames.
        """
        if self.metrics_every is not None:
            return self.metrics_every
        if self.n <= SMALL_SWARM:
            return 1
        return max(1, math.ceil(4000 / self.record_every))

    @cached_property
    def theorem4_sup(self) -> np.ndarray:
        """Per follower, the supremum of ``|du/dt| / A`` inside ``rho''`` under the gains in
        use (:func:`swarmnav.method.theorems.inner_accel_sup`); Theorem 4 holds where <= 1."""
        return table_accel_sup(self.table)

    @cached_property
    def unreachable(self) -> list[int]:
        """Followers the leader cannot reach through "is in the band of" links
        (:func:`swarmnav.method.placement.band_unreachable`); none for a generated placement,
        which is built along such links."""
        if self.placement_generated:
            return []
        return band_unreachable(self.positions, self.followers, self.table)

    @cached_property
    def unsafe_reasons(self) -> list[str]:
        """Why the guarantees do not apply to this scenario, one line each (empty: they do)."""
        reasons = []
        if self.leader_speed > self.leader_speed_bound * (1.0 + SPEED_TOLERANCE):
            reasons.append(
                f"leader.speed: {self.leader_speed:.6g} m/s exceeds the leader speed bound "
                f"U_leader = min V_i = {self.leader_speed_bound:.6g} m/s"
            )
        broken = np.flatnonzero(self.theorem4_sup > LIMIT) + 1
        if len(broken):
            values = ", ".join(f"{self.theorem4_sup[i - 1]:.4g}" for i in broken[:20])
            who = "follower" if len(broken) == 1 else "followers"
            numbers = ", ".join(str(i) for i in broken[:20])
            more = f" and {len(broken) - 20} more" if len(broken) > 20 else ""
            reasons.append(
                f"{who} {numbers}{more}: Theorem 4 (|du/dt| < A) fails for its parameters, "
                f"sup |du/dt|/A inside inner_radius = {values} (min_radius too small next to "
                f'inner_radius; [method] gains = "corrected" keeps it)'
            )
        if self.unreachable:
            reasons.append(describe_unreachable(self.unreachable))
        return reasons

    @property
    def connectivity_period(self) -> int:
        """Recorded frames between evaluations of ``lambda_2`` (0: never), a multiple of
        :attr:`metrics_period`. ``metrics_every``, when given, sets both. By default, beyond
        :data:`SPECTRUM_EVERY_METRICS_FROM` followers, ``lambda_2`` is evaluated at every
        ``round((n / 1250)^(1/3))``-th evaluation of the other metrics (2 at 10,000 followers,
        4 at 100,000): an evaluation of ``lambda_2`` costs about ``n^(4/3)`` (the iterations
        grow with the swarm's diameter), a step of the simulation about ``n``."""
        period = self.metrics_period
        if self.metrics_every is not None or self.n <= SPECTRUM_EVERY_METRICS_FROM:
            return period
        return period * max(1, round((self.n / 1250) ** (1 / 3)))

    @property
    def unsafe(self) -> bool:
        """Whether the guarantees do not apply (see :attr:`unsafe_reasons`)."""
        return bool(self.unsafe_reasons)

    @property
    def guarantees_apply(self) -> bool:
        """Whether the theorems prove the guarantees for this run: the scenario is within
        them and its robots are ideal (with imperfections a run measures, it does not prove),
        with no safety filter changing their commands (docs/avoidance.md)."""
        return not self.unsafe and self.imperfections.ideal and self.avoidance is None

    def with_changes(self, **changes: Any) -> Scenario:
        """A copy with some fields replaced (not re-validated)."""
        return replace(self, **changes)


def builtin_names() -> list[str]:
    """Names of the built-in scenarios."""
    folder = resources.files("swarmnav.scenario") / "builtin"
    return sorted(
        p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml")
    )


def builtin_text(name: str) -> str:
    """The TOML file of the built-in scenario ``name``, as text to copy and edit;
    :class:`ScenarioError` naming the built-ins when there is none of that name."""
    if name not in builtin_names():
        raise ScenarioError(
            name, "", f"no such built-in scenario (built-ins: {', '.join(builtin_names())})"
        )
    return (resources.files("swarmnav.scenario") / "builtin" / f"{name}.toml").read_text()


def load_scenario(path_or_name: str | Path, check_placement: bool = True) -> Scenario:
    """Load a scenario from a TOML file or a built-in name (see :func:`builtin_names`).

    With ``check_placement=False`` a placement that breaks Assumption 1 is accepted (use
    :func:`swarmnav.assumption1_problems` to list what is wrong), and so is a scenario outside
    the guarantees (:attr:`Scenario.unsafe_reasons`) without ``allow_unsafe``; the guarantees
    need both.
    """
    text, source = scenario_text(path_or_name)
    return parse_scenario(text, source, check_placement)


def scenario_text(path_or_name: str | Path) -> tuple[str, str]:
    """The TOML text of a scenario file or built-in, and the name errors should use."""
    path = Path(path_or_name)
    name = str(path_or_name)
    if path.is_file():
        return read_text(path), name
    if name in builtin_names():
        return builtin_text(name), name
    builtins = f"built-ins: {', '.join(builtin_names())}"
    if path.is_dir():
        raise ScenarioError(name, "", f"is a folder, not a scenario file ({builtins})")
    raise ScenarioError(name, "", f"no such file or built-in scenario ({builtins})")


def scenario_dict(path_or_name: str | Path) -> tuple[dict[str, Any], str]:
    """A scenario file or built-in parsed to a plain dict (not validated), and its source
    name; change it and pass it to :func:`scenario_from_dict`."""
    text, source = scenario_text(path_or_name)
    return parse_toml(text, source), source


def parse_scenario(text: str, source: str = "<scenario>", check_placement: bool = True) -> Scenario:
    """Parse and validate a scenario from TOML text; ``source`` names it in errors."""
    return scenario_from_dict(parse_toml(text, source), source, check_placement)


def scenario_from_dict(
    data: dict[str, Any],
    source: str = "<scenario>",
    check_placement: bool = True,
    base_dir: str | Path | None = None,
) -> Scenario:
    """Validate a scenario given as the dict a TOML file parses to.

    A scenario outside the guarantees (:attr:`Scenario.unsafe_reasons`) is refused unless it
    sets ``allow_unsafe = true`` or ``check_placement`` is false.

    ``base_dir`` is where a ``[followers] file`` is looked for when its path is relative
    (default: the folder of ``source`` if it is a file, else the working folder).
    """
    spec = _validated(data, source)
    _check_steps(spec, source)
    if base_dir is None:
        base_dir = Path(source).parent if Path(source).is_file() else Path(".")
    followers, given, overrides = _swarm(spec, source, Path(base_dir))
    table = parameter_table(followers, spec.method.gains)
    bound = table_leader_speed_bound(table)
    leader = _leader(spec.leader, _leader_speed(spec, followers, bound, source), source)
    allow_unsafe = spec.allow_unsafe or spec.leader.allow_unsafe or spec.simulation.allow_unsafe
    if leader.max_speed > bound * (1.0 + SPEED_TOLERANCE) and not allow_unsafe:
        raise ScenarioError(
            source,
            "leader.speed",
            f"{leader.max_speed:.6g} m/s exceeds the leader speed bound U_leader = min V_i = "
            f"{bound:.6g} m/s (set allow_unsafe = true to run outside the guarantees)",
        )
    _check_travel(spec, table, leader, source)
    swarm_file = isinstance(spec.followers, FollowerSource) and spec.followers.file is not None
    where = str(_swarm_path(spec, Path(base_dir))) if swarm_file else source
    positions, generated = _positions(spec, followers, table, given, where, check_placement)
    scenario = Scenario(
        followers=followers,
        positions=positions,
        leader=leader,
        dt=spec.simulation.dt,
        duration=spec.simulation.duration,
        seed=spec.simulation.seed,
        record_every=spec.simulation.record_every,
        graph_every=spec.simulation.graph_every,
        metrics_every=spec.simulation.metrics_every,
        allow_unsafe=allow_unsafe,
        source=source,
        description=spec.description or "",
        placement_generated=generated,
        gains=spec.method.gains,
        placement_source=where if where != source else "",
        imperfections=_imperfections(
            spec, overrides, len(followers), source, where if swarm_file else None
        ),
        leader_margin=spec.leader.margin,
    )
    scenario = scenario.with_changes(avoidance=_avoidance(spec, scenario, source))
    scenario.__dict__["table"] = table  # the cached property, already computed
    reasons = scenario.unsafe_reasons
    if reasons and check_placement and not allow_unsafe:
        raise ScenarioError(
            where,  # the swarm table, when the followers come from one
            "followers",
            "outside the guarantees: "
            + summarize(reasons)
            + " (set allow_unsafe = true to run it anyway, without the guarantees)",
        )
    return scenario


def _check_steps(spec: ScenarioFile, source: str) -> None:
    """``dt`` no longer than ``duration``, and at most :data:`MAX_STEPS` steps."""
    dt, duration = spec.simulation.dt, spec.simulation.duration
    if dt > duration:
        raise ScenarioError(
            source, "simulation.dt", f"must not exceed duration ({dt:g} s > {duration:g} s)"
        )
    steps = duration / dt
    if not steps <= MAX_STEPS:
        raise ScenarioError(
            source,
            "simulation",
            f"duration / dt is {steps:.3g} steps, at most {MAX_STEPS:.0e} are allowed "
            "(raise dt or shorten duration)",
        )


def _check_travel(spec: ScenarioFile, table: np.ndarray, leader: LeaderPath, source: str) -> None:
    """No agent can travel beyond the coordinates positions may take (:data:`MAX_COORDINATE`)."""
    fastest = max(float(table[1:, U].max()), leader.max_speed)
    reach = fastest * spec.simulation.duration
    if not reach <= MAX_COORDINATE:
        raise ScenarioError(
            source,
            "simulation.duration",
            f"too long: at {fastest:g} m/s an agent could travel {reach:.3g} m, beyond the "
            f"{MAX_COORDINATE:g} m that positions may take",
        )


def _validated(data: dict[str, Any], source: str) -> ScenarioFile:
    """The schema check. A ``[followers]`` table (a file or a generator) and
    ``[[followers]]`` tables are told apart first, so errors point into the form used."""
    followers = data.get("followers") if isinstance(data, dict) else None
    if not isinstance(followers, dict):
        return validated(TablesOnly, data, source)
    validated(FollowerSource, followers, source, prefix=("followers",))
    return validated(ScenarioFile, data, source)


def _swarm(
    spec: ScenarioFile, source: str, base_dir: Path
) -> tuple[tuple[Follower, ...], np.ndarray | None, Overrides]:
    """The followers, their positions (n, 3) if every one has one, and their per-follower
    imperfections (:data:`swarmnav.method.imperfections.PER_FOLLOWER_KEYS`)."""
    if isinstance(spec.followers, list):
        given = [t.position is not None for t in spec.followers]
        if any(given) and not all(given):
            missing = given.index(False) + 1
            raise ScenarioError(
                source,
                f"follower {missing}: position",
                "missing while other followers have one (give every follower a position or none)",
            )
        positions = np.array([t.position for t in spec.followers]) if all(given) else None
        return _followers(spec.followers, source), positions, _table_overrides(spec.followers)
    if spec.followers.file is not None:
        return read_swarm(_swarm_path(spec, base_dir))
    generator = spec.followers.random
    assert generator is not None
    seed = spec.simulation.seed if generator.seed is None else generator.seed
    try:
        ranges = {name: (lo, hi) for name, (lo, hi) in generator.ranges.items()}
        return tuple(random_followers(generator.n, seed=seed, **ranges)), None, {}
    except ParameterError as error:
        raise ScenarioError(source, f"followers.random.ranges.{error.field}", error.rule) from None


def _table_overrides(tables: Sequence[FollowerTable]) -> Overrides:
    """The per-follower imperfections of ``[[followers]]`` tables (NaN where not given)."""
    overrides = {}
    for key in PER_FOLLOWER_KEYS:
        values = [getattr(t, key) for t in tables]
        if any(v is not None for v in values):
            overrides[key] = tuple(math.nan if v is None else v for v in values)
    return overrides


def _swarm_path(spec: ScenarioFile, base_dir: Path) -> Path:
    """Where a ``[followers] file`` is: its path, relative to ``base_dir`` unless absolute."""
    assert isinstance(spec.followers, FollowerSource) and spec.followers.file is not None
    path = Path(spec.followers.file)
    return path if path.is_absolute() else base_dir / path


def _followers(tables: Sequence[FollowerTable], source: str) -> tuple[Follower, ...]:
    followers = []
    for number, table in enumerate(tables, start=1):
        try:
            followers.append(Follower(**table.model_dump(exclude={"position", *PER_FOLLOWER_KEYS})))
        except ParameterError as error:
            raise ScenarioError(source, f"follower {number}: {error.field}", error.rule) from None
    return tuple(followers)


def _leader_speed(
    spec: ScenarioFile, followers: Sequence[Follower], bound: float, source: str
) -> float:
    """The leader's speed (m/s): ``leader.speed``, the speed that leaves ``leader.margin``
    metres to every follower (:func:`swarmnav.method.margins.robust_leader_speed`), or the
    bound."""
    table = spec.leader
    if table.speed is not None:
        return table.speed
    if table.margin is None:
        return bound
    speed = robust_leader_speed(followers, table.margin, spec.method.gains)
    if speed is None:
        raise ScenarioError(
            source,
            "leader.margin",
            f"no leader speed leaves {table.margin:g} m to every follower (the margin must "
            "be below every follower's min(sensing_radius - outer_radius, inner_radius - "
            "min_radius))",
        )
    return speed


def _imperfections(
    spec: ScenarioFile, per_follower: Overrides, n: int, source: str, swarm_table: str | None
) -> Imperfections:
    """The robots' imperfections, with the followers' own values ``per_follower`` (from the
    scenario's ``[[followers]]`` tables, or from its swarm table ``swarm_table``), checked
    against the swarm and the time step."""
    dt = spec.simulation.dt
    sensing, control, actuation = spec.sensing, spec.control, spec.actuation
    if control.rate is not None and control.rate * dt > 1.0 + 1e-9:
        raise ScenarioError(
            source,
            "control.rate",
            f"must be at most 1 / dt = {1.0 / dt:g} Hz (commands cannot change within a step)",
        )
    imperfections = Imperfections(
        noise=sensing.noise,
        delay=sensing.delay,
        dropout=sensing.dropout,
        rate=control.rate,
        on_lost_target=control.on_lost_target,
        lost_timeout=control.lost_timeout,
        actuation=actuation.model,
        time_constant=actuation.time_constant,
        faults=_faults(spec, n, source),
        per_follower=per_follower,
    )
    delays = imperfections.follower_values("sensing_delay", sensing.delay, n)
    if delays.max() / dt > MAX_DELAY_STEPS:
        where = _own(
            per_follower, "sensing_delay", delays / dt > MAX_DELAY_STEPS, source, swarm_table
        )
        raise ScenarioError(
            *(where or (source, "sensing.delay")),
            f"at most {MAX_DELAY_STEPS} steps of dt are allowed (got {delays.max() / dt:.6g})",
        )
    constants = imperfections.follower_values("time_constant", actuation.time_constant, n)
    if actuation.model == "second_order" and constants.min() < 2.0 * dt:
        where = _own(per_follower, "time_constant", constants < 2.0 * dt, source, swarm_table)
        raise ScenarioError(
            *(where or (source, "actuation.time_constant")),
            f"must be at least 2 dt = {2.0 * dt:g} s for the second-order model "
            "(explicit Euler is unstable faster than that)",
        )
    if np.any(constants <= 0.0):
        number = int(np.argmax(constants <= 0.0)) + 1
        raise ScenarioError(
            source,
            f"follower {number}: time_constant",
            f"must be > 0 (got {constants[number - 1]:g})",
        )
    return imperfections


def _avoidance(spec: ScenarioFile, sc: Scenario, source: str) -> Avoidance | None:
    """``[avoidance]`` and ``[[obstacles]]``, checked against the swarm and the control period:
    every follower senses farther than D (it must sense a neighbour before they are too close),
    and the horizon is at least the control period (``gamma * period <= 1`` keeps a gap
    positive from tick to tick)."""
    table = spec.avoidance
    if table is None:
        if spec.obstacles:
            raise ScenarioError(
                source, "obstacles", "need an [avoidance] table with a distance to be avoided"
            )
        return None
    radii = sc.table[1:, RHO]
    if table.distance >= radii.min():
        number = int(np.argmin(radii)) + 1
        raise ScenarioError(
            source,
            "avoidance.distance",
            f"must be below every follower's sensing_radius (follower {number}: "
            f"{radii.min():g} m <= {table.distance:g} m): a follower must sense a neighbour "
            "before it is too close",
        )
    period = sc.imperfections.tick_steps(sc.dt) * sc.dt
    if table.horizon < period * (1.0 - 1e-9):
        raise ScenarioError(
            source,
            "avoidance.horizon",
            f"must be at least the control period {period:g} s (got {table.horizon:g} s)",
        )
    obstacles = tuple(_obstacle(number, o, source) for number, o in enumerate(spec.obstacles, 1))
    return Avoidance(table.distance, table.horizon, obstacles)


def _obstacle(number: int, table: Any, source: str) -> Obstacle:
    """One ``[[obstacles]]`` table, its vectors checked: a direction not zero, a box not
    empty."""
    values = {key: table_value for key in SHAPE_KEYS[table.shape]
              if (table_value := getattr(table, key)) is not None}  # fmt: skip
    for key in ("normal", "axis"):
        if key in values and not any(values[key]):
            raise ScenarioError(source, f"obstacles[{number}].{key}", "must not be zero")
    if table.shape == "box":
        for axis, low, high in zip("xyz", values["min"], values["max"], strict=True):
            if not low < high:
                raise ScenarioError(
                    source,
                    f"obstacles[{number}]",
                    f"min must be below max in every coordinate ({axis}: {low:g} >= {high:g})",
                )
    return Obstacle(
        table.shape,
        {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()},
    )


def _own(
    per_follower: Overrides, key: str, broken: np.ndarray, source: str, swarm_table: str | None
) -> tuple[str, str] | None:
    """Where the first follower in ``broken`` gave its own ``key`` (``row 3, column key`` of
    the swarm table, or ``follower 3: key`` of ``source``), or None if it took the
    scenario's."""
    number = int(np.argmax(broken)) + 1
    own = per_follower.get(key)
    if own is None or math.isnan(own[number - 1]):
        return None
    if swarm_table is not None:
        return swarm_table, f"row {number}, column {key}"
    return source, f"follower {number}: {key}"


def _faults(spec: ScenarioFile, n: int, source: str) -> tuple[Fault, ...]:
    seen: set[int] = set()
    faults = []
    for number, table in enumerate(spec.faults, start=1):
        if table.follower > n:
            raise ScenarioError(
                source,
                f"faults[{number}].follower",
                f"no follower {table.follower} (the swarm has {n})",
            )
        if table.follower in seen:
            raise ScenarioError(
                source,
                f"faults[{number}].follower",
                f"follower {table.follower} already has a fault (one per follower)",
            )
        seen.add(table.follower)
        faults.append(Fault(table.follower, table.time, table.mode))
    return tuple(faults)


def _leader(table: LeaderTable, speed: float, source: str) -> LeaderPath:
    try:
        if table.segments is not None:
            pairs = [(s.until, s.direction) for s in table.segments]
            return from_segments(table.position, speed, pairs)
        return from_waypoints(table.position, speed, table.waypoints or [])
    except ParameterError as error:
        raise ScenarioError(source, f"leader.{error.field}", error.rule) from None


def _positions(
    spec: ScenarioFile,
    followers: Sequence[Follower],
    table: np.ndarray,
    given: np.ndarray | None,
    source: str,
    check: bool,
) -> tuple[np.ndarray, bool]:
    if given is None:
        try:
            placement = generate_placement(
                followers, spec.leader.position, spec.simulation.seed, table=table
            )
        except PlacementError as error:
            raise ScenarioError(source, "followers", str(error)) from None
        return placement, True
    positions = np.vstack([np.asarray(spec.leader.position, dtype=float), given])
    if np.abs(positions).max() > MAX_COORDINATE:
        raise ScenarioError(source, "followers", f"positions must lie within {MAX_COORDINATE:g} m")
    problems = assumption1_problems(positions, followers, table) if check else []
    if problems:
        raise ScenarioError(source, "followers", "Assumption 1 violated: " + summarize(problems))
    return positions, False


def summarize(problems: Sequence[str], limit: int = 5) -> str:
    """The first ``limit`` problems joined in one line, and how many more there are."""
    shown = "; ".join(problems[:limit])
    return shown + (f"; and {len(problems) - limit} more" if len(problems) > limit else "")
