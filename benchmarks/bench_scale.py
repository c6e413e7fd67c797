"""Large swarms: throughput from 10 to 100,000 followers, threads, start-up and memory.

    python benchmarks/bench_scale.py [--sizes 10 100 1000 10000 100000] [--quick]
    python benchmarks/bench_scale.py --million


For each size, a random heterogeneous swarm (``swarmnav.random_followers``) placed by
``placement_tree`` starts in steady state (every follower already following the agent it was
placed next to) and the leader turns sharply; the run is timed with the serial engine on one
thread and the threaded engine on two, without the swarm metrics (they are timed by
bench_engine.py on the paper run). Agent-steps count followers with a target only (here
all). At 10 and 1,000 followers the plain NumPy reference runs the same scenario, and the
ratio compares time per step. Cold compilation (an empty Numba cache) and a cached start
(import, load a scenario, first step) are timed in fresh processes, and the peak memory of a
100,000-follower run recorded every 100 steps for 200 s (frames streamed to HDF5) is read
from the child process. Prints a table and writes benchmarks/results/scale.json.

``--million`` runs only the long case instead: a scenario of 1,000,000 random followers
(``[followers] random``, default parameters, the placement generated from the seed) led for
10 s at ``dt = 1 ms`` with every other setting at its default, end to end through
``swarmnav run`` (frames streamed to HDF5, metrics, figures, report), timed from outside by
``/usr/bin/time -v`` (wall time and peak resident memory of the process). The generated
placement is then checked against Assumption 1 and the connectivity rule
(``swarmnav.assumption1_problems``, not timed). Writes benchmarks/results/million.json.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from machine import describe

import swarmnav as sn
from swarmnav.engine.reference import simulate_reference
from swarmnav.method.placement import placement_tree

AGENT_STEPS = 2e8
"""Work per timed run (followers x steps), capped at 200,000 steps."""


def steady_scenario(n: int, steps: int, dt: float = 0.001) -> tuple[sn.Scenario, np.ndarray]:
    followers = tuple(sn.random_followers(n, seed=1))
    positions, parents = placement_tree(followers, seed=1)
    bound = sn.leader_speed_bound(followers)
    duration = steps * dt
    turns = [(duration * f, d) for f, d in [(0.3, [1, 0, 0]), (0.6, [-1, 0, 0]), (1.0, [0, 0, 1])]]
    leader = sn.from_segments(positions[0], bound, turns)
    scenario = sn.Scenario(
        followers, positions, leader, dt=dt, duration=duration, seed=1, record_every=1000,
        metrics_every=0,
    )  # fmt: skip
    return scenario, parents


def timed(run) -> float:
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


def throughput(n: int, quick: bool) -> dict:
    steps = int(min(200_000, max(1000, AGENT_STEPS / n / (10 if quick else 1))))
    scenario, parents = steady_scenario(n, steps)
    row = {"n": n, "steps": steps, "simulated_s": scenario.duration}
    for threads, parallel in ((1, False), (2, True)):
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        sn.simulate(scenario.with_changes(duration=10 * scenario.dt), parallel=parallel)
        wall = timed(lambda p=parallel: sn.simulate(scenario, parallel=p, targets=parents))
        row[f"wall_s_{threads}t"] = wall
        row[f"sim_s_per_wall_s_{threads}t"] = scenario.duration / wall
        row[f"agent_steps_per_s_{threads}t"] = n * (steps + 1) / wall
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    if n in (10, 1000):
        ref_steps = min(steps, 20_000 if n == 10 else 300)
        short = scenario.with_changes(duration=ref_steps * scenario.dt)
        ref = timed(lambda: simulate_reference(short, targets=parents)) / (ref_steps + 1)
        fast = row["wall_s_1t"] / (steps + 1)
        row["reference_s_per_step"] = ref
        row["ratio_to_reference_1t"] = ref / fast
    return row


def fresh_process_seconds(code: str, env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
    return time.perf_counter() - start


START = (
    "import swarmnav as sn; sc = sn.load_scenario('paper');"
    "sn.simulate(sc.with_changes(duration=sc.dt))"
)


def start_times() -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold = fresh_process_seconds(START, env)
        cached = fresh_process_seconds(START, env)
    return {"cold_compile_s": cold, "cached_start_s": cached}


MEMORY = """
import resource, sys, tempfile, pathlib
import swarmnav as sn
from swarmnav.frames.store import HDF5Frames
n, duration, dt = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
followers = tuple(sn.random_followers(n, seed=1))
positions = sn.generate_placement(followers, seed=1)
bound = sn.leader_speed_bound(followers)
leader = sn.from_segments(positions[0], bound, [(duration / 2, [1, 0, 0]), (duration, [0, 0, 1])])
sc = sn.Scenario(followers, positions, leader, dt=dt, duration=duration, record_every=100)
with tempfile.TemporaryDirectory() as out:
    sink = HDF5Frames(pathlib.Path(out) / "frames.h5", n + 1)
    result = sn.simulate(sc, frames_to=sink)
    print(result.positions.shape[0])
