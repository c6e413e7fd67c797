"""The interactive viewer: one self-contained, offline HTML page of a run (Plotly, inlined).

:func:`write_viewer` writes ``viewer.html``: the leader and the followers in 3D with play/pause,
a time slider and speed control, trails, the target-tree links at the current time, the
spheres ``rho`` (``sensing_radius``), ``rho'`` (``outer_radius``) and ``rho''``
(``inner_radius``) of a selected follower, colour by an indicator (``r/rho``,
``|u|/U_leader``, ``|du/dt|/A``) or by follower number (the figures' colours), and a hover
label with the follower's number, parameters and current indicators. Positions are
interpolated linearly between recorded frames during playback.

The page opens at an informative moment: when the last follower selects its target (or at
the time ``#t=SECONDS`` in its address, which the page keeps up to date so a moment can be
shared). The slider and a panel of time series (the selected follower's ``r/rho``,
``|u|/U_leader``, ``|du/dt|/A``, or their maxima over followers, and the swarm metrics) mark
the leader's manoeuvres and the current time; followers are labelled with their numbers
(up to :data:`LABEL_AGENTS`), and the selected follower shows its ``rho'''`` sphere too.

The page embeds plotly.js (from the ``plotly`` package, gzip-compressed and base64-encoded,
unpacked by the browser's ``DecompressionStream``) and the run's data (positions and
indicators quantised to 16 bits, base64); it needs no network and no server. Large runs are
decimated: at most :data:`MAX_AGENTS` agents are shown (evenly spread by number, with every
shown follower's chain of targets up to the leader) and frames are thinned so that shown
agents x frames stays under :data:`MAX_AGENT_FRAMES`.
"""

from __future__ import annotations

import base64
import functools
import gzip
import html
import json
import os
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import to_hex

from ..frames.metrics import DIRECT_MAX_AGENTS, METRIC_NAMES, result_metrics, stored_metrics
from ..method.parameters import PARAMETER_NAMES
from ..util.atomic import atomic_path
from .marks import manoeuvres
from .style import evenly, follower_colors

if TYPE_CHECKING:  # annotations only: the result object is a layer above
    from ..results.result import SimulationResult

MAX_AGENTS = 2000
"""Most agents drawn (leader included); beyond, an evenly spread subset."""

MAX_AGENT_FRAMES = 1_000_000
"""Most (shown agents x shown frames) embedded; frames are thinned to stay under it."""

TRAIL_AGENTS = 200
"""Most followers drawn with a trail (evenly spread by number)."""

TRAIL_POINTS = 40
"""Most points per trail."""

METRICS_MAX_AGENTS = DIRECT_MAX_AGENTS
"""Runs without stored metrics get them computed for the page only up to this many agents."""

LABEL_AGENTS = 60
"""Up to this many shown followers, each is labelled with its number in the 3D view."""

PLAYBACK_SECONDS = 20.0
"""The default speed plays the whole run in about this many seconds."""

_NONE = 65535  # quantised "no value" (NaN)


def write_viewer(
    result: SimulationResult,
    path: str | os.PathLike[str],
    max_agents: int = MAX_AGENTS,
    max_agent_frames: int = MAX_AGENT_FRAMES,
) -> Path:
    """Write the viewer page of ``result`` to ``path`` (atomically) and return the path."""
    page = viewer_html(result, max_agents=max_agents, max_agent_frames=max_agent_frames)
    path = Path(path)
    with atomic_path(path) as temporary:
        temporary.write_text(page, encoding="utf-8")
    return path


