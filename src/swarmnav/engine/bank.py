"""All followers' controllers as one compiled object: :class:`FollowerBank`.

A bank tick is one control tick of the loop of imperfect robots (:mod:`.robot_loop`) with one
step per tick, on positions that the caller supplies (from its own simulator, or a ground
station's tracking): they are kept in a ring of past ticks for the sensing delay, every
resting follower is offered the agents near it through the loop's own crossing test
(:func:`swarmnav.engine.robot_loop._consider`), and the law or the lost-target behaviour runs
in the loop's own tick (:data:`swarmnav.engine.robot_loop.tick_serial`). Its commands are
therefore those of :class:`swarmnav.method.controller.FollowerController`, one per robot, and
those of the engine at the same control rate. With ``avoidance`` each command goes through the
loop's safety filter (:func:`swarmnav.engine.avoidance.filter_follower`) on a grid of the
agents built at the tick, as in the engine.

The caller's robots move as they will between ticks, resting ones too, so every agent may
cross a sphere: an agent is offered again only once its own path, plus the farthest any
resting follower has drifted, may have reached the nearest sphere (:data:`BANK_BUDGETS`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from ..method.avoidance import OBSTACLE_COLUMNS, Avoidance
from ..method.avoidance_compiled import CONSTRAINTS
from ..method.imperfections import LOST_TARGET_MODES
from ..method.parameters import (
    GAINS,
    OUTER,
    RHO,
    Follower,
    parameter_table,
    table_leader_speed_bound,
)
from ..method.selection_compiled import NO_TARGET
from ..scenario.scenario import Scenario
from ..util import grid
from .avoidance import ACTIVE, DISTANCE, REACH, existing_agents, moving_followers
from .loop import GAP_SAFETY, compiled_variant
from .robot_loop import NOISE_REACH, _consider, _sphere_gap, path_step, sensing_cell, tick_serial
from .robots import filter_monitors, filter_params

BANK_BUDGETS = True
"""Whether an agent is offered to the resting followers near it only once it, or any resting
follower, may have moved as far as the nearest sphere (every tick otherwise: the variant
:data:`bank_tick_exhaustive` that tests hold the budgets to)."""


@njit(cache=True)
def _spread(hist, pos):
    """The farthest (m) any agent's position in the ring ``hist`` lies from its ``pos``."""
    far = 0.0
    for row in range(hist.shape[0]):
        for j in range(pos.shape[0]):
            d2 = (
                (hist[row, j, 0] - pos[j, 0]) ** 2
                + (hist[row, j, 1] - pos[j, 1]) ** 2
                + (hist[row, j, 2] - pos[j, 2]) ** 2
            )
            far = max(far, d2)
    return math.sqrt(far)


@njit(cache=True)
def _add_paths(hist, k, target, path, drift):
    """Each agent's path length (m) up to tick ``k`` into the ring ``path``, and into the ring
    ``drift`` the sum over ticks of the farthest any resting follower moved in the tick: no
    resting follower moved farther than that since any earlier tick."""
    ring = path.shape[0]
    widest = 0.0
    for j in range(hist.shape[1]):
        step = path_step(hist, path, k, j)
        if j > 0 and target[j] == NO_TARGET:
            widest = max(widest, step)
    drift[k % ring] = drift[(k - 1) % ring] + widest if k > 0 else 0.0


