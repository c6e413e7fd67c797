"""Running a sweep: every run not yet recorded, in batches, on local processes or Dask.

One worker runs in this process; more run in a process pool (forked from this process where
that is safe, see :func:`start_method`, so they start in milliseconds); with a
scheduler address (or a ``distributed.Client``) the batches go to a Dask cluster. Batches are
sized to take about :data:`TARGET_BATCH_SECONDS` each once run times are known, and at most
two per worker are in flight, so an interruption loses little. Each finished batch is
written at once as a new part of the results folder (see :mod:`swarmnav.studies.store`).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba

from ..flight.quadrotors import check_flight
from ..util.errors import SweepError
from .backend import INTEGRATOR, worker_problem
from .store import SweepStore, manifest_of
from .sweep import RunSpec, Sweep, load_sweep_file
from .worker import FAILED, cores, init_worker, is_failed, run_batch

TARGET_BATCH_SECONDS = 1.0
MAX_BATCH = 64


@dataclass
class SweepProgress:
    """Where a sweep stands: ``total`` runs, ``skipped`` (recorded before this call),
    ``done`` (recorded by this call, ``failed`` ones included), ``run_seconds`` (s, summed
    run times of this call) and ``started`` (``time.perf_counter()`` at the start)."""

    total: int
    skipped: int
    done: int = 0
    failed: int = 0
    run_seconds: float = 0.0
    started: float = field(default_factory=time.perf_counter)

    @property
    def remaining(self) -> int:
        """Runs not recorded yet."""
        return self.total - self.skipped - self.done

    @property
    def wall_seconds(self) -> float:
        """Seconds since the start of this call."""
        return time.perf_counter() - self.started

    def add(self, rows: list[dict[str, Any]]) -> None:
        self.done += len(rows)
        self.failed += sum(is_failed(r) for r in rows)
        self.run_seconds += sum(r.get("run_time_s", 0.0) for r in rows)


ProgressCallback = Callable[[SweepProgress], None]

MAX_RUNS = 1_000_000
"""Most runs a sweep may have unless the caller raises the limit."""


def run_sweep(
    sweep: Sweep | str | Path,
    out: str | Path,
    workers: int | None = None,
    scheduler: Any = None,
    batch: int | None = None,
    retry_failed: bool = False,
    progress: ProgressCallback | None = None,
    max_runs: int | None = MAX_RUNS,
) -> SweepProgress:
    """Run every run of ``sweep`` (a :class:`Sweep` or a sweep file) not yet in ``out``.

    Before anything is written: the number of runs is checked against ``max_runs`` (None:
    no limit), every value of the sweep against the scenario rules and its backend
    (:meth:`Sweep.check_values`), the scheduler is reached, and on a backend that flies,
    this process (for local workers) or every Dask worker is checked to be able to.

    ``workers``: local processes (default: every core; 1 runs in this process).
    ``scheduler``: a Dask scheduler address or ``distributed.Client`` (``workers`` is then
    ignored). ``batch``: runs per task (default: sized from the run times). With
    ``retry_failed`` the failed runs are run again. ``progress`` is called after each batch.
    When every run is recorded the parts are merged into one.
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep_file(sweep)
    total = sweep.spec.points * sweep.spec.repeats
    if max_runs is not None and total > max_runs:
        raise SweepError(
            sweep.spec.source,
            f"{total} runs ({sweep.spec.points} points x {sweep.spec.repeats} repeats) is more "
            f"than the limit of {max_runs} (raise it with --max-runs)",
        )
    sweep.check_values()
    if sweep.backend != INTEGRATOR and scheduler is None:
        check_flight()  # here, before the local workers start from this process
    cluster = _DaskPool(scheduler) if scheduler is not None else None  # reached before writing
    if cluster is not None and sweep.backend != INTEGRATOR:
        cluster.check_can_fly(scheduler)
    with SweepStore(out, manifest_of(sweep)) as store:
        recorded = store.done_ids(retry_failed)
        todo = [run for run in sweep.runs() if run.run_id not in recorded]
        state = SweepProgress(total=total, skipped=0)
        state.skipped = state.total - len(todo)
        pool = (cluster or _pool(workers, None, [store.lock_fd])) if todo else _SerialPool()
        if cluster is not None and pool is not cluster:
            cluster.close()
        try:
            if progress is not None:  # after the workers have forked: no display thread yet
                progress(state)
            _drive(pool, sweep, todo, store, state, batch, progress)
        except Exception:
            pool.abort()
            raise
        finally:
            pool.close()
        if state.remaining == 0:
            store.compact()
    return state