"""


def peak_memory(n: int, duration: float, dt: float) -> dict:
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", MEMORY, str(n), str(duration), str(dt)],
        check=True,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - start
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return {
        "memory_n": n,
        "memory_duration_s": duration,
        "memory_dt_s": dt,
        "memory_frames": int(done.stdout.strip()),
        "memory_wall_s": wall,
        "peak_rss_mib": peak_kib / 1024,
    }


MILLION = """
[simulation]
dt = 0.001
duration = 10.0
seed = 1

[leader]
segments = [
    { until = 5.0, direction = [1.0, 0.0, 0.0] },
    { until = 10.0, direction = [0.0, 0.0, 1.0] },
]

[followers]
random = { n = 1000000, seed = 1 }
"""


def million() -> dict:
    """The million-follower run through ``swarmnav run``, measured by ``/usr/bin/time -v``."""
    with tempfile.TemporaryDirectory() as folder:
        scenario = Path(folder) / "million.toml"
        scenario.write_text(MILLION)
        out = Path(folder) / "out"
        command = ["/usr/bin/time", "-v", sys.executable, "-m", "swarmnav", "run"]
        done = subprocess.run(
            [*command, str(scenario), "-o", str(out), "-q"], capture_output=True, text=True
        )
        usage = dict(
            line.strip().rsplit(": ", 1) for line in done.stderr.splitlines() if ": " in line
        )
        report = json.loads((out / "report.json").read_text()) if done.returncode < 2 else {}
        files = {p.name: p.stat().st_size for p in out.iterdir()} if out.is_dir() else {}
        problems = placement_problems(out) if done.returncode < 2 else ["no run written"]
    clock = usage["Elapsed (wall clock) time (h:mm:ss or m:ss)"].split(":")
    h, m, sec = ["0", "0", *clock][-3:]
    return {
        "n": 1_000_000,
        "simulated_s": 10.0,
        "dt_s": 0.001,
        "exit_status": done.returncode,
        "wall_s": 3600 * int(h) + 60 * int(m) + float(sec),
        "peak_rss_mib": int(usage["Maximum resident set size (kbytes)"]) / 1024,
        "cpu_s": float(usage["User time (seconds)"]) + float(usage["System time (seconds)"]),
        "placement_problems": problems[:5],
        "followers_selected": sum(f["target"] is not None for f in report.get("followers", [])),
        "report_wall_time_s": report.get("wall_time_s"),
        "files_bytes": files,
    }


def placement_problems(out: Path) -> list[str]:
    """Assumption 1 and initial connectivity checked on the run's generated placement."""
    run = sn.load_run(out)
    return sn.assumption1_problems(run.scenario.positions, run.scenario.followers)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000, 10_000, 100_000])
    parser.add_argument("--quick", action="store_true", help="a tenth of the work per size")
    parser.add_argument(
        "--memory-dt", type=float, default=0.01, help="dt of the 200 s memory run (s)"
    )
    parser.add_argument(
        "--million",
        action="store_true",
        help="only the 1,000,000-follower run through `swarmnav run` (minutes)",
    )
    parser.add_argument("--out", default=None, help="default: results/scale.json or million.json")
    args = parser.parse_args()
    results = Path(__file__).parent / "results"
    if args.million:
        row = million()
        print(
            "1,000,000 followers, 10 s at dt = 1 ms through swarmnav run: "
            f"exit {row['exit_status']}, wall {row['wall_s']:.0f} s, "
            f"peak RSS {row['peak_rss_mib']:.0f} MiB, CPU {row['cpu_s']:.0f} s; "
            f"placement problems: {row['placement_problems'] or 'none'}"
        )
        out = Path(args.out or results / "million.json")
        out.write_text(json.dumps({"machine": describe(), **row}, indent=2) + "\n")
        return
    args.out = args.out or str(results / "scale.json")

    starts = start_times()
    rows = [throughput(n, args.quick) for n in args.sizes]
    memory = peak_memory(100_000, 200.0, args.memory_dt)
    header = f"{'n':>7} {'steps':>7} {'wall 1t':>8} {'wall 2t':>8} {'sim s/s 1t':>10} "
    header += f"{'agent-steps/s 1t':>17} {'agent-steps/s 2t':>17} {'vs NumPy':>9}"
    print(header)
    for r in rows:
        ratio = f"{r['ratio_to_reference_1t']:8.0f}x" if "ratio_to_reference_1t" in r else ""
        print(
            f"{r['n']:>7} {r['steps']:>7} {r['wall_s_1t']:8.3f} {r['wall_s_2t']:8.3f} "
            f"{r['sim_s_per_wall_s_1t']:10.1f} {r['agent_steps_per_s_1t']:17.3g} "
            f"{r['agent_steps_per_s_2t']:17.3g} {ratio:>9}"
        )
    print(
        f"cold compile {starts['cold_compile_s']:.1f} s, "
        f"cached start {starts['cached_start_s']:.2f} s"
    )
    print(
        f"peak memory {memory['peak_rss_mib']:.0f} MiB: {memory['memory_n']} followers, "
        f"{memory['memory_duration_s']:g} s at dt = {memory['memory_dt_s']:g} s, "
        f"{memory['memory_frames']} frames streamed ({memory['memory_wall_s']:.0f} s)"
    )
    machine = describe()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(
        json.dumps({"machine": machine, "sizes": rows, **starts, **memory}, indent=2) + "\n"
    )


if __name__ == "__main__":
    main()
