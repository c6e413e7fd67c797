"""3D animations of a run: MP4 (H.264 through the ffmpeg of ``imageio-ffmpeg``) or GIF (Pillow).

The leader is a black diamond with a thick black path; followers are dots in the figures'
colours (:mod:`swarmnav.viz.figures`) with trails over the last :data:`TRAIL_FRACTION` of the run
and their target-tree links; the camera box follows the swarm (a fixed size, the largest
extent of the swarm over the run, re-centred smoothly) and turns slowly around it. Video time
maps linearly onto the run's time; positions are interpolated between recorded frames.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib import rc_context
from matplotlib.animation import FFMpegWriter, PillowWriter
from matplotlib.figure import Figure

from ..frames.metrics import targets_at
from ..util.atomic import atomic_path
from .style import drawn_followers, evenly, follower_colors

if TYPE_CHECKING:  # annotations only: the result object is a layer above
    from ..results.result import SimulationResult

FORMATS = ("mp4", "gif")
DEFAULT_FPS = 20
DEFAULT_DURATION = 10.0
"""Video length (s) by default: the whole run plays in this long."""

MAX_FPS = 120
MAX_DURATION = 600.0
TRAIL_FRACTION = 0.08
"""Trails cover this fraction of the run (at least one recorded frame)."""

MAX_POINTS = 5000
"""Most followers drawn as dots (evenly spread by number beyond)."""

MAX_LINKS = 500
"""Target links are drawn up to this many followers."""


def check_options(path: str | os.PathLike[str], fps: int, duration: float) -> str:
    """The format (``mp4`` or ``gif``, from the suffix of ``path``); raises ValueError naming the
    option when ``path``, ``fps`` or ``duration`` is not allowed."""
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise ValueError(f"--out must end in .mp4 or .gif (got {Path(path).name!r})")
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or not 1 <= fps <= MAX_FPS:
        raise ValueError(f"--fps must be a whole number from 1 to {MAX_FPS} (got {fps!r})")
    if not np.isfinite(duration) or not 0.0 < duration <= MAX_DURATION:
        raise ValueError(f"--duration must be > 0 and <= {MAX_DURATION:g} s (got {duration!r})")
    return fmt


FRAME_HEIGHT = 5.4
"""Height of the drawn frame (inches): the text keeps its share of the frame at any size."""

MIN_SIDE, MAX_SIDE = 64, 4096
"""Smallest and largest width or height (pixels) of ``--size``."""


def parse_size(text: str, fmt: str = "gif") -> tuple[int, int]:
    """``"WxH"`` as (width, height) in pixels; ValueError naming ``--size`` and the rule when the
    text is not two whole numbers from :data:`MIN_SIDE` to :data:`MAX_SIDE` (even for MP4,
    which H.264 needs)."""
    width, sep, height = text.lower().partition("x")
    if not sep or not width.strip().isdigit() or not height.strip().isdigit():
        raise ValueError(f"--size must be WIDTHxHEIGHT in pixels, e.g. 1280x720 (got {text!r})")
    size = int(width), int(height)
    if not all(MIN_SIDE <= side <= MAX_SIDE for side in size):
        raise ValueError(f"--size sides must be from {MIN_SIDE} to {MAX_SIDE} pixels (got {text})")
    if fmt == "mp4" and any(side % 2 for side in size):
        raise ValueError(f"--size sides must be even for MP4 (got {text})")
    return size


def write_animation(
    result: SimulationResult,
    path: str | os.PathLike[str],
    fps: int = DEFAULT_FPS,
    duration: float = DEFAULT_DURATION,
    dpi: int | None = None,
    size: tuple[int, int] | None = None,
) -> Path:
    """Write the animation of ``result`` to ``path`` (``.mp4`` or ``.gif``): ``fps`` frames per
    second for ``duration`` seconds of video. Written under a temporary name in the same folder
    and renamed onto ``path`` when complete. ``size`` is (width, height) in pixels; without it
    the frame is 7.2 x 5.4 inches at ``dpi``, by default 100 (MP4) or 60 (GIF). With it, the
    resolution is ``height / 5.4``, so text and markers keep their share of the frame."""
    fmt = check_options(path, fps, duration)
    path = Path(path)
    if size is not None:
        dpi = size[1] / FRAME_HEIGHT
        inches = (size[0] / dpi, FRAME_HEIGHT)
    else:
        dpi = dpi or (100 if fmt == "mp4" else 60)
        inches = (7.2, FRAME_HEIGHT)
    count = max(2, round(fps * duration))
    scene = _Scene(result, count, inches)
    try:
        with atomic_path(path) as temporary, rc_context(_ffmpeg_rc() if fmt == "mp4" else {}):
            writer = _writer(fmt, fps)
            # the writer picks the container from the suffix, so the temporary name keeps it
            video = temporary.with_suffix(path.suffix)
            try:
                with writer.saving(scene.fig, str(video), dpi):
                    for k in range(count):
                        scene.draw(k)
                        writer.grab_frame()
                video.replace(temporary)
            finally:
                video.unlink(missing_ok=True)
    finally:
        scene.fig.clear()
    return path


def _ffmpeg_rc() -> dict[str, str]:
    import imageio_ffmpeg

    return {"animation.ffmpeg_path": imageio_ffmpeg.get_ffmpeg_exe()}


def _writer(fmt: str, fps: int) -> FFMpegWriter | PillowWriter:
    if fmt == "gif":
        return PillowWriter(fps=fps)
    args = ["-pix_fmt", "yuv420p", "-preset", "veryfast", "-crf", "23", "-f", "mp4"]
    return FFMpegWriter(fps=fps, codec="libx264", extra_args=args)


class _Scene:
    """The figure and its artists; :meth:`draw` sets them for video frame ``k``."""

    def __init__(
        self,
        result: SimulationResult,
        count: int,
        inches: tuple[float, float] = (7.2, FRAME_HEIGHT),
    ) -> None:
        self.result = result
        sc = result.scenario
        self.times = np.linspace(result.times[0], result.times[-1], count)
        self.dots = evenly(np.arange(1, sc.n + 1), MAX_POINTS)
        self.trailed = drawn_followers(sc.n)
        self.trail = max(TRAIL_FRACTION * (self.times[-1] - self.times[0]), 1e-9)
        self.centres, self.halves = _camera(result, self.times)
        self.fig = Figure(figsize=inches)  # fixed layout: no re-layout per frame
        self.fig.subplots_adjust(left=0.0, right=0.95, bottom=0.03, top=0.95)
        self.ax = self.fig.add_subplot(projection="3d")
        self.ax.set_box_aspect((1.0, 1.0, 1.0), zoom=0.95)
        self.ax.set_xlabel("x [m]")
        self.ax.set_ylabel("y [m]")
        self.ax.set_zlabel("z [m]")
        colors = np.array(follower_colors(sc.n))
        start = result.positions[0]
        clip = {"axlim_clip": True}
        self.trails = [
            self.ax.plot([], [], [], color=colors[i - 1], lw=0.9, alpha=0.8, **clip)[0]
            for i in self.trailed
        ]
        self.links = None
        if sc.n <= MAX_LINKS:
            self.links = self.ax.plot(
                [], [], [], color="0.55", lw=0.6, label="target links", **clip
            )[0]
        self.path = self.ax.plot([], [], [], color="black", lw=2.0, label="leader path", **clip)[0]
        size = 18 if sc.n <= 50 else 6 if sc.n <= 1000 else 2
        self.points = self.ax.scatter(
            *start[self.dots].T,
            s=size,
            c=colors[self.dots - 1],
            depthshade=False,
            label="followers",
            **clip,
        )
        self.leader = self.ax.scatter(
            *start[[0]].T, s=80, c="black", marker="D", depthshade=False, label="leader", **clip
        )
        self.ax.legend(loc="upper left", fontsize="small")

    def positions(self, t: float) -> np.ndarray:
        """All agents' positions (m, (n+1, 3)) at time ``t``, interpolated between frames."""
        times = self.result.times
        k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
        if k == len(times) - 1:
            return self.result.positions[k]
        a = (t - times[k]) / (times[k + 1] - times[k])
        return (1 - a) * self.result.positions[k] + a * self.result.positions[k + 1]

    def draw(self, k: int) -> None:
        t = self.times[k]
        r = self.result
        pos = self.positions(t)
        past = (r.times <= t) & (r.times >= t - self.trail)
        for line, i in zip(self.trails, self.trailed, strict=True):
            tail = np.vstack([r.positions[past, i], pos[i]])
            line.set_data_3d(*tail.T)
        upto = np.vstack([r.positions[r.times <= t, 0], pos[0]])
        self.path.set_data_3d(*upto.T)
        if self.links is not None:
            held = targets_at(t, r.targets, r.t_select)
            followers = np.flatnonzero(held >= 0)
            followers = followers[followers > 0]
            segments = np.full((len(followers), 3, 3), np.nan)
            segments[:, 0], segments[:, 1] = pos[followers], pos[held[followers]]
            self.links.set_data_3d(*segments.reshape(-1, 3).T)
        self.points._offsets3d = tuple(pos[self.dots].T)
        self.leader._offsets3d = tuple(pos[[0]].T)
        centre, half = self.centres[k], np.full(3, self.halves[k])
        self.ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
        self.ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
        self.ax.set_zlim(centre[2] - half[2], centre[2] + half[2])
        self.ax.view_init(elev=22.0, azim=-60.0 + 40.0 * k / max(1, len(self.times) - 1))
        self.ax.set_title(f"{r.scenario.source}: t = {t:6.1f} s", fontsize="medium")


