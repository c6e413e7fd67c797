"""swarmnav: decentralized navigation of heterogeneous robot swarms in 3D.

A single leader steers followers that each have their own sensing radius, maximum speed and
maximum acceleration; every follower uses only what it senses, and the swarm provably stays
leader semi-connected within every robot's limits wherever the paper's theorems hold
(docs/method.md says where they do not).
"""

from .util.version import __version__

_LAZY = {
    "simulate": ("engine.driver", "simulate"),
    "FollowerBank": ("engine.bank", "FollowerBank"),
    "FollowerController": ("method.controller", "FollowerController"),
    "control_law": ("method.law", "control_law"),
    "LeaderPath": ("method.leader", "LeaderPath"),
    "from_segments": ("method.leader", "from_segments"),
    "from_waypoints": ("method.leader", "from_waypoints"),
    "Follower": ("method.parameters", "Follower"),
    "Gains": ("method.parameters", "Gains"),
    "leader_speed_bound": ("method.parameters", "leader_speed_bound"),
    "assumption1_problems": ("method.placement", "assumption1_problems"),
    "check_placement": ("method.placement", "check_placement"),
    "generate_placement": ("method.placement", "generate_placement"),
    "SimulationResult": ("results.result", "SimulationResult"),
    "load_run": ("results.run_files", "load_run"),
    "save_run": ("results.run_files", "save_run"),
    "random_followers": ("scenario.random_swarm", "random_followers"),
    "Scenario": ("scenario.scenario", "Scenario"),
    "builtin_names": ("scenario.scenario", "builtin_names"),
    "load_scenario": ("scenario.scenario", "load_scenario"),
    "parse_scenario": ("scenario.scenario", "parse_scenario"),
    "ParameterError": ("util.errors", "ParameterError"),
    "PlacementError": ("util.errors", "PlacementError"),
    "RunError": ("util.errors", "RunError"),
    "ScenarioError": ("util.errors", "ScenarioError"),
    "SwarmnavError": ("util.errors", "SwarmnavError"),
    "load_sweep": ("studies.store", "load_sweep"),
    "run_sweep": ("studies.runner", "run_sweep"),
    "load_sweep_file": ("studies.sweep", "load_sweep_file"),
}
"""Every public name, imported on first use so that ``import swarmnav`` (and the command
line's start-up, which must answer Ctrl-C at once) stays light."""


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


def __getattr__(name: str):
    """A public name from :data:`_LAZY`, imported on first use."""
    if name in _LAZY:
        import importlib

        module, attribute = _LAZY[name]
        value = getattr(importlib.import_module(f".{module}", __name__), attribute)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'swarmnav' has no attribute {name!r}")


__all__ = [
    "Follower",
    "FollowerBank",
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
