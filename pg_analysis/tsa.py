"""Planet-separated time-synchronous averaging (TSA) of planetary-gearbox vibration.

A local fault on a planet tooth repeats once per revolution of the planet *relative to the carrier*, i.e. every
``Zp`` mesh periods (:attr:`~pg_analysis.kinematics.PlanetaryKinematics.fault_interval_s`). The average is
therefore taken over that revolution: the signal is resampled uniformly in the planet's relative angle
``phi = theta_m / Zp`` (``theta_m`` the mesh phase, ``Zr theta_c`` with the ring fixed, ``theta_c`` the carrier
angle), cut into revolutions and averaged. In that domain the mesh harmonics fall on the orders ``k Zp`` and the
planet fault on every integer order, the residual/difference masks of :mod:`pg_analysis.features` apply with
``fs = samples_per_rev`` and ``mesh_hz = Zp`` (orders), and the indicators of :mod:`pg_analysis.indicators`
follow.

A sensor on the housing sees a planet only while it passes under the sensor, and sees the other planets
meanwhile. McFadden's planet-separation [1]_ (reviewed by Samuel & Pines [2]_) weights each sample by a window of
the planet's angular distance to the sensor before averaging,

``TSA_p(phi_j) = sum_r w_rj x_rj / sum_r w_rj``,

over the revolutions ``r`` of the planet and the positions ``j`` in a revolution (:func:`planet_average`); with
``w = 1`` (a sensor on the planet, or a plain TSA) it is the ordinary average of McFadden 1987 [3]_. The window
is a Hann window of full width ``4 pi / N`` (the ``N`` planets' windows then sum to one, so every sample counts
once over the planets). A position whose summed weight is below ``min_coverage`` times its mean is uncovered:
the average is then incomplete and :class:`PlanetAverage` says so (indicators of it are not reported).

The carrier angle comes from :mod:`pg_analysis.speed`: a measured carrier angle (the shaft stream, a tacho), the
recording's kinematics (a constant speed) or, without either, the vibration itself (the mesh line).

References
----------
.. [1] P. D. McFadden, "Window functions for the calculation of the time domain averages of the vibration of the
   individual planet gears and sun gear in an epicyclic gearbox", J. Vib. Acoust. 116(2):179-187, 1994.
   https://doi.org/10.1115/1.2930410
.. [2] P. D. Samuel, D. J. Pines, "A review of vibration-based techniques for helicopter transmission
   diagnostics", J. Sound Vib. 282:475-508, 2005. https://doi.org/10.1016/j.jsv.2004.02.058
.. [3] P. D. McFadden, "A revised model for the extraction of periodic waveforms by time domain averaging",
   Mech. Syst. Signal Process. 1(1):83-95, 1987. https://doi.org/10.1016/0888-3270(87)90085-9
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import LinAlgError
from scipy.linalg.lapack import dgtsv

from .kinematics import PlanetaryKinematics

__all__ = ["EDGE_SAMPLES", "MIN_COVERAGE", "OVERSAMPLING", "PlanetAverage", "planet_average", "planet_window",
           "samples_per_planet_rev"]

TWO_PI = 2.0 * np.pi
OVERSAMPLING = 4
"""Upsampling factor before the angular resampling (:func:`planet_average`)."""
_PAD = 32  # samples mirrored at each end before upsampling (the FIR's half-length is 10 input samples)
_HALF_LENGTH = 10 * OVERSAMPLING  # of the upsampling FIR, in output samples
#: The first 41 of the 81 taps of ``scipy.signal.firwin(81, 1 / OVERSAMPLING, window=("kaiser", 5.0))`` (the rest
#: mirror them), as scipy computes them: the FIR that :func:`scipy.signal.resample_poly` designs for an upsampling
#: by :data:`OVERSAMPLING` with its default Kaiser window (beta 5, half-length 10 input samples, cut-off at the
#: input's Nyquist frequency). Stored, so that the analysis does without scipy.signal (about 1 s to import);
#: tests/test_analysis_without_scipy_signal.py checks them against firwin, bit for bit.
_TAPS_HALF = (
    -3.5799115519692397e-19, -0.0002826493947961155, -0.0005257919654294691, -0.00047541698372319285,
    9.272602735059742e-19, 0.000731628527240472, 0.0012546327308679554, 0.0010630797667137766,
    -1.7472805760904004e-18, -0.001483012960945929, -0.0024477084927997236, -0.0020065313653163737,
    2.8035592572493556e-18, 0.002651272519201363, 0.004278788757244029, 0.0034384897676579384,
    -4.045988095590758e-18, -0.004394791312789362, -0.006995819252739529, -0.00555497139192494,
    5.391207661875756e-18, 0.00696672908988022, 0.011012871024959067, 0.008698813687590281,
    -6.730639783647048e-18, -0.010855771610528713, -0.017172133746420345, -0.01360637276719563,
    7.943245736495797e-18, 0.017243084699543745, 0.027647432518231367, 0.022320837133011542,
    -8.911164139411955e-18, -0.03003358753863673, -0.05047110570576384, -0.04349443574288513,
    9.535783356055299e-18, 0.0741357049010938, 0.15836902171996836, 0.22490814275255214,
    0.250159141272278)
EDGE_SAMPLES = 12
"""Samples a record needs beyond the span :func:`planet_average` averages (its ``span``): the upsampling FIR
(half-length 10 input samples) reaches that far into the mirrored padding, whose kink at the record's end is no
signal (a healthy planet channel read FM4 500 instead of 3.9 when a relative revolution started within 6 samples of
the end)."""
MIN_COVERAGE = 0.05
"""Smallest summed window weight of a position, relative to the mean over the revolution, that counts as covered."""


@dataclass(frozen=True)
class PlanetAverage:
    """A planet-separated TSA (:func:`planet_average`).

    Attributes
    ----------
    signal : ndarray, shape (M,)
        One relative revolution of the planet, ``M`` samples from relative angle 0 (units of the signal).
    coverage : ndarray, shape (M,)
        Summed window weight at each position (number of revolutions for ``w = 1``).
    revolutions : float
        Revolutions averaged: the mean coverage (-).
    teeth : int
        Teeth ``Zp`` of the planet: the mesh order of ``signal``.
    """

    signal: NDArray[np.float64]
    coverage: NDArray[np.float64]
    revolutions: float
    teeth: int

    @property
    def samples_per_rev(self) -> int:
        """Samples ``M`` per relative revolution."""
        return int(self.signal.size)

    @property
    def complete(self) -> bool:
        """Whether every position is covered (summed weight at least :data:`MIN_COVERAGE` times the mean)."""
        return bool(self.coverage.size) and bool(self.coverage.min() >= MIN_COVERAGE * self.coverage.mean() > 0.0)


def samples_per_planet_rev(kinematics: PlanetaryKinematics, fs: float) -> int:
    """Angle samples per relative planet revolution: the time samples of one revolution, ``fs Zp / f_m``, rounded
    (at least ``2 Zp``). Close to the time sampling, the angular resampling moves each sample by less than half a
    sample and creates no orders above the record's Nyquist frequency.

    >>> from pg_analysis.kinematics import PlanetaryKinematics
    >>> samples_per_planet_rev(PlanetaryKinematics(18, 27, 72, 3, 800.0), 12800.0)  # f_pc = 7.11 Hz
    1800
    """
    return max(2 * kinematics.planet_teeth, int(round(fs / kinematics.planet_fault_hz)))


def _resample(x: NDArray[np.float64], t: NDArray[np.float64], times: NDArray[np.float64]) -> NDArray[np.float64]:
    """``x`` (sampled at the uniform times ``t``) at ``times``: upsampled :data:`OVERSAMPLING` times by a polyphase
    FIR (:func:`_upsample`, :func:`scipy.signal.resample_poly`'s, Kaiser window), then a cubic spline.
    Oversampling first is Fyfe & Munck's remedy for the interpolation error near the Nyquist frequency, which a
    spline on the raw samples turns into spurious orders (with content up to 0.4 fs, kurtosis errors of several
    units)."""
    pad = min(_PAD, x.size - 1)  # mirrored ends keep the filter's start and end transients off the record
    fine = _upsample(np.pad(x, pad, mode="reflect"))
    step = (t[-1] - t[0]) / (t.size - 1) / OVERSAMPLING
    return _spline_at(t[0] + step * (np.arange(fine.size) - pad * OVERSAMPLING), fine, times)


@lru_cache(maxsize=1)
def _upsampling_taps() -> NDArray[np.float64]:
    """The FIR that :func:`scipy.signal.resample_poly` designs for an upsampling by :data:`OVERSAMPLING` with its
    default Kaiser window (:data:`_TAPS_HALF` mirrored; read-only)."""
    half = np.array(_TAPS_HALF)
    taps = np.concatenate([half, half[-2::-1]])
    taps.flags.writeable = False
    return taps


@lru_cache(maxsize=1)
def _polyphase_taps() -> NDArray[np.float64]:
    """:func:`_upsampling_taps` as :func:`scipy.signal.upfirdn` applies them for ``resample_poly(x, OVERSAMPLING,
    1)``: times ``OVERSAMPLING``, one zero in front (which centres the output), zero-padded to a multiple of
    ``OVERSAMPLING``; row ``p`` the taps of output phase ``p``, reversed (read-only, shape (OVERSAMPLING, 21))."""
    h = np.concatenate([[0.0], _upsampling_taps() * OVERSAMPLING])
    h = np.concatenate([h, np.zeros(-h.size % OVERSAMPLING)])
    phases = np.ascontiguousarray(h.reshape(-1, OVERSAMPLING).T[:, ::-1])
    phases.flags.writeable = False
    return phases


def _upsample(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``scipy.signal.resample_poly(x, OVERSAMPLING, 1, window=_upsampling_taps())`` by upfirdn's arithmetic: each
    output sample the sum, from 0 and in upfirdn's order, of its phase's taps times the input samples they meet
    (the same numbers, to the bit), for every output sample at once, without importing scipy.signal."""
    phases = _polyphase_taps()
    per_phase = phases.shape[1]
    length = x.size + per_phase - 1  # input positions an output phase is computed at
    padded = np.concatenate([np.zeros(per_phase - 1), x, np.zeros(per_phase - 1)])
    out = np.zeros((OVERSAMPLING, length))  # out[p, i]: output sample OVERSAMPLING i + p
    product = np.empty_like(out)
    for j in range(per_phase):
        np.multiply(padded[None, j:j + length], phases[:, j:j + 1], out=product)
        out += product
    first = _HALF_LENGTH + 1  # resample_poly's n_pre_remove: the delay of the centred filter
    return out.T.reshape(-1)[first:first + OVERSAMPLING * x.size]


def _spline_at(knots: NDArray[np.float64], y: NDArray[np.float64], at: NDArray[np.float64]) -> NDArray[np.float64]:
    """The not-a-knot cubic spline through ``(knots, y)`` (``knots`` increasing) at ``at``: the arithmetic of
    :class:`scipy.interpolate.CubicSpline` (the same tridiagonal system for the knot slopes, solved by the same
    LAPACK routine, ``?gtsv``, and the same power-form evaluation, so the same numbers), without its input checks and
    with the polynomial coefficients of only the intervals ``at`` falls in (outside the knots, the end
    intervals' polynomials, as ``CubicSpline`` extrapolates). Fewer than four knots: ``CubicSpline`` itself."""
    n = knots.size
    if n < 4:
        from scipy.interpolate import CubicSpline   # here: scipy.interpolate takes about 1 s to import

        return np.asarray(CubicSpline(knots, y)(at), dtype=float)
    dx = np.diff(knots)
    slope = np.diff(y) / dx
    lower, diagonal, upper = np.empty(n - 1), np.empty(n), np.empty(n - 1)
    rhs = np.empty((n, 1))
    diagonal[1:-1] = 2 * (dx[:-1] + dx[1:])
    upper[1:] = dx[:-1]
    lower[:-1] = dx[1:]
    rhs[1:-1, 0] = 3 * (dx[1:] * slope[:-1] + dx[:-1] * slope[1:])
    d = knots[2] - knots[0]  # not-a-knot at the start: the third derivative continuous at knots[1]
    diagonal[0], upper[0] = dx[1], d
    rhs[0, 0] = ((dx[0] + 2 * d) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d
    d = knots[-1] - knots[-3]  # and at the end
    diagonal[-1], lower[-1] = dx[-2], d
    rhs[-1, 0] = (dx[-1] ** 2 * slope[-2] + (2 * d + dx[-1]) * dx[-2] * slope[-1]) / d
    *_, solution, info = dgtsv(lower, diagonal, upper, rhs, 1, 1, 1, 1)  # solve_banded's LAPACK call
    if info > 0:
        raise LinAlgError(f"the spline's slope system is singular (pivot {info} is zero)")
    slopes = solution[:, 0]
    i = np.clip(np.searchsorted(knots, at, side="right") - 1, 0, n - 2)
    h, s0 = dx[i], slopes[i]
    cubic = (s0 + slopes[i + 1] - 2 * slope[i]) / h  # CubicHermiteSpline's coefficients of interval i
    z = at - knots[i]
    z2 = z * z
    return y[i] + s0 * z + ((slope[i] - s0) / h - cubic) * z2 + cubic / h * (z2 * z)


def planet_window(carrier_angle: ArrayLike, *, sensor_angle: float, planet_angle: float, planets: int
                  ) -> NDArray[np.float64]:
    """McFadden's planet-separation window [1]_: a Hann window of full width ``4 pi / planets`` of the angular
    distance between the planet (at ``carrier_angle + planet_angle``) and a housing sensor at ``sensor_angle``
    (all rad, fixed frame). The windows of ``planets`` equally spaced planets sum to one.

    >>> w = [planet_window(1.0, sensor_angle=0.0, planet_angle=2 * np.pi * n / 3, planets=3) for n in range(3)]
    >>> round(float(np.sum(w)), 12)
    1.0
    """
    distance = np.angle(np.exp(1j * (np.asarray(carrier_angle, dtype=float) + planet_angle - sensor_angle)))
    width = 2.0 * TWO_PI / planets
    return np.where(np.abs(distance) < 0.5 * width, 0.5 * (1.0 + np.cos(TWO_PI * distance / width)), 0.0)


def planet_average(x: ArrayLike, t: ArrayLike, carrier_angle: ArrayLike, kinematics: PlanetaryKinematics,
                   samples_per_rev: int, *, sensor_angle: float | None = None, planet: int = 1,
                   planet_angles: Sequence[float] | None = None, span: tuple[float, float] | None = None
                   ) -> PlanetAverage:
    """Planet-separated TSA of one channel over one relative revolution of ``planet`` [1]_, [3]_.

    The signal is resampled at ``samples_per_rev`` points per relative planet revolution (cubic splines, as in
    :func:`pg_analysis.order.resample_to_angle`) over the complete revolutions of the record, each sample
    weighted by :func:`planet_window` when ``sensor_angle`` is given (a housing sensor), by 1 otherwise (a sensor
    on the planet), and the weighted average formed per position (module docstring).

    Parameters
    ----------
    x : array_like, shape (N,)
        Signal at the times ``t``.
    t : array_like, shape (N,)
        Sample times (s).
    carrier_angle : array_like, shape (N,)
        Unwrapped carrier angle at ``t`` (rad), increasing (:func:`carrier_angle_at`,
        :func:`nominal_carrier_angle`).
    kinematics : PlanetaryKinematics
        The gear set, ring fixed (the planet-relative angle is ``Zr theta_c / Zp``).
    samples_per_rev : int
        Angle samples per relative revolution (:func:`samples_per_planet_rev`); a multiple of ``Zp``.
    sensor_angle : float, optional
        Fixed-frame angle of a housing sensor (rad); None: no window.
    planet : int
        Planet examined (1-based), at ``planet_angles[planet - 1]`` in the carrier frame.
    planet_angles : sequence of float, optional
        Planet angles in the carrier frame (rad); default equally spaced, ``2 pi (n - 1) / N``.
    span : (float, float), optional
        Carrier angles (rad) between which positions are averaged; default the whole record. The record should
        reach :data:`EDGE_SAMPLES` samples beyond them (the resampling's end effects).

    Raises
    ------
    ValueError
        A carrier-fixed set, a ``samples_per_rev`` that is not a multiple of ``Zp``, an angle track that does not
        increase or covers no complete relative revolution, or an unknown planet.
    """
    if kinematics.fixed != "ring":
        raise ValueError("planet_average needs a turning carrier (ring fixed); with the carrier fixed use "
                         "pg_analysis.order.time_synchronous_average over the planet's revolution")
    zp, n = kinematics.planet_teeth, kinematics.planet_count
    if samples_per_rev < 2 * zp:
        raise ValueError(f"samples_per_rev = {samples_per_rev} must be at least 2 Zp = {2 * zp}")
    if not 1 <= planet <= n:
        raise ValueError(f"planet = {planet} must be 1 ... {n}")
    angles = [TWO_PI * k / n for k in range(n)] if planet_angles is None else list(planet_angles)
    t = np.asarray(t, dtype=float)
    theta = np.asarray(carrier_angle, dtype=float)
    if np.any(np.diff(theta) <= 0.0):
        raise ValueError("the carrier angle must increase strictly over the record (forward rotation)")
    phi = theta * kinematics.ring_teeth / zp  # relative planet angle (rad)
    lo, hi = (phi[0], phi[-1]) if span is None else (span[0] * kinematics.ring_teeth / zp,
                                                         span[1] * kinematics.ring_teeth / zp)
    if sensor_angle is None:  # complete revolutions, each position averaged equally often
        first = int(np.ceil(lo / TWO_PI)) * samples_per_rev
        count = (int(np.floor(hi / TWO_PI)) - first // samples_per_rev) * samples_per_rev
    else:  # every grid point: the window weights the passage, wherever the record cuts it
        first = int(np.ceil(lo / TWO_PI * samples_per_rev))
        count = int(np.floor(hi / TWO_PI * samples_per_rev)) - first + 1
    if count < samples_per_rev:
        raise ValueError(f"the record covers {(hi - lo) / TWO_PI:.2f} relative planet revolutions: at "
                         "least one complete revolution is needed")
    index = first + np.arange(count)
    grid = TWO_PI * index / samples_per_rev
    values = _resample(np.asarray(x, dtype=float), t, _spline_at(phi, t, grid))
    if sensor_angle is None:
        weights = np.ones_like(values)
    else:
        weights = planet_window(grid * zp / kinematics.ring_teeth, sensor_angle=sensor_angle,
                                planet_angle=angles[planet - 1], planets=n)
    position = index % samples_per_rev
    coverage = np.bincount(position, weights, minlength=samples_per_rev)
    with np.errstate(invalid="ignore", divide="ignore"):
        average = np.where(coverage > 0.0, np.bincount(position, weights * values, samples_per_rev) / coverage, 0.0)
    return PlanetAverage(signal=average, coverage=coverage, revolutions=float(coverage.mean()), teeth=zp)