@njit(cache=True)
def _select_resting(table, sensing, hist, k, pos, target, best, budget):
    """What every resting follower selects at tick ``k`` (``best`` as for
    :func:`~swarmnav.engine.robot_loop.select_all`).

    Every agent ``j`` is offered (:func:`~swarmnav.engine.robot_loop._consider`) to the
    resting followers within a grid cell of it; the cell covers the sensing radius ``rho``,
    the reach of the noise and twice the farthest any agent moved over the ring, so it holds
    every follower that can sense ``j`` at ticks ``k - 1`` and ``k`` (delayed). As in the
    loop, ``j`` is offered again only once its own path plus the resting followers' drift
    (in the delayed positions) reach the distance it then had to the nearest sphere: before,
    no sensed displacement of ``j`` can cross one. ``budget`` is ``(path, drift, mark, gap,
    least delay, most delay)`` (:func:`_add_paths`; ``mark`` is ``(path, drift)`` arrays at
    the oldest delayed tick the last offer saw)."""
    chosen, chosen_tau, _, _, offered = best
    offered[0] = 0
    path, drift, mark, gap, least_delay, most_delay = budget
    mark_path, mark_drift = mark
    ring = path.shape[0]
    n_agents = pos.shape[0]
    rho_max, outer_max, noise_max = 0.0, 0.0, 0.0
    resting = np.empty(n_agents, dtype=np.int64)
    count = 0
    for i in range(1, n_agents):
        chosen[i], chosen_tau[i] = NO_TARGET, math.inf
        rho_max = max(rho_max, table[i, RHO])
        outer_max = max(outer_max, table[i, OUTER])
        noise_max = max(noise_max, sensing[0][i])
        if target[i] == NO_TARGET:
            resting[count] = i
            count += 1
    spread = _spread(hist, pos)
    cell = sensing_cell(rho_max, spread, 1, 1.0, noise_max)
    # a follower beyond the 27 cells is this far from any sphere of it, in any delayed position
    floor = max(0.0, cell - 2.0 * spread - outer_max - NOISE_REACH * noise_max)
    inv_cell = 1.0 / cell
    starts, items, mask = grid.build(pos, resting[:count], inv_cell)
    newest, oldest = max(0, k - least_delay) % ring, max(0, k - most_delay) % ring
    buckets = np.empty(27, dtype=np.int64)
    for j in range(n_agents):
        moved = path[newest, j] - mark_path[j] + drift[newest] - mark_drift[j]
        if BANK_BUDGETS and moved < gap[j]:
            continue
        left = floor
        cx, cy, cz = grid.cell_of(pos[j, 0], pos[j, 1], pos[j, 2], inv_cell)
        for q in range(grid.distinct_neighbour_buckets(cx, cy, cz, mask, buckets)):
            for m in range(starts[buckets[q]], starts[buckets[q] + 1]):
                i = items[m]
                if i != j:
                    left = min(left, _sphere_gap(table, sensing, hist, k, i, j))
                    _consider(table, sensing, hist, k, 1, k, i, j, best)
        gap[j] = left - GAP_SAFETY
        mark_path[j], mark_drift[j] = path[oldest, j], drift[oldest]


def _bank_tick(table, sensing, control, hist, k, pos, state, cmd, best, budget, avoid):
    """Tick ``k`` of a bank: ``pos`` (shape (n + 1, 3), m) into the ring ``hist``, selection
    for the resting followers (:func:`_select_resting`), then the law or the lost-target
    behaviour (:data:`~swarmnav.engine.robot_loop.tick_serial`) writing ``cmd`` (m/s), through
    the safety filter when ``avoid`` is on (:func:`_filter_cells`).
    ``state`` is ``(target, t_select, u_prime, halted, exists, last_d, last_own, lost_since,
    lost_time, max_cmd_speed2, max_cmd_accel2)``; ``control`` as for the loop's tick, with
    one step per tick; ``avoid`` ``(on, params, obstacles, rows, follower_mon, flags,
    moving)`` as the loop's (:mod:`swarmnav.engine.avoidance`). Returns how many followers
    selected a target."""
    (target, t_select, u_prime, halted, exists, last_d, last_own, lost_since, lost_time,
     max_cmd_speed2, max_cmd_accel2) = state  # fmt: skip
    on, params, obstacles, rows, follower_mon, flags, moving = avoid
    hist[k % hist.shape[0]] = pos
    resting = 0
    for i in range(1, pos.shape[0]):
        resting += target[i] == NO_TARGET
    if resting > 0:
        _add_paths(hist, k, target, budget[0], budget[1])
        if k >= 1:
            select_resting(table, sensing, hist, k, pos, target, best, budget)
    cells = _no_cells()
    if on:
        moving_followers(target, exists, halted, moving)
        cells = _filter_cells(table, sensing, hist, pos, exists, params)
    return tick_serial(
        table, sensing, control, hist, k, k * control[1], target, t_select, u_prime, halted,
        exists, last_d, last_own, lost_since, lost_time, cmd, max_cmd_speed2, max_cmd_accel2,
        (best[0], best[1], np.arange(len(pos)), best[3], 0), on, moving, cells, params,
        obstacles, rows, follower_mon, flags, _unknown_clearance(len(pos)),
    )  # fmt: skip


