"""Gear condition indicators of a synchronous average: FM0, FM4, M6A, M8A, NA4, NA4*, NB4, energy ratio and
sideband level factor, on the regular, residual and difference signals of one revolution.

The average (:func:`pg_analysis.tsa.planet_average`) is one revolution of ``M`` samples, so the rfft bin ``j`` is
the order ``j`` (cycles per revolution) and the mesh harmonics are the orders ``k Z`` (``Z`` the teeth of the gear
averaged). :func:`gear_signals` band-limits it to ``max_order`` (the usable band of the record, see
:data:`USABLE_BANDWIDTH`) and splits it with :func:`pg_analysis.features.regular_and_difference` (``fs = M``,
``mesh_hz = Z``, ``shaft_hz = 1``: the mesh orders, the first shaft orders and the first-order sidebands):

* FM0, peak-to-peak over the summed mesh-harmonic amplitudes, on the average (Stewart; [1]_, [2]_);
* FM4, M6A, M8A: the normalised 4th, 6th and 8th moments of the difference signal ([1]_, [2]_);
* energy ratio: RMS of the difference over RMS of the regular signal ([2]_);
* NA4: the kurtosis of the residual over the running mean of the residual variances of the records so far
  (Zakrajsek et al. [3]_); NA4*: the same over the variance of a healthy baseline (Decker [4]_), so it keeps
  growing with the damage instead of adapting to it;
* NB4: NA4 of the envelope of the average band-passed around the dominant mesh harmonic (+- half a mesh order),
  the envelope's modulation by a local fault (Zakrajsek [3]_);
* sideband level factor (SLF): the first-order sidebands of the dominant mesh harmonic, summed, over the standard
  deviation of the average ([2]_; Lebold et al. define it about the fundamental mesh, which the pit does not
  modulate most, so the dominant harmonic is used and reported).

References
----------
.. [1] P. D. Samuel, D. J. Pines, "A review of vibration-based techniques for helicopter transmission
   diagnostics", J. Sound Vib. 282:475-508, 2005. https://doi.org/10.1016/j.jsv.2004.02.058
.. [2] M. Lebold, K. McClintic, R. Campbell, C. Byington, K. Maynard, "Review of vibration analysis methods for
   gearbox diagnostics and prognostics", Proc. 54th Meeting of the Society for Machinery Failure Prevention
   Technology, Virginia Beach, 2000, pp. 623-634.
.. [3] J. J. Zakrajsek, D. P. Townsend, H. J. Decker, "An analysis of gear fault detection methods as applied to
   pitting fatigue failure data", NASA TM-105950, 1993.
.. [4] H. J. Decker, "Crack detection for aerospace quality spur gears", NASA TM-2002-211492, 2002.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .features import _fm0, _peak_amplitude, _split, _standardised_moments, na4, rms

__all__ = ["USABLE_BANDWIDTH", "GearSignals", "check_band", "gear_signals", "gear_signals_of", "na4_star", "nb4",
           "sideband_level_factor", "tsa_indicators"]

USABLE_BANDWIDTH = 1.0 / 2.56
"""Usable bandwidth of a record as a fraction of its sample rate, fs / 2.56: the convention of FFT analysers and
data-acquisition front ends (the anti-alias filter's pass band; the simulator's cuts off at 0.4 fs). Orders above
it hold the filter's transition band and interpolation error, not machine vibration."""


@dataclass(frozen=True)
class GearSignals:
    """The signals of one synchronous average (:func:`gear_signals`), each one revolution of ``M`` samples.

    Attributes
    ----------
    average : ndarray
        The band-limited average.
    regular, residual, difference : ndarray
        As in :func:`pg_analysis.features.regular_and_difference`.
    envelope : ndarray
        Envelope of the average band-passed around the dominant mesh harmonic (NB4).
    teeth : int
        Teeth ``Z`` of the averaged gear (the mesh order).
    dominant_harmonic : int
        Mesh harmonic ``k`` of the largest amplitude below ``max_order``.
    spectrum : ndarray, complex
        rfft of ``average`` (bin ``j`` the order ``j``).
    """

    average: NDArray[np.float64]
    regular: NDArray[np.float64]
    residual: NDArray[np.float64]
    difference: NDArray[np.float64]
    envelope: NDArray[np.float64]
    teeth: int
    dominant_harmonic: int
    spectrum: NDArray[np.complex128]

    @cached_property
    def residual_moments(self) -> tuple[float, float]:
        """Second and fourth central moments of the residual (biased, as NA4 takes them)."""
        return _moments(self.residual)

    @cached_property
    def envelope_moments(self) -> tuple[float, float]:
        """Second and fourth central moments of the envelope."""
        return _moments(self.envelope)


