"""The strict schema of scenario files: every table and key, with its type and range.

The method's rules (the radii's order, Assumption 1, the leader bound) are checked after the
schema, in :mod:`.scenario`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, create_model, model_validator

from ..method.avoidance import DEFAULT_HORIZON, SHAPE_KEYS, SHAPES
from ..method.imperfections import (
    ACTUATION_MODELS,
    FAULT_MODES,
    LOST_TARGET_MODES,
    PER_FOLLOWER_KEYS,
)
from ..method.parameters import PARAMETER_NAMES
from ..util.strict import Strict
from .random_swarm import MAX_RANDOM_FOLLOWERS

SPEED_TOLERANCE = 1e-9
"""Relative slack allowed above the leader bound (so a bound typed in full is accepted)."""


MAX_COORDINATE = 1e9
"""Largest coordinate accepted (m): beyond it, positions are not physical."""


MAX_STEPS = 10**10
"""Most Euler steps (``duration / dt``) a scenario may ask for."""


MAX_SEED = 2**63 - 1
"""Largest seed: the engine keeps it in a 64-bit integer."""


Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE)]


Vector3 = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]


PositiveFloat = Annotated[float, Field(gt=0.0)]


PositiveInt = Annotated[int, Field(gt=0)]


NonNegativeFloat = Annotated[float, Field(ge=0.0)]


class SimulationTable(Strict):
    dt: PositiveFloat
    duration: PositiveFloat
    seed: Annotated[int, Field(ge=0, le=MAX_SEED)] = 0
    record_every: PositiveInt = 100
    graph_every: PositiveInt | None = None
    metrics_every: Annotated[int, Field(ge=0)] | None = None
    allow_unsafe: bool = False


class SegmentTable(Strict):
    until: PositiveFloat
    direction: Vector3


class LeaderTable(Strict):
    position: Vector3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    speed: PositiveFloat | None = None
    margin: NonNegativeFloat | None = None
    segments: Annotated[list[SegmentTable], Field(min_length=1)] | None = None
    waypoints: Annotated[list[Vector3], Field(min_length=1)] | None = None
    allow_unsafe: bool = False

    @model_validator(mode="after")
    def _one_motion(self) -> LeaderTable:
        if (self.segments is None) == (self.waypoints is None):
            raise ValueError("give exactly one of 'segments' or 'waypoints'")
        if self.speed is not None and self.margin is not None:
            raise ValueError(
                "give 'speed' or 'margin' (which sets the speed that leaves that margin), not both"
            )
        return self


FollowerTable = create_model(
    "FollowerTable",
    __base__=Strict,
    __doc__="One ``[[followers]]`` table: the eight parameters and an optional position.",
    **{name: (float, ...) for name in PARAMETER_NAMES},
    **{name: (NonNegativeFloat | None, None) for name in PER_FOLLOWER_KEYS},
    position=(Vector3 | None, None),
)


class RandomFollowers(Strict):
    n: Annotated[int, Field(gt=0, le=MAX_RANDOM_FOLLOWERS)]
    seed: Annotated[int, Field(ge=0, le=MAX_SEED)] | None = None
    ranges: dict[str, Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(
        default_factory=dict
    )


class FollowerSource(Strict):
    file: Annotated[str, Field(min_length=1)] | None = None
    random: RandomFollowers | None = None

    @model_validator(mode="after")
    def _one_source(self) -> FollowerSource:
        if (self.file is None) == (self.random is None):
            raise ValueError("give exactly one of 'file' or 'random'")
        return self


class MethodTable(Strict):
    gains: Literal["paper", "corrected"] = "paper"


class SensingTable(Strict):
    noise: NonNegativeFloat = 0.0
    delay: NonNegativeFloat = 0.0
    dropout: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0


class ControlTable(Strict):
    rate: PositiveFloat | None = None
    on_lost_target: Literal[tuple(LOST_TARGET_MODES)] = "stop"  # type: ignore[valid-type]
    lost_timeout: NonNegativeFloat = 1.0


class ActuationTable(Strict):
    model: Literal[tuple(ACTUATION_MODELS)] = "ideal"  # type: ignore[valid-type]
    time_constant: PositiveFloat = 0.1


class FaultTable(Strict):
    follower: PositiveInt
    time: NonNegativeFloat
    mode: Literal[tuple(FAULT_MODES)]  # type: ignore[valid-type]


class AvoidanceTable(Strict):
    distance: PositiveFloat
    horizon: PositiveFloat = DEFAULT_HORIZON


Length = Annotated[float, Field(gt=0.0, le=MAX_COORDINATE)]


class ObstacleTable(Strict):
    """One ``[[obstacles]]`` table: a shape and exactly the keys it takes (:data:`SHAPE_KEYS`)."""

    shape: Literal[tuple(SHAPES)]  # type: ignore[valid-type]
    point: Vector3 | None = None
    normal: Vector3 | None = None
    center: Vector3 | None = None
    radius: Length | None = None
    min: Vector3 | None = None
    max: Vector3 | None = None
    base: Vector3 | None = None
    axis: Vector3 | None = None
    height: Length | None = None

    @model_validator(mode="after")
    def _keys_of_its_shape(self) -> ObstacleTable:
        wanted = SHAPE_KEYS[self.shape]
        given = [key for key in SHAPE_KEYS_ALL if getattr(self, key) is not None]
        missing = [key for key in wanted if key not in given]
        if missing:
            raise ValueError(f"a {self.shape} needs {_listed(wanted)} (missing {_listed(missing)})")
        extra = [key for key in given if key not in wanted]
        if extra:
            raise ValueError(f"a {self.shape} takes {_listed(wanted)}, not {_listed(extra)}")
        return self


SHAPE_KEYS_ALL = ("point", "normal", "center", "radius", "min", "max", "base", "axis", "height")


def _listed(keys: tuple[str, ...] | list[str]) -> str:
    quoted = [f"'{key}'" for key in keys]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " and " + quoted[-1]


class ScenarioFile(Strict):
    simulation: SimulationTable
    leader: LeaderTable
    followers: Annotated[list[FollowerTable], Field(min_length=1)] | FollowerSource
    method: MethodTable = Field(default_factory=MethodTable)
    sensing: SensingTable = Field(default_factory=SensingTable)
    control: ControlTable = Field(default_factory=ControlTable)
    actuation: ActuationTable = Field(default_factory=ActuationTable)
    faults: list[FaultTable] = Field(default_factory=list)
    avoidance: AvoidanceTable | None = None
    obstacles: list[ObstacleTable] = Field(default_factory=list)
    allow_unsafe: bool = False
    name: str | None = None
    description: str | None = None


class TablesOnly(ScenarioFile):
    followers: Annotated[list[FollowerTable], Field(min_length=1)]  # type: ignore[assignment]