@njit(cache=True)
def _filter_cells(table, sensing, hist, pos, exists, params):
    """The grid of the existing agents at ``pos`` for the safety filter, ``(starts, items,
    mask, inv_cell, cell, item_cells)`` (:func:`swarmnav.util.grid.build_keyed`): every
    agent that a follower may sense within the filter's reach (delayed, noisy) lies within
    ``cell`` (m) of it, for no agent's position in the ring ``hist`` lies farther than the
    ring's spread from its ``pos``."""
    rho_max, noise_max = 0.0, 0.0
    for i in range(1, pos.shape[0]):
        rho_max = max(rho_max, table[i, RHO])
        noise_max = max(noise_max, sensing[0][i])
    reach = min(rho_max, params[REACH])
    cell = max(sensing_cell(reach, _spread(hist, pos), 1, 1.0, noise_max), params[DISTANCE])
    inv_cell = 1.0 / cell
    starts, items, mask, item_cells = grid.build_keyed(pos, existing_agents(exists), inv_cell)
    return starts, items, mask, inv_cell, cell, item_cells


@njit(cache=True)
def _unknown_clearance(n_agents):
    """No bound on any agent's distance to the others
    (:func:`swarmnav.engine.avoidance.clear_of`): the filter searches the grid for all."""
    return np.full(n_agents, -math.inf), np.zeros(n_agents), np.zeros(1)