def _drive(
    pool: Any,
    sweep: Sweep,
    todo: list[RunSpec],
    store: SweepStore,
    state: SweepProgress,
    batch: int | None,
    progress: ProgressCallback | None,
) -> None:
    pending = deque(todo)
    in_flight: dict[Any, list[RunSpec]] = {}

    def record(future: Any) -> None:
        rows = _rows(pool, future, sweep, in_flight.pop(future))
        store.append(rows)
        state.add(rows)
        if progress is not None:
            progress(state)

    try:
        while pending or in_flight:
            while pending and len(in_flight) < pool.slots:
                size = batch or batch_size(state, len(pending), pool.slots)
                runs = [pending.popleft() for _ in range(min(size, len(pending)))]
                in_flight[pool.submit(sweep, runs)] = runs
            for future in pool.finished(list(in_flight)):
                record(future)
    except KeyboardInterrupt:
        _drain(pool, in_flight, record)
        raise


def _drain(pool: Any, in_flight: dict[Any, list[RunSpec]], record: Callable) -> None:
    """After a first interrupt: cancel what has not started, record what is running (a
    second interrupt drops it)."""
    for future in list(in_flight):
        if pool.cancel(future):
            in_flight.pop(future)
    try:
        while in_flight:
            for future in pool.finished(list(in_flight)):
                record(future)
    except KeyboardInterrupt:
        pool.abort()
        raise


def batch_size(state: SweepProgress, pending: int, slots: int) -> int:
    """Runs in the next task: one until a run time is known, then about
    :data:`TARGET_BATCH_SECONDS` of work, no more than a fair share of what is left."""
    if state.done == 0:
        return 1
    per_run = max(state.run_seconds / state.done, 1e-6)
    size = int(TARGET_BATCH_SECONDS / per_run)
    return max(1, min(size, MAX_BATCH, math.ceil(pending / slots)))


def _rows(pool: Any, future: Any, sweep: Sweep, runs: list[RunSpec]) -> list[dict[str, Any]]:
    try:
        return future.result()
    except Exception as error:  # the worker died or the cluster lost the task
        pool.recover()
        message = f"worker lost ({type(error).__name__}: {error})"
        return [_lost_row(sweep, run, message) for run in runs]


def _lost_row(sweep: Sweep, run: RunSpec, message: str) -> dict[str, Any]:
    seed = sweep.seeds(run).simulation
    row = {"run_id": run.run_id, "point": run.point, "repeat": run.repeat, "seed": seed}
    return {**row, **run.params, "status": FAILED, "error": " ".join(message.split())}


def _pool(workers: int | None, scheduler: Any, private_fds: list[int]) -> Any:
    if scheduler is not None:
        return _DaskPool(scheduler)
    count = workers or cores()
    if count < 1:
        raise SweepError("--workers", f"must be at least 1 (got {count})")
    return _SerialPool() if count == 1 else _ProcessPool(count, private_fds)


def start_method() -> str:
    """``fork`` where it is safe (this process runs no other thread, Python's, Numba's or
    JAX's, which a flight in this process starts): workers then start in milliseconds with
    everything imported; else ``forkserver`` (workers fork from a server that has imported
    swarmnav), or ``spawn`` where neither exists."""
    methods = multiprocessing.get_all_start_methods()
    alone = threading.active_count() == 1 and not _numba_threads() and "jax" not in sys.modules
    if "fork" in methods and alone:
        return "fork"
    return "forkserver" if "forkserver" in methods else "spawn"


def _numba_threads() -> bool:
    try:
        numba.threading_layer()
    except ValueError:  # never started
        return False
    return True


