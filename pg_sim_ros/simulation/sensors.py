"""Virtual sensors: channel layout, the anti-alias low-pass, the housing transfer path and sensor noise.

A channel is built in three stages, mirroring a real measurement chain:

1. a *primitive* signal linear in the model's accelerations and mesh forces (a planet's radial or tangential
   acceleration in the carrier frame, the ring's acceleration, each planet's dynamic ring-mesh force);
2. an analog Butterworth anti-alias low-pass integrated together with the model, so the content above the
   Nyquist frequency (the model's natural frequencies reach 20 kHz) is removed *before* sampling, as a
   data-acquisition front end does. The default 12th order at 0.4 fs attenuates the first alias band
   (content at 0.6 fs folding onto 0.4 fs) by 57 dB and the model's 13-21 kHz modes by more than 100 dB; its
   low-frequency group delay (:func:`group_delay`) is 0.24 ms, about 3 samples at 12.8 kHz;
3. at each output sample, the housing channels combine the filtered primitives with slowly varying gains:
   the ring's acceleration projected on the sensor's radial direction, plus every planet's ring-mesh force
   weighted by a Hann window of its angular distance to the sensor and divided by the ring mass (the transfer
   path of McFadden & Smith [1]_ and Inalpolat & Kahraman [2]_, PHYSICS.md section 4). The gains vary at the
   carrier frequency, far below the filter's cut-off, so applying them after filtering is exact to first order.

Sensor noise is white and Gaussian with a one-sided density ``rho`` (m/s^2/sqrt(Hz)): per-sample standard
deviation ``rho sqrt(fs / 2)``.

References
----------
.. [1] P. D. McFadden, J. D. Smith, "An explanation for the asymmetry of the modulation sidebands about the
   tooth meshing frequency in epicyclic gear vibration", Proc. IMechE C 199(1):65-70, 1985.
   https://doi.org/10.1243/PIME_PROC_1985_199_092_02
.. [2] M. Inalpolat, A. Kahraman, "A theoretical and experimental investigation of modulation sidebands of
   planetary gear sets", J. Sound Vib. 323:677-696, 2009. https://doi.org/10.1016/j.jsv.2009.01.004
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["SensorLayout", "butterworth_state_space", "group_delay", "hann_path_gain", "housing_signal",
           "noise_std"]


def butterworth_state_space(order: int, cutoff_hz: float) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                                   NDArray[np.float64]]:
    """Analog Butterworth low-pass of even ``order`` as a cascade of unity-gain biquads, ``(A, B, C)``.

    Section ``k = 1 .. order/2`` solves ``w'' + (w0/Q_k) w' + w0^2 w = w0^2 v`` with ``Q_k = 1 / (2 cos((2k - 1)
    pi / (2 order)))`` (the Butterworth pole pairs), its input ``v`` the previous section's ``w``; the states are
    ``(w, w'/w0)`` per section, so every entry of ``A`` is of size ``w0`` (well conditioned).

    Parameters
    ----------
    order : int
        Even filter order.
    cutoff_hz : float
        -3 dB frequency (Hz).

    Returns
    -------
    A : ndarray, shape (order, order)
        State matrix (1/s).
    B : ndarray, shape (order,)
        Input vector (1/s).
    C : ndarray, shape (order,)
        Output vector; DC gain ``-C A^-1 B = 1``.

    References
    ----------
    S. Butterworth, "On the theory of filter amplifiers", Wireless Engineer 7:536-541, 1930.
    """
    if order < 2 or order % 2:
        raise ValueError(f"solver.antialias_order = {order} must be an even integer >= 2")
    if not cutoff_hz > 0.0:
        raise ValueError(f"anti-alias cut-off {cutoff_hz!r} Hz must be > 0")
    w0 = 2.0 * math.pi * cutoff_hz
    a = np.zeros((order, order))
    b = np.zeros(order)
    c = np.zeros(order)
    for k in range(order // 2):
        q = 1.0 / (2.0 * math.cos((2 * k + 1) * math.pi / (2 * order)))
        i = 2 * k
        a[i, i + 1] = w0
        a[i + 1, i] = -w0
        a[i + 1, i + 1] = -w0 / q
        if k == 0:
            b[i + 1] = w0
        else:
            a[i + 1, i - 2] = w0  # input of this section: w of the previous one
    c[order - 2] = 1.0
    return a, b, c


def group_delay(order: int, cutoff_hz: float) -> float:
    """Low-frequency group delay (s) of :func:`butterworth_state_space`: ``sum_k 1 / (Q_k w0)``.

    >>> round(group_delay(2, 1.0 / (2.0 * math.pi)) , 6)  # one biquad, Q = 1/sqrt(2), w0 = 1
    1.414214
    """
    w0 = 2.0 * math.pi * cutoff_hz
    return sum(2.0 * math.cos((2 * k + 1) * math.pi / (2 * order)) / w0 for k in range(order // 2))


def hann_path_gain(distance: ArrayLike, width: float) -> NDArray[np.float64]:
    """Transfer-path gain of a planet at angular ``distance`` (rad) from a sensor: a Hann window of full ``width``.

    ``g = (1 + cos(2 pi d / width)) / 2`` for ``|d| < width / 2`` (``d`` wrapped to (-pi, pi]), else 0 [1]_.

    References
    ----------
    .. [1] M. Inalpolat, A. Kahraman, J. Sound Vib. 323:677-696, 2009. https://doi.org/10.1016/j.jsv.2009.01.004

    >>> hann_path_gain([0.0, math.pi / 2, math.pi], math.pi).round(12).tolist()
    [1.0, 0.0, 0.0]
    """
    d = np.angle(np.exp(1j * np.asarray(distance, dtype=float)))
    gain = 0.5 * (1.0 + np.cos(2.0 * np.pi * d / width))
    return np.where(np.abs(d) < 0.5 * width, gain, 0.0)


#: Largest angle step (rad) between points that the housing signal takes by rotation (a degree-8 Taylor series:
#: error below 1e-19); a larger one (a new segment, a carrier turn) is evaluated afresh.
_ROTATION_STEP = 0.05
#: Points between fresh evaluations of the sensor angle's cosine and sine (the rotations' rounding stays < 1e-14).
_ROTATION_RUN = 64


@nb.njit(inline="always", cache=True, nogil=True)
def _small_rotation(angle):  # type: ignore[no-untyped-def]
    """``(cos(angle), sin(angle))`` for ``|angle| <=`` :data:`_ROTATION_STEP` (Taylor series to degree 8)."""
    a2 = angle * angle
    cosine = 1.0 - a2 / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0)))
    sine = angle * (1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0 * (1.0 - a2 / 72.0))))
    return cosine, sine


@nb.njit(cache=True, nogil=True)
def housing_signal(ring, forces, carrier, sensor, psi, width, ring_mass, out):  # type: ignore[no-untyped-def]
    """A housing accelerometer at fixed angle ``sensor`` (rad), at M internal points.

    ``ring`` (M, 2): the ring's (x'', y'') in the carrier frame (m/s^2); ``forces`` (M, N): each planet's dynamic
    ring-mesh force, compressive positive (N); ``carrier`` (M,): the nominal carrier angle at each point (rad).
    Writes ``out`` (M,) (m/s^2): the ring's radial acceleration at the sensor plus ``sum_n g_n F_n / m_ring``,
    ``g_n`` the Hann path gain (:func:`hann_path_gain`) of planet ``n`` at angle ``psi[n]`` in the carrier frame:
    ``g = (1 + cos(2 pi d / width)) / 2`` for ``|d| < width / 2``, ``d = psi[n] - (sensor - carrier)``, expanded by
    the angle-difference formula. The sensor's angle in the carrier frame moves by a small step from one point to
    the next, so its cosines and sines are carried from point to point by rotation (fresh every
    :data:`_ROTATION_RUN` points and after any step beyond :data:`_ROTATION_STEP`); a planet is in the window when
    ``cos(d) > cos(width / 2)`` (the gain is 0 at the window's edge, so the edge itself does not matter).
    """
    scale = 2.0 * math.pi / width
    edge = math.cos(0.5 * width)
    cos_psi, sin_psi = np.cos(psi), np.sin(psi)
    cos_window, sin_window = np.cos(scale * psi), np.sin(scale * psi)
    c = s = c_w = s_w = 0.0
    previous = 0.0
    for k in range(out.size):
        local = sensor - carrier[k]
        step = local - previous
        if k % _ROTATION_RUN == 0 or abs(step) > _ROTATION_STEP or abs(scale * step) > _ROTATION_STEP:
            c, s = math.cos(local), math.sin(local)
            c_w, s_w = math.cos(scale * local), math.sin(scale * local)
        else:
            dc, ds = _small_rotation(step)
            c, s = c * dc - s * ds, s * dc + c * ds
            dc, ds = _small_rotation(scale * step)
            c_w, s_w = c_w * dc - s_w * ds, s_w * dc + c_w * ds
        previous = local
        value = ring[k, 0] * c + ring[k, 1] * s
        for n in range(psi.size):
            if cos_psi[n] * c + sin_psi[n] * s > edge:
                value += 0.5 * (1.0 + cos_window[n] * c_w + sin_window[n] * s_w) * forces[k, n] / ring_mass
        out[k] = value


def noise_std(density: float, sample_rate: float) -> float:
    """Per-sample standard deviation (m/s^2) of white noise of one-sided density ``density`` (m/s^2/sqrt(Hz)).

    >>> noise_std(1.0, 2.0)
    1.0
    """
    return density * math.sqrt(0.5 * sample_rate)


@dataclass(frozen=True)
class SensorLayout:
    """Which channels a run produces (from the ``sensors.*`` configuration keys).

    Attributes
    ----------
    planets : tuple of int
        0-based planets whose radial and tangential accelerations are output.
    housing_angles : tuple of float
        Fixed-frame angles (rad) of the housing accelerometers.
    window_width : float
        Full width (rad) of the transfer-path window.
    noise_density : float
        Sensor noise density (m/s^2/sqrt(Hz)).
    noise_seed : int
        Seed of the noise generator.
    """

    planets: tuple[int, ...]
    housing_angles: tuple[float, ...]
    window_width: float
    noise_density: float
    noise_seed: int

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> SensorLayout:
        """Layout of a validated configuration."""
        return cls(planets=tuple(int(n) - 1 for n in values["sensors.planets"]),
                   housing_angles=tuple(math.radians(a) for a in values["sensors.housing_angles_deg"]),
                   window_width=math.radians(float(values["sensors.path_window_deg"])),
                   noise_density=float(values["sensors.noise_density"]),
                   noise_seed=int(values["sensors.noise_seed"]))

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Acceleration channel names, in output column order (planets numbered from 1)."""
        names = [f"planet{n + 1}_{axis}" for n in self.planets for axis in ("radial", "tangential")]
        names += [f"housing{k + 1}" for k in range(len(self.housing_angles))]
        return tuple(names)

    @property
    def channel_descriptions(self) -> tuple[str, ...]:
        """One line per channel saying what it measures."""
        out = [f"planet {n + 1} {axis} acceleration, carrier frame" for n in self.planets
               for axis in ("radial", "tangential")]
        out += [f"housing accelerometer, radial, at {math.degrees(a):g} deg" for a in self.housing_angles]
        return tuple(out)
