"""The nominal (rigid-body) motion of a run: the linear parameter ramps of
:meth:`~pg_sim_ros.simulation.solver.Simulator.ramp`, the piecewise-linear speed schedules of
:meth:`~pg_sim_ros.simulation.solver.Simulator.follow_speed`, and the angles they integrate to
(:class:`Motion`)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numba as nb
import numpy as np
from numpy.typing import NDArray

from pg_analysis.kinematics import PlanetaryKinematics


__all__ = ["Motion", "Phase", "Ramp", "SpeedSchedule", "floor_mod"]


@dataclass(frozen=True)
class Ramp:
    """A linear change of numeric parameters, applied as steps every ``interval`` samples."""

    start: dict[str, float]
    target: dict[str, float]
    first: int
    samples: int
    interval: int
    integers: set[str]

    def step_at(self, sample: int) -> tuple[dict[str, Any], int | None]:
        """Values in force from ``sample`` on, and the sample of the next step (None once at the target)."""
        done = sample - self.first
        if done >= self.samples:
            return dict(self.target), None
        step = done // self.interval
        fraction = min(1.0, (step + 1) * self.interval / self.samples)  # each step holds its end value
        values: dict[str, Any] = {k: a + fraction * (self.target[k] - a) for k, a in self.start.items()}
        for key in self.integers:
            values[key] = round(values[key])
        return values, min(self.first + self.samples, self.first + (step + 1) * self.interval)


@dataclass(frozen=True)
class SpeedSchedule:
    """A piecewise-linear sun speed over sample indices: linear between breakpoints, a step where two share a
    sample, the speed of a breakpoint in force from it on
    (:meth:`~pg_sim_ros.simulation.solver.Simulator.follow_speed`)."""

    samples: NDArray[np.int64]   #: breakpoint sample indices, nondecreasing
    hz: NDArray[np.float64]      #: sun speed at each breakpoint (Hz)
    sample_rate: float           #: (Hz)
    interval: int                #: samples between refreshes of the model's speed
    final_rpm: float             #: the last breakpoint's speed as given (r/min): the configuration's at the end

    @property
    def end(self) -> int:
        """Sample of the last breakpoint: the schedule ends there, at the last speed."""
        return int(self.samples[-1])

    def line(self, sample: int) -> tuple[float, float]:
        """Speed (Hz) at ``sample`` and its rate of change (Hz/s) over the piece that starts there or holds it."""
        j = int(np.searchsorted(self.samples, sample, side="right")) - 1
        if j >= self.samples.size - 1:
            return float(self.hz[-1]), 0.0
        slope = (self.hz[j + 1] - self.hz[j]) / (self.samples[j + 1] - self.samples[j]) * self.sample_rate
        return float(self.hz[j] + slope * (sample - self.samples[j]) / self.sample_rate), float(slope)

    def next_action(self, sample: int) -> int:
        """The next sample after ``sample`` at which the model is refreshed: ``interval`` later, or the next
        breakpoint if that comes first."""
        later = self.samples[self.samples > sample]
        return int(min(sample + self.interval, later[0])) if later.size else sample + self.interval


class Phase(NamedTuple):
    """The nominal motion at given times (:meth:`Motion.at`)."""

    theta: NDArray[np.float64]         #: planet rotation relative to the carrier (rad, unwrapped from the start)
    carrier: NDArray[np.float64]       #: carrier angle (rev, [0, 1))
    sun: NDArray[np.float64]           #: sun angle (rev, [0, 1))
    sun_hz: NDArray[np.float64]        #: sun speed (Hz)
    carrier_hz: NDArray[np.float64]    #: carrier speed (Hz)
    sun_acceleration: NDArray[np.float64]  #: (rad/s^2)


@dataclass(frozen=True)
class Motion:
    """The nominal (rigid-body) motion from time ``t0`` on: the sun speed ``hz + rate (t - t0)`` and the angles it
    integrates to exactly, from the planet rotation ``theta0`` (rad) and the carrier and sun angles ``carrier0``,
    ``sun0`` (rev) at ``t0``.

    Examples
    --------
    >>> from pg_analysis.kinematics import PlanetaryKinematics
    >>> kin = PlanetaryKinematics(18, 27, 72, 3, 800.0)
    >>> m = Motion(kin, t0=0.0, theta0=0.0, carrier0=0.0, sun0=0.0, hz=800 / 60, rate=0.0)
    >>> round(float(m.at(np.array([1.0])).carrier[0] * 1e4))  # 2.6667 carrier turns in 1 s
    6667
    """

    kinematics: PlanetaryKinematics
    t0: float
    theta0: float
    carrier0: float
    sun0: float
    hz: float
    rate: float

    @functools.cached_property
    def _ratios(self) -> tuple[float, float]:
        """Planet rotation relative to the carrier and carrier turns per sun turn."""
        kin = self.kinematics
        return kin.planet_relative_hz / kin.sun_hz, kin.carrier_hz / kin.sun_hz

    def _evaluate(self, kernel: Any, times: NDArray[np.float64], columns: int) -> NDArray[np.float64]:
        """``kernel`` (:func:`_phase`, :func:`_planet` or :func:`_carrier`, which take the same arguments and read
    the ones they need) at ``times`` (s): (n, ``columns``)."""
        times = np.ascontiguousarray(times, dtype=float)
        out = np.empty((times.size, columns))
        kernel(times, self.t0, self.theta0, self.carrier0, self.sun0, self.hz, self.rate, *self._ratios, out)
        return out

    def planet(self, times: NDArray[np.float64]) -> NDArray[np.float64]:
        """Planet rotation relative to the carrier at ``times`` (rad, unwrapped from ``theta0``)."""
        out: NDArray[np.float64] = self._evaluate(_planet, times, 1)[:, 0]
        return out

    def at(self, times: NDArray[np.float64]) -> Phase:
        """The nominal motion at ``times`` (s, >= ``t0``)."""
        columns = self._evaluate(_phase, times, 5)
        return Phase(theta=columns[:, 0], carrier=columns[:, 1], sun=columns[:, 2], sun_hz=columns[:, 3],
                     carrier_hz=columns[:, 4], sun_acceleration=np.full(columns.shape[0], 2.0 * math.pi * self.rate))

    def carrier(self, times: NDArray[np.float64]) -> NDArray[np.float64]:
        """Carrier angle (rad, in [0, 2 pi)) at ``times`` (s): the part of :meth:`at` that forms the housing
        channels."""
        out: NDArray[np.float64] = self._evaluate(_carrier, times, 1)[:, 0]
        return out

    def planet_rate(self, time: float) -> float:
        """Planet rotation rate relative to the carrier at ``time`` (rad/s)."""
        kin = self.kinematics
        return 2.0 * math.pi * (self.hz + self.rate * (time - self.t0)) * kin.planet_relative_hz / kin.sun_hz


@nb.njit(cache=True, nogil=True)
def floor_mod(a, b):  # type: ignore[no-untyped-def]
    """``np.mod(a, b)`` of two floats, as numpy computes it: C ``fmod``, moved by ``b`` onto the sign of ``b``,
    a zero remainder signed as ``b``."""
    mod = np.fmod(a, b)
    if mod != 0.0:
        if (b < 0.0) != (mod < 0.0):
            mod += b
    else:
        mod = math.copysign(0.0, b)
    return mod


# The nominal motion of Motion at times t (s), the operations in the order numpy took them on whole arrays (so the
# results are those, bit for bit): tau = t - t0, the sun turns tau (hz + rate tau / 2), the planet rotation
# theta0 + 2 pi turns planet_ratio (rad), the carrier angle carrier0 + turns carrier_ratio and the sun angle
# sun0 + turns modulo a turn (rev), the sun speed hz + rate tau and the carrier speed (Hz).

@nb.njit(inline="always", cache=True, nogil=True)
def _turns(tau, hz, rate):  # type: ignore[no-untyped-def]
    """Sun turns ``tau`` (s) after ``t0``."""
    return tau * (hz + 0.5 * rate * tau)


@nb.njit(inline="always", cache=True, nogil=True)
def _planet_angle(theta0, turns, planet_ratio):  # type: ignore[no-untyped-def]
    """Planet rotation relative to the carrier (rad) after ``turns`` sun turns."""
    return theta0 + 2.0 * math.pi * turns * planet_ratio


@nb.njit(inline="always", cache=True, nogil=True)
def _carrier_turn(carrier0, turns, carrier_ratio):  # type: ignore[no-untyped-def]
    """Carrier angle (rev, in [0, 1)) after ``turns`` sun turns."""
    return floor_mod(carrier0 + turns * carrier_ratio, 1.0)


@nb.njit(cache=True, nogil=True)
def _phase(times, t0, theta0, carrier0, sun0, hz, rate,  # type: ignore[no-untyped-def]
           planet_ratio, carrier_ratio, out):
    """Rows of :meth:`Motion.at` into ``out`` (n, 5): planet rotation, carrier and sun angle (rev), sun and carrier
    speed (Hz)."""
    for k in range(times.size):
        tau = times[k] - t0
        turns = _turns(tau, hz, rate)
        out[k, 0] = _planet_angle(theta0, turns, planet_ratio)
        out[k, 1] = _carrier_turn(carrier0, turns, carrier_ratio)
        out[k, 2] = floor_mod(sun0 + turns, 1.0)
        sun_hz = hz + rate * tau
        out[k, 3] = sun_hz
        out[k, 4] = sun_hz * carrier_ratio


@nb.njit(cache=True, nogil=True)
def _planet(times, t0, theta0, carrier0, sun0, hz, rate,  # type: ignore[no-untyped-def]
            planet_ratio, carrier_ratio, out):
    """:meth:`Motion.planet` into ``out`` (n, 1) (rad)."""
    for k in range(times.size):
        out[k, 0] = _planet_angle(theta0, _turns(times[k] - t0, hz, rate), planet_ratio)


@nb.njit(cache=True, nogil=True)
def _carrier(times, t0, theta0, carrier0, sun0, hz, rate,  # type: ignore[no-untyped-def]
             planet_ratio, carrier_ratio, out):
    """:meth:`Motion.carrier` into ``out`` (n, 1) (rad, in [0, 2 pi))."""
    for k in range(times.size):
        out[k, 0] = 2.0 * math.pi * _carrier_turn(carrier0, _turns(times[k] - t0, hz, rate), carrier_ratio)
