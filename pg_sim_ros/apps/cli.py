"""``pgsim``: the command line (info, tvms, modal, simulate, analyze, import, compare, bag, demo, paper, sweep,
replay): its argument parser and the dispatch to the handler of each subcommand (:mod:`.commands`).

Exit codes: 0 on success, 2 on bad input (one line, ``pgsim <command>: error: <input>: <rule>``: numbers
outside their limits (:mod:`.limits`), missing, unreadable, truncated or oversized files, unwritable folders,
configuration rules), 1 when a sweep finished with failed cases, 130 when interrupted (Ctrl-C or SIGTERM). Heavy
imports happen inside the subcommands so that ``pgsim --help`` is instant.

Examples
--------
::

    pgsim info --preset paper
    pgsim info --set gears.planet_count=4 --json
    pgsim tvms --preset paper --set fault.r=0.2 --out out/tvms --json
    pgsim modal --json
    pgsim simulate --duration 5 --out bags/paper_5s
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any, NoReturn

from ..errors import PgSimError
from . import commands
from .limits import (MAX_BATCH, MAX_DURATION_S, MAX_PAPER_DURATION_S, SPEED_SOURCES, band_type, count_type,
                     envelope_band_type, level_pair_type, max_workers, rate_type, seconds_type, start_time_type,
                     teeth_pair_type, threshold_type)
from .process_exit import exit_now

__all__ = ["console_main", "main"]

_EPILOG_INFO = """examples:
  pgsim info --preset paper              resolved configuration and derived quantities
  pgsim info --keys                      every parameter: unit, default, rule, source
  pgsim info --config my.yaml --set gears.planet_count=4 --json
"""
_EPILOG_TVMS = """examples:
  pgsim tvms --out out/tvms                              paper preset (fractal set A, pit r 15 %, delta 64 %)
  pgsim tvms --preset paper-hertz --out out/hertz --json
  pgsim tvms --set roughness.preset=D --set fault.r=0.05 --out out/tvms_d
writes tvms.csv (tables over one planet revolution), tvms_summary.json, tvms_fault.png and
tvms_contact_models.png (Hertz vs fractal sets A-D) into --out.
"""
_EPILOG_MODAL = """examples:
  pgsim modal                                    paper set, mean mesh stiffness
  pgsim modal examples/lin_parker_1999.yaml --json
frequencies include the rigid-body zeros; mode types follow Lin & Parker (1999): rotational (multiplicity 1),
translational (2) and planet (N - 3).
"""
_EPILOG_SIMULATE = """examples:
  pgsim simulate --duration 5 --out bags/paper_5s            paper preset: pit r 15 %, delta 64 %, set A
  pgsim simulate --preset paper-healthy --duration 2 --npz out/healthy.npz
  pgsim simulate my.yaml --set roughness.preset=D --duration 10 --out bags/rough --json
  pgsim simulate --profile examples/profile_runup.yaml --out bags/runup      400 -> 1200 r/min in 3 s
  pgsim simulate --profile examples/profile_steps.yaml --settle 0.5 --npz out/steps.npz
  pgsim simulate --speed-trace examples/speed_trace.csv --out bags/trace     time_s,speed_rpm[,torque_Nm]
