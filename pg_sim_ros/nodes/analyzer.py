"""Node ``pg_analyzer``: live condition monitoring of an acceleration stream (``ros2 run pg_sim_ros analyzer``,
``pg-analyzer-node``).

Subscriptions, by relative names that resolve in the node's namespace and that ROS remapping renames
(``--ros-args -r pg_sim/accel:=/gb1/pg_sim/accel``); the defaults are the simulator's topics in the same namespace:

- ``pg_sim/accel`` (sensor-data QoS: best effort, which also matches a reliable publisher; depth
  :data:`STREAM_DEPTH`): the stream, ``std_msgs/msg/Float64MultiArray`` in the simulator's layout;
- ``pg_sim/stream_info`` (reliable, transient local): its description (:mod:`pg_sim_ros.io.contract`), from
  which the sample rate, the columns and the segment come; nothing is analysed before it arrives, and a new
  segment (a restarted simulator, another layout, a replay's next pass) resets the rolling windows;
- ``pg_sim/shafts`` (``sensor_msgs/msg/JointState``): the ``sun`` speed, which replaces
  ``operating.sun_speed_rpm`` when a publisher is there, and the ``carrier`` angle at each stamp, on the stream's
  sample-time axis (``(stamp - start_ns) / 1e9`` s, the stream contract), which gives the live TSA its carrier
  phase (:mod:`pg_analysis.live`: the planet windows of a housing channel at ``sensors.housing_angles_deg``).

Every batch is checked first (:class:`~pg_sim_ros.nodes.intake.StreamIntake`): a malformed message, one that
disagrees with the description, one off the sample grid, a repeat, or one holding a NaN or infinite value is
counted, reported and skipped, never a crash; continuity is counted by sample count. Good batches feed
:class:`pg_analysis.monitor.GearboxMonitor` (all channels); whenever the rolling spectrum has a new segment (every
``spectrum.nperseg * (1 - spectrum.overlap)`` samples) it publishes

- ``~/spectrum``: ``std_msgs/msg/Float64MultiArray``, dims ``[("bins", B), ("columns", 2)]``: frequency (Hz),
  peak amplitude (m/s^2) of channel ``channel``;
- ``~/lines``: dims ``[("lines", L), ("columns", 3)]``: theoretical Hz, detected Hz, amplitude of each
  characteristic line (order of :meth:`PlanetaryKinematics.characteristic_lines`) whose measurement is finite.

At 1 Hz, and at once when the stream stops, ``/diagnostics`` carries ``pg_analyzer: <node>`` with numeric
KeyValues (the declared rate, the segment, counts of batches, gaps, missing and skipped samples per reason, mesh
harmonics, fault harmonics n f_pc, strongest sidebands, the finite indicators). Level: STALE when no batch came for
a few batch periods (:class:`~pg_sim_ros.nodes.intake.Staleness`); ERROR on the fault indicator's error threshold,
while the latest batch holds NaN or inf, or for a ``channel`` the stream does not have; at least WARN after a gap, a
repeat, a skipped batch or any NaN/inf batch; else the fault indicator's level.

Parameters are validated when declared (a bad start-up value exits 2 with one line) and on every change (a
rejected change returns the reason and leaves the node as it was): the gear set and ``sensors.housing_angles_deg``
by the configuration schema's rules, the others by :data:`SETTINGS` and the rule ``thresholds.warn <=
thresholds.error``.
"""

from __future__ import annotations

import array
import math
import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
# The analysis imports these where it uses them (a sweep worker needs none of them); the live node takes them at
# its start: imported by its first analysis, they held the stream's intake for over a second ("stream stale").
import scipy.interpolate  # noqa: F401
import scipy.signal  # noqa: F401
import scipy.stats  # noqa: F401
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from pg_analysis.kinematics import PlanetaryKinematics
from pg_analysis.live import LiveIndicators
from pg_analysis.monitor import DEFAULT_THRESHOLDS, ChannelReport, GearboxMonitor

from ..config import SCHEMA, resolve_config
from ..errors import PgSimError
from ..io.contract import INFO_ROLE, StreamInfo
from ..params_files import SIMULATOR_NODE
from .common import INFO_QOS, array_layout, run_node
from .intake import StreamIntake
from .ros_parameters import descriptor

