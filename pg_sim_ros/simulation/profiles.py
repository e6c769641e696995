"""Operating profiles: the sun speed (r/min), the input torque (N m) and the fault's severity of a run as
functions of time.

A profile is two piecewise-linear signals of the time since the start of the recording (s): linear between
breakpoints, a step where two breakpoints share a time, the last value held after the last breakpoint.
:class:`ProfileDriver` makes a :class:`~pg_sim_ros.simulation.solver.Simulator` follow one: the speed exactly
(:meth:`~pg_sim_ros.simulation.solver.Simulator.follow_speed`: the mesh phase and the shaft angles are the integral
of the speed at every sample, not of a staircase), the torque in steps, because every new torque rebuilds the
load-dependent TVMS tables (about 0.07 s of computation per step on the paper set, as long as RK4 takes for
0.3 s of simulated time): constant pieces and steps are applied exactly, linear pieces as steps of at most
``load_step_s`` holding the mean of each step.

Spec, a YAML file (:func:`load_profile`) or a mapping (:meth:`OperatingProfile.from_spec`)::

    duration_s: 4.0        # optional, > 0; default: the last breakpoint of speed and torque
    speed_rpm: SIGNAL      # required
    torque_Nm: SIGNAL      # optional; default: the configuration's operating.input_torque
    load_step_s: 0.1       # optional, > 0: longest torque (or severity) step on a ramp (s)
    fault:                 # optional: fault growth, numeric keys of any fault slot (fault.*, fault2.*, ...)
      fault.crack_depth: {steps: [[0, 0.5e-3], [2, 1.0e-3], [3, 1.5e-3]]}
      fault2.r: {ramps: [[0, 0.05], [4, 0.2]]}

where a ``SIGNAL`` is one of::

    800                                           constant
    {steps: [[0, 600], [2, 800], [4, 1000]]}      [time_s, value] pairs: each value from its time on
    {ramps: [[0, 500], [2.5, 1000], [3, 1000]]}   linear between the [time_s, value] points
    {run_up: {from: 400, to: 1200, start_s: 0.5, ramp_s: 3}}      hold, linear ramp, hold
    {coast_down: {from: 1200, to: 400, start_s: 0.5, ramp_s: 3}}  the same, downwards
    {csv: speed_trace.csv}                        a measured trace (:meth:`Signal.from_csv`); a relative path
                                                  is relative to the spec file

for example ``examples/profile_runup.yaml``::

    duration_s: 4.0
    speed_rpm: {run_up: {from: 400, to: 1200, start_s: 0.5, ramp_s: 3.0}}
    torque_Nm: 20

Times are >= 0, never decrease and start at 0; they are rounded to whole samples when run. Every speed and
torque must be allowed for ``operating.sun_speed_rpm`` and ``operating.input_torque`` by the configuration
schema (:mod:`pg_sim_ros.config`; :meth:`OperatingProfile.validate`), every severity value for its key, with
the rest of the configuration (a crack must stay short of the tooth centre line at every step).

A fault's severity changes like the torque, in steps (each a live :meth:`Simulator.update
<pg_sim_ros.simulation.solver.Simulator.update>` of the ``fault.*`` keys, which rebuilds the mesh stiffness at
that sample without a gap in the stream): steps exactly, ramps as steps of at most ``load_step_s``. The ground
truth records each step (:meth:`GroundTruth.metadata <pg_sim_ros.simulation.ground_truth.GroundTruth.metadata>`,
``fault_history``).

>>> profile = OperatingProfile.from_spec({"speed_rpm": {"run_up": {"from": 400, "to": 1200, "ramp_s": 2}}})
>>> profile.duration, [profile.speed.at(t) for t in (0.0, 1.0, 2.0, 5.0)]
(2.0, [400.0, 800.0, 1200.0, 1200.0])
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..config import SCHEMA, Config, read_yaml
from ..errors import ConfigError
from ..gears.faults import is_fault_key
from .changes import updated_config
from .solver import SPEED_KEY, Simulator

__all__ = ["TORQUE_KEY", "TRACE_COLUMNS", "OperatingProfile", "ProfileDriver", "Signal", "load_profile", "read_trace"]

TORQUE_KEY = "operating.input_torque"
#: Columns of a speed trace CSV file (the torque one optional).
TRACE_COLUMNS = ("time_s", "speed_rpm", "torque_Nm")
_SIGNAL_KINDS = ("steps", "ramps", "run_up", "coast_down", "csv")
_SPEC_KEYS = ("duration_s", "speed_rpm", "torque_Nm", "load_step_s", "fault")


def _error(source: str, message: str) -> ConfigError:
    return ConfigError("profile", f"profile {source}: {message}")


@dataclass(frozen=True, eq=False)
class Signal:
    """A piecewise-linear function of time: linear between breakpoints, a step where two share a time, the
    last value after the last breakpoint.

    Parameters
    ----------
    times : array_like
        Breakpoint times (s): finite, starting at 0, never decreasing.
    values : array_like
        Value at each breakpoint (the unit of the signal), finite.
    source : str
        Where it comes from, for error messages.
    """

    times: NDArray[np.float64]
    values: NDArray[np.float64]
    source: str = "signal"

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float)
        values = np.asarray(self.values, dtype=float)
        if times.ndim != 1 or times.shape != values.shape or times.size < 1:
            raise _error(self.source, f"need one value per time (>= 1), got {times.size} times and "
                                      f"{values.size} values")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
            raise _error(self.source, "times and values must be finite numbers")
        if times[0] != 0.0:
            raise _error(self.source, f"the first time is {times[0]:g} s; it must be 0")
        back = np.flatnonzero(np.diff(times) < 0.0)
        if back.size:
            i = int(back[0])
            raise _error(self.source, f"time {times[i + 1]:g} s after {times[i]:g} s: times must never decrease")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    @classmethod
    def constant(cls, value: float, source: str = "signal") -> Signal:
        """``value`` at every time."""
        return cls(np.zeros(1), np.array([float(value)]), source)

    @classmethod
    def steps(cls, points: ArrayLike, source: str = "signal") -> Signal:
        """Each value of ``points`` ``[[time_s, value], ...]`` held from its time on."""
        pairs = _pairs(points, source)
        times = np.repeat(pairs[:, 0], 2)[1:]
        values = np.repeat(pairs[:, 1], 2)[:-1]
        return cls(times, values, source)

    @classmethod
    def ramps(cls, points: ArrayLike, source: str = "signal") -> Signal:
        """Linear between the ``[[time_s, value], ...]`` points."""
        pairs = _pairs(points, source)
        return cls(pairs[:, 0], pairs[:, 1], source)

    @classmethod
    def run_up(cls, start: float, end: float, ramp_s: float, start_s: float = 0.0, source: str = "signal"
               ) -> Signal:
        """``start`` until ``start_s``, then linear to ``end`` over ``ramp_s`` seconds, then ``end`` (a run-up, or a
        coast-down when ``end < start``)."""
        if not (ramp_s > 0.0 and start_s >= 0.0):
            raise _error(source, f"ramp_s = {ramp_s!r} s must be > 0 and start_s = {start_s!r} s >= 0")
        return cls(np.array([0.0, start_s, start_s + ramp_s]), np.array([start, start, end], dtype=float), source)

    @classmethod
    def from_csv(cls, path: str | Path, column: str = "speed_rpm") -> Signal:
        """``column`` of a measured trace (:func:`read_trace`) against its time, linear between rows.

        Raises
        ------
        ConfigError
            Naming the file, the line and the value at fault, or the missing column.
        """
        trace = read_trace(path)
        if column not in trace:
            raise _error(str(path), f"the trace has no {column} column (it has {', '.join(trace)})")
        return cls(trace["time_s"], trace[column], f"{path} {column}")

    @property
    def end(self) -> float:
        """Time of the last breakpoint (s)."""
        return float(self.times[-1])

    @property
    def is_constant(self) -> bool:
        """Whether the signal never changes."""
        return bool(np.all(self.values == self.values[0]))

    def at(self, t: float) -> float:
        """Value at time ``t`` (s); after a step, the new value."""
        j = int(np.searchsorted(self.times, t, side="right")) - 1
        if j >= self.times.size - 1:
            return float(self.values[-1])
        t0, t1 = self.times[j], self.times[j + 1]
        return float(self.values[j] + (self.values[j + 1] - self.values[j]) * (t - t0) / (t1 - t0))

    def until(self, duration: float) -> Signal:
        """The breakpoints up to ``duration`` (s), with the value at ``duration`` as the last one."""
        keep = self.times < duration
        return Signal(np.append(self.times[keep], duration), np.append(self.values[keep], self.at(duration)),
                      self.source)

    def mean(self, start: float, end: float) -> float:
        """Mean value over ``[start, end]`` (s), a stretch without steps (exactly the common value when constant)."""
        inner = self.times[(self.times > start) & (self.times < end)]
        points = np.concatenate([[start], inner, [end]])
        values = np.array([self.at(t) for t in points[:-1]] + [self.at(float(np.nextafter(end, start)))])
        if np.all(values == values[0]):
            return float(values[0])
        return float(np.sum(np.diff(points) * (values[1:] + values[:-1])) / (2.0 * (end - start)))

    def staircase(self, duration: float, step: float) -> list[tuple[float, float]]:
        """``(time, value)`` steps approximating the signal up to ``duration`` (s): its own steps where it has them;
        in between, steps of at most ``step`` seconds holding the signal's mean over each (a constant stretch is
        one step); a value equal to the one before is left out. The first step is at 0."""
        signal = self.until(duration)
        times, values = signal.times, signal.values
        jumps = times[1:][(np.diff(times) == 0.0) & (np.diff(values) != 0.0)]
        edges = sorted({0.0, float(duration), *jumps.tolist()})
        out: list[tuple[float, float]] = []
        for a, b in zip(edges[:-1], edges[1:]):
            count = math.ceil((b - a) / step)
            for m in range(count):
                value = signal.mean(a + (b - a) * m / count, a + (b - a) * (m + 1) / count)
                if not out or value != out[-1][1]:
                    out.append((a + (b - a) * m / count, value))
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready breakpoints."""
        return {"times_s": self.times.tolist(), "values": self.values.tolist(), "source": self.source}