the bag holds /pg_sim/accel (std_msgs/msg/Float64MultiArray, layout [samples, channels], column 0 the time
in s) and /pg_sim/shafts (sensor_msgs/msg/JointState per batch), the topics of the live node, the ground
truth /pg_sim/truth (same layout: sun_hz, mesh_hz, sun_angle, carrier_angle, planet_rotation, pit_sun_mesh,
pit_ring_mesh, pit_fault_window, the same per extra fault slot: fault2_sun_mesh ... fault3_window) with each
faulty tooth's engagement and fault-window times in custom data
pg_sim_ros.ground_truth, and the resolved configuration (and profile) in its metadata. A profile (YAML:
speed_rpm and torque_Nm as a number, {steps: ...}, {ramps: ...}, {run_up: ...}, {coast_down: ...} or
{csv: FILE}; see pg_sim_ros.simulation.profiles) sets the speed and load from the first recorded sample; --settle runs
at its start values; --duration defaults to its length.
"""
_EPILOG_IMPORT = """examples:
  pgsim import ../shared/data/cwru/IR007_0.mat --out bags/cwru_ir007        CWRU: 12 000 Hz, g to m/s^2
  pgsim import ../shared/data/cwru/IR007_0.mat --resample 12800 --out bags/cwru_ir007_12k8
  pgsim import rig.csv --units g --out bags/rig                             time column found by its name
  pgsim import rig.tsv --fs 25600 --channel acc_y --channel acc_x --out bags/rig_yx
  pgsim import mic.wav --units 0.981 --out bags/mic                         m/s^2 per full scale
  pgsim import run.mat --fs 5000 --units acc_gearbox=g --units acc_motor=m/s2 --out bags/run
  pgsim import rig.csv --units g --tacho keyphasor --tacho-ppr 1 --tacho-shaft sun --out bags/rig_tacho
formats: .csv/.tsv/.txt/.dat/.asc (delimiter detected), .wav, .npy, .npz, .mat (v4/v5), .tdms (needs nptdms).
the bag holds /pg_sim/accel (column 0 the time in s, then the channels in m/s^2, named as in the file), the
import description (custom data pg_sim_ros.import) and the file's other content (pg_sim_ros.source_metadata);
pgsim analyze reads it like a simulation.
"""
_EPILOG_COMPARE = """examples:
  pgsim compare bags/sim_fractal bags/rig --baseline bags/sim_hertz --out out/compare
  pgsim compare bags/sim out/rig.csv --rig-channel acc_x --out out/compare_rig
writes compare.json (lines found in each with deviations in %, the paper's Table 4; normalised-spectrum and
envelope RMSE, its Table 5; indicators) and spectra_overlay.png, spectra_overlay_db.png, envelope_overlay.png.
"""
_EPILOG_PAPER = """examples:
  pgsim paper --out out/paper                        the paper preset (planet 27, sun 18, ring 72; pit on planet 1)
  pgsim paper --set mesh.sun_planet.damping_ratio=0.05 --out out/paper_damped
writes fig02_contact_stiffness.png ... fig16_fractal_vs_hertz.png, results.json (every number measured),
table4.csv and REPORT.md (each stated result of the paper next to ours, and why they differ). About 15 s.
"""
_EPILOG_SWEEP = """examples:
  pgsim sweep examples/sweep_grid.yaml --out sweeps/grid               local pool, one worker per core
  pgsim sweep examples/sweep_random.yaml --out sweeps/random --workers 2 --format npz
  pgsim sweep spec.yaml --out /shared/sweeps/big --scheduler tcp://10.0.0.5:8786     Dask cluster
the spec names the base configuration, the duration per case and the axes (lists, grids {from, to, num},
random draws {dist, ..., count}), combined as their product or zip; see pg_sim_ros.apps.sweep.spec. Writes
DIR/cases/<case> (one recording per case), DIR/manifest.csv and DIR/manifest.json (parameters, characteristic
frequencies, health label, indicators, path and SHA-256 per case). Re-running skips the complete cases; exit
code 1 when a case failed (its error is in the manifest).
"""
_EPILOG_ANALYZE = """examples:
  pgsim analyze bags/demo_paper_2s --out out/analysis            the recording's own gear set
  pgsim analyze bags/run --channel housing1 --out out/housing
  pgsim analyze ../shared/data/cwru/IR007_0.mat --envelope-band 2000:5000 --out out/cwru_ir
  pgsim analyze ../shared/data/cwru/IR007_0.mat --envelope-band kurtogram --out out/cwru_ir_kurtogram
  pgsim analyze rig.csv --parallel 24:60 --shaft-hz 25 --out out/rig
  pgsim analyze bags/run --baseline bags/healthy --out out/run    alarm on the deviation from a healthy run