def _moments(x: NDArray[np.float64]) -> tuple[float, float]:
    centred = x - x.mean()
    square = centred * centred
    return float(square.mean()), float((square * square).mean())


def gear_signals(average: ArrayLike, teeth: int, max_order: float) -> GearSignals:
    """Split one revolution ``average`` (``M`` samples) of a gear of ``teeth`` teeth into its signals.

    Parameters
    ----------
    average : array_like, shape (M,)
        One revolution (a TSA).
    teeth : int
        Mesh order ``Z``.
    max_order : float
        Highest order kept (the usable band); must reach the first mesh harmonic.

    Raises
    ------
    ValueError
        When ``max_order`` is below the mesh order or above the Nyquist order ``M / 2``.

    >>> theta = 2 * np.pi * np.arange(64) / 64
    >>> s = gear_signals(np.cos(8 * theta) + 0.5 * np.cos(9 * theta) + 0.1 * np.cos(12 * theta), 8, 20)
    >>> bool(np.allclose(s.difference, 0.1 * np.cos(12 * theta))), s.dominant_harmonic
    (True, 1)
    """
    return gear_signals_of(np.asarray(average, dtype=float)[None, :], teeth, max_order)[0]


def check_band(teeth: int, max_order: float, samples: int) -> None:
    """Raise the ValueError of :func:`gear_signals` unless ``teeth <= max_order <= samples / 2``."""
    if not teeth <= max_order <= samples / 2:
        raise ValueError(f"max_order = {max_order:g} must lie between the mesh order {teeth} and the Nyquist order "
                         f"{samples / 2:g}")