@dataclass(frozen=True)
class OperatingProfile:
    """The sun speed, input torque and fault severity of a run over time.

    Parameters
    ----------
    speed : Signal
        Sun speed (r/min).
    duration : float
        Length of the run (s), > 0; the signals hold their last value beyond their last breakpoint.
    torque : Signal, optional
        Input torque (N m); None keeps the configuration's ``operating.input_torque``.
    load_step : float
        Longest torque or severity step on a linear piece (s), > 0.
    source : str
        Where the profile comes from, for messages and metadata.
    faults : tuple of (str, Signal)
        Numeric ``fault.*`` keys and their signals (the fault's growth).
    """

    speed: Signal
    duration: float
    torque: Signal | None = None
    load_step: float = 0.1
    source: str = "profile"
    faults: tuple[tuple[str, Signal], ...] = ()

    def __post_init__(self) -> None:
        if not (self.duration > 0.0 and math.isfinite(self.duration)):
            raise _error(self.source, f"duration_s = {self.duration!r} s must be > 0")
        if not self.load_step > 0.0:
            raise _error(self.source, f"load_step_s = {self.load_step!r} s must be > 0")

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any], *, source: str = "spec", base: str | Path = ".",
                  duration: float | None = None) -> OperatingProfile:
        """Build a profile from its spec (module docstring); relative CSV paths are relative to ``base``.

        Without ``duration_s`` in the spec the profile lasts ``duration`` (s) if given, else until its last
        breakpoint.

        Raises
        ------
        ConfigError
            For an unknown key or kind, a missing speed, or a malformed signal.
        """
        if not isinstance(spec, Mapping):
            raise _error(source, f"expected a mapping with keys {', '.join(_SPEC_KEYS)}, got {type(spec).__name__}")
        unknown = sorted(set(spec) - set(_SPEC_KEYS))
        if unknown:
            raise _error(source, f"unknown key(s) {unknown}; allowed: {', '.join(_SPEC_KEYS)}")
        if "speed_rpm" not in spec:
            raise _error(source, "speed_rpm is required (a number, or steps, ramps, run_up, coast_down or csv)")
        speed = _signal(spec["speed_rpm"], "speed_rpm", f"{source} speed_rpm", Path(base))
        torque = None if spec.get("torque_Nm") is None else _signal(spec["torque_Nm"], "torque_Nm",
                                                                   f"{source} torque_Nm", Path(base))
        faults = _fault_signals(spec.get("fault"), source, Path(base))
        ends = [speed.end] + ([torque.end] if torque is not None else []) + [signal.end for _, signal in faults]
        if "duration_s" not in spec and duration is None and max(ends) <= 0.0:
            raise _error(source, "duration_s is required for a profile without breakpoints after t = 0 (or give "
                                 "the run's duration)")
        duration = _number(spec.get("duration_s", max(ends) if duration is None else duration), "duration_s",
                           source)
        return cls(speed=speed, torque=torque, duration=duration,
                   load_step=_number(spec.get("load_step_s", 0.1), "load_step_s", source), source=source,
                   faults=faults)

    @classmethod
    def from_trace(cls, path: str | Path, duration: float | None = None) -> OperatingProfile:
        """The profile of a measured speed trace (:func:`read_trace`), with its torque if the trace has a
        ``torque_Nm`` column; ``duration`` defaults to the trace's length (s)."""
        trace = read_trace(path)
        speed = Signal(trace["time_s"], trace["speed_rpm"], f"{path} speed_rpm")
        torque = Signal(trace["time_s"], trace["torque_Nm"], f"{path} torque_Nm") if "torque_Nm" in trace else None
        return cls(speed=speed, torque=torque, duration=duration or speed.end, source=str(path))

    def start_values(self) -> dict[str, float]:
        """The configuration values at t = 0: ``operating.sun_speed_rpm`` and, with a torque signal,
        ``operating.input_torque``, and the severity keys of the fault signals."""
        values = {SPEED_KEY: self.speed.at(0.0)}
        if self.torque is not None:
            values[TORQUE_KEY] = self.torque.at(0.0)
        values.update({key: signal.at(0.0) for key, signal in self.faults})
        return values

    def steps(self) -> list[tuple[float, dict[str, float]]]:
        """The torque and severity changes after t = 0, as ``(time_s, changes)`` in time order (the speed is
        followed exactly, not in steps)."""
        changes: dict[float, dict[str, float]] = {}
        signals = ([] if self.torque is None else [(TORQUE_KEY, self.torque)]) + list(self.faults)
        for key, signal in signals:
            for time, value in signal.staircase(self.duration, self.load_step)[1:]:
                changes.setdefault(time, {})[key] = value
        return sorted(changes.items())

    def validate(self, config: Config) -> None:
        """Check every speed and torque of the profile against the configuration schema.

        Raises
        ------
        ConfigError
            Naming the profile, the time, the key, the value and the rule.
        """
        for key, signal in ((SPEED_KEY, self.speed), (TORQUE_KEY, self.torque), *self.faults):
            if signal is None:
                continue
            for i in (int(np.argmin(signal.values)), int(np.argmax(signal.values))):
                try:
                    updated_config(config, {key: float(signal.values[i])})
                except ConfigError as exc:
                    raise ConfigError(key, f"profile {signal.source} at t = {signal.times[i]:g} s: {exc}") from None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready description (the ``pg_sim_ros.profile`` custom data of a recording)."""
        return {"source": self.source, "duration_s": self.duration, "load_step_s": self.load_step,
                "speed_rpm": self.speed.as_dict(), "torque_Nm": None if self.torque is None else self.torque.as_dict(),
                "fault": {key: signal.as_dict() for key, signal in self.faults}}


def read_trace(path: str | Path) -> dict[str, NDArray[np.float64]]:
    """Read a measured speed trace: a text table with a header row naming its columns.

    Columns ``time_s`` (s) and ``speed_rpm`` (r/min) are required, ``torque_Nm`` (N m) is optional, others
    are ignored; the delimiter is a comma, semicolon, tab or whitespace; lines starting with ``#`` are comments.
    Time must increase strictly from row to row and is shifted to start at 0; speeds and torques must be > 0.

    Returns
    -------
    dict of str to ndarray
        The :data:`TRACE_COLUMNS` the file has, in that order.

    Raises
    ------
    ConfigError
        Naming the file, the line, the column and the value at fault.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise _error(str(path), f"cannot read the speed trace ({exc.strerror})") from None
    numbered = [(n, line) for n, line in enumerate(lines, 1) if line.strip() and not line.lstrip().startswith("#")]
    if not numbered:
        raise _error(str(path), "the speed trace is empty; expected a header time_s,speed_rpm[,torque_Nm]")
    delimiter = next((d for d in ",;\t" if d in numbered[0][1]), None)
    rows = [[cell.strip() for cell in line.split(delimiter)] for _, line in numbered]
    header = rows[0]
    missing = [name for name in TRACE_COLUMNS[:2] if name not in header]
    if missing:
        raise _error(str(path), f"line {numbered[0][0]}: header {header} lacks {missing}; expected columns "
                                f"{', '.join(TRACE_COLUMNS)} (torque_Nm optional)")
    columns = [name for name in TRACE_COLUMNS if name in header]
    data: list[list[float]] = []
    for (line, _), row in zip(numbered[1:], rows[1:]):
        values = []
        for name in columns:
            i = header.index(name)
            text = row[i] if i < len(row) else ""
            try:
                value = float(text)
            except ValueError:
                raise _error(str(path), f"line {line}: {name} = {text!r} is not a number") from None
            if not math.isfinite(value) or (name != "time_s" and value <= 0.0):
                raise _error(str(path), f"line {line}: {name} = {text} must be finite" +
                             ("" if name == "time_s" else " and > 0"))
            values.append(value)
        if data and values[0] <= data[-1][0]:
            raise _error(str(path), f"line {line}: time_s = {values[0]:g} s does not increase (previous row "
                                    f"{data[-1][0]:g} s)")
        data.append(values)
    if not data:
        raise _error(str(path), "the speed trace has a header but no rows")
    array = np.array(data)
    array[:, 0] -= array[0, 0]
    return {name: array[:, i].copy() for i, name in enumerate(columns)}


