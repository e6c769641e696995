"""The nominal (rigid-body) motion of a run: the linear parameter ramps of
:meth:`~pg_sim_ros.simulation.solver.Simulator.ramp`, the piecewise-linear speed schedules of
:meth:`~pg_sim_ros.simulation.solver.Simulator.follow_speed`, and the angles they integrate to
(:class:`Motion`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from pg_analysis.kinematics import PlanetaryKinematics


__all__ = ["Motion", "Phase", "Ramp", "SpeedSchedule"]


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

    def turns(self, times: NDArray[np.float64]) -> NDArray[np.float64]:
        """Sun revolutions since ``t0`` at ``times`` (s)."""
        tau = np.asarray(times, dtype=float) - self.t0
        out: NDArray[np.float64] = tau * (self.hz + 0.5 * self.rate * tau)
        return out

    def planet(self, times: NDArray[np.float64]) -> NDArray[np.float64]:
        """Planet rotation relative to the carrier at ``times`` (rad, unwrapped from ``theta0``)."""
        kin = self.kinematics
        out: NDArray[np.float64] = self.theta0 + 2.0 * math.pi * self.turns(times) * (
            kin.planet_relative_hz / kin.sun_hz)
        return out

    def at(self, times: NDArray[np.float64]) -> Phase:
        """The nominal motion at ``times`` (s, >= ``t0``)."""
        kin = self.kinematics
        turns = self.turns(times)
        sun_hz = self.hz + self.rate * (np.asarray(times, dtype=float) - self.t0)
        return Phase(theta=self.planet(times),
                     carrier=np.mod(self.carrier0 + turns * (kin.carrier_hz / kin.sun_hz), 1.0),
                     sun=np.mod(self.sun0 + turns, 1.0), sun_hz=sun_hz,
                     carrier_hz=sun_hz * (kin.carrier_hz / kin.sun_hz),
                     sun_acceleration=np.full(turns.size, 2.0 * math.pi * self.rate))

    def carrier(self, times: NDArray[np.float64]) -> NDArray[np.float64]:
        """Carrier angle (rad, in [0, 2 pi)) at ``times`` (s): the part of :meth:`at` that forms the housing
        channels."""
        kin = self.kinematics
        tau = np.asarray(times, dtype=float) - self.t0
        ratio = kin.carrier_hz / kin.sun_hz
        out: NDArray[np.float64] = 2.0 * math.pi * np.mod(self.carrier0 + tau * (self.hz + 0.5 * self.rate * tau)
                                                          * ratio, 1.0)
        return out

    def planet_rate(self, time: float) -> float:
        """Planet rotation rate relative to the carrier at ``time`` (rad/s)."""
        kin = self.kinematics
        return 2.0 * math.pi * (self.hz + self.rate * (time - self.t0)) * kin.planet_relative_hz / kin.sun_hz
