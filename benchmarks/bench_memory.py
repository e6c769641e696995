"""Benchmark: peak resident memory of a long ``pgsim simulate`` and of a ``pgsim sweep`` (not a test).

Each command runs as a child process (``python -m pg_sim_ros.apps.cli``, numba on one thread), and two figures
are taken of it:

- ``ru_maxrss``: the kernel's peak resident set of the child, and of every process it waited for (the sweep's
  workers), from ``os.wait4`` (Linux: KiB). The largest single process.
- the peak of the summed resident sets of the child and all its descendants, sampled from ``/proc/<pid>/status``
  (``VmRSS``) every 20 ms: what the run as a whole holds at once (the sweep's client and its workers together).

Runs:

  1. ``pgsim simulate --preset paper --settle 0.5 --duration 60 --out BAG`` (``--duration``): one minute recorded
     to a bag (accelerations, shafts, ground truth), written span by span;
  2. ``pgsim sweep`` of ``--cases`` cases (paper preset, fault.r x 700, 950, 1234, 1500 r/min, 2 s each after
     0.5 s) with ``--workers`` (2) local workers: model, maps, recording, read back, analysis and hash per case.

The last line printed is the claim against the target (< 2 GiB for each run). Run with the venv python:

    .venv/bin/python benchmarks/bench_memory.py [--duration 60] [--cases 8] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
TARGET_BYTES = 2 * 2**30
SPEEDS = [700, 950, 1234, 1500]
RADII = [0.05, 0.1, 0.15, 0.2]


def _tree_rss(root: int) -> int:
    """Summed ``VmRSS`` (bytes) of ``root`` and all its descendants now (processes that vanish are skipped)."""
    children: dict[int, list[int]] = {}
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            with open(f"/proc/{entry.name}/stat", encoding="ascii") as stat:
                parent = int(stat.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(parent, []).append(int(entry.name))
    total, stack = 0, [root]
    while stack:
        pid = stack.pop()
        stack.extend(children.get(pid, []))
        try:
            with open(f"/proc/{pid}/status", encoding="ascii") as status:
                total += next((int(line.split()[1]) * 1024 for line in status if line.startswith("VmRSS:")), 0)
        except OSError:
            continue
    return total


def peak_memory(arguments: list[str], cwd: Path) -> tuple[int, int, float]:
    """Run ``python -m pg_sim_ros.apps.cli ARGUMENTS``: (ru_maxrss in bytes, peak summed RSS of its process tree in
    bytes, wall s)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", MPLBACKEND="Agg")
    started = time.perf_counter()
    child = subprocess.Popen([sys.executable, "-m", "pg_sim_ros.apps.cli", *arguments], cwd=cwd, env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    peak = [0]
    done = threading.Event()

    def sample() -> None:
        while not done.is_set():
            peak[0] = max(peak[0], _tree_rss(child.pid))
            done.wait(0.02)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    _, status, usage = os.wait4(child.pid, 0)
    done.set()
    sampler.join()
    child.returncode = os.waitstatus_to_exitcode(status)
    error = child.stderr.read().decode(errors="replace") if child.stderr else ""
    if child.returncode != 0:
        raise RuntimeError(f"pgsim {' '.join(arguments)}: exit {child.returncode}\n{error[-2000:]}")
    return usage.ru_maxrss * 1024, peak[0], time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=60.0, help="s recorded by pgsim simulate")
    parser.add_argument("--cases", type=int, default=8, choices=range(1, 17), metavar="1..16",
                        help="cases of the sweep (fault.r x 4 speeds, in order)")
    parser.add_argument("--workers", type=int, default=2, help="local workers of the sweep")
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        simulate = peak_memory(["simulate", "--preset", "paper", "--settle", "0.5", "--duration",
                                f"{args.duration:g}", "--start-time", "0", "--out", str(folder / "bag")], folder)
        radii = RADII[:(args.cases + len(SPEEDS) - 1) // len(SPEEDS)]
        spec = {"duration": 2.0, "settle": 0.5, "seed": 1, "combine": "product",
                "axes": {"fault.r": radii, "operating.sun_speed_rpm": SPEEDS}}
        (folder / "sweep.yaml").write_text(yaml.safe_dump(spec))
        sweep = peak_memory(["sweep", str(folder / "sweep.yaml"), "--out", str(folder / "sweep"), "--workers",
                             str(args.workers)], folder)
    cases = len(radii) * len(SPEEDS)
    rows = [(f"pgsim simulate, {args.duration:g} s recorded", simulate),
            (f"pgsim sweep, {cases} cases of 2 s, {args.workers} workers", sweep)]
    for name, (single, tree, wall) in rows:
        print(f"{name:45s} largest process {single / 2**20:7.0f} MiB, all processes at once {tree / 2**20:7.0f} MiB"
              f" ({wall:.1f} s)")
    worst = max(max(single, tree) for _, (single, tree, _) in rows)
    verdict = "PASS" if worst < TARGET_BYTES else "FAIL"
    print("peak RSS: " + "; ".join(f"{name}: {tree / 2**20:.0f} MiB (largest process {single / 2**20:.0f} MiB)"
                                   for name, (single, tree, _) in rows)
          + f" (target < {TARGET_BYTES / 2**30:g} GiB) {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
