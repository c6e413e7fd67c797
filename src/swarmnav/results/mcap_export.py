"""A run as an MCAP file with Foxglove schemas, to open in Foxglove (the robotics log viewer).

One message per topic per recorded frame, logged at the frame's time ``t`` (ns from 0):

=========================  ====================  =============================================
topic                      schema                what it holds
=========================  ====================  =============================================
``/swarm/scene``           ``foxglove.SceneUpdate``  entity ``agents``: one sphere per agent
                                                 (leader black, resting followers grey,
                                                 following green, within 5 % of a bound
                                                 orange, beyond a bound red); entity
                                                 ``target_links``: a line from each follower to
                                                 its target (frame ``world``, m)
``/followers/indicators``  JSON ``swarmnav.FollowerIndicators``  per follower (list index
                                                 ``number - 1``): ``number``, ``target`` (-1
                                                 none), ``distance`` r [m],
                                                 ``distance_ratio`` r/rho,
                                                 ``speed_ratio`` |u|/U_leader, ``accel_ratio``
                                                 |du/dt|/A, ``theta`` [rad]; NaN is null
``/swarm/metrics``         JSON ``swarmnav.SwarmMetrics``  ``selected`` (followers with a target)
                                                 and, when the run has them, the swarm metrics
                                                 of :mod:`swarmnav.frames.metrics`
=========================  ====================  =============================================

The encoder is the ``foxglove-sdk`` package's; read the file with the ``mcap`` package.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..frames.metrics import METRIC_NAMES, targets_at
from ..method.parameters import MIN
from ..util.atomic import atomic_path

if TYPE_CHECKING:  # annotations only
    from .result import SimulationResult

SCENE_TOPIC, INDICATORS_TOPIC, METRICS_TOPIC = (
    "/swarm/scene",
    "/followers/indicators",
    "/swarm/metrics",
)
FRAME_ID = "world"
NEAR_BOUND = 0.95
"""A follower whose r/rho, |u|/U_leader or |du/dt|/A is at least this is drawn orange."""

STATUS_COLORS = {
    "leader": (0.0, 0.0, 0.0),
    "resting": (0.6, 0.6, 0.6),
    "following": (0.17, 0.63, 0.17),
    "near_bound": (1.0, 0.5, 0.05),
    "beyond_bound": (0.84, 0.15, 0.16),
}
_INDICATORS = ("distance", "distance_ratio", "speed_ratio", "accel_ratio", "theta")


def nanoseconds(t: float) -> int:
    """Time ``t`` (s) as the MCAP log time: whole nanoseconds from 0."""
    return round(t * 1e9)


def export_mcap(result: SimulationResult, path: str | os.PathLike[str]) -> Path:
    """Write ``result`` to ``path`` as MCAP (see the module's table of topics); written to a
    temporary name and renamed onto ``path`` when complete."""
    import foxglove
    from foxglove.channels import SceneUpdateChannel

    path = Path(path)
    context = foxglove.Context()
    with atomic_path(path) as temporary:
        temporary.unlink(missing_ok=True)
        with foxglove.open_mcap(temporary, context=context):
            scene = SceneUpdateChannel(SCENE_TOPIC, context=context)
            indicators = foxglove.Channel(
                INDICATORS_TOPIC, schema=_schema("FollowerIndicators"), context=context
            )
            metrics = foxglove.Channel(
                METRICS_TOPIC, schema=_schema("SwarmMetrics"), context=context
            )
            sizes = _sphere_sizes(result)
            for frame, t in enumerate(result.times):
                held = targets_at(t, result.targets, result.t_select)
                when = nanoseconds(t)
                scene.log(_scene(result, frame, held, sizes), log_time=when)
                indicators.log(_indicators(result, frame, held), log_time=when)
                metrics.log(_metrics(result, frame, held), log_time=when)
    return path


def _schema(name: str) -> dict[str, Any]:
    """A JSON schema titled ``swarmnav.<name>`` (Foxglove shows the title as the schema)."""
    return {"title": f"swarmnav.{name}", "type": "object"}


def _sphere_sizes(result: SimulationResult) -> np.ndarray:
    """Sphere diameters (m, (n+1,)): each follower's rho''' (its closest allowed approach to
    its target); the leader at the largest of them."""
    min_radius = result.scenario.table[:, MIN].copy()
    min_radius[0] = min_radius[1:].max()
    return min_radius


def statuses(result: SimulationResult, frame: int, held: np.ndarray) -> list[str]:
    """Each agent's status at ``frame``: a key of :data:`STATUS_COLORS`."""
    ratios = np.stack(
        [
            result.distance_ratio[frame],
            result.speed_ratio[frame],
            result.accel_peak_ratio[frame],
        ]
    )
    with np.errstate(invalid="ignore"):
        worst = np.nanmax(np.where(np.isnan(ratios), -np.inf, ratios), axis=0)
    names = ["leader"]
    for i in range(1, len(held)):
        if held[i] < 0:
            names.append("resting")
        elif worst[i] > 1.0:
            names.append("beyond_bound")
        elif worst[i] >= NEAR_BOUND:
            names.append("near_bound")
        else:
            names.append("following")
    return names


def _scene(result: SimulationResult, frame: int, held: np.ndarray, sizes: np.ndarray) -> Any:
    from foxglove.messages import (
        Color,
        LinePrimitive,
        LinePrimitiveLineType,
        Point3,
        Pose,
        Quaternion,
        SceneEntity,
        SceneUpdate,
        SpherePrimitive,
        Timestamp,
        Vector3,
    )

    pos = result.positions[frame]
    t = result.times[frame]
    stamp = Timestamp(int(t), round((t - int(t)) * 1e9) % 1_000_000_000)
    upright = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    colors = {key: Color(r=r, g=g, b=b, a=1.0) for key, (r, g, b) in STATUS_COLORS.items()}
    spheres = [
        SpherePrimitive(
            pose=Pose(position=Vector3(x=p[0], y=p[1], z=p[2]), orientation=upright),
            size=Vector3(x=d, y=d, z=d),
            color=colors[status],
        )
        for p, d, status in zip(
            pos.tolist(), sizes.tolist(), statuses(result, frame, held), strict=True
        )
    ]
    followers = [i for i in range(1, len(held)) if held[i] >= 0]
    points = [Point3(x=v[0], y=v[1], z=v[2]) for i in followers for v in (pos[i], pos[held[i]])]
    links = LinePrimitive(
        type=LinePrimitiveLineType.LineList,
        pose=Pose(position=Vector3(x=0.0, y=0.0, z=0.0), orientation=upright),
        thickness=1.5,
        scale_invariant=True,
        points=points,
        color=Color(r=0.45, g=0.45, b=0.45, a=0.8),
    )
    common = {"timestamp": stamp, "frame_id": FRAME_ID}
    return SceneUpdate(
        entities=[
            SceneEntity(id="agents", spheres=spheres, **common),
            SceneEntity(id="target_links", lines=[links], **common),
        ]
    )


def _indicators(result: SimulationResult, frame: int, held: np.ndarray) -> dict[str, Any]:
    values = {
        "distance": result.distances[frame],
        "distance_ratio": result.distance_ratio[frame],
        "speed_ratio": result.speed_ratio[frame],
        "accel_ratio": result.accel_peak_ratio[frame],
        "theta": result.theta[frame],
    }
    columns = {name: [_finite(v) for v in values[name][1:].tolist()] for name in _INDICATORS}
    targets = held[1:].tolist()
    followers = [
        {
            "number": i + 1,
            "target": targets[i],
            **{name: columns[name][i] for name in _INDICATORS},
        }
        for i in range(len(targets))
    ]
    return {"time": float(result.times[frame]), "followers": followers}


def _metrics(result: SimulationResult, frame: int, held: np.ndarray) -> dict[str, Any]:
    message: dict[str, Any] = {
        "time": float(result.times[frame]),
        "selected": int((held[1:] >= 0).sum()),
    }
    for name in METRIC_NAMES:
        values = getattr(result, name)
        if values is not None:
            message[name] = _finite(float(values[frame]))
    return message


def _finite(value: float) -> float | None:
    """``value``, or None (JSON null) for NaN and infinities."""
    return value if math.isfinite(value) else None
