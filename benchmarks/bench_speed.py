"""Benchmark: what a user runs, at every operating point, side by side with a baseline version (not a test).

For this checkout and for a baseline commit (``--baseline``, default the last commit before the angle-domain
engine; checked out into a temporary git worktree), each measurement runs in a fresh child process with that
version on its path, one after the other, alternating versions ``--repeats`` times (best of them is kept: the
machine may be shared), after a warm-up run of each (kernels compiled, transition maps and TVMS pieces in the
disk cache, as for a configuration run before). Times are the child's CPU time (``time.process_time``, one numba
thread), which a busy machine disturbs far less than wall time; start-up (imports, compiled-kernel loading) is
excluded. Modules load from bytecode in both versions (``PYTHONDONTWRITEBYTECODE`` is dropped for the children;
the warm-up writes it), as in an installed package.

  1. ``solver 800`` / ``solver 1234``: :class:`Simulator` of the paper preset alone, ``advance(1280)`` over 3 s
     after 0.5 s (the transition tables built): real-time factor (simulated s / CPU s). 1234 r/min has no
     integer number of samples per planet revolution.
  2. ``RK4 only``: the same at 800 r/min with ``solver.table_memory_mb = 0`` (the general path,
     :mod:`pg_sim_ros.simulation.general`: every point by RK4, as speed schedules, contact loss and the
     fallback use it).
  3. ``simulate 800`` / ``simulate 1234``: ``pgsim simulate --settle 0.5 --duration D --out BAG`` (bag with
     ground truth, closed) at D = 4 s and D = ``--long`` (20 s), each in its own child: end to end, the 4-s
     run's recorded s per CPU s (model, tables, settle and the bag's set-up and close included: what a short
     run costs a user); per simulated second, issue 14's metric with the start-up differenced out, the extra
     recorded s per extra CPU s of the long run over the short one (fixed costs cancel). The ratio of the
     solver alone to the latter is printed for each speed whose solver row was measured too (issue 14: within
     1.5).
  4. ``run-up``: ``pgsim simulate --profile examples/profile_runup.yaml --settle 0.5`` (400 -> 1200 r/min),
     end to end; ``steps`` the same with ``examples/profile_steps.yaml`` (speed steps, load steps and a torque
     ramp in 0.25-s steps, 4.5 s) and ``speed trace`` with ``--speed-trace examples/speed_trace.csv`` (a measured
     trace with its torque, 3 s): recorded s per CPU s.
  5. ``pgsim 4 s``: the whole ``pgsim`` process of the 4-s run of ``simulate 800``
     (``python -m pg_sim_ros.apps.cli simulate ...``): recorded s per wall s from its start to its exit, imports,
     kernel loading and the interpreter's exit included (the one row in wall time: what a user waits for).

The last line printed is the claim, with the ratios current / baseline. Run with the venv python:

    .venv/bin/python benchmarks/bench_speed.py [--baseline REF] [--repeats 2] [--only NAME ...]

``--baseline a04af29 --only "RK4 only" run-up "solver 800"`` compares the general path with the plain RK4
kernel before it (main before the fused kernel), the constant-speed table path as a control.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "ceaab4d"   # main before the angle-domain engine (fidelity front end included)

#: name -> (kind, argument) of the child run (:data:`_CHILD`): "solver" overrides or "simulate" CLI arguments.
MEASUREMENTS = {
    "solver 800": ("solver", {"operating.sun_speed_rpm": 800.0}),
    "solver 1234": ("solver", {"operating.sun_speed_rpm": 1234.0}),
    "RK4 only": ("solver", {"solver.table_memory_mb": 0}),
    "simulate 800": ("simulate", ["--set", "operating.sun_speed_rpm=800"]),
    "simulate 1234": ("simulate", ["--set", "operating.sun_speed_rpm=1234"]),
    "run-up": ("simulate", ["--profile", str(ROOT / "examples" / "profile_runup.yaml")]),
    "steps": ("simulate", ["--profile", str(ROOT / "examples" / "profile_steps.yaml")]),
    "speed trace": ("simulate", ["--speed-trace", str(ROOT / "examples" / "speed_trace.csv")]),
    "pgsim 4 s": ("process", ["--set", "operating.sun_speed_rpm=800"]),
}

#: Recorded seconds of the measurements that follow a profile or speed trace (their own durations).
PROFILE_S = {"run-up": 4.0, "steps": 4.5, "speed trace": 3.0}

#: Recorded seconds of the short ``simulate`` run (the end-to-end figure; the long one is ``--long``).
SHORT_S = 4.0

_CHILD = r"""
import json, sys, tempfile, time
kind, arg, duration = json.loads(sys.argv[1])
from pg_sim_ros.config import resolve_config
from pg_sim_ros.simulation.solver import Simulator
from pg_sim_ros.apps.cli import main
Simulator(resolve_config("paper", overrides={"solver.table_memory_mb": 0})).advance(64)   # load the kernels
if kind == "solver":
    sim = Simulator(resolve_config("paper", overrides=arg))
    sim.advance(6400)
    chunks = 30
    start = time.process_time()
    for _ in range(chunks):
        sim.advance(1280)
    print(chunks * 1280 / sim.sample_rate / (time.process_time() - start))