@njit(cache=True)
def _no_cells():
    """An empty grid, for a bank without the safety filter."""
    starts, items = np.zeros(17, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return starts, items, np.int64(15), 1.0, 0.0, np.zeros((0, 3), dtype=np.int64)


def filter_arrays(avoidance: Avoidance | None, bound: float, n_agents: int) -> tuple:
    """The safety filter's settings and work space for a bank (``avoid`` of
    :func:`_bank_tick`), as the loop's (:func:`swarmnav.engine.robots.filter_params`,
    :func:`~swarmnav.engine.robots.filter_monitors`): off, of no size, when ``avoidance``
    is None; ``bound`` (m/s) is the filter's speed bound ``U_leader``."""
    on = avoidance is not None
    obstacles = avoidance.rows() if avoidance is not None else np.zeros((0, OBSTACLE_COLUMNS))
    follower_mon, flags = filter_monitors(n_agents)
    return (
        on,
        filter_params(avoidance, bound),
        obstacles,
        np.zeros((n_agents if on else 1, CONSTRAINTS, 7)),
        follower_mon,
        flags,
        np.zeros(n_agents, dtype=np.bool_),
    )


select_resting = _select_resting
bank_tick = compiled_variant(_bank_tick, parallel=False, suffix="budgets")
bank_tick_exhaustive = compiled_variant(
    _bank_tick,
    parallel=False,
    suffix="exhaustive",
    select_resting=compiled_variant(
        _select_resting, parallel=False, suffix="exhaustive", BANK_BUDGETS=False
    ),
)
"""A bank tick with every agent offered at every tick (no travel budgets)."""


def _per_follower(name: str, value: ArrayLike, n: int) -> np.ndarray:
    """``value`` (a number, or one per follower) as n finite non-negative floats."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        array = np.full(n, float(array))
    if array.shape != (n,):
        raise ValueError(
            f"{name} must be a number or one per follower ({n}), got shape {array.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(array) | (array < 0.0))
    if len(bad):
        raise ValueError(
            f"{name} of follower {bad[0] + 1} must be finite and >= 0 (got {array[bad[0]]})"
        )
    return array


class FollowerBank:
    """Every follower's controller, stepped together once per control tick.

    Parameters
    ----------
    followers : sequence of Follower
        The followers 1..n (the paper's Table 1 rows).
    rate : float
        Control rate (Hz); :meth:`step` is called once every ``1 / rate`` s.
    gains : {"paper", "corrected"}
        The gains of eq. 9 (as a scenario's ``[method] gains``).
    seed : int
        Seed of the sensing draws and of the choice between simultaneous crossings (a
        scenario's ``[simulation] seed``).
    noise : float or array_like, shape (n,)
        Standard deviation (m) of the Gaussian noise on each component of each sensed
        displacement (``[sensing] noise``).
    delay : float or array_like, shape (n,)
        Age (s) of what each follower senses, rounded to whole ticks (``[sensing] delay``).
    dropout : float
        Probability that a detection is missed in a tick (``[sensing] dropout``).
    on_lost_target : {"stop", "hold"}, lost_timeout : float
        What a follower does when it does not sense its target (``[control]``).
    avoidance : Avoidance or None
        The safety filter's distance ``D``, horizon and obstacles (a scenario's
        ``[avoidance]`` and ``[[obstacles]]``): every command is filtered as in the engine,
        from what the follower senses, with the speed bound ``U_leader`` of the followers;
        :class:`~swarmnav.method.controller.FollowerController` with the same ``avoidance``
        filters one robot alike (docs/avoidance.md says where the two can part: dropout).

    Each :meth:`step` takes every agent's true position (row 0 the leader) and returns the
    followers' velocity commands, shape (n, 3), m/s, in the frame of the positions ("up" is
    +z), held until the next tick. A follower senses agent ``j`` when ``j``'s sensed
    (delayed, noisy, not missed) displacement lies within its sensing radius ``rho``; it
    selects as a :class:`~swarmnav.method.controller.FollowerController` does and steers by
    the law with ``U'``. Velocities are not needed: the law uses displacements only, and a
    follower's own motion (for ``"hold"``) is read from its positions.
    """

    def __init__(
        self,
        followers: Sequence[Follower],
        rate: float,
        *,
        gains: str = "paper",
        seed: int = 0,
        noise: ArrayLike = 0.0,
        delay: ArrayLike = 0.0,
        dropout: float = 0.0,
        on_lost_target: str = "stop",
        lost_timeout: float = 1.0,
        avoidance: Avoidance | None = None,
        _period: float | None = None,
    ) -> None:
        followers = tuple(followers)
        if not followers or not all(isinstance(f, Follower) for f in followers):
            raise ValueError("followers must be a non-empty sequence of Follower")
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate must be a finite number of Hz > 0 (got {rate!r})")
        if gains not in GAINS:
            raise ValueError(f"gains must be one of {GAINS} (got {gains!r})")
        if on_lost_target not in LOST_TARGET_MODES:
            raise ValueError(f"on_lost_target must be 'stop' or 'hold' (got {on_lost_target!r})")
        if not (math.isfinite(lost_timeout) and lost_timeout >= 0):
            raise ValueError(f"lost_timeout must be finite and >= 0 s (got {lost_timeout!r})")
        if not (0.0 <= dropout < 1.0):
            raise ValueError(f"dropout must be in [0, 1) (got {dropout!r})")
        if avoidance is not None and not isinstance(avoidance, Avoidance):
            raise ValueError(f"avoidance must be an Avoidance or None (got {avoidance!r})")
        if not (isinstance(seed, (int, np.integer)) and 0 <= seed < 2**63):
            raise ValueError(f"seed must be an integer in [0, 2**63) (got {seed!r})")
        n = len(followers)
        self.followers = followers
        self.rate = float(rate)
        self.period = float(_period) if _period is not None else 1.0 / self.rate
        self.table = parameter_table(followers, gains)
        bound = table_leader_speed_bound(self.table)
        noise_ = np.concatenate([[0.0], _per_follower("noise", noise, n)])
        ticks = np.rint(_per_follower("delay", delay, n) * self.rate).astype(np.int64)
        self.delay_ticks = np.concatenate([[0], ticks])
        self._sensing = (noise_, self.delay_ticks, float(dropout), int(seed))
        lost = (LOST_TARGET_MODES[on_lost_target], float(lost_timeout))
        self._control = (1, self.period, bound, *lost)
        self.tick = 0
        self._hist: np.ndarray | None = None
        self._budget: tuple | None = None
        self._advance = bank_tick
        n_agents = n + 1
        self.avoidance = avoidance
        self._avoid = filter_arrays(avoidance, bound, n_agents)
        self.target = np.full(n_agents, NO_TARGET, dtype=np.int64)
        self.t_select = np.full(n_agents, np.nan)
        self.u_prime = np.zeros(n_agents)
        self.lost_since = np.full(n_agents, np.inf)
        self.lost_time = np.zeros(n_agents)
        self._cmd = np.zeros((n_agents, 3))
        self._max_cmd = (np.zeros(n_agents), np.zeros(n_agents))
        self._state = (
            self.target, self.t_select, self.u_prime, np.zeros(n_agents, dtype=np.bool_),
            np.ones(n_agents, dtype=np.bool_), np.zeros((n_agents, 3)), np.zeros((n_agents, 3)),
            self.lost_since, self.lost_time, *self._max_cmd,
        )  # fmt: skip
        self._best = (
            np.full(n_agents, NO_TARGET, dtype=np.int64),
            np.full(n_agents, np.inf),
            np.zeros(n_agents, dtype=np.uint64),
            np.zeros(n_agents, dtype=np.int64),
            np.zeros(1, dtype=np.int64),
        )

    @classmethod
    def from_scenario(cls, scenario: Scenario, rate: float | None = None) -> FollowerBank:
        """The bank of ``scenario``'s followers, with its gains, seed, ``[sensing]`` model,
        lost-target behaviour and ``[avoidance]`` (with its obstacles), at ``rate`` (Hz;
        default its ``[control] rate``, or 1 / dt)."""
        imp = scenario.imperfections
        n = scenario.n
        period = None
        if rate is None:
            period = imp.tick_steps(scenario.dt) * scenario.dt
            rate = 1.0 / period
        return cls(
            scenario.followers,
            rate,
            gains=scenario.gains,
            seed=scenario.seed,
            noise=imp.follower_values("sensing_noise", imp.noise, n),
            delay=imp.follower_values("sensing_delay", imp.delay, n),
            dropout=imp.dropout,
            on_lost_target=imp.on_lost_target,
            lost_timeout=imp.lost_timeout,
            avoidance=scenario.avoidance,
            _period=period,
        )

    @property
    def n(self) -> int:
        """Number of followers."""
        return len(self.followers)

    @property
    def time(self) -> float:
        """Time (s) of the next tick, the first at 0."""
        return self.tick * self.period

    @property
    def lost(self) -> np.ndarray:
        """Per follower (shape (n,)): whether it did not sense its target at the last tick."""
        return np.isfinite(self.lost_since[1:])

    @property
    def filter_active(self) -> np.ndarray:
        """Per follower (shape (n,)): whether the safety filter changed its command at the last
        tick (never without ``avoidance``)."""
        return self._avoid[5][1:, ACTIVE].copy()

    @property
    def filter_monitors(self) -> tuple[np.ndarray, np.ndarray]:
        """The safety filter's monitors per agent (row 0 the leader), the bank's own arrays,
        updated at every tick: columns :data:`swarmnav.engine.avoidance.FOLLOWER_COLUMNS`
        (seconds the filter acted, its largest change, m/s, and when first, s) and the flags
        :data:`~swarmnav.engine.avoidance.FLAG_COLUMNS`."""
        return self._avoid[4], self._avoid[5]

    @property
    def max_command_speed_ratio(self) -> np.ndarray:
        """Per agent (row 0 the leader): the largest command speed over the leader bound."""
        return np.sqrt(self._max_cmd[0])

    @property
    def max_command_accel_ratio(self) -> np.ndarray:
        """Per agent: the largest change of command over a tick, over ``max_accel * period``."""
        return np.sqrt(self._max_cmd[1])

    def _start(self, pos: np.ndarray) -> None:
        """The rings of past positions and path lengths, from the first positions."""
        ring = int(self.delay_ticks.max()) + 2
        n_agents = self.n + 1
        self._hist = np.repeat(pos[None], ring, axis=0)
        delays = self.delay_ticks[1:]
        self._budget = (
            np.zeros((ring, n_agents)), np.zeros(ring),
            (np.zeros(n_agents), np.zeros(n_agents)), np.zeros(n_agents),
            int(delays.min()), int(delays.max()),
        )  # fmt: skip

    def step(self, positions: ArrayLike) -> np.ndarray:
        """The followers' velocity commands (m/s, shape (n, 3)) at the next tick, from every
        agent's position ``positions`` (m, shape (n + 1, 3), row 0 the leader)."""
        pos = np.asarray(positions, dtype=float)
        if pos.shape != (self.n + 1, 3):
            raise ValueError(
                f"positions must have shape ({self.n + 1}, 3): the leader, then "
                f"followers 1..{self.n} (got {pos.shape})"
            )
        if not np.isfinite(pos).all():
            row = int(np.flatnonzero(~np.isfinite(pos).all(axis=1))[0])
            raise ValueError(f"positions of agent {row} must be finite (got {pos[row]})")
        pos = np.ascontiguousarray(pos)
        if self._hist is None:
            self._start(pos)
        self._advance(
            self.table, self._sensing, self._control, self._hist, self.tick, pos, self._state,
            self._cmd, self._best, self._budget, self._avoid,
        )  # fmt: skip
        self.tick += 1
        return self._cmd[1:].copy()
