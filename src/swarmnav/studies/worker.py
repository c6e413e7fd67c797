"""What a worker does: run a batch of sweep runs and return one small row dict per run.

A run that fails (a bad point, a numerical error, any exception) gives a row with
``status = "failed"`` and its one-line ``error``; it never stops the batch. Rows carry only
scalars, so nothing large travels back to the process that writes the results.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import threading
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np

from ..engine.driver import simulate
from ..results.result import SimulationResult
from ..scenario.scenario import Scenario
from ..util.errors import SwarmnavError
from .backend import INTEGRATOR, check_scenario
from .rows import flight_row, result_row
from .sweep import RunSeeds, RunSpec, Sweep

DONE, FAILED = "done", "failed"
_WATCH_SECONDS = 1.0
_HAS_PROC = Path("/proc/self/stat").exists()


def run_batch(sweep: Sweep, runs: list[RunSpec]) -> list[dict[str, Any]]:
    """The rows of ``runs``, in order."""
    cache = _PointCache(sweep)
    return [run_one(sweep, run, cache) for run in runs]


class _PointCache:
    """The last point's validated scenario, when repeats differ only in the seed.

    Without generators or [random] draws, the repeats of a point share one scenario but for
    ``simulation.seed``; unless the placement is generated from that seed, the validated
    scenario is reused with the next seed instead of being built and validated again.
    """

    def __init__(self, sweep: Sweep) -> None:
        spec = sweep.spec
        self.enabled = spec.swarm is None and spec.leader_path is None and not spec.random
        self.run_seed = "simulation.seed" not in {**spec.fixed, **spec.axes}
        self.point: int | None = None
        self.scenario: Scenario | None = None

    def scenario_for(self, sweep: Sweep, run: RunSpec, seeds: RunSeeds) -> Scenario:
        if self.enabled and run.point == self.point and self.scenario is not None:
            seed = seeds.simulation if self.run_seed else self.scenario.seed
            return self.scenario.with_changes(seed=seed)
        scenario = sweep.scenario(run, seeds, {})
        reusable = self.enabled and not scenario.placement_generated
        self.point, self.scenario = (run.point, scenario) if reusable else (None, None)
        return scenario


def run_one(sweep: Sweep, run: RunSpec, cache: _PointCache | None = None) -> dict[str, Any]:
    """Build, run (on the sweep's backend) and report one run; see
    :mod:`swarmnav.studies.rows` for the figures.

    The row also holds ``run_id``, ``point``, ``repeat``, ``seed`` (the simulation seed), the
    run's parameters by path, ``status``, ``error``, ``run_time_s`` (s, build + simulate +
    figures) and ``worker`` (host:pid).
    """
    started = time.perf_counter()
    seeds = sweep.seeds(run)
    row: dict[str, Any] = {
        "run_id": run.run_id,
        "point": run.point,
        "repeat": run.repeat,
        "seed": seeds.simulation,
    }
    try:
        row.update(run.params)
        drawn = sweep.draws(run)
        row.update(drawn)
        if cache is not None and not drawn:
            scenario = cache.scenario_for(sweep, run, seeds)
        else:
            scenario = sweep.scenario(run, seeds, drawn)
        row["seed"] = scenario.seed
        result, backend_columns = execute(scenario, sweep.backend)
        row.update(result_row(result))
        row.update(backend_columns)
        row["status"], row["error"] = _status(result.positions)
    except Exception as error:  # a failed run is recorded, whatever failed
        row["status"], row["error"] = FAILED, _message(error)
    row["run_time_s"] = time.perf_counter() - started
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


def execute(scenario: Scenario, backend: str) -> tuple[SimulationResult, dict[str, Any]]:
    """Run ``scenario`` on ``backend``: the result and the row's backend columns (none for
    the integrator, :func:`~.rows.flight_row` for a flight)."""
    if backend == INTEGRATOR:
        return simulate(scenario), {}
    from ..flight.fly import flight_rate, fly

    check_scenario(scenario, backend, scenario.source)
    flight = fly(scenario, flight_rate(scenario))
    return flight.result, flight_row(flight)


def _status(positions: np.ndarray) -> tuple[str, str | None]:
    finite = np.isfinite(positions).all(axis=(1, 2))
    if finite.all():
        return DONE, None
    return FAILED, f"numerical error: non-finite positions from frame {int(np.argmin(finite))}"


def _message(error: BaseException) -> str:
    text = str(error) if isinstance(error, SwarmnavError) else f"{type(error).__name__}: {error}"
    return " ".join(text.split()) or type(error).__name__


def init_worker(parent: int, workers: int, private_fds: list[int]) -> None:
    """Process-pool initializer: leave Ctrl-C to the parent (which stops the pool) and
    SIGTERM to its default, close the parent's ``private_fds`` (its lock on the results
    folder), share the cores with the other ``workers`` (Numba threads, for large swarms),
    and exit once the parent is gone, so a killed sweep leaves no worker behind."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    for fd in private_fds:
        with contextlib.suppress(OSError):
            os.close(fd)
    numba.set_num_threads(max(1, min(numba.config.NUMBA_NUM_THREADS, cores() // workers)))
    identity = _identity(parent)
    watch = threading.Thread(target=_watch, args=(parent, identity), daemon=True)
    watch.start()


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _watch(parent: int, identity: str | None) -> None:
    while True:
        time.sleep(_WATCH_SECONDS)
        if _identity(parent) != identity:
            os._exit(3)


def _identity(pid: int) -> str | None:
    """The start time of a live process (None once it has exited, zombies included).

    Workers fork from a fork server, not from the sweep, and a killed sweep may stay a zombie
    until reaped, so neither the parent pid nor ``kill(pid, 0)`` tells that it died.
    """
    if not _HAS_PROC:
        return _exists(pid)
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return None if fields[0] in ("Z", "X") else fields[19]


def _exists(pid: int) -> str | None:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        pass
    return "alive"


def is_failed(row: dict[str, Any]) -> bool:
    """Whether a row records a failed run."""
    return row.get("status") != DONE