else:
    with tempfile.TemporaryDirectory() as folder:
        span = [] if "--profile" in arg or "--speed-trace" in arg else ["--duration", repr(duration)]
        start = time.process_time()
        code = main(["simulate", "--preset", "paper", "--settle", "0.5", *span, *arg, "--out",
                     folder + "/bag", "--json"])
        spent = time.process_time() - start
    assert code == 0
    print(spent, file=sys.stderr)
"""


def measure(tree: Path, name: str, duration: float = SHORT_S) -> float:
    """One child process with the code of ``tree``: the real-time factor of a ``solver`` measurement, the CPU
    seconds of a ``simulate`` one (``duration`` recorded seconds; a profile's own duration), the wall seconds of a
    ``process`` one."""
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", MPLBACKEND="Agg")
    env.pop("PYTHONDONTWRITEBYTECODE", None)   # modules from bytecode, as installed (the warm-up writes it)
    kind, arg = MEASUREMENTS[name]
    if kind == "process":
        with tempfile.TemporaryDirectory() as folder:
            started = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "pg_sim_ros.apps.cli", "simulate", "--preset", "paper",
                                   "--settle", "0.5", "--duration", repr(duration), *arg, "--out", folder + "/bag",
                                   "--json"], cwd=tree, env=env, capture_output=True, text=True, timeout=3600)
            wall = time.perf_counter() - started
        if done.returncode != 0:
            raise RuntimeError(f"{name} in {tree}: exit {done.returncode}\n{done.stderr[-2000:]}")
        return wall
    done = subprocess.run([sys.executable, "-c", _CHILD, json.dumps([kind, arg, duration])], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=3600)
    if done.returncode != 0:
        raise RuntimeError(f"{name} in {tree}: exit {done.returncode}\n{done.stderr[-2000:]}")
    lines = (done.stdout if kind == "solver" else done.stderr).strip().splitlines()
    return float(lines[-1])


def _rates(name: str, times: dict[float, float]) -> tuple[float, float | None]:
    """(end to end, per simulated second) of a measurement from its best times: a solver's real-time factor
    (both), a simulate run's 4 s / CPU s and extra s / extra CPU s of the long run (None: a profile)."""
    kind, arg = MEASUREMENTS[name]
    if kind == "solver":
        return times[0.0], times[0.0]
    short = times[SHORT_S]
    if kind == "process":
        return SHORT_S / short, None
    if name in PROFILE_S:
        return PROFILE_S[name] / short, None   # the profile's own duration recorded
    (long_s, long_cpu), = ((d, t) for d, t in times.items() if d != SHORT_S)
    return SHORT_S / short, (long_s - SHORT_S) / (long_cpu - short)


def _text(rate: float | None) -> str:
    return "      -" if rate is None else f"{rate:7.2f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", default=BASELINE, help="git ref of the baseline version")
    parser.add_argument("--repeats", type=int, default=2, help="runs per measurement and version (best kept)")
    parser.add_argument("--long", type=float, default=20.0,
                        help="recorded s of the long simulate run (the per-second rate's; > 4)")
    parser.add_argument("--only", nargs="*", choices=sorted(MEASUREMENTS), help="measurements to run")
    args = parser.parse_args()
    if not args.long > SHORT_S:
        parser.error(f"--long {args.long!r} must be > {SHORT_S:g} s")
    names = args.only or list(MEASUREMENTS)
    results: dict[str, dict[str, tuple[float, float | None]]] = {}
    with tempfile.TemporaryDirectory() as scratch:
        baseline = Path(scratch) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(baseline), args.baseline],
                       check=True, capture_output=True)
        try:
            for tree in (baseline, ROOT):   # each version's kernels compiled, maps (and TVMS pieces) cached first
                measure(tree, "RK4 only")
                for name in names:
                    if MEASUREMENTS[name][0] in ("simulate", "process") and name not in PROFILE_S:
                        measure(tree, name, 0.1)
            print(f"{'':16s} {'baseline':>17s}   {'current':>17s}   current / baseline\n"
                  f"{'':16s} {'4 s':>8s} {'per s':>8s}   {'4 s':>8s} {'per s':>8s}   {'4 s':>6s} {'per s':>6s}")
            for name in names:
                kind, arg = MEASUREMENTS[name]
                durations = [0.0] if kind == "solver" else [SHORT_S] if name in PROFILE_S or kind == "process" \
                    else [SHORT_S, args.long]
                best: dict[str, dict[float, float]] = {"baseline": {}, "current": {}}
                for _ in range(args.repeats):
                    for label, tree in (("baseline", baseline), ("current", ROOT)):
                        for duration in durations:   # best rate of a solver, least CPU of a simulate run
                            value = measure(tree, name, duration)
                            old = best[label].get(duration)
                            best[label][duration] = value if old is None else \
                                max(old, value) if kind == "solver" else min(old, value)
                results[name] = {label: _rates(name, times) for label, times in best.items()}
                (b4, bs), (c4, cs) = results[name]["baseline"], results[name]["current"]
                print(f"{name:16s} {_text(b4)} {_text(bs)}   {_text(c4)} {_text(cs)}   x{c4 / b4:5.2f} "
                      + ("" if bs is None or cs is None else f"x{cs / bs:5.2f}"), flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(baseline)],
                           capture_output=True)
    within = []
    for rpm in ("800", "1234"):   # issue 14: simulate per simulated second within 1.5x of the solver alone
        if f"solver {rpm}" in results and f"simulate {rpm}" in results:
            pairs = {label: results[f"solver {rpm}"][label][1] / results[f"simulate {rpm}"][label][1]
                     for label in ("baseline", "current")}
            within.append(f"solver / simulate per s at {rpm} r/min {pairs['current']:.2f} "
                          f"(baseline {pairs['baseline']:.2f})")
            print(within[-1])
    print(f"speed (simulated or recorded s per CPU s, best of {args.repeats}; baseline {args.baseline}; simulate: "
          f"4-s run end to end / per s over {SHORT_S:g} -> {args.long:g} s): "
          + ", ".join(f"{n} {r['current'][0]:.1f}" + ("" if r['current'][1] is None or n.startswith("solver")
                      or n == "RK4 only" else f" / {r['current'][1]:.1f}")
                      + f" (x{r['current'][0] / r['baseline'][0]:.2f})" for n, r in results.items())
          + ("; " + "; ".join(within) if within else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