class _SerialPool:
    """Runs each batch in this process, when it is submitted."""

    slots = 1

    def submit(self, sweep: Sweep, runs: list[RunSpec]) -> Future:
        future: Future = Future()
        future.set_result(run_batch(sweep, runs))
        return future

    def finished(self, futures: Iterable[Future]) -> list[Future]:
        return list(futures)

    def cancel(self, future: Future) -> bool:
        return False

    def recover(self) -> None:
        pass

    def abort(self) -> None:
        pass

    def close(self) -> None:
        pass


class _ProcessPool:
    """A pool of ``workers`` local processes."""

    def __init__(self, workers: int, private_fds: list[int]) -> None:
        self.workers = workers
        self.slots = 2 * workers
        self.private_fds = private_fds
        self.executor = self._start()

    def _start(self) -> ProcessPoolExecutor:
        method = start_method()
        context = multiprocessing.get_context(method)
        if method == "forkserver":
            context.set_forkserver_preload(["swarmnav.studies.worker"])
        inherited = self.private_fds if method == "fork" else []
        executor = ProcessPoolExecutor(
            self.workers,
            mp_context=context,
            initializer=init_worker,
            initargs=(os.getpid(), self.workers, inherited),
        )
        executor.submit(int).result()  # start the workers now (all of them, with fork)
        return executor

    def submit(self, sweep: Sweep, runs: list[RunSpec]) -> Future:
        try:
            return self.executor.submit(run_batch, sweep, runs)
        except BrokenProcessPool:
            self.recover()
            return self.executor.submit(run_batch, sweep, runs)

    def finished(self, futures: Iterable[Future]) -> set[Future]:
        return wait(futures, return_when=FIRST_COMPLETED).done

    def cancel(self, future: Future) -> bool:
        """Cancel a batch that has not started (True), or leave a running one (False)."""
        return future.cancel()

    def recover(self) -> None:
        """Replace the pool if a worker died (its batches are recorded as failed)."""
        if getattr(self.executor, "_broken", False):
            self.executor.shutdown(wait=False, cancel_futures=True)
            self.executor = self._start()

    def abort(self) -> None:
        """Stop now: the runs in flight are lost (they will run again on resume)."""
        for process in list(getattr(self.executor, "_processes", {}).values()):
            process.terminate()
        self.executor.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        self.executor.shutdown(wait=True, cancel_futures=True)


class _DaskPool:
    """Batches on a Dask distributed cluster (the sweep is sent to every worker once)."""

    def __init__(self, scheduler: Any) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise SweepError(
                "--scheduler", "needs dask.distributed: pip install 'swarmnav[cluster]'"
            ) from None
        self.owned = not isinstance(scheduler, Client)
        try:
            self.client = Client(scheduler, timeout=30) if self.owned else scheduler
        except (OSError, TimeoutError) as error:
            raise SweepError(f"--scheduler {scheduler}", f"cannot connect ({error})") from None
        self.slots = max(2, 2 * sum(self.client.nthreads().values()))
        self._sweep: Any = None
        self._futures: list[Any] = []

    def check_can_fly(self, scheduler: Any) -> None:
        """Every worker can fly (:func:`~.backend.worker_problem`), else SweepError."""
        problems = self.client.run(worker_problem)
        for address, problem in sorted(problems.items()):
            if problem is not None:
                hint = "start the workers with SCIPY_ARRAY_API=1 and swarmnav[flight]"
                where = f"--scheduler {scheduler}: worker {address}"
                self.close()
                raise SweepError(where, f"cannot fly: {problem} ({hint})")

    def submit(self, sweep: Sweep, runs: list[RunSpec]) -> Any:
        if self._sweep is None:
            self._sweep = self.client.scatter(sweep, broadcast=True)
        future = self.client.submit(run_batch, self._sweep, runs, pure=False)
        self._futures.append(future)
        return future

    def finished(self, futures: Iterable[Any]) -> set[Any]:
        from distributed import wait as dask_wait

        done = dask_wait(list(futures), return_when="FIRST_COMPLETED").done
        self._futures = [f for f in self._futures if not f.done()]
        return done

    def cancel(self, future: Any) -> bool:
        self.client.cancel([future])
        return True

    def recover(self) -> None:
        pass

    def abort(self) -> None:
        self.client.cancel([f for f in self._futures if not f.done()])
        self.close()

    def close(self) -> None:
        self._futures.clear()
        if self.owned:
            self.client.close()
