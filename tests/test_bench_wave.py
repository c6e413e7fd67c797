"""benchmarks/bench_wave.py runs end to end on a tiny swarm and writes its numbers."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_wave_benchmark_runs_a_tiny_swarm(tmp_path):
    out = tmp_path / "wave.json"
    run = subprocess.run(
        [sys.executable, "bench_wave.py", "--followers", "30", "--duration", "3", "--repeat", "1",
         "--reference-steps", "5", "--out", str(out)],
        cwd=ROOT / "benchmarks", capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    numbers = json.loads(out.read_text())
    assert numbers["followers"] == 30 and numbers["steps"] == 300
    assert numbers["best_seconds"]["metrics_off"] > 0 and numbers["reference_ratio_per_step"] > 0
    assert "30 followers, 300 steps from rest" in run.stdout