writes analysis.json (fs, channel, duration_s, spectrum_peaks, envelope_peaks, envelope_band and
envelope_band_choice (method; with the kurtogram its level and kurtosis), indicators,
lines with theory_hz / detected_hz / amplitude and the cepstrum's rahmonics at the planet fault, carrier, sun
and mesh periods when the gear set is known; with a planetary set the TSA
indicators planet<N>.<name>, the windows under tsa, the alarm and level), baseline.json (this record as a
baseline) and waveform.png, spectrum.png, zoom_low.png, zoom_mesh3.png, spectrogram.png, envelope.png.
"""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, ``pgsim <command>: error: <argument>: <rule>`` (exit 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")


def _add_gear_set_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--preset", default=None, help="planetary gear set from a preset (default: the "
                        "recording's own configuration when it is a pg_sim_ros bag)")
    parser.add_argument("--config", action="append", default=[], metavar="FILE", help="YAML gear set; repeatable")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="assignments",
                        help="override one gear-set parameter, e.g. --set operating.sun_speed_rpm=1000")
    parser.add_argument("--parallel", type=teeth_pair_type, metavar="Z1:Z2",
                        help="a simple gear pair instead of a planetary set (tooth counts)")
    parser.add_argument("--shaft-hz", type=rate_type(), metavar="F", help="input shaft rate (Hz) of --parallel")


def _add_config_options(parser: argparse.ArgumentParser) -> None:
    from ..config import PRESETS

    parser.add_argument("config_file", nargs="?", metavar="CONFIG",
                        help="YAML configuration (plain mapping or ROS 2 params file), applied after --preset")
    parser.add_argument("--preset", default="paper", choices=sorted(PRESETS),
                        help="named parameter set (default: paper)")
    parser.add_argument("--config", action="append", default=[], metavar="FILE",
                        help="YAML file (plain mapping or ROS 2 params file); repeatable, applied in order")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="assignments",
                        help="override one parameter, e.g. --set fault.r=0.2; repeatable")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pgsim`` (also used to generate the CLI reference)."""
    parser = _Parser(prog="pgsim", description="Planetary gearbox vibration simulator: mesh "
                                     "stiffness, dynamics, recordings, analysis, the paper's reproduction and "
                                     "labelled datasets.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    info = sub.add_parser("info", help="print the resolved configuration and derived quantities",
                          epilog=_EPILOG_INFO, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_config_options(info)
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.add_argument("--keys", action="store_true", help="list every parameter of the schema and exit")
    info.add_argument("--markdown", action="store_true",
                      help="list the parameters as the README's Markdown table (implies --keys)")
    info.add_argument("--ros-params", action="store_true",
                      help="print the resolved configuration as a ROS 2 params file (/**: ros__parameters)")
    info.set_defaults(handler=commands.info_command)
    tvms = sub.add_parser("tvms", help="compute and plot the time-varying mesh stiffness tables",
                          epilog=_EPILOG_TVMS, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_config_options(tvms)
    tvms.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    tvms.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    tvms.set_defaults(handler=commands.tvms_command)
    modal = sub.add_parser("modal", help="natural frequencies and mode types of the linearised model",
                           epilog=_EPILOG_MODAL, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_config_options(modal)
    modal.add_argument("--json", action="store_true",
                       help='print {"frequencies_hz": [...], "modes": [{"hz", "type", "multiplicity"}]}')
    modal.set_defaults(handler=commands.modal_command)
    simulate = sub.add_parser("simulate", help="simulate a run and record it (rosbag2 MCAP and/or .npz)",
                              epilog=_EPILOG_SIMULATE, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_config_options(simulate)
    simulate.add_argument("--duration", type=seconds_type(MAX_DURATION_S), metavar="S",
                          help="simulated time (s); required without a profile, else default its length")
    source = simulate.add_mutually_exclusive_group()
    source.add_argument("--profile", metavar="PROFILE.yaml",
                        help="operating profile: speed (r/min) and input torque (N m) over time, see above")
    source.add_argument("--speed-trace", metavar="CSV",
                        help="measured speed trace: columns time_s, speed_rpm[, torque_Nm], linear between rows")
    simulate.add_argument("--out", metavar="DIR", help="rosbag2 directory to create (MCAP storage)")
    simulate.add_argument("--npz", metavar="FILE", help="also (or only) write the run as a numpy .npz file")
    simulate.add_argument("--batch", type=count_type(MAX_BATCH), default=256, metavar="N",
                          help=f"samples per message, 1 ... {MAX_BATCH} (default 256)")
    simulate.add_argument("--settle", type=seconds_type(MAX_DURATION_S, allow_zero=True), default=0.0, metavar="S",
                          help="simulate S seconds first without recording them (the start-up transient)")
    simulate.add_argument("--start-time", type=start_time_type, metavar="T",
                          help="epoch of the run's start (t = 0): ISO 8601 with a time zone, e.g. "
                               "2025-06-01T12:00:00Z, or seconds since 1970; bag log times and stamps are T + t "
                               "(default: the wall clock when the run starts)")
    simulate.add_argument("--json", action="store_true", help="print the run summary as one JSON object")
    simulate.set_defaults(handler=commands.simulate_command)
    analyze = sub.add_parser("analyze", help="analyse a recording (bag, .npz, .csv, CWRU .mat): JSON and figures",
                             epilog=_EPILOG_ANALYZE, formatter_class=argparse.RawDescriptionHelpFormatter)
    analyze.add_argument("source", metavar="BAG_OR_FILE", help="rosbag2 directory, .npz, .csv or CWRU .mat")
    analyze.add_argument("config_file", nargs="?", metavar="CONFIG", help="YAML gear set (planetary)")
    _add_gear_set_options(analyze)
    analyze.add_argument("--topic", help="accel topic of a bag (default /pg_sim/accel)")
    analyze.add_argument("--channel", metavar="NAME", help="channel to analyse (default: the first)")
    analyze.add_argument("--envelope-band", type=envelope_band_type, metavar="LO:HI|psd|kurtogram",
                         help="envelope band (Hz), or the rule that chooses it: psd (default: the strongest "
                              "high-frequency band of the PSD) or kurtogram (the fast kurtogram's maximum)")
    analyze.add_argument("--baseline", metavar="BAG_OR_JSON",
                         help="healthy recording (same channel) or baseline.json: alarm on the deviation from it")
    analyze.add_argument("--threshold", action="append", default=[], type=threshold_type,
                         metavar="NAME=WARN:ERROR",
                         help="absolute alarm levels of an indicator (repeatable), used without --baseline")
    analyze.add_argument("--alarm-z", type=level_pair_type, metavar="WARN:ERROR",
                         help="|z| deviations from the baseline for WARN and ERROR (default 5:10)")
    analyze.add_argument("--speed", choices=SPEED_SOURCES, default="auto",
                         help="carrier angle of the synchronous averages: the gear set's nominal speed, a bag's "
                              "shaft stream, an imported bag's tacho (pgsim import --tacho), or the mesh line "
                              "(default: kinematics for a pg_sim_ros bag, the tacho for an imported bag with one, "
                              "else the mesh line)")
    analyze.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    analyze.add_argument("--json", action="store_true", help="also print analysis.json")
    analyze.set_defaults(handler=commands.analyze_command)
    imp = sub.add_parser("import", help="convert a rig log (CSV, WAV, .npy/.npz, .mat, TDMS) into a bag",
                         epilog=_EPILOG_IMPORT, formatter_class=argparse.RawDescriptionHelpFormatter)
    imp.add_argument("source", metavar="FILE",
                     help="rig log: .csv .tsv .txt .dat .asc .wav .npy .npz .mat .tdms")
    imp.add_argument("--out", required=True, metavar="DIR", help="rosbag2 directory to create (MCAP storage)")
    imp.add_argument("--fs", type=rate_type(), metavar="HZ",
                     help="sample rate of the file when it states none (no time column, .npy, plain .mat)")
    imp.add_argument("--channel", action="append", default=[], metavar="NAME",
                     help="channel to import, by its name in the file; repeatable, sets the order "
                          "(default: all)")
    imp.add_argument("--units", action="append", default=[], metavar="UNIT|NAME=UNIT",
                     help="source unit: g, m/s2 or a factor to m/s^2, for every channel, or NAME=UNIT per channel "
                          "(repeatable); required for .wav")
    imp.add_argument("--resample", type=rate_type(), metavar="HZ", help="resample to this rate (polyphase)")
    imp.add_argument("--time-column", metavar="INDEX|NAME",
                     help="time column of a text log (default: the column named time, timestamp or t)")
    imp.add_argument("--batch", type=count_type(MAX_BATCH), default=1280, metavar="N",
                     help=f"samples per message, 1 ... {MAX_BATCH} (default 1280)")
    imp.add_argument("--tacho", metavar="NAME",
                     help="channel to read as a tacho (pulses per revolution of a shaft), not as an acceleration; "
                          "pgsim analyze takes the carrier angle of its synchronous averages from it")
    imp.add_argument("--tacho-ppr", type=int, default=1, metavar="N",
                     help="tacho pulses per revolution (default 1)")
    imp.add_argument("--tacho-shaft", choices=("carrier", "sun"), default="carrier",
                     help="shaft the tacho is on (default carrier)")
    imp.add_argument("--tacho-level", type=float, metavar="V",
                     help="trigger level, in the channel's unit (default: the middle of its span)")
    imp.add_argument("--tacho-hysteresis", type=float, metavar="V",
                     help="trigger hysteresis, in the channel's unit (default 0.2 of its span)")
    imp.add_argument("--json", action="store_true", help="print the import summary as one JSON object")
    imp.set_defaults(handler=commands.import_command)
    comp = sub.add_parser("compare", help="compare a simulation with a rig log (spectra, lines, RMSE, indicators)",
                          epilog=_EPILOG_COMPARE, formatter_class=argparse.RawDescriptionHelpFormatter)
    comp.add_argument("sim", metavar="SIM", help="simulated recording (bag, .npz, ...)")
    comp.add_argument("rig", metavar="RIG", help="rig recording (bag from pgsim import, .csv, .mat, ...)")
    comp.add_argument("--baseline", metavar="SIM2", help="a second model to compare with the rig (e.g. Hertz)")
    comp.add_argument("--channel", metavar="NAME", help="channel of SIM (and SIM2) (default: the first)")
    comp.add_argument("--rig-channel", metavar="NAME", help="channel of RIG (default: the first)")
    comp.add_argument("--envelope-band", type=band_type, metavar="LO:HI",
                      help="envelope band (Hz); default chosen on the rig")
    _add_gear_set_options(comp)
    comp.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    comp.add_argument("--json", action="store_true", help="print compare.json")
    comp.set_defaults(handler=commands.compare_command)
    bag = sub.add_parser("bag", help="bag maintenance: pgsim bag repair DIR (a recording whose writer was killed)")
    bag_sub = bag.add_subparsers(dest="bag_command", required=True, metavar="ACTION")
    repair = bag_sub.add_parser("repair", help="recover every complete message of a killed recording into a valid "
                                "bag (the damaged original is kept as DIR.damaged)")
    repair.add_argument("path", metavar="DIR", help="rosbag2 directory without metadata.yaml")
    repair.add_argument("--json", action="store_true", help="print the repair report as one JSON object")
    repair.set_defaults(handler=commands.bag_repair_command)
    demo = sub.add_parser("demo", help="live demo: simulator, analyzer and recorder over loopback DDS")
    demo.add_argument("--duration", type=seconds_type(MAX_DURATION_S), default=20.0, metavar="S",
                      help="seconds to run (default 20)")
    demo.add_argument("--bag", metavar="DIR", help="recording to create (default bags/demo_<UTC time>)")
    demo.add_argument("--report", default="out/demo_report", metavar="DIR",
                      help="analysis of the recording (default out/demo_report)")
    demo.set_defaults(handler=commands.demo_command)
    paper = sub.add_parser("paper", help="reproduce the paper's Figs. 2-4, 6-8, 10-12, 16 and Table 4: PNGs, "
                           "results.json and REPORT.md (ours next to the paper's numbers)",
                           epilog=_EPILOG_PAPER, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_config_options(paper)
    paper.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    paper.add_argument("--duration", type=seconds_type(MAX_PAPER_DURATION_S), default=4.5, metavar="S",
                       help="steady-state record per run, rounded up to whole system periods (default 4.5)")
    paper.add_argument("--settle", type=seconds_type(MAX_PAPER_DURATION_S, allow_zero=True), default=1.0,
                       metavar="S",
                       help="start-up time simulated and dropped before each record (default 1.0)")
    paper.set_defaults(handler=commands.paper_command)
    sweep = sub.add_parser("sweep", help="simulate every case of a parameter grid: recordings and a labelled "
                           "manifest (resumable; local pool or Dask)",
                           epilog=_EPILOG_SWEEP, formatter_class=argparse.RawDescriptionHelpFormatter)
    sweep.add_argument("spec", metavar="SPEC.yaml", help="sweep specification (base, duration, axes, combine, seed)")
    sweep.add_argument("--out", required=True, metavar="DIR", help="sweep folder (created if missing; re-run to "
                       "resume)")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=count_type(max_workers()), metavar="N",
                       help=f"local worker processes, 1 ... {max_workers()} (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="Dask distributed scheduler, e.g. "
                       "tcp://host:8786 (DIR on a filesystem shared by every worker)")
    sweep.add_argument("--format", choices=("bag", "npz"), default="bag",
                       help="recording format: rosbag2 MCAP directory (default) or .npz")
    sweep.add_argument("--json", action="store_true", help="print the sweep summary as one JSON object")
    sweep.set_defaults(handler=commands.sweep_command)
    sub.add_parser("replay", add_help=False, help="publish a bag's topics with their original timing "
                   "(pgsim replay BAG [--rate R] [--loop] [--topics T ...] [--remap OLD:=NEW ...]; see "
                   "pgsim replay --help)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pgsim``; returns the exit code: 0 success, 2 bad input (one line on stderr, ``pgsim <command>: error:
    <input>: <rule>``), 130 interrupted (Ctrl-C or SIGTERM; nothing half-written is left), sweeps 1 for failed
    cases. A bad input never prints a traceback; a bug still does."""
    given = list(sys.argv[1:] if argv is None else argv)
    if given[:1] == ["replay"]:  # its own parser: keeps --ros-args and OLD:=NEW remaps intact
        from ..nodes.replay import main as replay

        return replay(given[1:], prog="pgsim replay")
    args = build_parser().parse_args(given)
    name = " ".join(filter(None, ("pgsim", args.command, getattr(args, "bag_command", None))))
    with _sigterm_as_interrupt():
        try:
            return int(args.handler(args))
        except KeyboardInterrupt:
            print(f"{name}: interrupted; no partial output was left", file=sys.stderr)
            return 130
        except PgSimError as exc:
            print(f"{name}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        except OSError as exc:  # a file or folder given on the command line: missing, unreadable, unwritable, full
            print(f"{name}: error: {_os_error(exc)}", file=sys.stderr)
    return 2


def _os_error(exc: OSError) -> str:
    """``<file>: <reason>`` of an OSError (its own text when it names no file)."""
    if exc.filename is None or not exc.strerror:
        return " ".join(str(exc).split())
    files = f"{exc.filename}" + (f" -> {exc.filename2}" if exc.filename2 is not None else "")
    return f"{files}: {exc.strerror}"


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """While a command runs, SIGTERM raises KeyboardInterrupt like Ctrl-C, so its staged output is removed and the
    nodes of ``pgsim demo`` are stopped (main thread only; the previous handler is restored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def console_main() -> NoReturn:
    """The ``pgsim`` console script: :func:`main`, then :func:`~.process_exit.exit_now` with its exit code (the
    interpreter's teardown skipped once the command is done)."""
    exit_now(main())


if __name__ == "__main__":
    console_main()
