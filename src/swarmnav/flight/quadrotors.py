"""Simulated Crazyflie quadrotors from ``crazyflow`` (pinned: its API changed between 0.1 and
0.4), tracking velocity commands through a set-point that moves with them.

``crazyflow`` is imported only here and only when a flight starts. It refuses to load after
SciPy unless ``SCIPY_ARRAY_API=1`` was set before SciPy was imported (its dynamics call SciPy
on JAX arrays): the command line sets it before anything imports SciPy when a command flies;
a Python program that flies must set it first too (or import nothing that loads SciPy first).
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib.util
import io
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..util.errors import SwarmnavError

CRAZYFLOW_VERSION = "0.4.0"
INSTALL_HINT = "pip install 'swarmnav[flight]'"
DEFAULT_DRONE, DEFAULT_DYNAMICS = "cf21B_500", "first_principles"
DRONES = ("cf21B_500", "cf2x_L250", "cf2x_P250", "cf2x_T350", "hb_x500")
"""crazyflow 0.4's airframes (``Drone``)."""
DYNAMICS = ("first_principles", "so_rpy", "so_rpy_rotor", "so_rpy_rotor_drag")
"""crazyflow 0.4's dynamics models (``Dynamics``)."""
PHYSICS_HZ = 500
"""Rate (Hz) of the simulated physics and of the attitude loop."""
STATE_HZ = 100
"""Rate (Hz) of the onboard position/velocity controller (Mellinger)."""
MAX_LEAD = 0.5
"""Farthest (m) a drone's reference runs ahead of the drone."""
TRIM_TIME = 0.5
"""Time constant (s) of the trim that removes the onboard loop's steady position error."""
MAX_TRIM = 0.5
"""Largest trim (m)."""


@contextlib.contextmanager
def _silenced() -> Iterator[None]:
    """Nothing written to stdout or stderr gets out, from Python or from C (crazyflow and
    MuJoCo print notes on optional back-ends and model building that are not the user's)."""
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with open(os.devnull, "w") as null:
        try:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            with (
                contextlib.redirect_stdout(io.StringIO()),
                contextlib.redirect_stderr(io.StringIO()),
            ):
                yield
        finally:
            libc.fflush(None)
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


def _ignore(message: str) -> None:
    """A MuJoCo warning while crazyflow builds its model (about the model file it writes)."""


class FlightUnavailable(SwarmnavError):
    """``crazyflow`` cannot be imported (the extra is not installed, or SciPy came first)."""


def _scipy_problem() -> str | None:
    if "scipy" in sys.modules and os.environ.get("SCIPY_ARRAY_API") != "1":
        return (
            "crazyflow needs the environment variable SCIPY_ARRAY_API=1 set before SciPy is "
            "imported (set it before starting Python, or fly from the swarmnav command line)"
        )
    return None


def check_flight() -> None:
    """Raise :class:`FlightUnavailable` unless this process can fly: the pinned crazyflow is
    installed (read from its metadata, not imported: a process that has not flown stays
    free of JAX's threads, so it may still fork workers) and SciPy, if loaded, was loaded
    with ``SCIPY_ARRAY_API=1``, which is set here for a SciPy imported later."""
    problem = _scipy_problem()
    if problem is not None:
        raise FlightUnavailable(problem)
    found = _installed_version()
    if found != CRAZYFLOW_VERSION:
        raise FlightUnavailable(
            f"flying needs the optional extra swarmnav[flight] (crazyflow {CRAZYFLOW_VERSION}, "
            f"found {found}); install it with: {INSTALL_HINT}"
        )
    os.environ["SCIPY_ARRAY_API"] = "1"


def _installed_version() -> str:
    """The version of the crazyflow that ``import crazyflow`` would load, or why there is
    none: it must be the installed distribution's own (not a folder that shadows it)."""
    from importlib.metadata import PackageNotFoundError, distribution

    spec = importlib.util.find_spec("crazyflow")
    if spec is None or spec.origin is None:
        return "none importable"
    try:
        dist = distribution("crazyflow")
    except PackageNotFoundError:
        return f"{spec.origin}, from no installed distribution"
    own = Path(str(dist.locate_file("crazyflow/__init__.py"))).resolve()
    if Path(spec.origin).resolve() != own:
        return f"{spec.origin} ahead of the installed {dist.version}"
    return dist.version