__all__ = ["SETTINGS", "AnalyzerNode", "check_settings", "main"]

NODE_NAME = "pg_analyzer"
GEAR_KEYS = ("gears.sun_teeth", "gears.planet_teeth", "gears.ring_teeth", "gears.planet_count",
             "operating.sun_speed_rpm")
#: The simulator's parameter that places the housing sensors (the planet windows of a ``housingK`` channel).
HOUSING_KEY = "sensors.housing_angles_deg"
#: Queue depth of the stream subscription (a simulator at realtime_factor 0 sends bursts of batches).
STREAM_DEPTH = 200
#: Window names of the rolling spectrum (scipy.signal.get_window names that take no parameter).
WINDOWS = ("hann", "hamming", "blackman", "blackmanharris", "nuttall", "flattop", "boxcar", "bartlett", "triang",
           "bohman", "parzen", "cosine")
AVERAGES = ("exponential", "linear", "none", "peak")
#: The analyzer's own parameters: default, description, allowed values (a closed range or the choices) and
#: whether it is fixed at start-up.
SETTINGS: dict[str, tuple[Any, str, tuple[Any, ...], bool]] = {
    "channel": (1, "Channel of the stream (1 = the first after time) for ~/spectrum, ~/lines and the level [-].",
                (1, 1024), False),
    "spectrum.nperseg": (32768, "Rolling spectrum window [samples] (resolution fs / nperseg).", (64, 262144), True),
    "spectrum.overlap": (0.5, "Rolling spectrum overlap fraction [-].", (0.0, 0.9375), True),
    "spectrum.window": ("hann", "Window of the rolling spectrum.", WINDOWS, True),
    "spectrum.average": ("exponential", "Averaging of the rolling spectrum.", AVERAGES, True),
    "spectrum.averages": (4, "Spectra averaged (weight 1/averages for exponential) [-].", (1, 1000), True),
    "alarm.reference": ("baseline", "What the fault level is judged against: the baseline learnt from the first "
                        "baseline.seconds of each segment (TSA indicators), or the absolute thresholds of "
                        "planet_fault_ratio.", ("baseline", "thresholds"), False),
    "baseline.seconds": (10.0, "Seconds of each segment's stream learnt as its healthy baseline [s].", (0.5, 3600.0),
                         True),
    "thresholds.warn": (DEFAULT_THRESHOLDS[0], "planet_fault_ratio at which the level becomes WARN [-].",
                        (0.0, 1e6), False),
    "thresholds.error": (DEFAULT_THRESHOLDS[1], "planet_fault_ratio at which the level becomes ERROR [-].",
                         (0.0, 1e6), False),
}
#: Relative change of the mean measured sun speed that restarts the live TSA and its baseline (the instantaneous
#: speed of a JointState holds the shaft's torsional vibration, 1.3 % on the paper set, which the nominal angle of
#: the averages must not follow).
LIVE_SPEED_CHANGE = 0.01
_SPEED_WEIGHT = 0.05  # weight of each JointState in the mean sun speed (about 20 messages, 2 s at 10 per s)
_LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN, "ERROR": DiagnosticStatus.ERROR}
_STALE_CHECK_S = 0.1  # s between looks at the stream's staleness


def check_settings(values: Mapping[str, Any]) -> dict[str, Any]:
    """Check the analyzer's own parameters (all of :data:`SETTINGS`); return them with their proper types.

    Raises
    ------
    PgSimError
        One line naming the parameter, the value and the rule.

    Examples
    --------
    >>> check_settings({**{k: v[0] for k, v in SETTINGS.items()}, "thresholds.warn": 0.5})
    Traceback (most recent call last):
    ...
    pg_sim_ros.errors.PgSimError: thresholds.warn = 0.5 and thresholds.error = 0.01: need thresholds.warn <= thresholds.error
    """
    checked: dict[str, Any] = {}
    for name, (default, _, allowed, _) in SETTINGS.items():
        value = values[name]
        if isinstance(default, str):
            if value not in allowed:
                raise PgSimError(f"{name} = {value!r} must be one of {', '.join(allowed)}")
        else:
            kind = type(default)
            numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not numeric or (kind is int and value != int(value)) or not math.isfinite(value) or not (
                    allowed[0] <= value <= allowed[1]):
                raise PgSimError(f"{name} = {value!r} must be {'an integer' if kind is int else 'a number'} in "
                                 f"[{allowed[0]:g}, {allowed[1]:g}]")
            value = kind(value)
        checked[name] = value
    if checked["thresholds.warn"] > checked["thresholds.error"]:
        raise PgSimError(f"thresholds.warn = {checked['thresholds.warn']:g} and thresholds.error = "
                         f"{checked['thresholds.error']:g}: need thresholds.warn <= thresholds.error")
    return checked


