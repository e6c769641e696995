"""The published streams of a run: topic names, message contents and the metadata that describes them.

One definition shared by the live simulator node (:mod:`pg_sim_ros.nodes.simulator`) and ``pgsim simulate``
(bags), so a recording and a live subscription carry the same topics, message types and columns, under the stream
contract of :mod:`pg_sim_ros.io.contract` (version 2). The node ``pg_sim`` publishes on its private names
``~/accel``, ``~/shafts`` and ``~/stream_info``, which resolve to :data:`ACCEL_TOPIC`, :data:`SHAFTS_TOPIC` and
:data:`STREAM_INFO_TOPIC` without a namespace:

- ``accel``: ``std_msgs/msg/Float64MultiArray`` batches, layout ``[("samples", N), ("channels", C)]``,
  column 0 the time since the segment start (s: sample k at k / fs), then one column per acceleration channel
  (m/s^2);
- ``shafts``: ``sensor_msgs/msg/JointState`` once per batch, stamped at the batch's first sample (exact integer
  ns, ``start_ns + round(k 1e9 / fs)``): joints ``sun``, ``carrier`` (angles in [0, 2 pi) rad with their torsional
  vibration, speeds in rad/s, torques in N m: the motor's drive torque and the brake's load torque) and
  ``planet1 .. planetN`` (nominal rotation relative to the carrier, counter-clockwise positive like the others, so
  negative speed; effort 0, the planets idle);
- ``stream_info``: ``std_msgs/msg/String``, latched, the JSON :class:`~pg_sim_ros.io.contract.StreamInfo` of the
  segment (start in ns, rate, columns, units, batch size, segment id, contract version).

A recording (``pgsim simulate``) adds ``truth``: ``std_msgs/msg/Float64MultiArray`` batches in the layout of
``accel``, column 0 the time, then :data:`~pg_sim_ros.simulation.ground_truth.TRUTH_CHANNELS`, the ground truth of
every sample (:mod:`pg_sim_ros.simulation.ground_truth`). Offline the segment starts at 0 ns: column 0 is the
simulation time since the simulator's first sample.

Metadata (bag ``custom_data``, JSON strings): the resolved configuration, the solver facts, the
characteristic frequencies of the gear set (ground truth for analysis) and what each channel measures.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..simulation.chunk import SimulationChunk
from ..simulation.ground_truth import TRUTH_CHANNELS, TRUTH_UNITS
from ..simulation.solver import Simulator
from .bags import StreamSpec
from .contract import INFO_ROLE, segment_id

__all__ = ["ACCEL_TOPIC", "SHAFTS_TOPIC", "STREAM_INFO_TOPIC", "TRUTH_TOPIC", "JointValues", "accel_spec",
           "joint_rows", "joint_values", "run_metadata", "truth_spec"]

ACCEL_TOPIC = "/pg_sim/accel"
SHAFTS_TOPIC = "/pg_sim/shafts"
TRUTH_TOPIC = "/pg_sim/truth"
STREAM_INFO_TOPIC = f"/pg_sim/{INFO_ROLE}"


@dataclass(frozen=True)
class JointValues:
    """The fields of one ``sensor_msgs/msg/JointState``."""

    names: tuple[str, ...]
    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    efforts: tuple[float, ...]


def accel_spec(sim: Simulator, topic: str = ACCEL_TOPIC, *, start_ns: int = 0, segment: str = "",
               batch_size: int = 0) -> StreamSpec:
    """Stream description of the acceleration channels of ``sim`` in a segment starting at ``start_ns`` (ns; 0:
    simulation time), with the id ``segment`` (default :func:`~pg_sim_ros.io.contract.segment_id` of the topic's
    namespace and the start) and ``batch_size`` samples per message (0: the writer takes the first message's)."""
    return StreamSpec(topic=topic, columns=("time", *sim.channel_names),
                      units=("s", *("m/s^2",) * len(sim.channel_names)), sample_rate=sim.sample_rate,
                      description="virtual accelerometers: " + "; ".join(
                          f"{name}: {text}" for name, text in zip(sim.channel_names, sim.channel_descriptions)),
                      start_ns=start_ns, segment=segment or _segment(topic, start_ns), batch_size=batch_size)


def truth_spec(sample_rate: float, topic: str = TRUTH_TOPIC, *, start_ns: int = 0, segment: str = "",
               batch_size: int = 0) -> StreamSpec:
    """Stream description of the ground truth of a run at ``sample_rate`` (Hz)
    (:mod:`pg_sim_ros.simulation.ground_truth`), in the segment of :func:`accel_spec`."""
    return StreamSpec(topic=topic, columns=("time", *TRUTH_CHANNELS), units=("s", *TRUTH_UNITS),
                      sample_rate=sample_rate,
                      description="ground truth per sample: nominal speeds and angles, reference (pitted) tooth in "
                                  "mesh with the sun and the ring, pit lowering the mesh stiffness",
                      start_ns=start_ns, segment=segment or _segment(topic, start_ns), batch_size=batch_size)


def _segment(topic: str, start_ns: int) -> str:
    """The default segment id of a stream: its publisher's name (the topic's namespace) and start."""
    return segment_id(topic.rpartition("/")[0] or "/", start_ns)


def joint_values(sim: Simulator, chunk: SimulationChunk) -> JointValues:
    """Shaft angles, speeds and torques at the first sample of ``chunk``.

    The sun torque is the speed-controlled motor's, ``T_in + J alpha_s - (J / tau) (omega_s - Omega_s)`` with
    ``Omega_s`` and ``alpha_s`` the nominal speed and acceleration; the carrier torque the constant balancing load
    (see :mod:`pg_sim_ros.dynamics.model`).
    """
    names, positions, velocities, efforts = joint_rows(sim, chunk, np.array([0]))
    return JointValues(names=names, positions=tuple(positions[0].tolist()), velocities=tuple(velocities[0].tolist()),
                       efforts=tuple(efforts[0].tolist()))


def joint_rows(sim: Simulator, chunk: SimulationChunk, rows: NDArray[np.intp]
               ) -> tuple[tuple[str, ...], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The fields of :func:`joint_values` at the samples ``rows`` of ``chunk`` at once (e.g. the first sample of
    every batch of a span): joint names, and positions (rad), velocities (rad/s) and efforts (N m) of shape
    ``(len(rows), joints)``."""
    model = sim.model
    kin = model.kinematics
    shaft = chunk.shaft[rows]
    sun_speed, nominal_speed = shaft[:, 2], chunk.nominal_shaft[rows, 2]
    control = model.train_inertia / float(sim.config["operating.speed_control_time"])
    sun_torque = float(sim.config["operating.input_torque"]) + model.train_inertia * chunk.sun_acceleration[rows] \
        - control * (sun_speed - nominal_speed)
    carrier_torque = float(model.force[model.coordinate_index("carrier", 2)] * model.params.carrier.base_radius)
    count = model.params.planet_count
    planet_angle = np.mod(-chunk.planet_rotation[rows], 2 * math.pi)
    planet_speed = -nominal_speed * kin.planet_relative_hz / kin.sun_hz
    names = ("sun", "carrier", *(f"planet{n + 1}" for n in range(count)))
    zeros = np.zeros((rows.size, count))
    positions = np.column_stack([shaft[:, 0], shaft[:, 1], *(planet_angle,) * count])
    velocities = np.column_stack([sun_speed, shaft[:, 3], *(planet_speed,) * count])
    efforts = np.column_stack([sun_torque, np.full(rows.size, carrier_torque), zeros])
    return names, positions, velocities, efforts


def run_metadata(sim: Simulator, **extra: Any) -> dict[str, str]:
    """``custom_data`` entries describing a run of ``sim`` (values are JSON strings)."""
    from .. import __version__

    data = {
        "pg_sim_ros.version": __version__,
        "pg_sim_ros.config": sim.config.nested(),
        # without the table build's wall time: a recording depends on its configuration only
        "pg_sim_ros.solver": {k: v for k, v in sim.describe().items() if k != "table_build_s"},
        "pg_sim_ros.kinematics": sim.model.kinematics.as_dict(),
        "pg_sim_ros.channels": dict(zip(sim.channel_names, sim.channel_descriptions)),
        **{f"pg_sim_ros.{k}": v for k, v in extra.items()},
    }
    return {key: json.dumps(value) for key, value in data.items()}
