"""Run a simulation to the end and record it: rosbag2 (MCAP) directory and/or a plain ``.npz`` file.

The bag carries the same topics and messages as the live node (:mod:`pg_sim_ros.io.streams`): per ``batch``
samples one acceleration message and one shaft ``JointState``, stamped at the batch's first sample, and the
ground truth of the same samples (``/pg_sim/truth``,
:mod:`pg_sim_ros.simulation.ground_truth`) with its events in the custom data ``pg_sim_ros.ground_truth``. The ``.npz``
holds the whole run as arrays (``time``, ``acceleration``, ``shaft`` at every sample, ``channels``,
``shaft_channels``, ``sample_rate``, ``config_json``, ``kinematics_json``; ``truth`` and ``truth_channels``,
the events ``truth_sun_engagement``, ``truth_ring_engagement`` and ``truth_fault_window`` (E, 3) as
``[start, centre, end]`` times in s (and per extra fault slot ``truth_fault2_sun_engagement`` ...
``truth_fault3_window``), and ``ground_truth_json``; with a profile, ``profile_json``).

An operating profile (:mod:`pg_sim_ros.simulation.profiles`) varies the speed and the load along the run.

Time: the run starts at the sample time t = 0 s (the settle included), which is the epoch ``start_ns``
(integer nanoseconds since 1970-01-01T00:00:00Z) and the segment start of the stream contract
(:mod:`pg_sim_ros.io.contract`): a message's log time and header stamp are ``start_ns + round(k 1e9 / fs)`` of
its first sample k, while the time column keeps t = k / fs itself (s). ``pgsim simulate``
takes the wall clock at the start of the run (or ``--start-time``), so Foxglove shows the date of the run; the
API's default 0 and a sweep's fixed start time keep a recording a function of its parameters only. The epoch
is in the custom data ``pg_sim_ros.start_time`` (``{"epoch_ns", "utc"}``; the ``.npz``: ``start_time_json``).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ..config import Config
from ..dynamics.model import DynamicModel
from ..errors import ConfigError
from ..io.bags import ArrayStreamBagWriter
from ..io.contract import sample_time_ns
from ..io.streams import ACCEL_TOPIC, SHAFTS_TOPIC, TRUTH_TOPIC, accel_spec, joint_rows, run_metadata, truth_spec
from ..simulation.chunk import SHAFT_CHANNELS, SimulationChunk
from ..simulation.ground_truth import TRUTH_CHANNELS, GroundTruth
from ..simulation.profiles import OperatingProfile, ProfileDriver
from ..simulation.solver import Simulator
from .limits import MAX_ARRAY_BYTES, MAX_BATCH, MAX_DURATION_S, MAX_START_NS

__all__ = ["SPAN_SAMPLES", "RunSummary", "progress_stream", "settled_simulator", "simulate"]

#: Samples the solver advances per call at constant operating conditions (0.2 s at 12.8 kHz; whole batches).
SPAN_SAMPLES = 2560


@dataclass(frozen=True)
class RunSummary:
    """What a finished run produced."""

    samples: int
    simulated_s: float
    wall_s: float
    bag: str | None
    npz: str | None
    solver: dict[str, Any]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else float("inf")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"samples": self.samples, "simulated_s": self.simulated_s, "wall_s": round(self.wall_s, 3),
                "real_time_factor": round(self.real_time_factor, 2), "bag": self.bag, "npz": self.npz,
                "solver": self.solver}


def settled_simulator(config: Config, settle: float, profile: OperatingProfile | None = None, *,
                      model: DynamicModel | None = None) -> Simulator:
    """A simulator of ``config`` past its start-up transient: at the profile's start values (if any), advanced by
    ``settle`` seconds that are not recorded (the state starts at the static equilibrium, PHYSICS.md 3).

    Parameters
    ----------
    config : Config
        The run's configuration.
    settle : float
        Time to simulate first (s), >= 0.
    profile : OperatingProfile, optional
        Checked against ``config`` (every speed and torque within the schema's rules) and its t = 0 values set.
    model : DynamicModel, optional
        A model already built from the configuration in force (saves the TVMS computation).

    Raises
    ------
    ConfigError
        On a ``settle`` outside 0 ... :data:`~.limits.MAX_DURATION_S` or a profile value outside the schema's
        rules.
    """
    if not 0.0 <= settle <= MAX_DURATION_S:
        raise ConfigError("settle", f"--settle: {settle!r} s is outside 0 <= S <= {MAX_DURATION_S:g} s")
    if profile is not None:
        profile.validate(config)
        config = config.updated(profile.start_values())
    sim = Simulator(config, model)
    sim.advance(round(settle * sim.sample_rate))
    return sim


def simulate(sim: Simulator, duration: float | None = None, *, profile: OperatingProfile | None = None,
             bag: str | Path | None = None, npz: str | Path | None = None, batch: int = 256,
             start_ns: int = 0, progress: TextIO | None = None) -> RunSummary:
    """Advance ``sim`` by ``duration`` seconds and record every sample with its ground truth.

    Parameters
    ----------
    sim : Simulator
        The simulator, at the start of the part to record.
    duration : float, optional
        Simulated time (s), > 0; rounded to whole samples. Default: the profile's duration.
    profile : OperatingProfile, optional
        Speed and input torque from the first recorded sample on
        (:class:`~pg_sim_ros.simulation.profiles.ProfileDriver`; beyond its duration the last values hold); None
        keeps the configuration's.
    bag : path, optional
        rosbag2 directory to create (must not exist).
    npz : path, optional
        ``.npz`` file to write.
    batch : int
        Samples per bag message (and per integration chunk).
    start_ns : int
        Epoch of the sample time t = 0 (ns since 1970-01-01T00:00:00Z, 0 ... :data:`~.limits.MAX_START_NS`):
        the segment start of the stream contract: log times and stamps are ``start_ns + round(k 1e9 / fs)``
        of each batch's first sample k.
    progress : text stream, optional
        Where to report elapsed time, simulated time and real-time factor (about twice a second).

    Returns
    -------
    RunSummary

    Raises
    ------
    ConfigError
        A duration or batch outside its limit (:mod:`.limits`), an ``.npz`` over
        :data:`~.limits.MAX_ARRAY_BYTES`, or a profile value the configuration schema does not allow (before
        anything is written).
    """
    if duration is None:
        if profile is None:
            raise ConfigError("duration", "--duration: give a duration (s) or a profile to simulate")
        duration = profile.duration
    if not 0.0 < duration <= MAX_DURATION_S:
        raise ConfigError("duration", f"--duration: {duration!r} s is outside 0 < S <= {MAX_DURATION_S:g} s")
    if isinstance(batch, bool) or not isinstance(batch, int) or not 1 <= batch <= MAX_BATCH:
        raise ConfigError("batch", f"--batch: {batch!r} is outside 1 ... {MAX_BATCH} samples per message")
    if isinstance(start_ns, bool) or not isinstance(start_ns, int) or not 0 <= start_ns <= MAX_START_NS:
        raise ConfigError("start_time", f"--start-time: {start_ns!r} ns is outside 0 ... {MAX_START_NS} ns since "
                          "1970-01-01T00:00:00Z")
    total = max(1, round(duration * sim.sample_rate))
    columns = 2 + len(sim.channel_names) + len(SHAFT_CHANNELS) + len(TRUTH_CHANNELS)  # time, channels, shaft, truth
    if npz is not None and 8 * total * columns > MAX_ARRAY_BYTES:
        raise ConfigError("duration", f"--npz: {total} samples of {columns} columns are "
                          f"{8 * total * columns / 2**20:.0f} MiB in memory, over the limit of "
                          f"{MAX_ARRAY_BYTES / 2**20:.0f} MiB (MAX_ARRAY_BYTES); record a bag with --out only, or "
                          "simulate less")
    started = time.perf_counter()
    last_report = started
    blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    driver = ProfileDriver(sim, profile) if profile is not None else None
    truth = GroundTruth(sim.model)
    extra: dict[str, Any] = {"start_time": {"epoch_ns": start_ns, "utc": _utc(start_ns)}}
    if profile is not None:
        extra["profile"] = profile.as_dict()
    specs = [accel_spec(sim, start_ns=start_ns), truth_spec(sim.sample_rate, start_ns=start_ns)]
    writer = ArrayStreamBagWriter(bag, specs, joint_state_topics=[SHAFTS_TOPIC],
                                  custom_data=run_metadata(sim, **extra)) if bag is not None else None
    try:
        done = 0
        # the solver advances a span of whole batches at a time (its per-call cost amortised); along a profile one
        # batch, so that each batch's shaft torques are those of the configuration in force for it
        span = batch if driver is not None else batch * max(1, SPAN_SAMPLES // batch)
        while done < total:
            chunk, truth_block = _advance(sim, driver, truth, min(span, total - done))
            acceleration = chunk.acceleration_block()
            firsts = np.arange(0, chunk.time.size, batch)
            if writer is not None:
                names, positions, velocities, efforts = joint_rows(sim, chunk, firsts)
                for row, first in enumerate(firsts.tolist()):
                    last = first + batch
                    stamp = sample_time_ns(start_ns, round(float(chunk.time[first]) * sim.sample_rate),
                                           sim.sample_rate)
                    writer.write(ACCEL_TOPIC, acceleration[first:last], stamp)
                    writer.write_joint_state(SHAFTS_TOPIC, stamp, names, positions[row], velocities[row],
                                             efforts[row])
                    writer.write(TRUTH_TOPIC, truth_block[first:last], stamp)
            if npz is not None:
                blocks.append((acceleration, chunk.shaft_block(), truth_block))
            done += chunk.time.size
            now = time.perf_counter()
            if progress is not None and (now - last_report > 0.5 or done == total):
                last_report = now
                print(f"\r{now - started:7.1f} s elapsed, {done / sim.sample_rate:9.3f} s simulated, "
                      f"real-time factor {done / sim.sample_rate / (now - started):7.1f}", end="",
                      file=progress, flush=True)
    finally:
        if writer is not None:
            writer.set_custom_data("pg_sim_ros.ground_truth", json.dumps(truth.metadata()))
            writer.close()
        if progress is not None:
            print(file=progress)
    wall = time.perf_counter() - started
    if npz is not None:
        acceleration, shaft, truth_blocks = (np.concatenate(column) for column in zip(*blocks))
        events = {f"truth_{name}": rows for name, rows in truth.events().items()}
        with open(npz, "wb") as handle:  # the name as given (np.savez would append .npz to a path without it)
            np.savez(handle, time=acceleration[:, 0], acceleration=acceleration[:, 1:], shaft=shaft[:, 1:],
                     channels=np.array(sim.channel_names), shaft_channels=np.array(SHAFT_CHANNELS),
                     sample_rate=sim.sample_rate, config_json=json.dumps(sim.config.nested()),
                     kinematics_json=json.dumps(sim.model.kinematics.as_dict()), truth=truth_blocks[:, 1:],
                     truth_channels=np.array(TRUTH_CHANNELS), ground_truth_json=json.dumps(truth.metadata()),
                     **events, **{f"{k}_json": json.dumps(v) for k, v in extra.items()})
    return RunSummary(samples=total, simulated_s=total / sim.sample_rate, wall_s=wall,
                      bag=None if bag is None else str(bag), npz=None if npz is None else str(npz),
                      solver=sim.describe())


def _advance(sim: Simulator, driver: ProfileDriver | None, truth: GroundTruth, count: int
             ) -> tuple[SimulationChunk, np.ndarray]:
    """The next ``count`` samples and their ground truth, following the profile: advanced in pieces that end
    at the profile's changes, so that each piece runs with the TVMS tables in force at its start."""
    chunks, truths = [], []
    while True:
        take = count
        if driver is not None:
            if driver.apply_due():
                truth.follow(sim.model)           # a severity step changes the fault the truth describes
            take = min(count, driver.samples_to_next_change() or count)
        tables = sim.model.tables
        chunk = sim.advance(take)
        chunks.append(chunk)
        truths.append(truth.add(chunk, tables))
        count -= take
        if count == 0:
            break
    if len(chunks) == 1:                          # a span at constant conditions: nothing to join (no copies)
        return chunks[0], truths[0]
    return SimulationChunk.concatenate(chunks), np.concatenate(truths)


def _utc(epoch_ns: int) -> str:
    """ISO 8601 UTC text of an epoch (ns), to the nanosecond: ``2025-06-01T12:00:00.500000000Z``."""
    seconds, nanoseconds = divmod(epoch_ns, 10**9)
    return datetime.fromtimestamp(seconds, timezone.utc).strftime("%Y-%m-%dT%H:%M:%S") + f".{nanoseconds:09d}Z"


def progress_stream() -> TextIO | None:
    """stderr when it is a terminal, else None (no progress lines in logs and pipes)."""
    return sys.stderr if sys.stderr.isatty() else None