def _setting_descriptor(name: str) -> ParameterDescriptor:
    default, text, allowed, fixed = SETTINGS[name]
    rule = f"one of {', '.join(allowed)}" if isinstance(default, str) else f"{allowed[0]:g} <= value <= {allowed[1]:g}"
    out = ParameterDescriptor(description=f"{text} Allowed: {rule}.", read_only=fixed, additional_constraints=rule)
    if isinstance(default, int):
        out.integer_range = [IntegerRange(from_value=allowed[0], to_value=allowed[1], step=1)]
    elif isinstance(default, float):
        out.floating_point_range = [FloatingPointRange(from_value=allowed[0], to_value=allowed[1], step=0.0)]
        out.dynamic_typing = True  # -p thresholds.warn:=0 (an integer) is accepted, then checked
    return out


def gear_set(values: Mapping[str, Any]) -> PlanetaryKinematics:
    """The kinematics of the gear keys ``values``, checked by the schema (ranges, tooth-count and assembly rules).

    Raises
    ------
    ConfigError
        Naming the parameter and the rule.
    """
    resolve_config("paper", overrides={key: values[key] for key in GEAR_KEYS})
    return PlanetaryKinematics.from_values(values)


def housing_angles(value: Any) -> tuple[float, ...]:
    """``sensors.housing_angles_deg`` checked by the schema (deg).

    Raises
    ------
    ConfigError
        Naming the parameter and the rule.
    """
    return tuple(float(a) for a in resolve_config("paper", overrides={HOUSING_KEY: value})[HOUSING_KEY])