def load_profile(path: str | Path, duration: float | None = None) -> OperatingProfile:
    """Read a profile spec from a YAML file (module docstring); ``duration`` (s) as in
    :meth:`OperatingProfile.from_spec`.

    Raises
    ------
    ConfigError
        When the file cannot be read or parsed, or the spec is invalid.
    """
    path = Path(path)
    spec = read_yaml(path, ConfigError("profile", f"profile {path}"))
    return OperatingProfile.from_spec(spec, source=str(path), base=path.parent, duration=duration)


class ProfileDriver:
    """Makes a simulator follow a profile from its current sample on.

    On construction the profile is validated, its start values are applied (:meth:`Simulator.update`, a no-op
    when the configuration has them already) and the speed schedule is started
    (:meth:`Simulator.follow_speed`). The caller advances the simulator and calls :meth:`apply_due` before
    each advance, which must not go past :meth:`samples_to_next_change`: then every advance runs with one set
    of TVMS tables (the ground truth's fault window uses them).

    Parameters
    ----------
    sim : Simulator
        The simulator, at the first sample of the profile.
    profile : OperatingProfile
        What to follow.
    interval : int
        Samples between refreshes of the model's speed-dependent terms (:meth:`Simulator.follow_speed`).
    """

    def __init__(self, sim: Simulator, profile: OperatingProfile, *, interval: int = 512) -> None:
        profile.validate(sim.config)
        start = profile.start_values()
        changes = {key: value for key, value in start.items() if sim.config[key] != value}
        if changes:
            sim.update(changes)
        self._sim = sim
        first = sim.samples_done
        speed = profile.speed.until(profile.duration)
        if not speed.is_constant:
            sim.follow_speed(speed.times, speed.values, interval=interval)
        self._steps = [(first + round(t * sim.sample_rate), changes) for t, changes in profile.steps()]

    def apply_due(self) -> bool:
        """Apply the torque and severity steps due at the simulator's current sample (merged, the later value
        of a key winning, if several round to it); True if anything changed (the caller's ground truth then
        follows the new model)."""
        now = self._sim.samples_done
        due = [changes for sample, changes in self._steps if sample <= now]
        if not due:
            return False
        self._steps = self._steps[len(due):]
        merged = {key: value for changes in due for key, value in changes.items()}
        self._sim.update(merged)
        return True

    def samples_to_next_change(self) -> int | None:
        """Samples from now to the next torque or severity step or the end of the speed schedule, or None if
        none comes."""
        now = self._sim.samples_done
        upcoming = [sample for sample, _ in self._steps[:1]]
        if self._sim.speed_schedule_end is not None:
            upcoming.append(self._sim.speed_schedule_end)
        later = [sample - now for sample in upcoming if sample > now]
        return min(later) if later else None