def import_crazyflow() -> Any:
    """The ``crazyflow`` module, or :class:`FlightUnavailable` saying how to get it."""
    problem = _scipy_problem()
    if problem is not None:
        raise FlightUnavailable(problem)
    os.environ["SCIPY_ARRAY_API"] = "1"
    try:
        with _silenced():
            from importlib.metadata import version

            import crazyflow
    except ImportError as error:
        raise FlightUnavailable(
            f"flying needs the optional extra swarmnav[flight] (crazyflow {CRAZYFLOW_VERSION}, "
            f"not importable: {error}); install it with: {INSTALL_HINT}"
        ) from None
    found = version("crazyflow")
    if found != CRAZYFLOW_VERSION:
        raise FlightUnavailable(
            f"flying needs crazyflow {CRAZYFLOW_VERSION} (found {found}); "
            f"install it with: {INSTALL_HINT}"
        )
    return crazyflow


class Quadrotors:
    """``count`` simulated quadrotors starting at rest at ``start`` (m, shape (count, 3), in
    crazyflow's world frame: z up, the floor at z = 0).

    Each control tick, :meth:`command` takes velocity commands ``u`` (m/s, shape (count, 3))
    held for ``period`` s: each drone's position set-point moves by ``u * period`` (kept
    within :data:`MAX_LEAD` of the drone) and ``u`` is its velocity feed-forward, so the
    onboard position loop removes the drift a velocity-only loop would leave (the onboard
    controller's mass model is biased on purpose). :meth:`state` gives the true positions and
    velocities.
    """

    def __init__(self, start: np.ndarray, drone: str, dynamics: str, period: float) -> None:
        crazyflow = import_crazyflow()
        from crazyflow.control import Control

        self._jnp = __import__("jax.numpy", fromlist=["asarray"])
        count = len(start)
        import mujoco

        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(_ignore)  # else MuJoCo appends them to ./MUJOCO_LOG.TXT
        with _silenced():
            self.sim = crazyflow.Sim(
                n_worlds=1, n_drones=count, drone=drone, dynamics=dynamics,
                control=Control.state, freq=PHYSICS_HZ, state_freq=STATE_HZ,
                attitude_freq=PHYSICS_HZ, device="cpu",
            )  # fmt: skip
        mujoco.set_mju_user_warning(previous)
        states = self.sim.data.states
        pos = states.pos.at[0].set(self._jnp.asarray(start))
        self.sim.data = self.sim.data.replace(states=states.replace(pos=pos))
        self.steps_per_tick = max(1, round(PHYSICS_HZ * period))
        self.period = period
        self.reference = np.array(start, dtype=float)
        self.trim = np.zeros_like(self.reference)
        self._controls = np.zeros((1, count, 16))
        self._controls[..., 12] = 1.0  # level, heading +x (quaternion x, y, z, w)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """True positions (m) and velocities (m/s), shape (count, 3) each."""
        states = self.sim.data.states
        return np.asarray(states.pos[0], dtype=float), np.asarray(states.vel[0], dtype=float)

    def command(
        self, velocity: np.ndarray, current: np.ndarray, pinned: np.ndarray | None = None
    ) -> None:
        """Fly one control tick on ``velocity`` (m/s, shape (count, 3)) from the drones' true
        positions ``current`` (m, from :meth:`state`); ``pinned`` (m, shape (3,)) is drone 0's
        reference instead of the moving one (a drone on a known path).

        The reference moves by ``velocity * period`` (kept within :data:`MAX_LEAD` of the
        drone); the set-point is the reference plus an offset that integrates the drone's
        error from it (time constant :data:`TRIM_TIME`, at most :data:`MAX_TRIM`): the
        onboard loop's steady error (its biased mass model) is trimmed away, so a drone
        flies where an integrator of its commands would."""
        ahead = self.reference + self.period * velocity - current
        size = np.linalg.norm(ahead, axis=1, keepdims=True)
        ahead *= np.minimum(1.0, MAX_LEAD / np.maximum(size, 1e-300))
        self.reference = current + ahead
        if pinned is not None:
            self.reference[0] = pinned
        self.trim += (self.period / TRIM_TIME) * (self.reference - current)
        size = np.linalg.norm(self.trim, axis=1, keepdims=True)
        self.trim *= np.minimum(1.0, MAX_TRIM / np.maximum(size, 1e-300))
        self._controls[0, :, 0:3] = self.reference + self.trim
        self._controls[0, :, 3:6] = velocity
        self.sim.state_control(self._controls)
        self.sim.step(self.steps_per_tick)

    def hover(self, seconds: float) -> None:
        """Hold the drones at their references for ``seconds`` (the rotors spin up from rest,
        the trim settles)."""
        hold = self.reference.copy()
        for _ in range(max(1, round(seconds / self.period))):
            self.reference[:] = hold
            self.command(np.zeros_like(hold), self.state()[0])
        self.reference[:] = hold
