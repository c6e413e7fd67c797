"""Imperfect robots: what real sensing, control and actuation do that the theorems exclude.

The theorems assume ideal single integrators that sense exactly and act at every instant. A
scenario's ``[sensing]``, ``[control]``, ``[actuation]`` and ``[[faults]]`` tables describe how
its robots differ (all off by default: the ideal robots of the paper, simulated bit for bit as
without them):

- **sensing**: each sensed displacement ``x_j - x_i`` is ``delay`` seconds old (the relative
  position at ``t - delay``), each of its components carries zero-mean Gaussian noise of
  standard deviation ``noise`` (m), and each detection is missed with probability
  ``dropout`` in a control tick;
- **control**: commands are computed at ``rate`` (Hz) and held in between; a follower that
  does not sense its target either stops (``on_lost_target = "stop"``, the paper's zero
  command) or, for ``lost_timeout`` seconds, steers on its last sensed displacement moved by
  its own motion since (``"hold"``), then stops;
- **actuation**: the robot's velocity follows the command exactly (``"ideal"``), through a
  first-order lag (``dv/dt = (u - v) / time_constant``) or a critically damped second-order
  loop (natural frequency ``1 / time_constant``); the actual ``|dv/dt|`` never exceeds the
  follower's ``max_accel``;
- **faults**: at ``time`` a follower halts where it is and is still sensed (``"stop"``) or no
  longer exists (``"vanish"``).

Times are turned into whole steps of ``dt``: a control tick every ``round(1 / (rate dt))``
steps (at least one), a delay of ``round(delay / dt)`` steps, a fault at the first step at or
after its time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

LOST_STOP, LOST_HOLD = 0, 1
LOST_TARGET_MODES = {"stop": LOST_STOP, "hold": LOST_HOLD}
ACTUATION_IDEAL, ACTUATION_FIRST_ORDER, ACTUATION_SECOND_ORDER = 0, 1, 2
ACTUATION_MODELS = {
    "ideal": ACTUATION_IDEAL,
    "first_order": ACTUATION_FIRST_ORDER,
    "second_order": ACTUATION_SECOND_ORDER,
}
FAULT_STOP, FAULT_VANISH = 1, 2
FAULT_MODES = {"stop": FAULT_STOP, "vanish": FAULT_VANISH}
NO_FAULT = 0
MAX_DELAY_STEPS = 100_000
"""Most steps of sensing delay: the engine keeps this many past positions of every agent."""
PER_FOLLOWER_KEYS = ("sensing_noise", "sensing_delay", "time_constant")
"""Keys a ``[[followers]]`` table or a swarm-table column may give to override, for that
follower, ``sensing.noise``, ``sensing.delay`` and ``actuation.time_constant``."""


@dataclass(frozen=True)
class Fault:
    """Follower ``follower`` (1-based) fails at ``time`` (s) in ``mode`` ("stop" or "vanish")."""

    follower: int
    time: float
    mode: str

    def step(self, dt: float) -> int:
        """The step at which it takes effect: the first at or after ``time``."""
        return int(np.ceil(self.time / dt - 1e-9))


@dataclass(frozen=True, eq=False)
class Imperfections:
    """The robots' imperfections; the defaults are the paper's ideal robots.

    ``noise`` (m), ``delay`` (s), ``dropout`` (probability per detection and tick), ``rate``
    (Hz, None: a tick at every step), ``on_lost_target`` ("stop" or "hold"), ``lost_timeout``
    (s), ``actuation`` ("ideal", "first_order" or "second_order"), ``time_constant`` (s),
    ``faults``. ``per_follower`` maps a key of :data:`PER_FOLLOWER_KEYS` to one value per
    follower (NaN: the scenario's value).
    """

    noise: float = 0.0
    delay: float = 0.0
    dropout: float = 0.0
    rate: float | None = None
    on_lost_target: str = "stop"
    lost_timeout: float = 1.0
    actuation: str = "ideal"
    time_constant: float = 0.1
    faults: tuple[Fault, ...] = ()
    per_follower: dict[str, tuple[float, ...]] = field(default_factory=dict)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Imperfections):
            return NotImplemented
        return self.as_dict() == other.as_dict()

    @property
    def sensing_ideal(self) -> bool:
        """Whether every robot senses exactly, at once and at every step."""
        exact = all(
            np.all(np.nan_to_num(np.asarray(self.per_follower.get(key, ())), nan=0.0) == 0.0)
            for key in ("sensing_noise", "sensing_delay")
        )
        return exact and self.noise == self.delay == self.dropout == 0.0 and self.rate is None

    @property
    def ideal(self) -> bool:
        """Whether these are the paper's ideal robots (nothing to model)."""
        return (
            bool(self.sensing_ideal)
            and self.on_lost_target == "stop"
            and self.actuation == "ideal"
            and not self.faults
        )

    def follower_values(self, key: str, default: float, n: int) -> np.ndarray:
        """Per follower (n values, follower 1 first) the override ``key`` or ``default``."""
        values = self.per_follower.get(key)
        if values is None:
            return np.full(n, float(default))
        array = np.asarray(values, dtype=float)
        return np.where(np.isnan(array), float(default), array)

    def tick_steps(self, dt: float) -> int:
        """Steps of ``dt`` (s) between control ticks (1 without a rate)."""
        if self.rate is None:
            return 1
        return max(1, round(1.0 / (self.rate * dt)))

    def as_dict(self) -> dict[str, Any]:
        """The imperfections as the nested tables of a scenario file (for ``report.json``)."""
        tables: dict[str, Any] = {
            "sensing": {"noise": self.noise, "delay": self.delay, "dropout": self.dropout},
            "control": {
                "rate": self.rate,
                "on_lost_target": self.on_lost_target,
                "lost_timeout": self.lost_timeout,
            },
            "actuation": {"model": self.actuation, "time_constant": self.time_constant},
            "faults": [
                {"follower": f.follower, "time": f.time, "mode": f.mode} for f in self.faults
            ],
        }
        if self.per_follower:
            tables["per_follower"] = {
                key: [None if math.isnan(v) else v for v in values]
                for key, values in self.per_follower.items()
            }
        return tables

    @classmethod
    def from_dict(cls, tables: dict[str, Any]) -> Imperfections:
        """The imperfections whose :meth:`as_dict` is ``tables`` (its inverse)."""
        sensing, control, actuation = tables["sensing"], tables["control"], tables["actuation"]
        return cls(
            noise=sensing["noise"],
            delay=sensing["delay"],
            dropout=sensing["dropout"],
            rate=control["rate"],
            on_lost_target=control["on_lost_target"],
            lost_timeout=control["lost_timeout"],
            actuation=actuation["model"],
            time_constant=actuation["time_constant"],
            faults=tuple(Fault(f["follower"], f["time"], f["mode"]) for f in tables["faults"]),
            per_follower={
                key: tuple(math.nan if v is None else v for v in values)
                for key, values in tables.get("per_follower", {}).items()
            },
        )


def vanish_times(imperfections: Imperfections, n: int, dt: float) -> np.ndarray:
    """When each agent stops existing (s, (n+1,), row 0 the leader): the step time of its
    ``"vanish"`` fault, inf for every other agent."""
    gone = np.full(n + 1, np.inf)
    for fault in imperfections.faults:
        if fault.mode == "vanish":
            gone[fault.follower] = fault.step(dt) * dt
    return gone


def steps_of(seconds: np.ndarray | float, dt: float) -> np.ndarray:
    """``seconds`` (s) as whole steps of ``dt``: ``round(seconds / dt)``, int64."""
    return np.rint(np.asarray(seconds, dtype=float) / dt).astype(np.int64)
