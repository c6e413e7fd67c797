"""Animations: GIF and MP4 files that hold the frames asked for, and a camera that keeps up."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from PIL import Image

import swarmnav as sn
from swarmnav.viz import animation as animate


@pytest.fixture(scope="module")
def result() -> sn.SimulationResult:
    return sn.simulate(sn.load_scenario("paper").with_changes(duration=40.0))


def test_gif_has_the_frames_asked_for(result, tmp_path):
    path = animate.write_animation(result, tmp_path / "swarm.gif", fps=5, duration=2.0, dpi=40)
    assert sorted(tmp_path.iterdir()) == [path]  # no temporary file left
    with Image.open(path) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == 10
        assert gif.info["duration"] == pytest.approx(200, abs=10)  # ms per frame at 5 fps
        gif.seek(0)
        first = np.asarray(gif.convert("RGB")).astype(int)
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB")).astype(int)
    assert (first.sum(axis=2) < 600).mean() > 0.005  # something is drawn
    assert np.abs(first - last).sum(axis=2).mean() > 1.0  # and it moves


def test_mp4_is_h264_of_the_right_length(result, tmp_path):
    import imageio_ffmpeg

    path = animate.write_animation(result, tmp_path / "swarm.mp4", fps=10, duration=1.5, dpi=40)
    assert path.read_bytes()[4:8] == b"ftyp"
    assert sorted(tmp_path.iterdir()) == [path]
    probe = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(path)], capture_output=True, text=True
    ).stderr
    assert "h264" in probe and "10 fps" in probe
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert frames == 15


@pytest.mark.parametrize(
    ("name", "fps", "duration", "message"),
    [
        ("a.avi", 20, 10.0, "mp4 or .gif"),
        ("a.mp4", 0, 10.0, "--fps"),
        ("a.mp4", 2.5, 10.0, "--fps"),
        ("a.mp4", True, 10.0, "--fps"),
        ("a.gif", 20, 0.0, "--duration"),
        ("a.gif", 20, float("nan"), "--duration"),
    ],
)
def test_bad_options_are_refused(result, tmp_path, name, fps, duration, message):
    with pytest.raises(ValueError, match=message):
        animate.write_animation(result, tmp_path / name, fps=fps, duration=duration)
    assert list(tmp_path.iterdir()) == []


def test_camera_keeps_every_agent_in_view(result):
    times = np.linspace(result.times[0], result.times[-1], 120)
    centres, halves = animate._camera(result, times)
    scene = animate._Scene(result, len(times))
    for k, t in enumerate(times):
        pos = scene.positions(t)
        assert np.all(np.abs(pos - centres[k]) <= halves[k])
    assert np.all(np.abs(np.diff(centres, axis=0)).max(axis=1) < 0.1 * halves[1:])  # smooth
    scene.fig.clear()


def test_positions_are_interpolated(result):
    scene = animate._Scene(result, 5)
    mid = (result.times[3] + result.times[4]) / 2
    np.testing.assert_allclose(
        scene.positions(mid), (result.positions[3] + result.positions[4]) / 2
    )
    np.testing.assert_array_equal(scene.positions(result.times[-1]), result.positions[-1])
    scene.fig.clear()


@pytest.mark.parametrize(("fmt", "size"), [("gif", (200, 120)), ("mp4", (320, 180))])
def test_size_gives_exactly_those_pixels(result, tmp_path, fmt, size):
    path = animate.write_animation(
        result, tmp_path / f"swarm.{fmt}", fps=4, duration=0.5, size=size
    )
    if fmt == "gif":
        with Image.open(path) as gif:
            assert gif.size == size
        return
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    reader.close()
    assert tuple(meta["size"]) == size


@pytest.mark.parametrize(
    ("text", "fmt", "message"),
    [
        ("1280", "mp4", "WIDTHxHEIGHT"),
        ("axb", "gif", "WIDTHxHEIGHT"),
        ("-5x100", "gif", "WIDTHxHEIGHT"),
        ("63x100", "gif", "from 64 to 4096"),
        ("100x4097", "gif", "from 64 to 4096"),
        ("101x100", "mp4", "even"),
    ],
)
def test_bad_sizes_are_refused(text, fmt, message):
    with pytest.raises(ValueError, match=message):
        animate.parse_size(text, fmt)


def test_good_sizes_parse():
    assert animate.parse_size("1280x720", "mp4") == (1280, 720)
    assert animate.parse_size("101X64", "gif") == (101, 64)
    assert animate.parse_size("64x4096", "gif") == (64, 4096)
