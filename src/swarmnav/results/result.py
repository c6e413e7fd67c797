"""The result of a simulation: recorded frames, per-follower monitors and the report."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..scenario.scenario import Scenario
from ..util.compare import dataclass_equal
from .report import build_report


@dataclass(frozen=True)
class Violation:
    """First time (s) a guarantee broke, the follower (number, or None for the swarm) and the
    offending value (m for distance, a ratio for speed and acceleration)."""

    time: float
    follower: int | None
    value: float


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """What a run produced. Agent axes have the leader at index 0, follower ``i`` at ``i``.

    Recorded every ``record_every`` steps and at the end (``F`` frames):
    ``times`` (s, (F,)), ``positions`` (m, (F, n+1, 3)), ``velocities`` (m/s, (F, n+1, 3)),
    ``distances`` (``r_i``, m, (F, n+1), NaN before selection), ``theta`` (rad, (F, n+1)),
    ``accel_peak_ratio`` (largest ``|du_i/dt|/A_i`` since the previous frame, (F, n+1)).

    Over every step: ``targets`` ((n+1,), 0 is the leader, -1 none), ``t_select`` (s, NaN if
    never), ``max_distance_ratio`` (max ``r/rho``), ``min_distance`` (min ``r``, m),
    ``max_speed_ratio`` (max ``|u|/U_leader``), ``max_accel_ratio`` (max ``|du/dt|/A``),
    and ``violations``: the first :class:`Violation` of each guarantee, or None. Speed and
    acceleration are those of the robot's actual velocity; ``max_command_speed_ratio`` and
    ``max_command_accel_ratio`` are those of its command (the same for ideal robots; for a
    command held between control ticks, its change per tick over the tick's length), and
    ``lost_target_time`` (s) is how long it did not sense its target.

    With ``[avoidance]`` (else None): ``avoidance_followers`` ((n+1, 5): per agent the
    seconds its safety filter changed the command, the largest change (m/s), the first time
    (s, inf never), the most it was held out of its band (m) and when first (s, inf never)),
    ``avoidance_run`` (the entries of :data:`swarmnav.results.report.AVOIDANCE_RUN`) and
    ``avoidance_obstacles`` ((k, 2): per obstacle the least signed distance of any agent (m)
    and when (s)); the guarantee ``collision_free`` joins ``violations`` (its value the
    distance, its follower the agent, 0 the leader).

    Swarm metrics (see :mod:`swarmnav.frames.metrics`), shape (F,), NaN at frames where they
    were not evaluated (they are every ``scenario.metrics_period`` frames, and
    ``algebraic_connectivity`` every ``scenario.connectivity_period``): ``algebraic_connectivity``
    (second smallest Laplacian eigenvalue of the mutual sensing graph), ``components`` (its
    connected components), ``tree_depth`` (of the target tree) and ``min_pair_distance`` (m,
    between any two agents).
    """

    __eq__ = dataclass_equal

    scenario: Scenario
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    distances: np.ndarray
    theta: np.ndarray
    accel_peak_ratio: np.ndarray
    targets: np.ndarray
    t_select: np.ndarray
    max_distance_ratio: np.ndarray
    min_distance: np.ndarray
    max_speed_ratio: np.ndarray
    max_accel_ratio: np.ndarray
    violations: dict[str, Violation | None]
    algebraic_connectivity: np.ndarray | None = None
    components: np.ndarray | None = None
    tree_depth: np.ndarray | None = None
    min_pair_distance: np.ndarray | None = None
    max_command_speed_ratio: np.ndarray | None = None
    max_command_accel_ratio: np.ndarray | None = None
    lost_target_time: np.ndarray | None = None
    avoidance_followers: np.ndarray | None = None
    avoidance_run: np.ndarray | None = None
    avoidance_obstacles: np.ndarray | None = None
    wall_time: float = field(default=0.0, compare=False)

    @property
    def distance_ratio(self) -> np.ndarray:
        """``r_i / rho_i`` at each frame, shape (F, n+1) (leader column NaN)."""
        rho = np.array([np.nan] + [f.sensing_radius for f in self.scenario.followers])
        return self.distances / rho

    @property
    def speed_ratio(self) -> np.ndarray:
        """``|u_i| / U_leader`` at each frame, shape (F, n+1)."""
        return np.linalg.norm(self.velocities, axis=2) / self.scenario.leader_speed_bound

    @property
    def held(self) -> bool:
        """Whether every guarantee held over the whole run."""
        return all(v is None for v in self.violations.values())

    @cached_property
    def report(self) -> dict[str, Any]:
        """The machine-readable report (what ``report.json`` holds)."""
        return build_report(self)

    def plot(self) -> dict[str, Any]:
        """Every figure (:func:`swarmnav.viz.figures.figures_of`), as matplotlib Figures by name."""
        from ..viz.figures import plot_all

        return plot_all(self)

    def to_dataframe(self) -> Any:
        """One row per agent per recorded frame, as a pandas DataFrame
        (:func:`swarmnav.results.tables.to_dataframe` lists the columns)."""
        from .tables import to_dataframe

        return to_dataframe(self)
