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
     than a sweep of the four fault.r = 0.05 cases, over the wall time more (the start-up cancels); and from the
     cases' own times in the workers (workers x duration over the median case), which a disturbed small sweep
     cannot distort.

Every timing is the best of ``--repeats`` (3): the machine may be shared, and the best run is the one least
disturbed, for the single case and the sweeps alike. With the wall times the CPU seconds (the single case's in
this process; a sweep's of the client and its workers), the load average before and after, and how many cases of
the sweep built TVMS tables (``timing.model_s`` above 0.03 s; the others took a worker's shared tables). The last
line printed is the claim with the measured numbers. ``--baseline DIR`` first runs the same measurement on the
checkout ``DIR`` (e.g. a ``git worktree`` of main; in a subprocess, its workers too) and then on this one, and
prints both side by side. Run with the venv python:

    .venv/bin/python benchmarks/bench_sweep.py [--duration 2] [--settle 0.5] [--workers 2] [--repeats 3]
                                               [--baseline DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

_CODE = "--code"   # the checkout measured (internal: how --baseline runs the other checkout)
sys.path.insert(0, sys.argv[sys.argv.index(_CODE) + 1] if _CODE in sys.argv else str(Path(__file__).resolve().parents[1]))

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


def run_cases(spec: SweepSpec, count: int, out: Path) -> tuple[float, float, list[dict[str, Any]]]:
    """``run_case`` on the first ``count`` cases (fault.r 0.05, speeds in order), in this process: (wall s, CPU s,
    rows)."""
    (out / "cases").mkdir(parents=True)
    started, cpu = time.perf_counter(), time.process_time()
    rows = [run_case(task(spec, i, out)) for i in range(count)]
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    failed = [r["error"] for r in rows if r["status"] != "ok"]
    if failed:
        raise RuntimeError(f"a single case failed: {failed[0]}")
    return wall, cpu, rows


def children_cpu() -> float:
    """CPU seconds of this process's finished children (the sweep's workers, once their pool has shut down)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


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


def best_sweep(spec: SweepSpec, out: Path, workers: int, repeats: int) -> tuple[SweepResult, float, int, float]:
    """The fastest of ``repeats`` sweeps of ``spec`` (each into a new folder): its result, CPU s (client and
    workers), the number of its cases that built TVMS tables and the median wall time of a case in a worker."""
    runs = []
    for i in range(repeats):
        cpu = time.process_time() + children_cpu()
        result = run_sweep(spec, out / str(i), workers=workers)
        rows = json.loads((out / str(i) / "manifest.json").read_text())["cases"]
        runs.append((result, time.process_time() + children_cpu() - cpu,
                     sum(row["timing"]["model_s"] > 0.03 for row in rows),
                     statistics.median(row["timing"]["total_s"] for row in rows)))
    failed = sum(run[0].failed for run in runs)
    if failed:
        raise RuntimeError(f"{failed} cases of the sweeps failed")
    return min(runs, key=lambda run: run[0].wall_s)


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


def measure(args: argparse.Namespace) -> dict[str, Any]:
    """Every number of the report (JSON-ready)."""
    os.environ.setdefault("PG_SIM_ROS_CACHE", "off")   # every case builds its maps: a first sweep, not a rerun
    spec = sweep_spec(args.duration, args.settle)
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        run_cases(spec, 1, root / "warmup")                        # imports, kernel loading
        single_wall, single_cpu, rows = min((run_cases(spec, len(SPEEDS), root / f"single{i}")
                                             for i in range(args.repeats)), key=lambda run: run[0])
        simulate_wall = min(simulate_path(spec, root / f"simulate{i}") for i in range(args.repeats))
        steps = breakdown(rows, integration_alone(spec))
        small, *_ = best_sweep(sweep_spec(args.duration, args.settle, RADII[:1]), root / "small", args.workers,
                                 args.repeats)
        result, sweep_cpu, builds, case_wall = best_sweep(spec, root / "sweep", args.workers, args.repeats)
    return {"code": sys.path[0], "cases": len(spec.cases()), "single_cases": len(rows), "single_wall": single_wall,
            "single_cpu": single_cpu, "simulate_wall": simulate_wall, "steps": steps,
            "small": {"cases": small.cases, "simulated_s": small.simulated_s, "wall_s": small.wall_s},
            "sweep": {"simulated_s": result.simulated_s, "wall_s": result.wall_s, "cpu_s": sweep_cpu,
                      "table_builds": builds, "case_wall_s": case_wall},
            "workers": args.workers,
            "load": [load_before, os.getloadavg()[0]]}


def derived(m: dict[str, Any], duration: float) -> dict[str, float]:
    """Real-time factors, throughputs and the start-up from the measured numbers."""
    sweep, small = m["sweep"], m["small"]
    steady = (sweep["simulated_s"] - small["simulated_s"]) / (sweep["wall_s"] - small["wall_s"])
    return {"single_rtf": m["single_cases"] * duration / m["single_wall"],
            "single_cpu_per_case": m["single_cpu"] / m["single_cases"],
            "simulate_rtf": m["single_cases"] * duration / m["simulate_wall"],
            "aggregate": sweep["simulated_s"] / sweep["wall_s"], "steady": steady,
            "startup": sweep["wall_s"] - sweep["simulated_s"] / steady,
            "sweep_cpu_per_case": sweep["cpu_s"] / m["cases"],
            "steady_cases": m["workers"] * duration / sweep["case_wall_s"]}


def report(m: dict[str, Any], args: argparse.Namespace) -> None:
    """The table, the time per step and the claim of one measurement."""
    d = derived(m, args.duration)
    cases, steps, sweep, small = m["cases"], m["steps"], m["sweep"], m["small"]
    print(f"code {m['code']}; load average {m['load'][0]:.2f} before, {m['load'][1]:.2f} after")
    print(f"{'measurement (best of ' + str(args.repeats) + ')':52s} {'value':>10s}   note")
    table = [
        ("single case end to end, one thread (RTF)", f"{d['single_rtf']:.2f}",
         f"{m['single_cases']} cases ({', '.join(map(str, SPEEDS))} r/min) in {m['single_wall']:.2f} s, "
         f"{d['single_cpu_per_case']:.3f} CPU s per case: model, settle, bag, analysis, hash"),
        ("pgsim simulate path, numba on every core (RTF)", f"{d['simulate_rtf']:.2f}", "model, settle, bag only"),
        (f"sweep, {args.workers} workers, with start-up (sim. s / s)", f"{d['aggregate']:.2f}",
         f"{cases} cases, {sweep['simulated_s']:g} s recorded in {sweep['wall_s']:.2f} s, "
         f"{d['sweep_cpu_per_case']:.3f} CPU s per case (client and workers, start-up included), "
         f"{sweep['table_builds']} TVMS table builds"),
        (f"sweep, {args.workers} workers, steady state (sim. s / s)", f"{d['steady']:.2f}",
         f"{cases - small['cases']} cases more than {small['cases']} cases ({small['wall_s']:.2f} s) take "
         f"{sweep['wall_s'] - small['wall_s']:.2f} s more; start-up about {d['startup']:.1f} s"),
        ("the same from the cases' own times (sim. s / s)", f"{d['steady_cases']:.2f}",
         f"{args.workers} workers x {args.duration:g} s / the median case in a worker, {sweep['case_wall_s']:.3f} s "
         "(robust to a disturbed small sweep)"),
        ("ratio sweep / single case, steady state", f"{d['steady'] / d['single_rtf']:.2f}x",
         f"with start-up {d['aggregate'] / d['single_rtf']:.2f}x; vs the pgsim simulate path "
         f"{d['steady'] / d['simulate_rtf']:.2f}x"),
    ]
    for name, value, note in table:
        print(f"{name:52s} {value:>10s}   {note}")
    total = sum(steps.values())
    print(f"where a single case's time goes (mean of {m['single_cases']}, {total:.3f} s per case):")
    for key in STEPS:
        print(f"  {LABELS[key]:50s} {steps[key]:8.3f} s {100 * steps[key] / total:5.1f} %")
    integration_share = steps["integration_s"] / total
    per_config = (steps["model_s"] + steps["tables_s"]) / total
    gain = 1.0 / (1.0 - integration_share)
    print(f"batch kernel over cases: the integration is {100 * integration_share:.1f} % of a case, so even an "
          f"infinitely fast one would speed a case up at most {gain:.2f}x; the model and transition tables "
          f"({100 * per_config:.0f} %) belong to each case's own speed (a worker's cases of one pit and load share "
          "the TVMS tables): not built")
    ratio = d["steady"] / d["single_rtf"]
    verdict = "PASS" if ratio >= TARGET_RATIO else "FAIL"
    print(f"sweep: {d['steady']:.2f} simulated s per wall s with {args.workers} workers in steady state "
          f"({d['aggregate']:.2f} over {cases} cases with the {d['startup']:.1f} s start-up) vs single case "
          f"{d['single_rtf']:.2f} (one thread, end to end): {ratio:.2f}x ({d['aggregate'] / d['single_rtf']:.2f}x) "
          f"(target >= {TARGET_RATIO:g}x) {verdict}; batch kernel not built (integration "
          f"{100 * integration_share:.0f} % of a case: at most {gain:.2f}x)")


def compare(old: dict[str, Any], new: dict[str, Any], duration: float) -> None:
    """The baseline's and this checkout's main numbers side by side."""
    a, b = derived(old, duration), derived(new, duration)
    rows = [("single case, one thread: recorded s per wall s", a["single_rtf"], b["single_rtf"]),
            ("single case: CPU s per case", a["single_cpu_per_case"], b["single_cpu_per_case"]),
            ("  of which read back + analysis (wall s)", old["steps"]["analysis_s"], new["steps"]["analysis_s"]),
            ("sweep with start-up: recorded s per wall s", a["aggregate"], b["aggregate"]),
            ("sweep: wall s", old["sweep"]["wall_s"], new["sweep"]["wall_s"]),
            ("sweep: CPU s per case (client + workers)", a["sweep_cpu_per_case"], b["sweep_cpu_per_case"]),
            ("sweep: TVMS table builds", old["sweep"]["table_builds"], new["sweep"]["table_builds"]),
            ("sweep steady state: recorded s per wall s", a["steady"], b["steady"]),
            ("  from the cases' own times", a["steady_cases"], b["steady_cases"]),
            ("sweep start-up (s)", a["startup"], b["startup"])]
    print(f"{'baseline ' + old['code'] + ' -> ' + new['code']:60s} {'baseline':>9s} {'this':>9s} {'ratio':>7s}")
    for name, x, y in rows:
        print(f"{name:60s} {x:9.3f} {y:9.3f} {y / x if x else float('nan'):6.2f}x")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=2.0, help="recorded s per case")
    parser.add_argument("--settle", type=float, default=0.5, help="s simulated before each recording")
    parser.add_argument("--workers", type=int, default=2, help="local worker processes of the sweep")
    parser.add_argument("--repeats", type=int, default=3, help="runs of every timing (best kept)")
    parser.add_argument("--baseline", type=Path, help="checkout measured first, for comparison")
    parser.add_argument(_CODE, type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--json", type=Path, help=argparse.SUPPRESS)   # where --code writes its numbers
    args = parser.parse_args()
    print(f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
          f"{os.cpu_count()} cores; {len(sweep_spec(args.duration, args.settle).cases())} cases of "
          f"{args.duration:g} s (+ {args.settle:g} s settle), paper preset, fault.r x speed", flush=True)
    baseline = None
    if args.baseline is not None:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "baseline.json"
            subprocess.run([sys.executable, __file__, _CODE, str(args.baseline.resolve()), "--json", str(out),
                            "--duration", str(args.duration), "--settle", str(args.settle),
                            "--workers", str(args.workers), "--repeats", str(args.repeats)], check=True)
            baseline = json.loads(out.read_text())
    numbers = measure(args)
    if args.json is not None:
        args.json.write_text(json.dumps(numbers))
    report(numbers, args)
    if baseline is not None:
        compare(baseline, numbers, args.duration)
    return 0


if __name__ == "__main__":
    sys.exit(main())
