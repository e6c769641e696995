"""Benchmark: aggregate throughput of ``pgsim sweep`` against a single case, and where a case's time goes (not a test).

Cases: the paper preset (fractal set A, pit, 12.8 kHz), ``--duration`` s recorded (default 2) after ``--settle``
s (0.5), fault.r in {0.05, 0.1, 0.15, 0.2} x input speed in {700, 950, 1234, 1500} r/min (16 cases; every
speed uses the transition maps of the rotation grid).

  1. Single case, end to end in this process: the sweep's case function (:func:`pg_sim_ros.apps.sweep.case.run_case`:
     model build with the TVMS tables, settle with the transition-table build, recording to a bag, analysis of
     every channel, content hash), on one thread as in a worker, for the four speeds (fault.r 0.05), after one
     warm-up case (imports and kernel loading excluded; the four share the warm-up's TVMS tables, as a worker's
     cases of one pit do): real-time factor = recorded s / wall s. For reference,
     the path of ``pgsim simulate --settle`` (model, settle, bag; no analysis, no hash) on the same cases with
     numba on every core.
  2. Where a case's time goes: the case function's own timings, with the recording split into the integration
     (``Simulator.advance`` of the same samples, timed alone) and the rest (messages, zstd, MCAP writing).
     From those, the most a batch kernel vectorised over cases could gain (it could only speed the integration:
     the transition tables belong to each case's speed, the TVMS tables to its pit and load).
  3. A sweep of the 16 cases with ``--workers`` (2) local worker processes: aggregate throughput (recorded s per
     wall s) including the workers' start-up (imports, kernel loading), and in steady state: the 12 cases more
     than a sweep of the four fault.r = 0.05 cases, over the wall time more (the start-up cancels).

Every timing is the best of ``--repeats`` (3): the machine may be shared, and the best run is the one least
disturbed, for the single case and the sweeps alike. The last line printed is the claim with the measured
numbers. Run with the venv python:

    .venv/bin/python benchmarks/bench_sweep.py [--duration 2] [--settle 0.5] [--workers 2] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from pg_sim_ros.apps.simulate import SPAN_SAMPLES, simulate  # noqa: E402
from pg_sim_ros.apps.sweep.case import CaseTask, run_case  # noqa: E402
from pg_sim_ros.apps.sweep.runner import SweepResult, run_sweep  # noqa: E402
from pg_sim_ros.apps.sweep.spec import SweepSpec, parse_spec  # noqa: E402
from pg_sim_ros.simulation.solver import Simulator  # noqa: E402

TARGET_RATIO = 1.5            # steady-state sweep throughput with 2 workers / single case, both end to end
SPEEDS = [700, 950, 1234, 1500]   # the grid of issue 14: any speed takes the transition maps
RADII = [0.05, 0.1, 0.15, 0.2]
STEPS = ("model_s", "tables_s", "settle_rest_s", "integration_s", "writing_s", "analysis_s", "hash_s")
LABELS = {"model_s": "model build (TVMS tables, matrices)", "tables_s": "transition tables",
          "settle_rest_s": "settle integration", "integration_s": "integration of the recorded samples",
          "writing_s": "messages + MCAP writing", "analysis_s": "read back + analysis (every channel)",
          "hash_s": "content hash"}


def sweep_spec(duration: float, settle: float, radii: list[float] = RADII) -> SweepSpec:
    return parse_spec({"duration": duration, "settle": settle, "seed": 1,
                       "axes": {"fault.r": radii, "operating.sun_speed_rpm": SPEEDS}})


def task(spec: SweepSpec, index: int, out: Path) -> CaseTask:
    case = spec.cases()[index]
    return CaseTask(case_id=case.case_id, base=spec.base, overrides=case.overrides, duration=spec.duration,
                    settle=spec.settle, fmt="bag", out=str(out))


def run_cases(spec: SweepSpec, count: int, out: Path) -> tuple[float, list[dict[str, Any]]]:
    """``run_case`` on the first ``count`` cases (fault.r 0.05, speeds in order), in this process: (wall s, rows)."""
    (out / "cases").mkdir(parents=True)
    started = time.perf_counter()
    rows = [run_case(task(spec, i, out)) for i in range(count)]
    wall = time.perf_counter() - started
    failed = [r["error"] for r in rows if r["status"] != "ok"]
    if failed:
        raise RuntimeError(f"a single case failed: {failed[0]}")
    return wall, rows


def simulate_path(spec: SweepSpec, out: Path) -> float:
    """Wall time (s) of the ``pgsim simulate --settle`` path (model, settle, bag) for the same cases, numba on
    every core."""
    out.mkdir()
    started = time.perf_counter()
    for case in spec.cases()[:len(SPEEDS)]:
        sim = Simulator(spec.base.updated(case.overrides))
        sim.advance(round(spec.settle * sim.sample_rate))
        simulate(sim, spec.duration, bag=out / case.case_id)
    return time.perf_counter() - started


def best_sweep(spec: SweepSpec, out: Path, workers: int, repeats: int) -> SweepResult:
    """The fastest of ``repeats`` sweeps of ``spec`` (each into a new folder)."""
    results = [run_sweep(spec, out / str(i), workers=workers) for i in range(repeats)]
    failed = sum(r.failed for r in results)
    if failed:
        raise RuntimeError(f"{failed} cases of the sweeps failed")
    return min(results, key=lambda r: r.wall_s)


def integration_alone(spec: SweepSpec) -> float:
    """Mean wall time (s) of integrating the recorded samples only (tables built, after the settle), one thread,
    in the spans of whole 256-sample batches that ``simulate`` advances (:data:`SPAN_SAMPLES`)."""
    walls = []
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        for case in spec.cases()[:len(SPEEDS)]:
            sim = Simulator(spec.base.updated(case.overrides))
            sim.advance(round(spec.settle * sim.sample_rate))
            total = round(spec.duration * sim.sample_rate)
            started = time.perf_counter()
            span = 256 * max(1, SPAN_SAMPLES // 256)
            for first in range(0, total, span):
                sim.advance(min(span, total - first))
            walls.append(time.perf_counter() - started)
    finally:
        numba.set_num_threads(threads)
    return statistics.mean(walls)


def breakdown(rows: list[dict[str, Any]], integration: float) -> dict[str, float]:
    """Mean seconds per case in each of :data:`STEPS` (the settle's table build counted as tables)."""
    mean = {k: statistics.mean(r["timing"][k] for r in rows) for k in rows[0]["timing"]}
    return {"model_s": mean["model_s"], "tables_s": mean["tables_s"],
            "settle_rest_s": max(0.0, mean["settle_s"] - mean["tables_s"]), "integration_s": integration,
            "writing_s": max(0.0, mean["record_s"] - integration), "analysis_s": mean["analysis_s"],
            "hash_s": mean["hash_s"]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=2.0, help="recorded s per case")
    parser.add_argument("--settle", type=float, default=0.5, help="s simulated before each recording")
    parser.add_argument("--workers", type=int, default=2, help="local worker processes of the sweep")
    parser.add_argument("--repeats", type=int, default=3, help="runs of every timing (best kept)")
    args = parser.parse_args()
    os.environ.setdefault("PG_SIM_ROS_CACHE", "off")   # every case builds its maps: a first sweep, not a rerun
    spec = sweep_spec(args.duration, args.settle)
    cases = len(spec.cases())
    print(f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}; {cases} cases of {args.duration:g} s "
          f"(+ {args.settle:g} s settle), paper preset, fault.r x speed")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        run_cases(spec, 1, root / "warmup")                        # imports, kernel loading
        single_wall, rows = min((run_cases(spec, len(SPEEDS), root / f"single{i}") for i in range(args.repeats)),
                                key=lambda run: run[0])
        simulate_wall = min(simulate_path(spec, root / f"simulate{i}") for i in range(args.repeats))
        steps = breakdown(rows, integration_alone(spec))
        small = best_sweep(sweep_spec(args.duration, args.settle, RADII[:1]), root / "small", args.workers,
                           args.repeats)
        result = best_sweep(spec, root / "sweep", args.workers, args.repeats)
    single_rtf = len(rows) * args.duration / single_wall
    simulate_rtf = len(rows) * args.duration / simulate_wall
    aggregate = result.throughput
    steady = (result.simulated_s - small.simulated_s) / (result.wall_s - small.wall_s)
    startup = result.wall_s - result.simulated_s / steady
    total = sum(steps.values())
    integration_share = steps["integration_s"] / total
    per_config = (steps["model_s"] + steps["tables_s"]) / total
    print(f"{'measurement (best of ' + str(args.repeats) + ')':52s} {'value':>10s}   note")
    table = [
        ("single case end to end, one thread (RTF)", f"{single_rtf:.2f}",
         f"{len(rows)} cases ({', '.join(map(str, SPEEDS))} r/min) in {single_wall:.2f} s: model, settle, bag, "
         "analysis, hash"),
        ("pgsim simulate path, numba on every core (RTF)", f"{simulate_rtf:.2f}", "model, settle, bag only"),
        (f"sweep, {args.workers} workers, with start-up (sim. s / s)", f"{aggregate:.2f}",
         f"{cases} cases, {result.simulated_s:g} s recorded in {result.wall_s:.2f} s"),
        (f"sweep, {args.workers} workers, steady state (sim. s / s)", f"{steady:.2f}",
         f"{cases - small.cases} cases more than {small.cases} cases ({small.wall_s:.2f} s) take "
         f"{result.wall_s - small.wall_s:.2f} s more; start-up about {startup:.1f} s"),
        ("ratio sweep / single case, steady state", f"{steady / single_rtf:.2f}x",
         f"with start-up {aggregate / single_rtf:.2f}x; vs the pgsim simulate path {steady / simulate_rtf:.2f}x"),
    ]
    for name, value, note in table:
        print(f"{name:52s} {value:>10s}   {note}")
    print(f"where a single case's time goes (mean of {len(rows)}, {total:.3f} s per case):")
    for key in STEPS:
        print(f"  {LABELS[key]:50s} {steps[key]:8.3f} s {100 * steps[key] / total:5.1f} %")
    gain = 1.0 / (1.0 - integration_share)
    print(f"batch kernel over cases: the integration is {100 * integration_share:.1f} % of a case, so even an "
          f"infinitely fast one would speed a case up at most {gain:.2f}x; the model and transition tables "
          f"({100 * per_config:.0f} %) belong to each case's own speed (a worker's cases of one pit and load share "
          "the TVMS tables): not built")
    verdict = "PASS" if steady / single_rtf >= TARGET_RATIO else "FAIL"
    print(f"sweep: {steady:.2f} simulated s per wall s with {args.workers} workers in steady state ({aggregate:.2f} "
          f"over {cases} cases with the {startup:.1f} s start-up) vs single case {single_rtf:.2f} (one thread, end "
          f"to end): {steady / single_rtf:.2f}x ({aggregate / single_rtf:.2f}x) (target >= {TARGET_RATIO:g}x) "
          f"{verdict}; batch kernel not built (integration {100 * integration_share:.0f} % of a case: at most "
          f"{gain:.2f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
