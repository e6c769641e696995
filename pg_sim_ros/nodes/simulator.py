"""Node ``pg_sim``: the virtual 12.8 kHz vibration sensor of a planetary gearbox, streamed over ROS 2.

Run it with ``ros2 run pg_sim_ros simulator`` (colcon install) or ``pg-sim-node`` (pip venv); with no
parameters it streams the ``paper`` preset in real time. Every schema key is a ROS parameter of the same
dotted name (``--ros-args --params-file config/paper.yaml``, ``-p fault.r:=0.2``); runtime changes are
validated in the on-set callback (a rejected change returns the reason and leaves the model untouched) and
put in force between two batches, with no gap in the stream. At start-up an unknown parameter (``-p
gears.sun_teth:=20``, a typo in a params file) and a params file with no section for this node are errors (exit
code 2, one line with the suggestion the CLI gives), not silently ignored.

Topics (publishers reliable, REP 2003; see :mod:`pg_sim_ros.io.streams` for the contents and
:mod:`pg_sim_ros.io.contract` for the stream contract):

- ``~/accel`` (``std_msgs/msg/Float64MultiArray``): ``batch_size`` samples per message, column 0 the time since
  the segment start (s, sample k at k / fs), then the acceleration channels (m/s^2);
- ``~/stream_info`` (``std_msgs/msg/String``, latched: reliable, transient local, depth 1): the JSON description
  of the segment (start in integer ns of the node clock, rate, columns, units, batch size, segment id, contract
  version), published before the first batch; a node run is one segment;
- ``~/shafts`` (``sensor_msgs/msg/JointState``): sun, carrier and planet angles, speeds and torques, once per
  batch, stamped at the batch's first sample (exact integer ns, ``start_ns + round(k 1e9 / fs)``);
- ``~/truth`` (``std_msgs/msg/Float64MultiArray``, with ``publish_truth:=true``; off by default, it is 3.75 times
  the accel stream's data): the ground truth of the same samples in the same layout, columns
  ``time`` and :data:`pg_sim_ros.simulation.ground_truth.TRUTH_CHANNELS` (nominal speeds and angles, the pitted tooth in
  mesh with the sun and the ring, the fault window); the recorder records it by default when it is there;
- ``/diagnostics`` (``diagnostic_msgs/msg/DiagnosticArray``, 1 Hz): state, real-time factor, batches,
  overruns, last change, TVMS rebuilds, the segment; WARN when behind real time, ERROR when the solver diverged
  (the node then stops publishing until a parameter change lets it go on).

Pacing runs on the steady clock (``realtime_factor``: 1 real time, > 1 faster, 0 as fast as possible), so it
works with ``use_sim_time``; each batch is computed ahead and published when its last sample is due, by a
timer whose period is the batch period (no busy polling: about 2 % of a core at real time).
"""

from __future__ import annotations

import array
import difflib
import sys
import time
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
# The mesh stiffness computation imports these where it uses them (a run whose stiffness pieces are cached needs
# neither); the live node takes them at its start, not in a parameter change that computes new pieces.
import scipy.integrate  # noqa: F401
import scipy.optimize  # noqa: F401
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from ..config import SCHEMA, read_yaml, resolve_config
from ..errors import ConfigError, PgSimError
from ..io.bags import describe_segment
from ..io.contract import StreamInfo, sample_time_ns, segment_id
from ..io.streams import accel_spec, joint_values, truth_spec
from ..params_files import SIMULATOR_NODE, node_key_matches, params_file_sections
from ..simulation.chunk import SimulationChunk
from ..simulation.ground_truth import GroundTruth
from ..simulation.solver import PreparedChange, SimulationDiverged, Simulator
from .common import INFO_QOS, array_layout, params_files, run_node
from .pacing import Pacer
from .ros_parameters import descriptor, ros_value

__all__ = ["SimulatorNode", "main"]

NODE_NAME = SIMULATOR_NODE
DEFAULT_BATCH = 1280
#: Read-only parameters derived from the model (declared once it is built; a value given for them is ignored, as
#: in a params file dumped from a running node).
DERIVED = ("sample_rate", "channel_names", "units")
#: History depth of the stream publishers (messages).
PUBLISH_DEPTH = 200
_FAST_TICK = 0.001  # s between timer calls at realtime_factor 0 (each publishes for up to 50 ms)