def viewer_html(
    result: SimulationResult,
    max_agents: int = MAX_AGENTS,
    max_agent_frames: int = MAX_AGENT_FRAMES,
) -> str:
    """The viewer page of ``result`` as one HTML string (see the module docstring)."""
    payload = viewer_payload(result, max_agents=max_agents, max_agent_frames=max_agent_frames)
    data = json.dumps(payload, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    assets = resources.files("swarmnav.viz") / "assets"
    template = (assets / "viewer.html").read_text(encoding="utf-8")
    title = html.escape(f"{result.scenario.source}: {result.scenario.n} followers")
    parts = {
        "__TITLE__": title,
        "__PLOTLY__": packed_plotly(),
        "__DATA__": data,
        "__PARTS_JS__": (assets / "viewer_parts.js").read_text(encoding="utf-8"),
        "__VIEWER_JS__": (assets / "viewer.js").read_text(encoding="utf-8"),
    }
    keys = ("__TITLE__", "__DATA__", "__PARTS_JS__", "__VIEWER_JS__", "__PLOTLY__")
    for key in keys:  # plotly.js last
        template = template.replace(key, parts[key])
    return template


@functools.cache
def packed_plotly() -> str:
    """plotly.js (from the ``plotly`` package), gzip-compressed (level 9, no timestamp, so the
    page is reproducible) and base64-encoded: about 2 MB instead of 4.8."""
    from plotly.offline import get_plotlyjs

    packed = gzip.compress(get_plotlyjs().encode("utf-8"), compresslevel=9, mtime=0)
    return base64.b64encode(packed).decode("ascii")


def opening_time(result: SimulationResult) -> float:
    """When the page opens (s): when the last follower that selects does so (the whole
    target tree is then in place), else the end of the run; rounded up to a recorded frame."""
    chosen = result.t_select[1:][np.isfinite(result.t_select[1:])]
    if not chosen.size:
        return float(result.times[-1])
    k = int(np.searchsorted(result.times, chosen.max(), side="left"))
    return float(result.times[min(k, len(result.times) - 1)])


def shown_agents(targets: np.ndarray, max_agents: int) -> np.ndarray:
    """Agent indices drawn: all, or about ``max_agents`` evenly spread by number, always with
    the leader (0) and with every shown follower's chain of targets (``targets`` (n+1,))."""
    count = len(targets)
    if count <= max_agents:
        return np.arange(count)
    picked = np.zeros(count, dtype=bool)
    picked[np.linspace(0, count - 1, max(2, max_agents // 2)).round().astype(int)] = True
    picked[0] = True
    parent = np.where(targets >= 0, targets, 0)
    parent[0] = 0
    picked = _closed(picked, parent)
    spare = max_agents - int(picked.sum())
    if spare > 0:  # top up with agents not picked yet, evenly spread, and their chains
        rest = np.flatnonzero(~picked)
        picked[evenly(rest, spare)] = True
        picked = _closed(picked, parent)
    return np.flatnonzero(picked)


def _closed(picked: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """``picked`` (bool mask) with every picked agent's target, the target's target, ...."""
    for _ in range(len(picked)):
        more = picked.copy()
        more[parent[picked]] = True
        if np.array_equal(more, picked):
            break
        picked = more
    return picked


def shown_frames(frames: int, agents: int, max_agent_frames: int) -> np.ndarray:
    """Frame indices embedded: every ``k``-th so ``agents * len <= max_agent_frames``, and the
    last frame always."""
    stride = max(1, int(np.ceil(frames * agents / max_agent_frames)))
    picked = np.arange(0, frames, stride)
    if picked[-1] != frames - 1:
        picked = np.append(picked, frames - 1)
    return picked


def viewer_payload(
    result: SimulationResult,
    max_agents: int = MAX_AGENTS,
    max_agent_frames: int = MAX_AGENT_FRAMES,
) -> dict[str, Any]:
    """The JSON object the page reads (every array on shown agents and shown frames)."""
    sc = result.scenario
    agents = shown_agents(result.targets, max_agents)
    frames = shown_frames(len(result.times), len(agents), max_agent_frames)
    index_of = np.full(sc.n + 1, -1)
    index_of[agents] = np.arange(len(agents))
    targets = result.targets[agents]
    positions = result.positions[np.ix_(frames, agents)]
    lo, hi = _bounds(result.positions)
    ratios = {
        "distance": result.distance_ratio,
        "speed": result.speed_ratio,
        "accel": result.accel_peak_ratio,
    }
    metrics = _metrics(result, frames)
    params = [None] + [
        [getattr(sc.followers[i - 1], p) for p in PARAMETER_NAMES] for i in agents[1:]
    ]
    return {
        "source": sc.source,
        "n": sc.n,
        "shown": agents.tolist(),
        "frames": frames.tolist(),
        "frames_total": len(result.times),
        "times": result.times[frames].tolist(),
        "positions": _quantised_positions(positions),
        "ratios": {name: _quantised(v[np.ix_(frames, agents)]) for name, v in ratios.items()},
        "target": [int(index_of[t]) if t >= 0 else -1 for t in targets],
        "t_select": [None if not np.isfinite(t) else float(t) for t in result.t_select[agents]],
        "params": params,
        "param_names": list(PARAMETER_NAMES),
        "palette": _palette(sc.n),
        "leader_speed_bound": sc.leader_speed_bound,
        "metrics": metrics,
        "trail_agents": evenly(np.arange(1, len(agents)), TRAIL_AGENTS).tolist(),
        "trail_points": TRAIL_POINTS,
        "range": [[float(lo[c]), float(hi[c])] for c in range(3)],
        "window": _window(positions).tolist(),
        "aspect": _aspect(lo, hi),
        "default_speed": max(float(result.times[-1] - result.times[0]), 1e-9) / PLAYBACK_SECONDS,
        "note": _note(result, len(agents), len(frames)),
        "opening_time": opening_time(result),
        "manoeuvres": [[t, label] for t, label in manoeuvres(sc.leader, result.times[-1])],
        "label_agents": LABEL_AGENTS,
    }


def _metrics(result: SimulationResult, frames: np.ndarray) -> dict[str, list] | None:
    """The swarm metrics at the shown frames: stored ones, or computed when the swarm is small
    enough (up to :data:`METRICS_MAX_AGENTS` agents); None otherwise."""
    if stored_metrics(result) is None and result.positions.shape[1] > METRICS_MAX_AGENTS:
        return None
    values = result_metrics(result, frames)
    return {name: _finite_list(values[name]) for name in METRIC_NAMES}


def _note(result: SimulationResult, agents: int, frames: int) -> str:
    sc = result.scenario
    held = "every guarantee held" if result.held else "a guarantee broke (see report.json)"
    if not sc.imperfections.ideal:
        held += " (imperfect robots: measured, not proven)"
    text = (
        f"{sc.description or sc.source} · dt = {sc.dt:g} s · U_leader = "
        f"{sc.leader_speed_bound:.4g} m/s · {held}"
    )
    if agents < sc.n + 1 or frames < len(result.times):
        text += (
            f" · decimated: {agents} of {sc.n + 1} agents, {frames} of {len(result.times)} frames"
        )
    return text


def _bounds(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis ranges (m) around every recorded position, each at least a quarter of the widest."""
    points = positions.reshape(-1, 3)
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 1e-6)
    span = np.maximum(span, 0.25 * span.max()) * 1.06
    mid = (lo + hi) / 2
    return mid - span / 2, mid + span / 2


def _palette(n: int) -> dict[str, Any]:
    """The figures' follower colours as a Plotly colour scale over follower numbers ``1..n``:
    tab10 steps for up to 10 followers, viridis from 1 to ``n`` beyond."""
    colors = [to_hex(c) for c in follower_colors(n)]
    if n <= 10:
        scale = []
        for k, color in enumerate(colors):
            scale += [[k / n, color], [(k + 1) / n, color]]
        return {"colorscale": scale, "cmin": 0.5, "cmax": n + 0.5}
    scale = [[k / 10, to_hex(colormaps["viridis"](k / 10))] for k in range(11)]
    return {"colorscale": scale, "cmin": 1, "cmax": max(n, 2)}


def _window(positions: np.ndarray) -> np.ndarray:
    """Size (m, per axis) of the box that follows the swarm: its largest extent over the
    frames (each axis at least a quarter of the widest) plus 10 % and 2 m."""
    extent = (positions.max(axis=1) - positions.min(axis=1)).max(axis=0)
    extent = np.maximum(extent, 0.25 * extent.max())
    return extent * 1.1 + 2.0


def _aspect(lo: np.ndarray, hi: np.ndarray) -> list[float]:
    span = hi - lo
    return [float(s / span.max()) for s in span]


def _quantised_positions(positions: np.ndarray) -> dict[str, Any]:
    """Positions (m, (F, A, 3)) as little-endian uint16 per axis: ``lo + q * step``."""
    lo = positions.min(axis=(0, 1))
    step = np.maximum(positions.max(axis=(0, 1)) - lo, 1e-9) / 65534.0
    q = np.rint((positions - lo) / step).astype("<u2")
    return {"data": _b64(q), "lo": lo.tolist(), "step": step.tolist()}


def _quantised(values: np.ndarray) -> dict[str, Any]:
    """Non-negative values ((F, A), NaN allowed) as uint16 ``q * step``; NaN is 65535."""
    finite = np.isfinite(values)
    top = float(values[finite].max()) if finite.any() else 1.0
    step = max(top, 1e-12) / 65534.0
    q = np.full(values.shape, _NONE, dtype="<u2")
    q[finite] = np.rint(np.clip(values[finite], 0.0, None) / step).astype("<u2")
    return {"data": _b64(q), "step": step}


def _b64(array: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(array).tobytes()).decode("ascii")


def _finite_list(values: np.ndarray) -> list[float | None]:
    return [float(v) if np.isfinite(v) else None for v in values]
