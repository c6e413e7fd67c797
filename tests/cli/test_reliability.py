"""Nothing a user does loses a run: run folders are swapped in whole, a second writer is
refused, interrupts (SIGINT, SIGTERM) at start-up, mid-simulation and while writing end in
one line and exit 130 or 143 with the earlier run intact, and a bug is exit 3."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import COMMAND, ENV, run_cli, table_1_row

from swarmnav.cli import main
from swarmnav.util.toml import dumps as to_toml

LINUX = sys.platform.startswith("linux")


def scenario(path: Path, followers: object, duration: float, record_every: int = 100) -> Path:
    data = {
        "simulation": {"dt": 0.01, "duration": duration, "record_every": record_every},
        "leader": {"segments": [{"until": duration, "direction": [1.0, 0.0, 0.0]}]},
        "followers": followers,
    }
    path.write_text(to_toml(data))
    return path


def contents(folder: Path) -> dict[str, str]:
    """Every file of ``folder`` by name, with a digest of its bytes."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def strays(parent: Path, name: str) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{name}"))


def staging(parent: Path, name: str) -> Path | None:
    return next(iter(parent.glob(f".{name}.*.partial")), None)


def wait_for(condition, proc: subprocess.Popen, what: str, limit: float = 300.0) -> None:
    """Poll ``condition`` until it holds; fail if ``proc`` ends first."""
    deadline = time.monotonic() + limit
    while not condition():
        if proc.poll() is not None:
            pytest.fail(f"the run ended (exit {proc.returncode}) before {what}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"never saw {what}")
        time.sleep(0.005)


def catches(proc: subprocess.Popen, signum: int) -> bool:
    """Whether ``proc`` has installed a handler for ``signum`` (Linux: /proc/PID/status)."""
    try:
        status = Path(f"/proc/{proc.pid}/status").read_text()
    except OSError:
        return False
    caught = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) >> (signum - 1) & 1)