def gear_signals_of(averages: ArrayLike, teeth: int, max_order: float) -> list[GearSignals]:
    """:func:`gear_signals` of each row of ``averages``, shape (K, M), with the FFTs of the K rows taken together
    (numpy's pocketfft transforms each row as alone, so every row's signals are those :func:`gear_signals` gives
    it, to the bit; three times faster for the few rows of a record's windows at an ``M`` with a large prime
    factor).

    Raises
    ------
    ValueError
        As :func:`gear_signals`.
    """
    x = np.asarray(averages, dtype=float)
    rows, m = x.shape
    check_band(teeth, max_order, m)
    spectrum = np.fft.rfft(x, axis=-1)
    spectrum[:, int(np.floor(max_order)) + 1:] = 0.0
    x = np.fft.irfft(spectrum, m, axis=-1)
    limited = np.fft.rfft(x, axis=-1)
    regular, residual, difference = _split(x, limited, float(m), float(teeth), 1.0)
    harmonics = np.arange(1, int(max_order // teeth) + 1)
    dominant = harmonics[np.argmax(np.abs(spectrum[:, harmonics * teeth]), axis=-1)]
    analytic = np.zeros((rows, m), dtype=complex)  # one-sided spectrum of the band, doubled: the analytic signal
    for row, k in enumerate(dominant):
        band = slice(max(1, k * teeth - teeth // 2), min(spectrum.shape[1], k * teeth + teeth // 2 + 1))
        analytic[row, band] = 2.0 * spectrum[row, band]
    envelope = np.abs(np.fft.ifft(analytic, axis=-1))
    return [GearSignals(average=x[row], regular=regular[row], residual=residual[row], difference=difference[row],
                        envelope=envelope[row], teeth=int(teeth), dominant_harmonic=int(dominant[row]),
                        spectrum=limited[row]) for row in range(rows)]


def sideband_level_factor(average: ArrayLike, teeth: int, harmonic: int = 1) -> float:
    """Sideband level factor (-) [2]_: the amplitudes of the first-order sidebands ``k Z - 1`` and ``k Z + 1`` of
    mesh harmonic ``k`` of one revolution ``average``, summed, over its standard deviation.

    >>> theta = 2 * np.pi * np.arange(128) / 128
    >>> x = np.cos(8 * theta) + 0.1 * np.cos(7 * theta) + 0.1 * np.cos(9 * theta)  # std = sqrt(1.02 / 2)
    >>> bool(np.isclose(sideband_level_factor(x, 8), 0.2 / np.sqrt(0.51)))
    True
    """
    x = np.asarray(average, dtype=float)
    return _sideband_level_factor(x, _peak_amplitude(np.fft.rfft(x), x.size), teeth, harmonic)


def _sideband_level_factor(x: NDArray[np.float64], amplitude: NDArray[np.float64], teeth: int, harmonic: int
                           ) -> float:
    """:func:`sideband_level_factor` of ``x`` from its peak-amplitude spectrum."""
    centre = harmonic * teeth
    return float((amplitude[centre - 1] + amplitude[centre + 1]) / np.std(x))


def nb4(envelopes: Sequence[ArrayLike]) -> NDArray[np.float64]:
    """NB4 of each record (-) [3]_: :func:`pg_analysis.features.na4` of the envelopes of the band around the mesh harmonic
    (:attr:`GearSignals.envelope`), 3 for a Gaussian envelope of constant variance.

    >>> nb4([[1.0, 3.0], [0.0, 4.0]]).tolist()  # m4 = 1, 16; running variance 1, (1 + 4) / 2
    [1.0, 2.56]
    """
    return na4(envelopes)


def na4_star(residual: ArrayLike, baseline_variance: float) -> float:
    """NA4* (-) [4]_: the fourth central moment of a residual over the squared residual variance of a healthy
    baseline (``baseline_variance``, unit^2), so that, unlike NA4, it does not adapt to a growing fault.

    >>> na4_star([2.0, -2.0], 1.0)  # m4 = 16 over a baseline variance of 1
    16.0
    """
    from scipy import stats   # here: scipy.stats takes about 1 s to import

    return float(stats.moment(np.asarray(residual, dtype=float), 4)) / float(baseline_variance) ** 2


def _running_ratio(moments: Sequence[tuple[float, float]]) -> float:
    """The last record's fourth moment over the squared mean of the records' second moments: NA4 (and NB4) of
    :func:`pg_analysis.features.na4` from moments computed once per record."""
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero residual: undefined (nan), never an exception
        return float(np.float64(moments[-1][1]) / np.mean([m2 for m2, _ in moments]) ** 2)


def tsa_indicators(signals: GearSignals, *, history: Sequence[GearSignals] = (),
                   baseline_residual_variance: float | None = None) -> dict[str, float]:
    """The indicators of one average (module docstring), by name.

    Parameters
    ----------
    signals : GearSignals
        The current average.
    history : sequence of GearSignals
        The earlier averages of the same run, oldest first (for NA4 and NB4; empty: NA4 is the residual's
        kurtosis, NB4 the envelope's).
    baseline_residual_variance : float, optional
        Mean residual variance of a healthy baseline (unit^2); gives ``na4_star``.

    Returns
    -------
    dict
        ``fm0``, ``fm4``, ``m6a``, ``m8a``, ``energy_ratio``, ``na4``, ``nb4``, ``sideband_level_factor``,
        ``dominant_mesh_harmonic`` and, with a baseline, ``na4_star``.
    """
    s = signals
    m = s.average.size
    records = [*history, s]
    amplitude = _peak_amplitude(s.spectrum, m)  # of the average, for FM0 and the sidebands
    fm4, m6a, m8a = _standardised_moments(s.difference, (4, 6, 8))
    out = {"fm0": float(_fm0(s.average, amplitude, float(m), float(s.teeth), int((m // 2) // s.teeth))),
           "fm4": float(fm4), "m6a": float(m6a), "m8a": float(m8a),
           "energy_ratio": float(rms(s.difference) / rms(s.regular)),
           "na4": _running_ratio([r.residual_moments for r in records]),
           "nb4": _running_ratio([r.envelope_moments for r in records]),
           "sideband_level_factor": _sideband_level_factor(s.average, amplitude, s.teeth, s.dominant_harmonic),
           "dominant_mesh_harmonic": float(s.dominant_harmonic)}
    if baseline_residual_variance is not None:
        out["na4_star"] = na4_star(s.residual, baseline_residual_variance)
    return out