class AnalyzerNode(Node):
    """The analyzer node (see the module docstring).

    Raises
    ------
    PgSimError
        For an invalid start-up parameter (the message names it and the rule).
    """

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        schema = {p.key: p for p in SCHEMA}
        for key in (*GEAR_KEYS, HOUSING_KEY):
            self.declare_parameter(key, schema[key].default, descriptor(schema[key]))
        for name in SETTINGS:
            self.declare_parameter(name, SETTINGS[name][0], _setting_descriptor(name))
        self.settings = check_settings({name: self.get_parameter(name).value for name in SETTINGS})
        self._gears = {key: self.get_parameter(key).value for key in GEAR_KEYS}
        self._kinematics = gear_set(self._gears)
        self._housing = housing_angles(self.get_parameter(HOUSING_KEY).value)
        self._last_sun: tuple[float, float, float] | None = None  # stamp (s), angle (rad), speed (rad/s)
        self._pending: tuple[dict[str, Any], dict[str, Any], PlanetaryKinematics, tuple[float, ...]] | None = None
        self.intake = StreamIntake("accel")
        self._monitor: GearboxMonitor | None = None
        self._report: ChannelReport | None = None
        self._live: LiveIndicators | None = None
        self._missing = 0  # samples the stream had lost at the last good batch (streams without exact times)
        self._mean_rpm: float | None = None  # exponential mean of the measured sun speed (r/min)
        self._info_problem = ""  # why the latest description cannot be used
        self._stale = False
        self._busy = 0.0
        self._started = time.monotonic()
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._spectrum_pub = self.create_publisher(Float64MultiArray, "~/spectrum", qos)
        self._lines_pub = self.create_publisher(Float64MultiArray, "~/lines", qos)
        self._diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # sensor-data QoS (best effort, matches a reliable publisher) with room for bursts at realtime_factor 0
        stream_qos = QoSProfile(depth=STREAM_DEPTH, reliability=qos_profile_sensor_data.reliability,
                                durability=qos_profile_sensor_data.durability)
        accel = self.create_subscription(Float64MultiArray, f"{SIMULATOR_NODE}/accel", self._on_accel, stream_qos)
        info = self.create_subscription(String, f"{SIMULATOR_NODE}/{INFO_ROLE}", self._on_info, INFO_QOS)
        self.create_subscription(JointState, f"{SIMULATOR_NODE}/shafts", self._on_shafts, qos_profile_sensor_data)
        self.topics = {"accel": accel.topic_name, "stream_info": info.topic_name}
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.create_timer(_STALE_CHECK_S, self._check_stale, clock=steady)
        self.get_logger().info(f"analysing {self.topics['accel']} as described on {self.topics['stream_info']}, "
                               f"f_m {self._kinematics.mesh_hz:g} Hz, f_pc {self._kinematics.planet_fault_hz:.4f} Hz")

    # ------------------------------------------------------------------------------------------ parameters
    def _validate(self, params: Sequence[Parameter]) -> SetParametersResult:
        """On-set callback: check the whole change (schema rules, :data:`SETTINGS`, the stream's channels); apply
        nothing."""
        changes = {p.name: p.value for p in params}
        try:
            settings = check_settings({**self.settings, **{k: v for k, v in changes.items() if k in SETTINGS}})
            gears = {**self._gears, **{k: v for k, v in changes.items() if k in GEAR_KEYS}}
            kinematics = gear_set(gears) if gears != self._gears else self._kinematics
            housing = housing_angles(changes[HOUSING_KEY]) if HOUSING_KEY in changes else self._housing
            self._check_channel(settings["channel"])
        except (PgSimError, ValueError) as exc:
            self._pending = None
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = (settings, gears, kinematics, housing)
        return SetParametersResult(successful=True)

    def _apply(self, params: Sequence[Parameter]) -> None:
        """Post-set callback: put the accepted change in force."""
        pending, self._pending = self._pending, None
        if pending is None:
            return
        old_channel = self.settings["channel"]
        changed = (pending[2] is not self._kinematics or pending[0]["channel"] != old_channel
                   or pending[3] != self._housing)
        self.settings, self._gears, self._kinematics, self._housing = pending
        if self._monitor is not None:
            self._monitor.kinematics = self._kinematics
            self._monitor.thresholds = (self.settings["thresholds.warn"], self.settings["thresholds.error"])
            if changed:
                self._new_live()

    def _check_channel(self, channel: int) -> None:
        """Raise PgSimError when ``channel`` is not a channel of the described stream."""
        layout = self.intake.layout
        if layout is not None and channel > len(layout.columns) - 1:
            raise PgSimError(f"channel = {channel} is not a channel of {self.topics['accel']}: it has "
                             f"{len(layout.columns) - 1} ({', '.join(layout.columns[1:])})")

    def _channel_problem(self) -> str:
        try:
            self._check_channel(self.settings["channel"])
        except PgSimError as exc:
            return str(exc)
        return ""

    # -------------------------------------------------------------------------------------- subscriptions
    def _on_info(self, msg: String) -> None:
        try:
            info = StreamInfo.from_json(msg.data)
            new = self.intake.describe(info)
        except ValueError as exc:
            self._info_problem = f"unusable description on {self.topics['stream_info']}: {exc}"
            self.get_logger().error(self._info_problem)
            return
        self._info_problem = ""
        if not new:
            return
        self._report = None
        self._stale = False
        self._monitor = GearboxMonitor(
            self.intake.sample_rate, len(info.streams["accel"].columns) - 1, self._kinematics,
            nperseg=self.settings["spectrum.nperseg"], overlap=self.settings["spectrum.overlap"],
            window=self.settings["spectrum.window"], average=self.settings["spectrum.average"],
            averages=self.settings["spectrum.averages"],
            thresholds=(self.settings["thresholds.warn"], self.settings["thresholds.error"]))
        self._new_live()
        self.get_logger().info(f"segment {info.segment}: {self.intake.sample_rate:g} Hz, columns "
                               f"{', '.join(info.streams['accel'].columns)} (contract {info.contract})")
        for first, channels in self.intake.drain_indexed():  # the batches that overtook their description
            self._feed(channels, first)

    def _on_shafts(self, msg: JointState) -> None:
        """Follow the sun speed: its mean between two consecutive shaft messages, from the advance of the sun
        angle (the instantaneous speed carries the torsional vibration, over 1 % in a start-up transient, which
        would move every characteristic line); the instantaneous speed only resolves the whole turns. Then give
        the live TSA the carrier angle (:meth:`_carrier_point`)."""
        self._follow_sun(msg)
        self._carrier_point(msg)

    def _carrier_point(self, msg: JointState) -> None:
        """The carrier angle of a shaft message to the live TSA, at its stamp on the segment's sample-time axis
        (``(stamp - start_ns) / 1e9`` s: the stream contract); a stamp before the segment start (a message of the
        previous segment) is left out."""
        names, live, info = list(msg.name), self._live, self.intake.info
        if live is None or info is None or "carrier" not in names or len(msg.position) <= names.index("carrier"):
            return
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        angle = float(msg.position[names.index("carrier")])
        if stamp_ns >= info.start_ns and math.isfinite(angle):
            live.carrier([(stamp_ns - info.start_ns) / 1e9], [angle])

    def _follow_sun(self, msg: JointState) -> None:
        """The sun-speed part of :meth:`_on_shafts`."""
        names = list(msg.name)
        if "sun" not in names or len(msg.velocity) <= names.index("sun") or len(msg.position) <= names.index("sun"):
            return
        sun = names.index("sun")
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        angle, speed = float(msg.position[sun]), float(msg.velocity[sun])
        previous, self._last_sun = self._last_sun, (stamp, angle, speed)
        if previous is None or not stamp > previous[0]:
            return
        span = stamp - previous[0]
        advance = angle - previous[1]
        advance += 2.0 * np.pi * round((0.5 * (speed + previous[2]) * span - advance) / (2.0 * np.pi))
        rpm = abs(advance / span) * 60.0 / (2.0 * np.pi)
        if math.isfinite(rpm) and rpm > 0 and abs(rpm / self._kinematics.sun_speed_rpm - 1.0) > 2e-3:
            self._kinematics = PlanetaryKinematics.from_values({**self._gears, "operating.sun_speed_rpm": rpm})
            if self._monitor is not None:
                self._monitor.kinematics = self._kinematics
        if math.isfinite(rpm) and rpm > 0:
            self._mean_rpm = rpm if self._mean_rpm is None else self._mean_rpm + _SPEED_WEIGHT * (rpm - self._mean_rpm)
            live = self._live
            if live is not None and abs(self._mean_rpm / live.kinematics.sun_speed_rpm - 1.0) > LIVE_SPEED_CHANGE:
                self._new_live()  # another operating point: another baseline

    def _on_accel(self, msg: Float64MultiArray) -> None:
        started = time.perf_counter()
        channels = self.intake.admit(msg, time.monotonic())
        if self._stale and self.intake.silence(time.monotonic()) is None:
            self._stale = False
        if channels is not None:
            self._feed(channels, self.intake.first_index)
        self._busy += time.perf_counter() - started

    def _new_live(self) -> None:
        """Start the live TSA indicators (and their baseline) afresh: a new segment, channel or gear set."""
        layout, self._live = self.intake.layout, None
        counter = self.intake.counter
        self._missing = 0 if counter is None else counter.missing_samples
        if layout is None or self._channel_problem() or self._kinematics.fixed != "ring":
            return
        nominal = PlanetaryKinematics.from_values(self._gears)  # the set's speed, unless measured well away
        mean = nominal.sun_speed_rpm if self._mean_rpm is None else self._mean_rpm
        kinematics = nominal if abs(mean / nominal.sun_speed_rpm - 1.0) <= LIVE_SPEED_CHANGE else (
            PlanetaryKinematics.from_values({**self._gears, "operating.sun_speed_rpm": mean}))
        self._live = LiveIndicators(self.intake.sample_rate, kinematics, layout.columns[self.settings["channel"]],
                                    baseline_s=self.settings["baseline.seconds"], housing_angles_deg=self._housing)

    def _feed(self, channels: np.ndarray, first: int | None) -> None:
        """Analyse the new samples of a good batch (``first``: the segment index of its first sample, None for a
        stream without exact sample times); publish the analysis of each new spectrum."""
        counter, live = self.intake.counter, self._live
        if live is not None and counter is not None:
            # on the segment's sample count: samples lost or skipped before this batch are a gap
            if first is None and counter.missing_samples != self._missing:
                live.gap(counter.missing_samples - self._missing)
            self._missing = counter.missing_samples
            live.update(channels[:, self.settings["channel"] - 1], first=first)
        if self._monitor is not None and self._monitor.update(channels) and not self._channel_problem():
            with np.errstate(divide="ignore", invalid="ignore"):  # a silent channel: 0 / 0, not published
                self._report = self._monitor.report(self.settings["channel"] - 1)
            self._publish_analysis(self._report)

    # ------------------------------------------------------------------------------------------- publishing
    def _publish_analysis(self, report: ChannelReport) -> None:
        spectrum = Float64MultiArray(layout=array_layout(report.freqs.size, ("bins", "columns"), 2))
        spectrum.data = array.array("d", np.column_stack([report.freqs, report.amplitude]).tobytes())
        self._spectrum_pub.publish(spectrum)
        rows = np.array([[m.theory_hz, m.detected_hz, m.amplitude] for m in report.lines]).reshape(-1, 3)
        rows = rows[np.all(np.isfinite(rows), axis=1)]
        lines = Float64MultiArray(layout=array_layout(rows.shape[0], ("lines", "columns"), 3))
        lines.data = array.array("d", rows.tobytes())
        self._lines_pub.publish(lines)

    def _check_stale(self) -> None:
        self.intake.expire(time.monotonic())
        if not self._stale and self.intake.silence(time.monotonic()) is not None:
            self._stale = True
            self._publish_diagnostics()  # at once, not at the next 1 Hz report

    def _publish_diagnostics(self) -> None:
        intake, counter = self.intake, self.intake.counter
        values: dict[str, str] = {
            "stream": self.topics["accel"], "stream_info": self.topics["stream_info"],
            "segments": str(intake.segments), "sample_rate": f"{intake.sample_rate:g}",
            "f_m": f"{self._kinematics.mesh_hz:.6g}", "f_pc": f"{self._kinematics.planet_fault_hz:.6g}",
            "cpu_fraction": f"{self._busy / max(time.monotonic() - self._started, 1e-9):.4f}",
            "held_batches": str(intake.held),
            **{f"skipped.{reason}": str(count) for reason, count in intake.skipped.items()},
        }
        if intake.info is not None:
            values.update(segment=intake.info.segment, start_ns=str(intake.info.start_ns),
                          contract=str(intake.info.contract))
        if counter is not None:
            values.update(batches=str(counter.batches), samples=str(counter.samples), stream_gaps=str(counter.gaps),
                          missing_samples=str(counter.missing_samples), duplicates=str(counter.duplicates),
                          repeated_samples=str(counter.repeated_samples))
            if counter.first_sample is not None:
                values.update(first_sample=str(counter.first_sample), last_sample=str(counter.last_sample))
        silence = intake.silence(time.monotonic())
        if intake.staleness.last is not None:
            values["seconds_since_last_batch"] = f"{time.monotonic() - intake.staleness.last:.3f}"
        level, message = self._level(values, silence)
        name = self.get_fully_qualified_name()
        status = DiagnosticStatus(level=level, name=f"pg_analyzer: {name}", message=message, hardware_id=name,
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        out = DiagnosticArray(status=[status])
        out.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(out)

    def _level(self, values: dict[str, str], silence: float | None) -> tuple[bytes, str]:
        """The status level and message; adds the report's finite values to ``values``."""
        intake, counter, report = self.intake, self.intake.counter, self._report
        level, parts = DiagnosticStatus.OK, []
        if report is not None:
            values.update({k: f"{v:.6g}" for k, v in report.indicators.items() if math.isfinite(v)})
            for line in report.lines:
                if ("f_pc" in line.name and "f_m" not in line.name or line.name.endswith("f_m")) and math.isfinite(
                        line.amplitude) and math.isfinite(line.detected_hz):
                    values[f"{line.name}.amplitude"] = f"{line.amplitude:.6g}"
                    values[f"{line.name}.detected_hz"] = f"{line.detected_hz:.6g}"
            for i, (hz, amplitude) in enumerate(report.sidebands, start=1):
                values[f"sideband{i}.hz"], values[f"sideband{i}.amplitude"] = f"{hz:.6g}", f"{amplitude:.6g}"
            if self.settings["alarm.reference"] == "thresholds":
                level = _LEVELS[report.level]
                if math.isfinite(report.indicators.get("planet_fault_ratio", 0.0)):
                    parts.append({"OK": "no fault indication", "WARN": "planet fault indication",
                                  "ERROR": "strong planet fault indication"}[report.level])
            else:
                level = self._baseline_level(values, parts)
            if not math.isfinite(report.indicators.get("planet_fault_ratio", 0.0)):
                level = max(level, DiagnosticStatus.WARN)
                parts.append("planet_fault_ratio undefined (a silent or constant channel?)")
        elif intake.info is None:
            parts.append(f"waiting for the stream description on {self.topics['stream_info']}")
        else:
            parts.append("waiting for the first complete window")
        skipped = {reason: count for reason, count in intake.skipped.items() if count}
        lossy = counter is not None and (counter.gaps or counter.duplicates)
        if skipped or lossy:
            level = max(level, DiagnosticStatus.WARN)
        if lossy:
            parts.append(f"stream gaps {counter.gaps} ({counter.missing_samples} samples), duplicates "
                         f"{counter.duplicates}")
        if skipped:
            parts.append("skipped batches: " + ", ".join(f"{reason} {count}" for reason, count in skipped.items()))
        problems = [p for p in (self._info_problem, self._channel_problem()) if p]
        if intake.last_nonfinite:
            problems.append("the latest batch holds NaN or inf")
        if problems:
            level = DiagnosticStatus.ERROR
            parts.extend(problems)
        if silence is not None:
            level = DiagnosticStatus.STALE
            parts.insert(0, f"stream stale: no batch on {self.topics['accel']} for {silence:.1f} s")
        return level, "; ".join(parts)


    def _baseline_level(self, values: dict[str, str], parts: list[str]) -> bytes:
        """The fault level against the live baseline; adds the TSA indicators, the baseline's state, the largest
        deviation and the carrier angle's source (``tsa.measured_angle`` 1 or 0, ``tsa.sensor_angle_deg`` and
        ``tsa.angle_points_rejected`` of planet windows) to ``values`` and the verdict and the angle source to ``parts``."""
        live = self._live
        if live is None:
            parts.append("no synchronous average (not a planetary set with the ring fixed)")
            return DiagnosticStatus.OK
        values.update({f"tsa.{k}": f"{v:.6g}" for k, v in live.medians().items()})
        values["tsa.update_s"] = f"{live.window_samples / live.fs:.6g}"
        values["tsa.measured_angle"] = "1" if live.measured else "0"
        values["tsa.carrier_hz"] = f"{live.kinematics.carrier_hz:.9g}"
        windows = ""
        if live.setup.sensor_angle is not None:
            values["tsa.sensor_angle_deg"] = f"{math.degrees(live.setup.sensor_angle):.6g}"
            values["tsa.angle_points_rejected"] = str(live.rejected_points)
            windows = f", planet windows at {values['tsa.sensor_angle_deg']} deg"
        elif len(live.setup.planets) > 1:
            windows = ", every planet unwindowed"
        source = f"TSA of {live.channel} on the {live.angle_source} carrier angle{windows}"
        level, worst, deviations = live.alarm()
        values["baseline.learnt_s"] = f"{live.learnt_s:.4g}"
        if level is None:
            parts.extend([f"no fault indication (learning the baseline: {live.learnt_s:.1f} of "
                          f"{live.baseline_s:g} s)", source])
            return DiagnosticStatus.OK
        if worst is not None and worst in deviations:
            values["tsa.worst_z"] = f"{deviations[worst]:.4g}"
        parts.extend(["no fault indication" if level == "OK" else
                      f"fault indication against the baseline: {worst}" + (
                          f" z = {deviations[worst]:.3g}" if worst in deviations else " undefined"), source])
        return _LEVELS[level]


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``analyzer`` / ``pg-analyzer-node``: spin until SIGINT or SIGTERM; 2 on bad input."""
    return run_node(AnalyzerNode, NODE_NAME, args)


if __name__ == "__main__":
    sys.exit(main())
