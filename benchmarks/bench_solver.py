"""Benchmark: the streaming solver of the paper preset on one core (not a test).

Measures, on ``resolve_config("paper")`` (fractal TVMS set A, pit, backlash, 12.8 kHz):

  1. Real-time factor (simulated s / wall s) of the production path: a :class:`Simulator` advances two planet
     revolutions (3600 samples; builds the transition tables and settles, timed separately as "table build"),
     then ``advance(1280)`` is timed over ``--rtf-seconds`` of simulated time. The same for the plain RK4 path
     (``solver.table_memory_mb = 0``) for reference.
  2. Accuracy against a converged reference: the stiffness pieces refined (``tvms.piece_nodes`` 13 -> 25) and
     the RK4 step a quarter (``solver.substeps = 4 x default``), plain RK4; both runs start at the static
     equilibrium; after ``--settle`` s, the relative RMS error rms(a - a_ref) / rms(a_ref) of every
     acceleration channel over ``--window`` s. (It includes the resolution of the stiffness representation:
     the contact events are exact in both, the pieces between them converge spectrally.)
  3. ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6) on the same right-hand side
     (:func:`pg_sim_ros.simulation.integrator.rhs`, the stiffness piece looked up at every evaluation, so the
     adaptive solver meets the stiffness jumps as a discontinuous right-hand side) over a short window
     (``--ivp-ms``) that starts at the production run's state ~10 ms before the pitted tooth's first mesh in the
     accuracy window. Its output (the channels formed from the prefilter outputs at the sample times) and the
     production path's (the same, before decimation) over that window are both compared with the converged
     reference run from the same start state; wall time per simulated second of both gives the speed ratio. At
     rtol 1e-6 solve_ivp is more accurate than the production step, so the same window is also solved at
     looser rtol (atol scaled alike) and the cheapest setting at least as accurate as ours on every channel
     gives the speed ratio at equal accuracy, the one the target applies to.

Timings: the production RTF is the median of ``--rtf-runs`` runs, solve_ivp the best of ``--ivp-runs`` (which
favours solve_ivp).

``--map-path REF`` measures instead the constant-speed map path side by side with the commit ``REF`` (checked out
into a temporary git worktree): in fresh processes, alternating versions ``--rtf-runs`` times (best kept), the CPU
seconds of 30 ``advance(1280)`` (3 s simulated, after 0.5 s) at 800 and 1234 r/min, of the map path's kernels
(``general.advance`` and, where it exists, ``blocks.block_primitives``) and of the whole ``advance``.

Every timed part runs on one core (NUMBA_NUM_THREADS=1 and the BLAS thread variables are set before numpy and
numba are imported, and the process is pinned to one CPU; the table build therefore runs single-threaded as
well). The last line printed is the claim with the measured numbers. Run with the venv python:

    .venv/bin/python benchmarks/bench_solver.py [--rtf-seconds 3] [--rtf-runs 7] [--ivp-ms 40] [--ivp-runs 3]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"          # one core: before numpy and numba are imported

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numba  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402
from numpy.typing import NDArray  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from pg_sim_ros.config import resolve_config  # noqa: E402
from pg_sim_ros.dynamics.model import DynamicModel  # noqa: E402
from pg_sim_ros.simulation import integrator  # noqa: E402
from pg_sim_ros.simulation.engine import channels  # noqa: E402
from pg_sim_ros.simulation.solver import Simulator  # noqa: E402

TARGET_RTF = 50.0            # production path, simulated s per wall s
TARGET_ERROR = 0.01          # relative RMS error vs the converged reference, every channel
TARGET_SPEEDUP = 300.0       # solve_ivp wall time / ours, at equal or better accuracy
WARMUP_SAMPLES = 3600        # two planet revolutions of the paper preset
CHUNK = 1280                 # samples per timed advance() call (0.1 s)
REFINED_NODES = 25           # tvms.piece_nodes of the converged reference (13 by default)
IVP_RTOL = 1e-6
ATOL_FRACTION = IVP_RTOL     # atol = this x the largest magnitude of the state group (see ivp_tolerances)
IVP_SCAN = (1e-5, 3e-5, 1e-4, 3e-4, 1e-3)   # looser rtol (atol scaled alike): solve_ivp at our accuracy


_MAP_PATH_CHILD = r"""
import json, sys, time
from pg_sim_ros.config import resolve_config
from pg_sim_ros.simulation import engine, general
from pg_sim_ros.simulation.solver import Simulator
spent = [0.0]
def timed(kernel):
    def run(*args):
        started = time.process_time()
        out = kernel(*args)
        spent[0] += time.process_time() - started
        return out
    return run