def start(*args: object, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [*COMMAND, *map(str, args)],
        cwd=cwd,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.fixture(scope="module")
def earlier(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """A folder holding a finished run, and scenarios that take a while to run or to write."""
    root = tmp_path_factory.mktemp("reliability")
    quick = scenario(root / "quick.toml", [table_1_row(1), table_1_row(2)], 4.0)
    done = run_cli("run", quick, "--out", root / "out", "--quiet", cwd=root)
    assert done.returncode == 0, done.stderr
    slow = scenario(root / "slow.toml", {"random": {"n": 1000, "seed": 1}}, 4000.0, 2000)
    return {"root": root, "quick": quick, "slow": slow, "before": contents(root / "out")}


def assert_interrupted(proc: subprocess.Popen, status: int, earlier: dict[str, object]) -> None:
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == status, err
    assert err.strip().splitlines() == ["swarmnav: interrupted"], err
    assert "Traceback" not in out + err
    root = earlier["root"]
    assert contents(root / "out") == earlier["before"]  # the earlier run, untouched
    assert strays(root, "out") == []  # no staging folder, no lock, no temporary file


@pytest.mark.skipif(not LINUX, reason="reads /proc to know when the handler is in place")
@pytest.mark.parametrize(("signum", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupt_at_start_up(earlier, signum: int, status: int) -> None:
    root = earlier["root"]
    proc = start("run", earlier["quick"], "--out", "out", "--quiet", cwd=root)
    # swarmnav's first act: before it, Python itself is starting (and may print a traceback)
    wait_for(lambda: catches(proc, signal.SIGTERM), proc, "the signal handlers")
    proc.send_signal(signum)
    assert_interrupted(proc, status, earlier)


@pytest.mark.parametrize(("signum", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupt_mid_simulation_keeps_the_earlier_run(earlier, signum, status) -> None:
    root = earlier["root"]
    proc = start("run", earlier["slow"], "--out", "out", "--quiet", cwd=root)
    wait_for(lambda: staging(root, "out") is not None, proc, "the staging folder")
    # a second writer of the same folder is refused, by the first one's process id
    second = run_cli("run", earlier["quick"], "--out", "out", "--quiet", cwd=root)
    assert second.returncode == 2, second.stderr
    assert f"process {proc.pid} is writing this folder" in second.stderr
    assert second.stderr.count("\n") == 1
    proc.send_signal(signum)
    assert_interrupted(proc, status, earlier)


def test_an_interrupt_while_writing_keeps_the_earlier_run(earlier) -> None:
    root = earlier["root"]
    proc = start("run", earlier["slow"], "--out", "out", "--quiet", cwd=root)

    def writing() -> bool:
        folder = staging(root, "out")
        return folder is not None and (folder / "trajectory.npz").exists()

    wait_for(writing, proc, "the trajectory written (the figures come next)")
    proc.send_signal(signal.SIGINT)
    assert_interrupted(proc, 130, earlier)


def test_a_run_replaces_an_earlier_one_whole(tmp_path: Path) -> None:
    quick = scenario(tmp_path / "quick.toml", [table_1_row(1)], 2.0)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "report.json").write_text("{}")
    (tmp_path / "out" / "viewer.html").write_text("an earlier page")
    done = run_cli("run", quick, "--out", "out", "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "viewer.html" not in contents(tmp_path / "out")
    assert (tmp_path / "out" / "report.json").read_text() != "{}"
    assert strays(tmp_path, "out") == []


def test_a_folder_of_other_files_needs_force(tmp_path: Path) -> None:
    quick = scenario(tmp_path / "quick.toml", [table_1_row(1)], 2.0)
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "mine.txt").write_text("keep")
    refused = run_cli("run", quick, "--out", "notes", cwd=tmp_path)
    assert refused.returncode == 2
    assert refused.stderr.strip().splitlines() == [
        "swarmnav: error: --out notes: holds files that are not a swarmnav run (use another "
        "folder, or --force to replace the folder and everything in it)"
    ]
    assert contents(tmp_path / "notes") == {"mine.txt": hashlib.sha256(b"keep").hexdigest()}
    forced = run_cli("run", quick, "--out", "notes", "--force", "--quiet", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert "mine.txt" not in contents(tmp_path / "notes")
    assert "report.json" in contents(tmp_path / "notes")


def in_process(monkeypatch, capsys, *args: str) -> tuple[int, str]:
    monkeypatch.setattr(sys, "argv", ["swarmnav", *args])
    with pytest.raises(SystemExit) as exit_info:
        main()
    return exit_info.value.code, capsys.readouterr().err


def test_a_bug_is_exit_3_in_one_line(monkeypatch, capsys) -> None:
    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("an invariant broke")

    monkeypatch.setattr("swarmnav.cli.run.load_scenario", broken)
    monkeypatch.delenv("SWARMNAV_DEBUG", raising=False)
    code, err = in_process(monkeypatch, capsys, "check", "paper")
    assert code == 3
    assert err.strip().splitlines() == [
        "swarmnav: internal error: RuntimeError: an invariant broke (run again with --debug or "
        "SWARMNAV_DEBUG=1 for details)"
    ]
    code, err = in_process(monkeypatch, capsys, "check", "paper", "--debug")
    assert code == 3
    assert "Traceback" in err and "an invariant broke" in err
    monkeypatch.setenv("SWARMNAV_DEBUG", "1")
    code, err = in_process(monkeypatch, capsys, "check", "paper")
    assert code == 3 and "Traceback" in err


def test_exit_statuses_are_in_the_help() -> None:
    proc = run_cli("--help")
    assert proc.returncode == 0
    text = " ".join(proc.stdout.replace("│", " ").split())
    for words in (
        "0 done and every guarantee held",
        "1 done but a guarantee broke",
        "2 bad",
        "3 an internal error",
        "130 interrupted",
        "143 terminated",
    ):
        assert words in text, words


def test_the_entry_point_starts_light() -> None:
    """Nothing heavy is imported before the signal handlers are in place."""
    code = "import sys, swarmnav.cli; print(sorted({'numpy', 'typer', 'numba'} & set(sys.modules)))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV)
    assert proc.stdout.strip() == "[]", proc.stderr


if not hasattr(os, "fork"):  # pragma: no cover
    pytestmark = pytest.mark.skip("needs POSIX signals")


def test_what_a_killed_run_left_is_removed_by_the_next(tmp_path: Path) -> None:
    quick = scenario(tmp_path / "quick.toml", [table_1_row(1)], 2.0)
    left = [tmp_path / ".out.swarmnav-k1ll3d.partial", tmp_path / ".out.4242.old"]
    kept = [tmp_path / ".out.b.swarmnav-other.partial", tmp_path / ".outer.4242.old"]
    for folder in left + kept:
        folder.mkdir()
        (folder / "trajectory.h5").write_bytes(b"\0" * 1000)
    done = run_cli("run", quick, "--out", "out", "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert [p.exists() for p in left + kept] == [False, False, True, True]
