"""swarmnav: decentralized navigation of heterogeneous robot swarms in 3D.

A single leader steers followers that each have their own sensing radius, maximum speed and
maximum acceleration; every follower uses only what it senses, and the swarm provably stays
leader semi-connected within every robot's limits.
"""

__version__ = "0.1.0"

from .controller import FollowerController
from .engine import simulate
from .errors import ParameterError, PlacementError, RunError, ScenarioError, SwarmnavError
from .law import control_law
from .leader import LeaderPath, from_segments, from_waypoints
from .model import Follower, Gains, leader_speed_bound
from .placement import assumption1_problems, check_placement, generate_placement
from .result import SimulationResult
from .runio import load_run, save_run
from .scenario import Scenario, builtin_names, load_scenario, parse_scenario
from .swarms import random_followers

_LAZY = {
    "load_sweep": ("sweepstore", "load_sweep"),
    "run_sweep": ("sweeprun", "run_sweep"),
    "load_sweep_file": ("sweep", "load_sweep_file"),
}


def __getattr__(name: str):
    """Sweep functions, imported on first use so that ``import swarmnav`` stays light."""
    if name in _LAZY:
        import importlib

        module, attribute = _LAZY[name]
        return getattr(importlib.import_module(f".{module}", __name__), attribute)
    raise AttributeError(f"module 'swarmnav' has no attribute {name!r}")


__all__ = [
    "Follower",
    "FollowerController",
    "Gains",
    "LeaderPath",
    "ParameterError",
    "PlacementError",
    "RunError",
    "Scenario",
    "ScenarioError",
    "SimulationResult",
    "SwarmnavError",
    "__version__",
    "assumption1_problems",
    "builtin_names",
    "check_placement",
    "control_law",
    "from_segments",
    "from_waypoints",
    "generate_placement",
    "leader_speed_bound",
    "load_run",
    "load_scenario",
    "load_sweep",
    "load_sweep_file",
    "parse_scenario",
    "random_followers",
    "run_sweep",
    "save_run",
    "simulate",
]
