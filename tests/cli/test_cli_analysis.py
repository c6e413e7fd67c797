"""`swarmnav view / animate / plot / export` on a saved run, and their one-line errors."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from helpers import run_main as swarmnav

import swarmnav as sn


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    result = sn.simulate(sn.load_scenario("paper").with_changes(duration=30.0))
    sn.save_run(result, out, figures=False)
    return out


def test_view_writes_the_page(run_dir, monkeypatch, capsys):
    opened = []
    monkeypatch.setattr("webbrowser.open", opened.append)
    code, out, _ = swarmnav(monkeypatch, capsys, "view", run_dir, "--open")
    assert code == 0
    page = run_dir / "viewer.html"
    assert f"wrote {page}" in out
    assert "swarm-data" in page.read_text(encoding="utf-8")
    assert opened == [page.resolve().as_uri()]


def test_animate_gif(run_dir, monkeypatch, capsys):
    out_file = run_dir / "swarm.gif"
    code, _, _ = swarmnav(
        monkeypatch, capsys, "animate", run_dir, "--out", out_file, "--fps", "4", "--duration", "1"
    )
    assert code == 0 and out_file.read_bytes()[:6] == b"GIF89a"


@pytest.mark.parametrize(("fmt", "magic"), [("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_plot_redraws_every_figure(run_dir, monkeypatch, capsys, fmt, magic):
    code, out, _ = swarmnav(monkeypatch, capsys, "plot", run_dir, "--format", fmt)
    assert code == 0
    files = sorted(run_dir.glob(f"*.{fmt}"))
    assert [f.stem for f in files] == [
        "fig5a_trajectories",
        "fig5b_distance_ratio",
        "fig5c_speed_ratio",
        "fig5d_accel_ratio",
        "fig5e_theta",
        "fig6_swarm_metrics",
        "fig7_target_tree",
    ]
    assert all(f.read_bytes().startswith(magic) for f in files)
    assert out.count("wrote ") == len(files)


def test_plot_multiples(run_dir, monkeypatch, capsys):
    code, out, _ = swarmnav(monkeypatch, capsys, "plot", run_dir, "--multiples", "4", "--dpi", "40")
    assert code == 0
    for name in ("distance_ratio", "speed_ratio", "accel_ratio"):
        path = run_dir / f"multiples_{name}.png"
        assert f"wrote {path}" in out and path.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_export_agrees_with_the_trajectory(run_dir, monkeypatch, capsys, fmt):
    code, _, _ = swarmnav(monkeypatch, capsys, "export", run_dir, "--format", fmt)
    assert code == 0
    path = run_dir / f"frames.{fmt}"
    table = pd.read_csv(path) if fmt == "csv" else pd.read_parquet(path)
    with np.load(run_dir / "trajectory.npz") as data:
        frames, agents = data["positions"].shape[:2]
        assert len(table) == frames * agents
        np.testing.assert_array_equal(
            table[["vx", "vy", "vz"]].to_numpy().reshape(frames, agents, 3), data["velocities"]
        )
        np.testing.assert_array_equal(
            table["distance"].to_numpy().reshape(frames, agents), data["distances"]
        )


def test_export_to_a_chosen_file(run_dir, tmp_path, monkeypatch, capsys):
    target = tmp_path / "table.csv"
    code, _, _ = swarmnav(monkeypatch, capsys, "export", run_dir, "--out", target)
    assert code == 0 and target.read_text().startswith("frame,time,agent,x,y,z")


@pytest.mark.parametrize(("name", "magic"), [("t.parquet", b"PAR1"), ("t.PQ", b"PAR1")])
def test_export_format_follows_the_suffix(run_dir, tmp_path, monkeypatch, capsys, name, magic):
    target = tmp_path / name
    code, _, _ = swarmnav(monkeypatch, capsys, "export", run_dir, "--out", target)
    assert code == 0 and target.read_bytes()[:4] == magic


def test_export_mcap_by_suffix(run_dir, tmp_path, monkeypatch, capsys):
    pytest.importorskip("foxglove", reason="the MCAP export needs foxglove-sdk (a dependency)")
    target = tmp_path / "run.mcap"
    code, out, _ = swarmnav(monkeypatch, capsys, "export", run_dir, "--out", target)
    assert code == 0 and out == f"wrote {target}\n"
    assert target.read_bytes()[:8] == b"\x89MCAP0\r\n"  # the MCAP magic


def test_animate_size(run_dir, tmp_path, monkeypatch, capsys):
    from PIL import Image

    target = tmp_path / "small.gif"
    args = ("animate", run_dir, "--out", target, "--fps", "2", "--duration", "1")
    code, _, _ = swarmnav(monkeypatch, capsys, *args, "--size", "240x160")
    assert code == 0
    with Image.open(target) as gif:
        assert gif.size == (240, 160)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("view", "{missing}"), "no such folder"),
        (("view", "{file}"), "not a folder"),
        (("view", "{empty}"), "trajectory"),
        (("plot", "{run}", "--format", "jpeg"), "--format must be one of png, svg, pdf"),
        (("plot", "{run}", "--dpi", "lots"), "--dpi must be a whole number"),
        (("plot", "{run}", "--multiples", "0"), "--multiples must be from 1 to 100"),
        (("export", "{run}", "--format", "xlsx"), "--format must be one of csv, parquet, mcap"),
        (("export", "{run}", "--format", "csv", "--out", "{run}/a.mcap"), "does not match"),
        (("export", "{run}", "--format", "mcap", "--out", "{run}/a.parquet"), "does not match"),
        (("export", "{run}", "--out", "{run}/a.xlsx"), "cannot tell the format"),
        (("animate", "{run}", "--out", "{run}/a.mp4", "--size", "big"), "--size"),
        (("animate", "{run}", "--out", "{run}/a.mp4", "--size", "641x480"), "even"),
        (("animate", "{run}", "--out", "{run}/a.avi"), "--out must end in .mp4 or .gif"),
        (("animate", "{run}", "--out", "{run}/a.mp4", "--fps", "0"), "--fps"),
        (("animate", "{run}", "--out", "{run}/a.mp4", "--fps", "fast"), "--fps"),
        (("animate", "{run}", "--out", "{run}/a.gif", "--duration", "-3"), "--duration"),
        (("animate", "{run}", "--out", "{missing}/a.gif"), "does not exist"),
        (("animate", "{missing}", "--out", "{empty}/a.gif"), "no such folder"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(run_dir, tmp_path, monkeypatch, capsys, args, message):
    (tmp_path / "empty").mkdir()
    (tmp_path / "file.txt").write_text("not a run")
    places = {
        "run": run_dir,
        "missing": tmp_path / "missing",
        "file": tmp_path / "file.txt",
        "empty": tmp_path / "empty",
    }
    before = sorted(p.name for p in run_dir.iterdir())
    code, out, err = swarmnav(monkeypatch, capsys, *(a.format(**places) for a in args))
    assert code == 2
    assert err.startswith("swarmnav: error: ") and err.count("\n") == 1
    assert message in err
    assert "Traceback" not in err and out == ""
    assert sorted(p.name for p in run_dir.iterdir()) == before  # nothing written


def test_export_mcap_without_foxglove_is_one_line(run_dir, tmp_path, monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "foxglove" else real(name, *a)
    )
    target = tmp_path / "run.mcap"
    code, out, err = swarmnav(monkeypatch, capsys, "export", run_dir, "--out", target)
    assert code == 2 and out == "" and not target.exists()
    assert err == (
        "swarmnav: error: --format mcap needs the foxglove-sdk package (pip install foxglove-sdk)\n"
    )
