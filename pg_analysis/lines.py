"""Characteristic-line extraction from an amplitude spectrum: theory, detected frequency, deviation, amplitude.

One :class:`LineMeasurement` is one row of the paper's Table 4 (line name, theoretical frequency, detected
frequency, deviation in Hz and %). The detected frequency is refined below the bin spacing by Gaussian
interpolation, a parabola through the logarithms of the peak bin and its two neighbours [1]_: with the Hann
window its bias stays below 0.02 bin, against up to 0.5 bin for the bare peak bin. Flattop's wide main lobe
is not Gaussian (bias up to 0.15 bin), so frequencies are best read from a Hann spectrum and amplitudes from a
flattop one, or both from Hann with ``amplitude_correction=True`` (within 0.7 %).

The amplitude is the peak bin's reading. That is amplitude-correct for a spectrum computed with
``window="flattop"`` (scalloping loss < 0.11 %, :mod:`pg_analysis.spectra`); with the Hann window it is low
by up to 15 % half-way between bins, which ``amplitude_correction=True`` removes using the Hann window's
response at the interpolated offset [2]_.

References
----------
.. [1] M. Gasior, J. L. Gonzalez, "Improving FFT frequency measurement resolution by parabolic and Gaussian
   spectrum interpolation", AIP Conf. Proc. 732:276-285, 2004. https://doi.org/10.1063/1.1831158
.. [2] F. J. Harris, "On the use of windows for harmonic analysis with the discrete Fourier transform",
   Proc. IEEE 66(1):51-83, 1978. https://doi.org/10.1109/PROC.1978.10837
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["LineMeasurement", "find_line", "measure_lines", "strongest_peaks"]


@dataclass(frozen=True)
class LineMeasurement:
    """A characteristic line: its theoretical and detected frequency and its amplitude.

    Attributes
    ----------
    name : str
        Line label, e.g. ``"mesh_hz"``.
    theory_hz : float
        Frequency predicted by the kinematics (Hz).
    detected_hz : float
        Interpolated frequency of the spectral peak (Hz).
    amplitude : float
        Peak amplitude (unit of the spectrum, e.g. m/s^2).

    Examples
    --------
    >>> m = LineMeasurement("mesh", 192.0, 193.92, 0.5)
    >>> round(m.deviation_hz, 6), round(m.deviation_pct, 6)
    (1.92, 1.0)
    """

    name: str
    theory_hz: float
    detected_hz: float
    amplitude: float

    @property
    def deviation_hz(self) -> float:
        """Detected minus theoretical frequency (Hz)."""
        return self.detected_hz - self.theory_hz

    @property
    def deviation_pct(self) -> float:
        """Deviation relative to the theoretical frequency, ``100 (detected - theory) / theory`` (%)."""
        return 100.0 * self.deviation_hz / self.theory_hz

    def as_dict(self) -> dict[str, str | float]:
        """The Table 4 row: name, theory_hz, detected_hz, deviation_hz, deviation_pct, amplitude."""
        return {"name": self.name, "theory_hz": self.theory_hz, "detected_hz": self.detected_hz,
                "deviation_hz": self.deviation_hz, "deviation_pct": self.deviation_pct,
                "amplitude": self.amplitude}


def _spectrum(freqs: ArrayLike, amplitude: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validated 1-D ``(freqs, amplitude)`` on a uniform increasing grid of at least 3 bins."""
    f = np.asarray(freqs, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    if f.ndim != 1 or a.shape != f.shape:
        raise ValueError(f"freqs {f.shape} and amplitude {a.shape} must be 1-D of equal length (one channel)")
    if f.size < 3:
        raise ValueError(f"a spectrum of {f.size} bins is too short: at least 3 are needed")
    step = np.diff(f)
    if not (step[0] > 0.0 and np.allclose(step, step[0], rtol=1e-9, atol=0.0)):
        raise ValueError("freqs must be uniformly spaced and increasing (an rfftfreq grid)")
    return f, a


def _gaussian_offset(a: NDArray[np.float64], k: int) -> float:
    """Peak offset (bins) from the local maximum ``k``: vertex of the parabola through ``ln a[k-1 : k+2]`` [1]_.

    0 when a neighbour is zero (its logarithm is undefined) or the three bins have no strict maximum.

    References
    ----------
    .. [1] M. Gasior, J. L. Gonzalez, AIP Conf. Proc. 732:276-285, 2004.
    """
    lo, mid, hi = a[k - 1], a[k], a[k + 1]
    if lo <= 0.0 or hi <= 0.0:
        return 0.0
    ln_lo, ln_mid, ln_hi = np.log(lo), np.log(mid), np.log(hi)
    curvature = 2.0 * ln_mid - ln_lo - ln_hi
    if not curvature > 0.0:  # a flat top (equal bins) has no vertex: keep the bin
        return 0.0
    return float(0.5 * (ln_hi - ln_lo) / curvature)


def _hann_response(offset: float) -> float:
    """Periodic Hann window's amplitude response at ``offset`` bins from a tone, relative to on-bin (-):
    ``sinc(offset) / (1 - offset^2)`` [1]_ (the large-N limit; 0.849 at half a bin)."""
    return float(np.sinc(offset) / (1.0 - offset**2))


def find_line(freqs: ArrayLike, amplitude: ArrayLike, theory_hz: float, *, tolerance_hz: float, name: str = "",
              amplitude_correction: bool = False) -> LineMeasurement:
    """Measure the line expected at ``theory_hz`` in a one-channel amplitude spectrum.

    The peak is the largest local maximum of ``amplitude`` (scipy.signal.find_peaks) with frequency in
    ``[theory_hz - tolerance_hz, theory_hz + tolerance_hz]``; its frequency is refined by Gaussian
    interpolation [1]_. When the band holds no local maximum (the spectrum rises or falls through it), the
    band's largest bin is reported at its bin frequency, without refinement.

    Parameters
    ----------
    freqs : array_like, shape (bins,)
        Uniform bin frequencies (Hz), as returned by :func:`pg_analysis.spectra.amplitude_spectrum`.
    amplitude : array_like, shape (bins,)
        Peak-amplitude spectrum (unit).
    theory_hz : float
        Expected frequency (Hz), > 0.
    tolerance_hz : float
        Half-width of the search band (Hz), > 0.
    name : str
        Line label carried into the result.
    amplitude_correction : bool
        Divide the peak bin's amplitude by the Hann window's response at the interpolated offset [2]_. Only
        valid for spectra computed with ``window="hann"``; a flattop spectrum needs no correction.

    Returns
    -------
    LineMeasurement

    Raises
    ------
    ValueError
        If no bin lies in the band (the message names the line and the band), or on invalid arguments.

    References
    ----------
    .. [1] M. Gasior, J. L. Gonzalez, AIP Conf. Proc. 732:276-285, 2004. https://doi.org/10.1063/1.1831158
    .. [2] F. J. Harris, Proc. IEEE 66(1):51-83, 1978 (Hann window kernel). https://doi.org/10.1109/PROC.1978.10837

    Examples
    --------
    >>> from pg_analysis.spectra import amplitude_spectrum
    >>> fs, n = 1024.0, 1024
    >>> t = np.arange(n) / fs
    >>> f, a = amplitude_spectrum(2.0 * np.cos(2 * np.pi * 100.37 * t), fs)
    >>> m = find_line(f, a, 100.0, tolerance_hz=2.0, name="mesh", amplitude_correction=True)
    >>> round(m.detected_hz, 2), round(m.amplitude, 2)  # Gaussian bias 0.01 bin, amplitude 0.5 % high
    (100.38, 2.01)
    """
    f, a = _spectrum(freqs, amplitude)
    from scipy import signal

    return _line_in(f, a, signal.find_peaks(a)[0], theory_hz, tolerance_hz, name, amplitude_correction)


def _line_in(f: NDArray[np.float64], a: NDArray[np.float64], peaks: NDArray[np.intp], theory_hz: float,
             tolerance_hz: float, name: str, amplitude_correction: bool) -> LineMeasurement:
    """:func:`find_line` in the checked spectrum ``(f, a)`` whose local maxima are ``peaks``."""
    if not theory_hz > 0.0:
        raise ValueError(f"line {name!r}: theory_hz = {theory_hz!r} Hz must be > 0")
    if not tolerance_hz > 0.0:
        raise ValueError(f"line {name!r}: tolerance_hz = {tolerance_hz!r} Hz must be > 0")
    low, high = theory_hz - tolerance_hz, theory_hz + tolerance_hz
    band = np.flatnonzero((f >= low) & (f <= high))
    if band.size == 0:
        raise ValueError(f"line {name!r}: no spectral bin in the band [{low:g}, {high:g}] Hz (spectrum "
                         f"{f[0]:g}..{f[-1]:g} Hz, bins every {f[1] - f[0]:g} Hz); widen tolerance_hz "
                         f"or check theory_hz")
    candidates = peaks[(peaks >= band[0]) & (peaks <= band[-1])]
    if candidates.size:
        k = int(candidates[np.argmax(a[candidates])])
        offset = _gaussian_offset(a, k)
    else:
        k = int(band[np.argmax(a[band])])
        offset = 0.0
    peak = float(a[k])
    if amplitude_correction:
        peak /= _hann_response(offset)
    return LineMeasurement(name=name, theory_hz=float(theory_hz),
                           detected_hz=float(f[k] + offset * (f[1] - f[0])), amplitude=peak)


def measure_lines(freqs: ArrayLike, amplitude: ArrayLike, lines: Mapping[str, float], *, tolerance_hz: float,
                  amplitude_correction: bool = False) -> list[LineMeasurement]:
    """:func:`find_line` for every ``name -> theory_hz`` of ``lines``, in their order.

    Parameters
    ----------
    freqs, amplitude : array_like, shape (bins,)
        One-channel amplitude spectrum (Hz, unit).
    lines : Mapping of str to float
        Expected frequencies (Hz) by name, e.g. a selection of
        :meth:`pg_analysis.kinematics.PlanetaryKinematics.as_dict`.
    tolerance_hz : float
        Half-width of every search band (Hz).
    amplitude_correction : bool
        Hann scalloping correction, see :func:`find_line`.

    Returns
    -------
    list of LineMeasurement

    Examples
    --------
    >>> f = np.arange(0.0, 50.0, 0.5)
    >>> a = np.exp(-((f - 10.0) / 0.5) ** 2) + 0.5 * np.exp(-((f - 20.2) / 0.5) ** 2)
    >>> [(m.name, round(m.detected_hz, 3)) for m in measure_lines(f, a, {"f1": 10.0, "f2": 20.0},
    ...                                                             tolerance_hz=1.0)]
    [('f1', 10.0), ('f2', 20.2)]
    """
    f, a = _spectrum(freqs, amplitude)
    from scipy import signal

    peaks = signal.find_peaks(a)[0]  # once for every line
    return [_line_in(f, a, peaks, theory, tolerance_hz, name, amplitude_correction) for name, theory in lines.items()]


def strongest_peaks(freqs: ArrayLike, amplitude: ArrayLike, count: int = 10, *, min_hz: float = 0.0,
                    min_separation_bins: int = 2) -> list[tuple[float, float]]:
    """The ``count`` largest local maxima of a one-channel spectrum, strongest first.

    Local maxima are scipy.signal.find_peaks's: the first (DC) and last bins are never peaks. Of two maxima
    closer than ``min_separation_bins`` the smaller is dropped.

    Parameters
    ----------
    freqs, amplitude : array_like, shape (bins,)
        One-channel amplitude spectrum (Hz, unit).
    count : int
        Maximum number of peaks returned.
    min_hz : float
        Lowest peak frequency considered (Hz).
    min_separation_bins : int
        Minimum distance between reported peaks (bins), >= 1.

    Returns
    -------
    list of (float, float)
        ``(frequency (Hz), amplitude (unit))`` at the peak bins, by decreasing amplitude.

    Examples
    --------
    >>> strongest_peaks([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [9.0, 1.0, 3.0, 1.0, 5.0, 2.0, 4.0], count=5)
    [(4.0, 5.0), (2.0, 3.0)]
    """
    if count < 0:
        raise ValueError(f"count = {count!r} must be >= 0")
    f, a = _spectrum(freqs, amplitude)
    from scipy import signal

    peaks, _ = signal.find_peaks(a, distance=min_separation_bins)
    peaks = peaks[f[peaks] >= min_hz]
    strongest = peaks[np.argsort(-a[peaks], kind="stable")][:count]
    return [(float(f[k]), float(a[k])) for k in strongest]