def _camera(result: SimulationResult, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cube centres (m, (K, 3)) and half-sizes (m, (K,)) that keep the swarm in view.

    Both are smoothed over about a tenth of the video; the half-size is the largest half-extent
    of the swarm within that window (so nobody leaves the cube while it lags) plus 10 % and
    1 m.
    """
    frames = np.clip(np.searchsorted(result.times, times), 0, len(result.times) - 1)
    pos = result.positions[frames]
    lo, hi = pos.min(axis=1), pos.max(axis=1)
    mid = (lo + hi) / 2
    width = max(1, len(times) // 10)
    centres = np.stack([_smooth(mid[:, c], width) for c in range(3)], axis=1)
    reach = np.maximum(np.abs(hi - centres), np.abs(centres - lo)).max(axis=1)
    halves = _smooth(_running_max(reach, width), width)
    return centres, np.maximum(halves, _running_max(reach, 1)) * 1.1 + 1.0


def _smooth(values: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average of ``values`` over ``width`` samples (edges held)."""
    padded = np.pad(values, (width // 2, width - 1 - width // 2), mode="edge")
    return np.convolve(padded, np.ones(width) / width, mode="valid")


def _running_max(values: np.ndarray, width: int) -> np.ndarray:
    """Centred moving maximum of ``values`` over ``width`` samples (edges held)."""
    padded = np.pad(values, (width // 2, width - 1 - width // 2), mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, width)
    return windows.max(axis=1)