class _Batch(NamedTuple):
    """A batch computed ahead: the samples and, with ``publish_truth``, their ground truth."""

    chunk: SimulationChunk
    truth: np.ndarray | None


class SimulatorNode(Node):
    """The simulator node; ``simulator`` may be passed in (tests), else it is built from the parameters.

    ``params_files`` are the ``--params-file`` arguments of the command line (:func:`main` passes them): each must
    hold a section for this node.

    Raises
    ------
    ConfigError, ModelError
        When the start-up parameters are invalid (the message names the parameter and the rule), a parameter is
        unknown, or a params file has no section for this node.
    """

    def __init__(self, *, simulator: Simulator | None = None, node_name: str = NODE_NAME,
                 params_files: Sequence[str] = (), **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        defaults = simulator.config if simulator is not None else resolve_config("paper")
        for p in SCHEMA:
            self.declare_parameter(p.key, ros_value(defaults[p.key]), descriptor(p))
        self.declare_parameter("batch_size", DEFAULT_BATCH, ParameterDescriptor(
            description="Samples per ~/accel message [-]; fixed at start-up.", read_only=True))
        self.declare_parameter("realtime_factor", 1.0, ParameterDescriptor(
            description="Pace of the stream: 1 = real time, > 1 faster, 0 = as fast as possible [-].",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0, step=0.0)]))
        self.declare_parameter("publish_truth", False, ParameterDescriptor(
            description="Also publish the ground truth of every sample on ~/truth; fixed at start-up.",
            read_only=True))
        self._check_start_up_sources(params_files)
        config = defaults.updated({p.key: self._value(p.key) for p in SCHEMA})
        self.sim = simulator if simulator is not None and config == simulator.config else Simulator(config)
        self.batch_size = int(self.get_parameter("batch_size").value)
        if self.batch_size < 1:
            raise PgSimError(f"batch_size = {self.batch_size} must be >= 1 sample")
        layout = ParameterDescriptor(read_only=True, description="Stream layout (read-only, derived).")
        for name, value in zip(DERIVED, (self.sim.sample_rate, ["time", *self.sim.channel_names],
                                         ["s", *("m/s^2",) * len(self.sim.channel_names)])):
            self.declare_parameter(name, value, layout, ignore_override=True)

        # reliable keep-last: a slow subscriber (a recorder on a busy machine) loses what falls out of this
        # history, so keep 20 s of batches at real time (about 1 s at realtime_factor 20)
        qos = QoSProfile(depth=PUBLISH_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self._accel = self.create_publisher(Float64MultiArray, "~/accel", qos)
        self._shafts = self.create_publisher(JointState, "~/shafts", qos)
        self._info_pub = self.create_publisher(String, "~/stream_info", INFO_QOS)
        self._truth_pub = self.create_publisher(Float64MultiArray, "~/truth", qos) \
            if self.get_parameter("publish_truth").value else None
        self._truth = GroundTruth(self.sim.model) if self._truth_pub is not None else None
        self._diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._prepared: PreparedChange | None = None
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self._state = "running"
        self._problem = ""
        self._last_change = "none"
        self._tvms_rebuilds = 0
        self._sample = 0
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.sim.build_tables()  # the whole revolution now, not batch by batch while streaming
        self._next = self._compute()
        # the segment start and the pacing schedule start together: sample k is due at start + k / fs
        self._origin_ns = self.get_clock().now().nanoseconds
        self.info = self._describe_segment()
        self._info_pub.publish(String(data=self.info.to_json()))
        self.pacer = Pacer(period=self.batch_size / self.sim.sample_rate,
                           factor=float(self.get_parameter("realtime_factor").value), start=time.monotonic())
        self._window = (time.monotonic(), 0)  # for the achieved real-time factor
        self._timer = self._pacing_timer()
        self._diag_timer = self.create_timer(1.0, self._diagnostics_due, clock=self._steady)
        self.get_logger().info(
            f"streaming {', '.join(self.sim.channel_names)} at {self.sim.sample_rate:g} Hz in batches of "
            f"{self.batch_size} on {self._accel.topic_name}; solver {self.sim.describe()}")

    def _check_start_up_sources(self, files: Sequence[str]) -> None:
        """Refuse a params file without a section for this node and every parameter override it does not declare
        (rclpy would ignore both silently)."""
        fqn = self.get_fully_qualified_name()
        for path in files:
            sections = params_file_sections(read_yaml(path, ConfigError("", f"--params-file {path}")))
            if not any(node_key_matches(key, fqn) for key in sections):
                raise ConfigError("", f"--params-file {path}: its sections {list(sections) or 'none'} do not apply "
                                      f"to the node {fqn}; use a key /**, {fqn} or /**/{self.get_name()}")
        # rclpy keeps every override meant for this node (params files and -p), declared or not
        for key in sorted(getattr(self, "_parameter_overrides", {})):
            if not self.has_parameter(key) and key not in DERIVED:
                close = difflib.get_close_matches(key, list(self._parameters), n=3)
                hint = f" (did you mean {', '.join(close)}?)" if close else " (see 'pgsim info --keys')"
                raise ConfigError(key, f"unknown parameter {key!r} for {fqn}{hint}")

    def _describe_segment(self) -> StreamInfo:
        """The stream description of this run (one segment, starting at the node clock's start)."""
        fqn = self.get_fully_qualified_name()
        common = {"start_ns": self._origin_ns, "segment": segment_id(fqn, self._origin_ns),
                  "batch_size": self.batch_size}
        specs = [accel_spec(self.sim, self._accel.topic_name, **common)]
        if self._truth_pub is not None:
            specs.append(truth_spec(self.sim.sample_rate, self._truth_pub.topic_name, **common))
        return describe_segment(specs, fqn)

    def _pacing_timer(self) -> Any:
        """A steady-clock timer firing when each batch is due (its period is the batch period at the pace),
        or every millisecond when running as fast as possible."""
        factor = self.pacer.factor
        period = self.pacer.period / factor if factor > 0.0 else _FAST_TICK
        return self.create_timer(period, self._tick, clock=self._steady)

    # ------------------------------------------------------------------------------------------ parameters
    def _value(self, key: str) -> Any:
        value = self.get_parameter(key).value
        return tuple(value) if isinstance(value, (list, array.array)) else value

    def _validate(self, params: Sequence[Parameter]) -> SetParametersResult:
        """On-set callback: check the whole change with the schema and build its model, apply nothing."""
        changes = {}
        for p in params:
            if p.name == "realtime_factor":
                continue  # range-checked by its descriptor
            changes[p.name] = tuple(p.value) if isinstance(p.value, (list, array.array)) else p.value
        if not changes:
            return SetParametersResult(successful=True)
        try:
            self._prepared = self.sim.prepare(changes)
        except PgSimError as exc:
            self._prepared = None
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, params: Sequence[Parameter]) -> None:
        """Post-set callback: put the accepted change in force before the next batch is computed."""
        names = [p.name for p in params]
        if "realtime_factor" in names:
            self.pacer.set_factor(float(self.get_parameter("realtime_factor").value), time.monotonic())
            self.destroy_timer(self._timer)
            self._timer = self._pacing_timer()
        prepared, self._prepared = self._prepared, None
        if prepared is None or not prepared.touched:
            return
        rebuilt = prepared.model is not None and prepared.model.tables is not self.sim.model.tables
        self.sim.apply(prepared)
        self.sim.build_tables()
        if self._truth is not None:
            self._truth.follow(self.sim.model)
        self._tvms_rebuilds += int(rebuilt)
        self._last_change = f"{', '.join(sorted(prepared.touched))} at sample {self.sim.samples_done}"
        self.get_logger().info(f"parameters changed: {self._last_change}")
        if self._state == "diverged":
            self._state, self._problem = "running", ""
        if self._next is None:  # stopped by a divergence: go on with the corrected parameters
            self._next = self._compute()
        # otherwise the batch computed ahead keeps the old parameters and the change shows from the next one

    # ------------------------------------------------------------------------------------------- streaming
    def _compute(self) -> _Batch | None:
        try:
            chunk = self.sim.advance(self.batch_size)
        except SimulationDiverged as exc:
            self._state, self._problem = "diverged", str(exc)
            self.get_logger().error(f"solver diverged, publishing stopped: {exc}")
            return None
        return _Batch(chunk, None if self._truth is None else self._truth.add(chunk, self.sim.model.tables))

    def _tick(self) -> None:
        deadline = time.monotonic() + 0.05
        while self._next is not None and self.pacer.is_due(time.monotonic() + 0.001):  # timer granularity
            self._publish(self._next)
            self.pacer.mark_published(time.monotonic())
            self._next = self._compute()
            if time.monotonic() > deadline:
                break  # let the executor serve parameter requests in between
        if time.monotonic() - self._window[0] >= 1.0:
            # at realtime_factor 0 this timer is always ready and could starve the diagnostics timer
            self._publish_diagnostics()

    def _publish(self, batch: _Batch) -> None:
        chunk = batch.chunk
        n = chunk.time.size
        times = (self._sample + np.arange(n)) / self.sim.sample_rate  # since the segment start: exact
        self._accel.publish(_stream_message(chunk.acceleration_block(), times))
        if self._truth_pub is not None and batch.truth is not None:  # both, or neither
            self._truth_pub.publish(_stream_message(batch.truth, times))
        joints = joint_values(self.sim, chunk)
        state = JointState()
        stamp_ns = sample_time_ns(self._origin_ns, self._sample, self.sim.sample_rate)
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        state.name = list(joints.names)
        state.position = array.array("d", joints.positions)
        state.velocity = array.array("d", joints.velocities)
        state.effort = array.array("d", joints.efforts)
        self._shafts.publish(state)
        self._sample += n

    def _diagnostics_due(self) -> None:
        if time.monotonic() - self._window[0] >= 0.99:
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        started, samples = self._window
        achieved = (self._sample - samples) / self.sim.sample_rate / max(now - started, 1e-9)
        self._window = (now, self._sample)
        factor = self.pacer.factor
        behind = factor > 0.0 and now - self.pacer.due_time() > 2 * self.pacer.period / factor
        if self._state == "diverged":
            level, message = DiagnosticStatus.ERROR, f"solver diverged: {self._problem}"
        elif behind:
            level, message = DiagnosticStatus.WARN, "falling behind real time"
        else:
            level, message = DiagnosticStatus.OK, "streaming"
        values = {
            "state": self._state, "realtime_factor_target": f"{factor:g}",
            "realtime_factor_achieved": f"{achieved:.3f}", "batches_published": str(self.pacer.published),
            "samples_published": str(self._sample), "overruns": str(self.pacer.overruns),
            "resyncs": str(self.pacer.resyncs), "last_parameter_change": self._last_change,
            "tvms_rebuilds": str(self._tvms_rebuilds), "sample_rate": f"{self.sim.sample_rate:g}",
            "batch_size": str(self.batch_size), "channels": ",".join(self.sim.channel_names),
            "segment": self.info.segment, "start_ns": str(self.info.start_ns),
            **{f"solver.{k}": str(v) for k, v in self.sim.describe().items()},
        }
        status = DiagnosticStatus(level=level, name=f"pg_sim: {self.get_fully_qualified_name()}",
                                  message=message, hardware_id=self.get_fully_qualified_name(),
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        out = DiagnosticArray(status=[status])
        out.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(out)


def _stream_message(block: np.ndarray, times: np.ndarray) -> Float64MultiArray:
    """A ``[samples, channels]`` message of ``block`` with its time column set to ``times`` (s since the segment
    start)."""
    block[:, 0] = times
    msg = Float64MultiArray(layout=array_layout(block.shape[0], ("samples", "channels"), block.shape[1]))
    msg.data = array.array("d", block.tobytes())
    return msg


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``simulator`` / ``pg-sim-node``: spin until SIGINT or SIGTERM; 2 on bad input."""
    files = params_files(sys.argv if args is None else args)
    return run_node(lambda: SimulatorNode(params_files=files), NODE_NAME, args)


if __name__ == "__main__":
    sys.exit(main())
