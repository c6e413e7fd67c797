"""What the runs of a study run on: ``integrator`` (:func:`swarmnav.simulate`, the robots as
the scenario models them; the default) or ``crazyflow`` (each run flown on simulated
quadrotors by :func:`swarmnav.flight.fly.fly`, at the run's ``control.rate`` or 50 Hz, the
leader on its path, the airframe and dynamics of :func:`flight_settings`).

A flight cannot fault a follower, model an actuation (the drone is the actuation) or step in
``simulation.dt`` (its step is the control period), so a study on ``crazyflow`` refuses
those paths (:func:`not_flown`) and scenarios (:func:`swarmnav.flight.fly.unflyable`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..flight.quadrotors import (
    DEFAULT_DRONE,
    DEFAULT_DYNAMICS,
    PHYSICS_HZ,
    FlightUnavailable,
    check_flight,
)
from ..util.errors import ParameterError, ScenarioError

if TYPE_CHECKING:
    from ..scenario.scenario import Scenario

INTEGRATOR, CRAZYFLOW = "integrator", "crazyflow"
BACKENDS = (INTEGRATOR, CRAZYFLOW)
NOT_FLOWN = {
    "avoidance": "a flight has no safety filter or separation monitors yet",
    "actuation": "a flight's actuation is the quadrotor itself",
    "faults": "a flight does not model [[faults]]",
    "simulation.dt": "a flight steps in its control period, 1 / control.rate",
}
"""Paths (and the tables below them) a study on ``crazyflow`` may not set, and why."""


def check_backend(name: str) -> str:
    """``name`` if it is one of :data:`BACKENDS`, else :class:`ParameterError`."""
    if name not in BACKENDS:
        rule = f"must be one of {', '.join(BACKENDS)} (got {name!r})"
        raise ParameterError("--backend", rule)
    return name


def not_flown(path: str) -> str | None:
    """Why a study on ``crazyflow`` may not set the dotted ``path``, or None."""
    for prefix, rule in NOT_FLOWN.items():
        if path == prefix or path.startswith(prefix + "."):
            return f"{rule}; not for --backend {CRAZYFLOW} (use --backend {INTEGRATOR})"
    return None


def flight_settings(backend: str) -> dict[str, Any] | None:
    """How the runs of ``backend`` are flown (None for the integrator)."""
    if backend == INTEGRATOR:
        return None
    return {
        "drone": DEFAULT_DRONE,
        "dynamics": DEFAULT_DYNAMICS,
        "physics_hz": PHYSICS_HZ,
        "control_rate": "the run's control.rate (50 Hz where it sets none)",
        "leader": "path",
    }


def check_scenario(scenario: Scenario, backend: str, source: str) -> None:
    """:class:`ScenarioError` (in ``source``) when ``backend`` cannot run ``scenario``."""
    from ..flight.fly import unflyable

    problem = unflyable(scenario) if backend == CRAZYFLOW else None
    if problem is not None:
        field, rule = problem
        raise ScenarioError(source, field, f"{rule}; not for --backend {CRAZYFLOW}")


def worker_problem() -> str | None:
    """Why this process (a Dask worker, say) cannot fly, or None (it then can)."""
    try:
        check_flight()
    except FlightUnavailable as error:
        return str(error)
    return None