general.advance = timed(general.advance)
if hasattr(engine, "block_primitives"):
    engine.block_primitives = timed(engine.block_primitives)
sim = Simulator(resolve_config("paper", overrides={"operating.sun_speed_rpm": float(sys.argv[1])}))
sim.advance(6400)
spent[0] = 0.0
started = time.process_time()
for _ in range(30):
    sim.advance(1280)
print(json.dumps([spent[0], time.process_time() - started]))
"""


def map_path(baseline: str, runs: int) -> int:
    """The ``--map-path`` comparison (module notes); prints a table and the claim."""
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as scratch:
        other = Path(scratch) / "baseline"
        subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", str(other), baseline], check=True,
                       capture_output=True)
        try:
            best: dict[tuple[str, float], list[float]] = {}
            for _ in range(runs):
                for label, tree in (("baseline", other), ("current", root)):
                    for rpm in (800.0, 1234.0):
                        env = dict(os.environ, PYTHONPATH=str(tree))
                        done = subprocess.run([sys.executable, "-c", _MAP_PATH_CHILD, str(rpm)], cwd=tree, env=env,
                                              capture_output=True, text=True, timeout=1800, check=True)
                        kernel, whole = json.loads(done.stdout.strip().splitlines()[-1])
                        old = best.get((label, rpm), [math.inf, math.inf])
                        best[(label, rpm)] = [min(old[0], kernel), min(old[1], whole)]
        finally:
            subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(other)], capture_output=True)
    print(f"CPU s per 3 s simulated, best of {runs}, baseline {baseline}")
    claims = []
    for rpm in (800.0, 1234.0):
        (bk, bw), (ck, cw) = best[("baseline", rpm)], best[("current", rpm)]
        print(f"{rpm:6.0f} r/min  map path {bk:.4f} -> {ck:.4f} s (x{bk / ck:.2f})   whole advance {bw:.4f} -> "
              f"{cw:.4f} s (x{bw / cw:.2f})")
        claims.append(f"{rpm:.0f} r/min map path x{bk / ck:.2f}, solver x{bw / cw:.2f}")
    print("map path against " + baseline + ": " + ", ".join(claims))
    return 0


def rel_rms(a: NDArray[np.float64], ref: NDArray[np.float64]) -> NDArray[np.float64]:
    """rms(a - ref) / rms(ref) per column."""
    out: NDArray[np.float64] = np.sqrt(np.mean((a - ref) ** 2, axis=0) / np.mean(ref ** 2, axis=0))
    return out


def time_advance(sim: Simulator, seconds: float) -> tuple[float, float, float]:
    """Advance ``sim`` in chunks of CHUNK samples for at least ``seconds`` simulated; (simulated s, wall s,
    fraction of samples from the transition tables)."""
    chunks = max(1, math.ceil(seconds * sim.sample_rate / CHUNK))
    fast = 0
    start = time.perf_counter()
    for _ in range(chunks):
        fast += int(np.count_nonzero(sim.advance(CHUNK).fast))
    wall = time.perf_counter() - start
    return chunks * CHUNK / sim.sample_rate, wall, fast / (chunks * CHUNK)


def filter_outputs(sim: Simulator, states: NDArray[np.float64]) -> NDArray[np.float64]:
    """Primitive signals (prefilter outputs) of states (rows ``[q, q', z]``), as the solver reads them."""
    n = sim.model.dof
    order = 2 * sim._setup.system.f_w0.size
    count = sim._setup.system.prim_acc.size
    cols = [2 * n + s * order + order - 2 for s in range(count)]
    return states[:, cols]


def point_channels(sim: Simulator, primitives: NDArray[np.float64], times: NDArray[np.float64],
                   dtheta: NDArray[np.float64]) -> NDArray[np.float64]:
    """The acceleration channels formed from prefilter outputs at internal points (times in s, their rotation
    advances in rad), as the engine forms them before the resampler."""
    segment = sim._engine.segment
    carrier, carrier_hz = segment.motion.carrier(times)
    advance = dtheta * (carrier_hz / sim.model.kinematics.planet_relative_hz)
    out = np.empty((times.size, len(sim.channel_names)))
    channels(sim.model, sim._setup, np.ascontiguousarray(primitives), carrier, advance, out)
    return out


def engine_at(sim: Simulator, samples: int) -> tuple[int, NDArray[np.float64]]:
    """Advance ``sim`` by ``samples`` and return its engine's next internal point and the state there."""
    sim.advance(samples)
    engine = sim._engine
    return engine.computed, engine.x.copy()


def raw_window(sim: Simulator, point: int, x0: NDArray[np.float64] | None, count: int
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]:
    """The channels of ``sim``'s engine at its internal points ``point .. point + count - 1``, before the
    resampler: its own path from where it is (the production run, already at ``point``), or, given the state
    ``x0``, plain RK4 up to ``point`` and from ``x0`` there (a reference on the same grid). Also the points'
    times (s), rotation advances (rad) and the rotation at ``point`` (rad)."""
    engine = sim._engine
    held = len(engine.points)
    if x0 is None:
        engine.extend_to(engine.last_time + count * sim._setup.dt)
    else:
        engine._integrate(point - engine.computed, 1, False, False)
        engine.x = x0.copy()
        held = len(engine.points)
        engine._integrate(count, 1, False, False)
    segment = engine.segment
    n = np.arange(point - segment.first, point - segment.first + count)
    times, theta, dtheta, _ = segment.kinematics_of(n)
    return engine.values[held:held + count].copy(), times, dtheta, float(theta[0])


def ivp_tolerances(sim: Simulator, samples: NDArray[np.float64]) -> NDArray[np.float64]:
    """Absolute tolerance per state component: ATOL_FRACTION x the largest magnitude, over ``samples`` (states
    of the settled production run), of the component's group: q (m), q' (m/s), and the filter states of each
    primitive signal (m/s^2 or N). Per group rather than per component, because by symmetry some coordinates
    (the centres' x, y) sit at ~1e-13 m of rounding noise: a per-component scale would ask for 1e-19 m there."""
    n = sim.model.dof
    order = 2 * sim._setup.system.f_w0.size
    atol = np.empty(samples.shape[1])
    groups = [slice(0, n), slice(n, 2 * n)] + [slice(2 * n + s * order, 2 * n + (s + 1) * order)
                                                for s in range(sim._setup.system.prim_acc.size)]
    for group in groups:
        atol[group] = ATOL_FRACTION * float(np.max(np.abs(samples[:, group])))
    return atol


def run_ivp(sim: Simulator, x0: NDArray[np.float64], theta0: float, t_eval: NDArray[np.float64],
            atol: NDArray[np.float64], rtol: float = IVP_RTOL, runs: int = 1
            ) -> tuple[float, Any, NDArray[np.float64]]:
    """solve_ivp RK45 from ``x0`` at rotation ``theta0`` over the times ``t_eval`` (s from 0); (best wall s of
    ``runs``, result, primitives at those times)."""
    system = sim._setup.system
    rate = float(system.rate)
    forces = np.zeros(system.mesh_idx.shape[0])
    rhs = integrator.rhs
    pieces = sim.model.mesh_pieces
    b0 = float(pieces.breaks[0])

    def fun(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        dx = np.empty_like(x)
        theta = theta0 + rate * t
        piece, _ = pieces.piece_of(theta)
        rhs(theta, b0 + (theta - b0) % (2.0 * math.pi), int(piece), x, dx, integrator.NONLINEAR, system, forces)
        return dx

    fun(0.0, x0)                                                  # compile/load the signature before timing
    wall = np.inf
    for _ in range(runs):
        start = time.perf_counter()
        result = solve_ivp(fun, (0.0, float(t_eval[-1])), x0, method="RK45", rtol=rtol, atol=atol,
                           t_eval=t_eval)
        wall = min(wall, time.perf_counter() - start)
    if not result.success:
        raise RuntimeError(f"solve_ivp failed: {result.message}")
    return wall, result, filter_outputs(sim, result.y.T)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rtf-seconds", type=float, default=3.0, help="simulated s timed per path (>= 3)")
    parser.add_argument("--rtf-runs", type=int, default=7, help="timed runs of the production path (median)")
    parser.add_argument("--ivp-runs", type=int, default=3, help="timed runs of each solve_ivp setting (best)")
    parser.add_argument("--settle", type=float, default=0.2, help="s before the accuracy window")
    parser.add_argument("--window", type=float, default=0.5, help="accuracy window (s)")
    parser.add_argument("--ivp-ms", type=float, default=40.0, help="solve_ivp window (ms of simulated time)")
    parser.add_argument("--map-path", metavar="REF", help="only the map path, side by side with commit REF")
    args = parser.parse_args()
    if args.map_path:
        return map_path(args.map_path, args.rtf_runs)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    numba.set_num_threads(1)

    cfg = resolve_config("paper")
    started = time.perf_counter()
    model = DynamicModel.from_values(cfg)        # the TVMS tables; shared by every simulator below
    model_seconds = time.perf_counter() - started
    cfg_rk4 = resolve_config("paper", overrides={"solver.table_memory_mb": 0})

    # ---------------------------------------------------------------- 1. real-time factor
    prod = Simulator(cfg, model)
    default_substeps = prod.substeps
    info = prod.describe()
    started = time.perf_counter()
    prod.advance(WARMUP_SAMPLES)
    warmup = time.perf_counter() - started
    runs = [time_advance(prod, args.rtf_seconds) for _ in range(args.rtf_runs)]
    rtfs = sorted(r[0] / r[1] for r in runs)
    sim_s, wall_s, fast_fraction = sorted(runs, key=lambda r: r[0] / r[1])[len(runs) // 2]   # the median run
    rtf = sim_s / wall_s

    plain = Simulator(cfg_rk4, model)
    plain.advance(CHUNK)                                           # load the compiled kernel
    plain_sim_s, plain_wall_s, _ = time_advance(plain, args.rtf_seconds)
    plain_rtf = plain_sim_s / plain_wall_s

    print(f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"numba {numba.__version__}, 1 thread (NUMBA_NUM_THREADS=1), "
          f"cpu {sorted(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else '?'}")
    print(f"paper preset: {model.dof} dof, state size {prod._setup.size}, channels {', '.join(prod.channel_names)}; "
          f"{default_substeps} RK4 steps/sample (h = {info['internal_step_s']:.3e} s), highest natural frequency "
          f"{info['highest_natural_frequency_hz']:.0f} Hz, {info['samples_per_planet_revolution']:g} "
          f"samples/planet revolution, table block {info['table_block']}")
    print(f"model build (TVMS tables) {model_seconds:.2f} s; warm-up {WARMUP_SAMPLES} samples {warmup:.2f} s, of "
          f"which table build {prod.describe()['table_build_s']:.2f} s (single-threaded here; the rest is numba "
          f"compilation or cache loading)")

    # ---------------------------------------------------------------- 2. accuracy vs the converged reference
    rate = prod.sample_rate
    block = prod._setup.block
    k0 = block * round(args.settle * rate / block)
    window = block * round(args.window * rate / block)
    ivp_count = block * round(args.ivp_ms * 1e-3 * rate / block)
    cfg_fine = resolve_config("paper", overrides={"solver.table_memory_mb": 0, "tvms.piece_nodes": REFINED_NODES,
                                                  "solver.substeps": math.floor(4 * default_substeps)})
    fine_model = DynamicModel.from_values(cfg_fine)
    fine = Simulator(cfg_fine, fine_model)
    prod2 = Simulator(cfg, model)
    plain2 = Simulator(cfg_rk4, model)
    a_ref = np.concatenate([fine.advance(k0).acceleration, fine.advance(window).acceleration])[k0:]
    a_prod = np.concatenate([prod2.advance(k0).acceleration, prod2.advance(window).acceleration])[k0:]
    a_plain = np.concatenate([plain2.advance(k0).acceleration, plain2.advance(window).acceleration])[k0:]
    err_prod = rel_rms(a_prod, a_ref)
    err_plain = rel_rms(a_plain, a_ref)
    print(f"accuracy window {k0 / rate:.2f} ... {(k0 + window) / rate:.2f} s ({window} samples), reference "
          f"{4 * default_substeps} RK4 steps/sample and {REFINED_NODES} nodes per stiffness piece, both from the "
          f"static equilibrium at t = 0")

    # ---------------------------------------------------------------- 3. solve_ivp on the same rhs
    # the solve_ivp window starts at k1, ~10 ms before the pitted tooth's first contact after k0
    period = int(round(rate / model.kinematics.planet_relative_hz))
    lead = block * round(0.010 * rate / block)
    fault = model.tables.fault_interval(model.tables.pit_flank) if model.tables.pit_planet is not None else None
    k1 = k0
    if fault is not None:
        first_pit = math.ceil(fault[0] / (2.0 * math.pi) * period)   # sample within the revolution
        k_pit = first_pit + period * math.ceil((k0 + lead - first_pit) / period)
        k1 = block * ((k_pit - lead) // block)
    k1 = min(k1, k0 + window - ivp_count)
    probe = Simulator(cfg, model)                                  # the production run at sample k1
    point, x0 = engine_at(probe, k1)
    points = int(round(ivp_count * probe._setup.points_per_sample))
    a_prod_w, times, dtheta, theta0 = raw_window(probe, point, None, points)
    a_ref_local = raw_window(Simulator(cfg_fine, fine_model), point, x0, points)[0]
    scan = Simulator(cfg, model)                                   # atol scales from the settled production run
    scan.advance(k1 - ivp_count)
    states = []
    for _ in range(ivp_count // block):
        scan.advance(block)
        states.append(scan._engine.x.copy())
    atol = ivp_tolerances(prod2, np.array(states))
    fault_samples = 0
    if fault is not None:
        window_theta = theta0 + np.concatenate([[0.0], np.cumsum(dtheta[:-1])])
        fault_samples = int(np.count_nonzero(np.mod(window_theta - fault[0], 2.0 * math.pi) < fault[1] - fault[0]))
        fault_samples = round(fault_samples / probe._setup.points_per_sample)
    ivp_sim_s = ivp_count / rate
    err_prod_local = rel_rms(a_prod_w, a_ref_local)
    ivp: dict[float, dict[str, Any]] = {}
    for rtol in (IVP_RTOL, *IVP_SCAN):          # rtol 1e-6 as asked, then looser: scipy at our accuracy
        wall, result, p_ivp = run_ivp(prod2, x0, theta0, times - times[0], atol * (rtol / IVP_RTOL), rtol,
                                       args.ivp_runs)
        a_ivp = point_channels(probe, p_ivp, times, dtheta)
        ivp[rtol] = {"per_s": wall / ivp_sim_s, "wall": wall, "nfev": result.nfev,
                     "local": rel_rms(a_ivp, a_ref_local)}
    ours_per_s = wall_s / sim_s
    main_ivp = ivp[IVP_RTOL]
    speedup = main_ivp["per_s"] / ours_per_s

    def at_our_accuracy(key: str, ours: NDArray[np.float64]) -> float | None:
        """The cheapest scanned rtol whose error (against reference ``key``) is <= ours on every channel."""
        matching = [r for r in ivp if np.all(ivp[r][key] <= ours)]
        return min(matching, key=lambda r: ivp[r]["per_s"]) if matching else None

    equal_rtol = at_our_accuracy("local", err_prod_local)
    equal_speedup = ivp[equal_rtol]["per_s"] / ours_per_s if equal_rtol is not None else float("nan")

    # ---------------------------------------------------------------- table
    names = prod.channel_names
    print(f"{'measurement':46s} {'value':>12s}   {'note'}")
    rows = [
        ("RTF production (tables), median", f"{rtf:.0f}",
         f"{sim_s:g} s simulated in {wall_s:.3f} s, {100 * fast_fraction:.1f} % table samples; "
         f"{len(rtfs)} runs: " + ", ".join(f"{r:.0f}" for r in rtfs)),
        ("RTF plain RK4 (table_memory_mb=0)", f"{plain_rtf:.1f}", f"{plain_sim_s:g} s simulated in "
                                                                  f"{plain_wall_s:.3f} s"),
        ("tables / plain RK4 speed", f"{rtf / plain_rtf:.0f}x", ""),
    ]
    for i, name in enumerate(names):
        rows.append((f"error vs converged, {name}", f"{100 * err_prod[i]:.3f} %",
                     f"plain RK4 {100 * err_plain[i]:.3f} %, {args.window:g} s window"))
    rows += [
        ("ours (production), wall per simulated s", f"{ours_per_s * 1e3:.2f} ms", "from the median RTF run"),
        ("solve_ivp RK45 rtol 1e-6, wall per sim. s", f"{main_ivp['per_s']:.2f} s",
         f"best of {args.ivp_runs}: {main_ivp['wall']:.2f} s for {ivp_sim_s * 1e3:g} ms ({ivp_count} samples), "
         f"{main_ivp['nfev']} rhs calls"),
        ("speed ratio solve_ivp rtol 1e-6 / ours", f"{speedup:.0f}x", ""),
    ]
    for i, name in enumerate(names):
        rows.append((f"{ivp_sim_s * 1e3:g} ms window error, ours, {name}", f"{100 * err_prod_local[i]:.3f} %",
                     f"solve_ivp rtol 1e-6 {100 * main_ivp['local'][i]:.4f} %"))
    for name, value, note in rows:
        print(f"{name:46s} {value:>12s}   {note}")
    print(f"window errors are against the converged reference run from the production state at t = {k1 / rate:g} s, "
          f"the state solve_ivp starts from ({fault_samples} of the window's samples have the pit lowering a "
          f"mesh), on the channels before decimation")
    print(f"solve_ivp atol per state group = rtol x its largest magnitude in the settled run (rtol 1e-6: q "
          f"{atol[0]:.1e} m, q' {atol[model.dof]:.1e} m/s, filter states "
          + ", ".join(f"{a:.1e}" for a in atol[2 * model.dof::2 * prod2._setup.system.f_w0.size])
          + " m/s^2 or N)")
    print(f"{'solve_ivp RK45 rtol':>20s} {'wall/sim. s':>12s} {'rhs calls':>10s} {'x ours':>8s}   "
          + "  ".join(f"{name:>12s}" for name in names))
    for rtol, r in ivp.items():
        mark = "  <- our accuracy" if rtol == equal_rtol else ""
        print(f"{rtol:>20.0e} {r['per_s']:>10.2f} s {r['nfev']:>10d} {r['per_s'] / ours_per_s:>7.0f}x   "
              + "  ".join(f"{100 * e:>10.4f} %" for e in r["local"]) + mark)
    print(f"{'ours (production)':>20s} {ours_per_s * 1e3:>9.2f} ms {'':>10s} {'':>8s}   "
          + "  ".join(f"{100 * e:>10.4f} %" for e in err_prod_local))

    ok_rtf = rtf >= TARGET_RTF
    max_err = float(np.max(err_prod))
    ok_err = max_err <= TARGET_ERROR
    ours_e, ivp_e = float(err_prod_local[0]), float(main_ivp["local"][0])
    ok_equal = equal_rtol is not None and equal_speedup >= TARGET_SPEEDUP
    if ours_e > ivp_e:
        print(f"note: at rtol 1e-6 solve_ivp is {ours_e / ivp_e:.0f}x more accurate than ours on {names[0]} "
              f"({100 * ivp_e:.4f} % vs {100 * ours_e:.3f} %), so {speedup:.0f}x is not at equal accuracy; at our "
              f"accuracy " + (f"(rtol {equal_rtol:.0e}) ours is {equal_speedup:.0f}x faster" if equal_rtol else
                              "no scanned rtol was as accurate as ours"))
    def verdict(ok: bool) -> str:
        return "PASS" if ok else "FAIL"

    equal_text = (f"{equal_speedup:.0f}x faster than solve_ivp at equal accuracy (rtol {equal_rtol:.0e})"
                  if equal_rtol is not None else "no solve_ivp run as accurate as ours")
    print(f"solver: RTF {rtf:.0f} (>= {TARGET_RTF:g}) {verdict(ok_rtf)}, error vs converged {100 * max_err:.2f} % "
          f"(<= {100 * TARGET_ERROR:g} %) {verdict(ok_err)}, {speedup:.0f}x faster than solve_ivp RK45 rtol 1e-6 "
          f"(its error {100 * ivp_e:.4f} % vs ours {100 * ours_e:.3f} %), {equal_text} "
          f"(>= {TARGET_SPEEDUP:g}x) {verdict(ok_equal)}")
    return 0

if __name__ == "__main__":
    sys.exit(main())