def _fault_signals(spec: Any, source: str, base: Path) -> tuple[tuple[str, Signal], ...]:
    """The ``fault`` entry of a spec: numeric keys of the schema's fault slots (``fault.*``, ``fault2.*`` ...) and
    their signals."""
    if spec is None:
        return ()
    numeric = [p.key for p in SCHEMA if is_fault_key(p.key) and p.kind in (int, float) and not p.is_list]
    if not isinstance(spec, Mapping) or not spec:
        raise _error(source, f"fault must map severity keys ({', '.join(numeric)}) to signals, got {spec!r}")
    unknown = sorted(str(key) for key in spec if key not in numeric)
    if unknown:
        raise _error(source, f"fault: {unknown} cannot grow along a run; numeric fault keys: {', '.join(numeric)}")
    return tuple((str(key), _signal(value, str(key), f"{source} fault {key}", base)) for key, value in spec.items())


def _signal(spec: Any, name: str, source: str, base: Path) -> Signal:
    """A :class:`Signal` from its spec (module docstring)."""
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return Signal.constant(float(spec), source)
    if not isinstance(spec, Mapping) or len(spec) != 1 or next(iter(spec)) not in _SIGNAL_KINDS:
        raise _error(source, f"{spec!r} is not a signal: give a number or one of {', '.join(_SIGNAL_KINDS)} "
                             "(e.g. {ramps: [[0, 500], [2, 1000]]})")
    ((kind, body),) = spec.items()
    if kind == "steps":
        return Signal.steps(body, source)
    if kind == "ramps":
        return Signal.ramps(body, source)
    if kind == "csv":
        path = Path(str(body))
        return Signal.from_csv(path if path.is_absolute() else base / path, name)
    allowed = ("from", "to", "ramp_s", "start_s")
    if not isinstance(body, Mapping) or set(body) - set(allowed) or not {"from", "to", "ramp_s"} <= set(body):
        raise _error(source, f"{kind} needs from, to and ramp_s (start_s optional), got {body!r}")
    start, end = _number(body["from"], "from", source), _number(body["to"], "to", source)
    if (end > start) != (kind == "run_up"):
        raise _error(source, f"{kind} from {start:g} to {end:g}: a run_up rises, a coast_down falls")
    return Signal.run_up(start, end, _number(body["ramp_s"], "ramp_s", source),
                         _number(body.get("start_s", 0.0), "start_s", source), source)


def _pairs(points: ArrayLike, source: str) -> NDArray[np.float64]:
    """``[[time_s, value], ...]`` as an (n, 2) float array."""
    try:
        pairs = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise _error(source, f"{points!r} is not a list of [time_s, value] pairs of numbers") from None
    if pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.shape[0] < 1:
        raise _error(source, f"expected a list of [time_s, value] pairs, got shape {pairs.shape}")
    return pairs


def _number(value: Any, name: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _error(source, f"{name} = {value!r} must be a number")
    return float(value)

