"""swarmnav: decentralized navigation of heterogeneous robot swarms in 3D.

A single leader steers followers that each have their own sensing radius, maximum speed and
maximum acceleration; every follower uses only what it senses, and the swarm provably stays
leader semi-connected within every robot's limits wherever the paper's theorems hold
(docs/method.md says where they do not).
"""

from .engine.driver import simulate
from .method.controller import FollowerController
from .method.law import control_law
from .method.leader import LeaderPath, from_segments, from_waypoints
from .method.parameters import Follower, Gains, leader_speed_bound
from .method.placement import assumption1_problems, check_placement, generate_placement
from .results.result import SimulationResult
from .results.run_files import load_run, save_run
from .scenario.random_swarm import random_followers
from .scenario.scenario import Scenario, builtin_names, load_scenario, parse_scenario
from .util.errors import ParameterError, PlacementError, RunError, ScenarioError, SwarmnavError
from .util.version import __version__

_LAZY = {
    "load_sweep": ("studies.store", "load_sweep"),
    "run_sweep": ("studies.runner", "run_sweep"),
    "load_sweep_file": ("studies.sweep", "load_sweep_file"),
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
