"""Condition indicators of a channel window by window: planet-separated TSA (:mod:`.tsa`), its gear indicators
(:mod:`.indicators`) and, against a learned baseline (:mod:`.baseline`), the deviation alarm.

A record is cut into consecutive windows of ``window_revolutions`` carrier revolutions (default 1: 0.375 s for the
paper set at 800 r/min, in which a housing sensor sees each planet pass once, over 1.78 of its relative
revolutions, and a planet sensor averages 2 complete relative revolutions). For a housing sensor each planet's
windows start when it is opposite the sensor, so that every window holds one whole passage. In each window every planet of the
channel gets its synchronous average over its relative revolution (a planet channel ``planetN_*``: planet N,
unwindowed; a housing channel: every planet, McFadden's window of its passage under the sensor) and the
indicators of :func:`pg_analysis.indicators.tsa_indicators`; NA4 and NB4 run over the windows in order.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .indicators import USABLE_BANDWIDTH, GearSignals, check_band, gear_signals_of, tsa_indicators
from .kinematics import PlanetaryKinematics
from .tsa import EDGE_SAMPLES, planet_average, samples_per_planet_rev

__all__ = ["WINDOW_MARGIN", "TsaSetup", "WindowIndicators", "averaged_span", "channel_planets", "window_indicators",
           "window_origin", "window_samples"]

_PLANET_CHANNEL = re.compile(r"planet(\d+)_")
_HOUSING_CHANNEL = re.compile(r"housing(\d+)$")
WINDOW_MARGIN = 3 + EDGE_SAMPLES
"""Samples taken beyond each end of a window (:func:`window_samples`): three for the interpolation and the
:data:`~pg_analysis.tsa.EDGE_SAMPLES` of the resampling's end effects; the average takes its positions within the
window (the ``span`` of :func:`~pg_analysis.tsa.planet_average`)."""


@dataclass(frozen=True)
class TsaSetup:
    """How a channel is averaged.

    Attributes
    ----------
    kinematics : PlanetaryKinematics
        The gear set (ring fixed).
    fs : float
        Sample rate (Hz).
    planets : tuple of int
        Planets averaged (1-based).
    sensor_angle : float or None
        Fixed-frame angle of a housing sensor (rad): McFadden's window; None for a sensor on a planet or a sensor
        of unknown place (plain TSA).
    window_revolutions : int
        Carrier revolutions per window.
    """

    kinematics: PlanetaryKinematics
    fs: float
    planets: tuple[int, ...]
    sensor_angle: float | None = None
    window_revolutions: int = 1

    @property
    def samples_per_rev(self) -> int:
        """Angle samples per relative planet revolution (:func:`pg_analysis.tsa.samples_per_planet_rev`)."""
        return samples_per_planet_rev(self.kinematics, self.fs)

    @property
    def max_order(self) -> float:
        """Highest planet order analysed: the usable band ``fs / 2.56`` over ``f_pc``, at most Nyquist."""
        return min(USABLE_BANDWIDTH * self.fs / self.kinematics.planet_fault_hz, self.samples_per_rev / 2)

    @property
    def window_s(self) -> float:
        """Window length (s) at the nominal speed."""
        return self.window_revolutions / self.kinematics.carrier_hz

    def describe(self) -> dict[str, float | int | str | list[int] | None]:
        """The setup as JSON values."""
        return {"planets": list(self.planets), "window_revolutions": self.window_revolutions,
                "window_s": self.window_s, "samples_per_rev": self.samples_per_rev, "max_order": self.max_order,
                "sensor_angle_deg": None if self.sensor_angle is None else math.degrees(self.sensor_angle)}


def channel_planets(name: str, kinematics: PlanetaryKinematics, fs: float, *,
                    housing_angles_deg: Sequence[float] | None = None, window_revolutions: int = 1) -> TsaSetup:
    """The :class:`TsaSetup` of a channel by its name: ``planetN_*`` averages planet N unwindowed; ``housingK``
    every planet, windowed at the K-th of ``housing_angles_deg`` (deg) when given; any other name every planet,
    unwindowed.

    >>> k = PlanetaryKinematics(18, 27, 72, 3, 800.0)
    >>> channel_planets("planet2_radial", k, 12800.0).planets, channel_planets("housing1", k, 12800.0, housing_angles_deg=[90.0]).sensor_angle
    ((2,), 1.5707963267948966)
    """
    every = tuple(range(1, kinematics.planet_count + 1))
    planet = _PLANET_CHANNEL.match(name)
    housing = _HOUSING_CHANNEL.match(name)
    if planet and 1 <= int(planet.group(1)) <= kinematics.planet_count:
        return TsaSetup(kinematics, fs, (int(planet.group(1)),), None, window_revolutions)
    angle = None
    if housing and housing_angles_deg is not None and int(housing.group(1)) <= len(housing_angles_deg):
        angle = math.radians(float(housing_angles_deg[int(housing.group(1)) - 1]))
    return TsaSetup(kinematics, fs, every, angle, window_revolutions)


@dataclass
class WindowIndicators:
    """The indicators of one channel over successive windows (:func:`window_indicators`).

    Attributes
    ----------
    setup : TsaSetup
        How the channel was averaged.
    values : dict of int to list of dict
        Per planet, one dict of indicators per window (incomplete averages are skipped).
    residual_variance : dict of int to list of float
        Per planet, the residual variance of each window (unit^2), for NA4* against this run as a baseline.
    skipped : int
        Windows whose average was incomplete (a planet never under the sensor).
    """

    setup: TsaSetup
    values: dict[int, list[dict[str, float]]] = field(default_factory=dict)
    residual_variance: dict[int, list[float]] = field(default_factory=dict)
    skipped: int = 0

    @property
    def windows(self) -> int:
        """Windows with an indicator set (of the first planet)."""
        return len(next(iter(self.values.values()), []))

    def medians(self) -> dict[str, float]:
        """Median of every indicator over the windows (robust to the heavy tails of the moment ratios of single
        windows), keyed ``planet<N>.<name>``; indicators finite in every window only."""
        out: dict[str, float] = {}
        for planet, rows in self.values.items():
            for name in rows[0] if rows else ():
                column = np.array([row[name] for row in rows])
                if np.isfinite(column).all():
                    out[f"planet{planet}.{name}"] = float(np.median(column))
        return out


def window_indicators(x: ArrayLike, t: ArrayLike, carrier_angle: ArrayLike, setup: TsaSetup, *,
                      baseline_residual_variance: dict[int, float] | None = None) -> WindowIndicators:
    """Cut a channel into windows of ``setup.window_revolutions`` carrier revolutions and compute, per planet of
    ``setup`` and per window, the indicators of its synchronous average (module docstring).

    Parameters
    ----------
    x, t, carrier_angle : array_like, shape (N,)
        Signal, sample times (s) and unwrapped carrier angle (rad) at them (:mod:`pg_analysis.speed`).
    setup : TsaSetup
        Planets, window and sensor.
    baseline_residual_variance : dict of int to float, optional
        Per planet, the residual variance of a healthy baseline (unit^2): adds NA4*.

    Raises
    ------
    ValueError
        When the record holds no complete window.
    """
    x, t, theta = (np.asarray(v, dtype=float) for v in (x, t, carrier_angle))
    span = 2.0 * np.pi * setup.window_revolutions
    result = WindowIndicators(setup)
    for planet in setup.planets:
        edges = _edges(theta, span, setup, planet)
        if edges.size < 2:
            raise ValueError(f"the record covers {(theta[-1] - theta[0]) / (2 * np.pi):.2f} carrier revolutions; "
                             f"a window needs {setup.window_revolutions}, plus up to one more for a housing "
                             f"sensor to see a whole passage (at least {setup.window_s:.3f} s at the nominal "
                             "speed)")
        averages: list[NDArray[np.float64]] = []
        for start, stop in zip(edges[:-1], edges[1:]):
            inside = window_samples(theta, start, stop)
            average = planet_average(x[inside], t[inside], theta[inside], setup.kinematics, setup.samples_per_rev,
                                     sensor_angle=setup.sensor_angle, planet=planet,
                                     span=averaged_span(theta[inside], start, stop))
            if average.complete:
                if not averages:   # the error of the first complete window's gear_signals, at the same point
                    check_band(average.teeth, setup.max_order, average.samples_per_rev)
                averages.append(average.signal)
            else:
                result.skipped += 1
        if not averages:
            continue
        history: list[GearSignals] = []
        reference = None if baseline_residual_variance is None else baseline_residual_variance.get(planet)
        for signals in gear_signals_of(np.array(averages), setup.kinematics.planet_teeth, setup.max_order):
            result.values.setdefault(planet, []).append(
                tsa_indicators(signals, history=history, baseline_residual_variance=reference))
            history.append(signals)
            result.residual_variance.setdefault(planet, []).append(float(np.var(signals.residual)))
    return result


def _edges(theta: NDArray[np.float64], span: float, setup: TsaSetup, planet: int) -> NDArray[np.float64]:
    """Window edges (carrier angles, rad) over the record: every ``span`` from :func:`window_origin`."""
    start = window_origin(float(theta[0]), setup, planet)
    return start + span * np.arange(max(int((theta[-1] - start) // span) + 1, 0))


def window_origin(first_angle: float, setup: TsaSetup, planet: int) -> float:
    """Carrier angle (rad) at which the first window of ``planet`` starts in a record whose first sample is at
    the carrier angle ``first_angle`` (rad): that angle; for a housing sensor the first angle from it at which
    ``planet`` is opposite the sensor, so that each window holds whole passages.

    >>> k = PlanetaryKinematics(18, 27, 72, 3, 800.0)
    >>> round(window_origin(0.25, channel_planets("housing1", k, 12800.0, housing_angles_deg=[0.0]), 1), 12)
    3.14159265359
    """
    if setup.sensor_angle is None:
        return first_angle
    psi = 2.0 * np.pi * (planet - 1) / setup.kinematics.planet_count
    return first_angle + float(np.mod(np.pi + setup.sensor_angle - psi - first_angle, 2.0 * np.pi))


def averaged_span(theta: NDArray[np.float64], start: float, stop: float) -> tuple[float, float]:
    """The carrier angles (rad) a window ``[start, stop]`` averages over, given the angles ``theta`` of the samples
    it holds (:func:`window_samples`): the window, within the record's first and last
    :data:`~pg_analysis.tsa.EDGE_SAMPLES` samples where it is cut by the record's ends."""
    edge = min(EDGE_SAMPLES, (theta.size - 1) // 2)
    return max(start, float(theta[edge])), min(stop, float(theta[-1 - edge]))


def window_samples(theta: NDArray[np.float64], start: float, stop: float) -> NDArray[np.intp]:
    """Indices of the samples covering ``[start, stop]`` of the carrier angle ``theta`` (rad, increasing), with
    :data:`WINDOW_MARGIN` samples more on each side, clipped to the record."""
    first = max(0, int(np.searchsorted(theta, start)) - WINDOW_MARGIN)
    last = min(theta.size, int(np.searchsorted(theta, stop)) + WINDOW_MARGIN)
    return np.arange(first, last)
