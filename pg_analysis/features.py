"""Condition indicators of vibration signals: statistics, the gear indicators FM0, FM4, M6A, M8A, NA4, the energy
ratio and the sideband energy ratio, and the ISO 20816 velocity RMS.

The gear indicators follow the definitions collected by Samuel & Pines [1]_ and Lebold et al. [2]_. They are
meant for a time-synchronous average (TSA, :func:`pg_analysis.order.time_synchronous_average`) of whole shaft
revolutions: then every shaft order, and so every mesh harmonic and sideband, falls exactly on an FFT bin, and the
spectral masks below (nearest bin by default) isolate them without leakage.

* residual signal ``r``: the signal without the shaft harmonics and the mesh harmonics;
* difference signal ``d``: the residual without the first-order (or up to ``sidebands``-order) sidebands of the
  mesh harmonics;
* regular signal: what the difference signal leaves out, ``x - d``.

Statistics are taken along ``axis`` (default the last); the spectral functions work along ``axis`` as well.

References
----------
.. [1] P. D. Samuel, D. J. Pines, "A review of vibration-based techniques for helicopter transmission
   diagnostics", J. Sound Vib. 282:475-508, 2005. https://doi.org/10.1016/j.jsv.2004.02.058
.. [2] M. Lebold, K. McClintic, R. Campbell, C. Byington, K. Maynard, "Review of vibration analysis methods for
   gearbox diagnostics and prognostics", Proc. 54th Meeting of the Society for Machinery Failure Prevention
   Technology, Virginia Beach, 2000, pp. 623-634.
.. [3] J. Hanna, C. Hatch, M. Kalb, A. Weiss, H. Luo, "Detection of wind turbine gear tooth defects using
   sideband energy ratio", China Wind Power 2011, GE Bently Nevada.
.. [4] ISO 20816-1:2016, "Mechanical vibration - Measurement and evaluation of machine vibration - Part 1:
   General guidelines" (broadband velocity RMS, 10 Hz to 1 kHz for machines above 600 r/min).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ISO_BAND_HZ", "crest_factor", "energy_ratio", "fm0", "fm4", "indicators", "kurtosis", "m6a", "m8a", "na4",
           "peak", "regular_and_difference", "rms", "sideband_energy_ratio", "velocity_rms"]

ISO_BAND_HZ = (10.0, 1000.0)
"""Velocity band (Hz) of ISO 20816-1 [4]_ for machines running above 600 r/min."""


def rms(x: ArrayLike, *, axis: int = -1) -> NDArray[np.float64] | float:
    """Root mean square ``sqrt(mean(x^2))`` (units of ``x``); the mean is *not* removed.

    >>> round(float(rms([3.0, -3.0, 3.0, -3.0])), 12)
    3.0
    """
    x = np.asarray(x, dtype=float)
    return np.sqrt(np.mean(x * x, axis=axis))


def peak(x: ArrayLike, *, axis: int = -1) -> NDArray[np.float64] | float:
    """Peak value ``max |x|`` (units of ``x``).

    >>> float(peak([1.0, -4.0, 2.0]))
    4.0
    """
    return np.max(np.abs(np.asarray(x, dtype=float)), axis=axis)


def crest_factor(x: ArrayLike, *, axis: int = -1) -> NDArray[np.float64] | float:
    """Crest factor ``peak / rms`` (-); sqrt(2) for a sine, 1 for a square wave.

    >>> float(crest_factor([1.0, -1.0, 1.0, -1.0]))
    1.0
    >>> float(crest_factor([0.0, 0.0]))  # undefined for a zero signal
    nan
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        return peak(x, axis=axis) / rms(x, axis=axis)


def _standardised_moment(x: ArrayLike, order: int, axis: int) -> NDArray[np.float64] | float:
    """``m_k / m_2^(k/2)`` with the central moments ``m_k = mean((x - mean x)^k)`` (biased, as in [1]_), computed as
    ``mean(z^k)`` of the z-scores ``z = (x - mean x) / sqrt(m_2)``: the same value, without the overflow of
    ``m_8`` for signals above about 1e38 (nan for a constant signal)."""
    return _standardised_moments(x, (order,), axis)[0]


def _standardised_moments(x: ArrayLike, orders: Sequence[int], axis: int = -1
                          ) -> list[NDArray[np.float64] | float]:
    """:func:`_standardised_moment` of each of ``orders``, the z-scores formed once."""
    x = np.asarray(x, dtype=float)
    centred = x - np.mean(x, axis=axis, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        z = centred / np.sqrt(np.mean(centred * centred, axis=axis, keepdims=True))
    return [np.mean(z**order, axis=axis) for order in orders]


def kurtosis(x: ArrayLike, *, axis: int = -1) -> NDArray[np.float64] | float:
    """Kurtosis ``m_4 / m_2^2`` of the mean-removed signal (-): 3 for Gaussian noise, 1.5 for a sine (not the
    excess kurtosis).

    >>> float(kurtosis([1.0, -1.0, 1.0, -1.0]))
    1.0
    >>> float(kurtosis([1e100, -1e100, 1e100, -1e100]))  # m_4 alone would overflow
    1.0
    """
    return _standardised_moment(x, 4, axis)


def fm4(d: ArrayLike, *, axis: int = -1) -> NDArray[np.float64] | float:
    """FM4: the normalised kurtosis of the difference signal ``d`` (-) [1]_, [2]_,

    ``FM4 = N sum (d - dbar)^4 / (sum (d - dbar)^2)^2``, i.e. :func:`kurtosis` of ``d``; near 3 for a healthy gear,
    higher when one or a few teeth carry a local fault. ``d`` comes from :func:`regular_and_difference`.
    """
    return kurtosis(d, axis=axis)


def m6a(d: ArrayLike, *, axis: int = -1) -> NDArray[np.float64] | float:
    """M6A: ``N^2 sum (d - dbar)^6 / (sum (d - dbar)^2)^3`` of the difference signal (-), 15 for Gaussian noise [1]_.

    >>> round(float(m6a(np.sin(2 * np.pi * np.arange(64) / 64))), 12)  # E sin^6 / (E sin^2)^3 = (5/16) / (1/8)
    2.5
    """
    return _standardised_moment(d, 6, axis)


def m8a(d: ArrayLike, *, axis: int = -1) -> NDArray[np.float64] | float:
    """M8A: ``N^3 sum (d - dbar)^8 / (sum (d - dbar)^2)^4`` of the difference signal (-), 105 for Gaussian noise
    [1]_.

    >>> round(float(m8a(np.sin(2 * np.pi * np.arange(64) / 64))), 12)  # (35/128) / (1/16)
    4.375
    """
    return _standardised_moment(d, 8, axis)


def na4(residuals: Sequence[ArrayLike]) -> NDArray[np.float64]:
    """NA4 trend of a sequence of residual-signal records (-) [1]_, [2]_.

    For record ``M`` (1-based) of ``N`` samples, the fourth central moment of that record over the squared
    *running average* of the variances of records 1..M:

    ``NA4_M = N sum_i (r_Mi - rbar_M)^4 / [(1/M) sum_j sum_i (r_ji - rbar_j)^2]^2`` (the inner sums over the ``N``
    samples of each record, which may differ in length: each variance is a per-record mean).

    Parameters
    ----------
    residuals : sequence of array_like, each of shape (N_j,)
        Residual signals (:func:`regular_and_difference`) of successive TSAs, oldest first.

    Returns
    -------
    ndarray, shape (M,)
        NA4 after each record. The first value is the record's kurtosis; for stationary records all values stay
        near the kurtosis, while growing damage raises NA4 above it because the baseline variance lags.

    >>> na4([[1.0, -1.0], [2.0, -2.0]]).tolist()  # 16 / ((1 + 4) / 2)^2
    [1.0, 2.56]
    """
    from scipy import stats   # here: scipy.stats takes about 1 s to import

    m4 = np.array([stats.moment(np.asarray(r, dtype=float), 4) for r in residuals])
    m2 = np.array([stats.moment(np.asarray(r, dtype=float), 2) for r in residuals])
    running_variance = np.cumsum(m2) / np.arange(1, len(m2) + 1)
    return m4 / running_variance**2


def _amplitude_spectrum(x: NDArray[np.float64], fs: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One-sided peak-amplitude spectrum along the last axis, rectangular window: ``2 |X_k| / N`` (DC and an even
    length's Nyquist bin not doubled), so a sine on a bin reads its amplitude."""
    n = x.shape[-1]
    return np.fft.rfftfreq(n, 1.0 / fs), _peak_amplitude(np.fft.rfft(x, axis=-1), n)


def _peak_amplitude(spectrum: NDArray[np.complex128], n: int) -> NDArray[np.float64]:
    """The amplitudes of :func:`_amplitude_spectrum` from the rfft ``spectrum`` of ``n`` samples."""
    amplitude = 2.0 * np.abs(spectrum) / n
    amplitude[..., 0] /= 2.0
    if n % 2 == 0:
        amplitude[..., -1] /= 2.0
    return amplitude


def _nearest_bins(lines_hz: NDArray[np.float64], n: int, fs: float) -> NDArray[np.intp]:
    """Index of the rfft bin nearest each frequency (Hz) of ``lines_hz`` for ``n`` samples at ``fs``."""
    return np.rint(np.asarray(lines_hz) * n / fs).astype(np.intp)


def _mesh_harmonics(fs: float, mesh_hz: float, harmonics: int | None = None) -> NDArray[np.float64]:
    """Mesh harmonics ``h f_m``, ``h = 1 .. harmonics`` (default: all up to the Nyquist frequency) (Hz)."""
    if not 0.0 < mesh_hz <= fs / 2.0:
        raise ValueError(f"mesh_hz = {mesh_hz!r} Hz must lie in (0, fs/2 = {fs / 2.0} Hz]")
    top = int(np.floor(fs / 2.0 / mesh_hz + 1e-9))
    if harmonics is not None:
        if not 1 <= harmonics <= top:
            raise ValueError(f"harmonics = {harmonics!r} must be 1..{top} (harmonics of {mesh_hz} Hz below fs/2)")
        top = harmonics
    return mesh_hz * np.arange(1, top + 1)


def fm0(x: ArrayLike, fs: float, mesh_hz: float, harmonics: int | None = None, *, axis: int = -1
        ) -> NDArray[np.float64] | float:
    """FM0: peak-to-peak value over the sum of the mesh-harmonic amplitudes (-) [1]_, [2]_.

    ``FM0 = PP / sum_h P_h`` with ``PP = max x - min x`` and ``P_h`` the peak amplitude at the bin nearest
    ``h f_m`` of the rectangular-window amplitude spectrum (exact for a TSA of whole revolutions, where every mesh
    harmonic falls on a bin).

    Parameters
    ----------
    x : array_like
        Signal, typically a TSA.
    fs : float
        Sampling rate (Hz).
    mesh_hz : float
        Mesh frequency f_m (Hz).
    harmonics : int, optional
        Number of mesh harmonics summed; default all up to ``fs / 2``.
    axis : int
        Time axis.

    >>> theta = 2 * np.pi * np.arange(256) / 256
    >>> round(float(fm0(np.cos(8 * theta), 256.0, 8.0)), 12)  # a pure mesh tone: PP = 2 P_1
    2.0
    """
    x = np.moveaxis(np.asarray(x, dtype=float), axis, -1)
    _, amplitude = _amplitude_spectrum(x, fs)
    return _fm0(x, amplitude, fs, mesh_hz, harmonics)


def _fm0(x: NDArray[np.float64], amplitude: NDArray[np.float64], fs: float, mesh_hz: float, harmonics: int | None
         ) -> NDArray[np.float64] | float:
    """:func:`fm0` of ``x`` (time on the last axis) from its :func:`_amplitude_spectrum` ``amplitude``."""
    bins = _nearest_bins(_mesh_harmonics(fs, mesh_hz, harmonics), x.shape[-1], fs)
    return np.ptp(x, axis=-1) / amplitude[..., bins].sum(axis=-1)


def regular_and_difference(x: ArrayLike, fs: float, mesh_hz: float, shaft_hz: float | None = None,
                           sidebands: int = 1, bandwidth_hz: float | None = None, *, shaft_harmonics: int = 2,
                           axis: int = -1) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Split a signal (typically a TSA) into its regular, residual and difference signals by FFT masking [1]_, [2]_.

    The spectrum ``X = rfft(x)`` is zeroed on the bins of the removed lines and transformed back:

    * *residual* ``r``: ``x`` without the mesh harmonics ``h f_m`` (``h = 1, 2, ...`` up to ``fs / 2``) and, when
      ``shaft_hz`` is given, without the low shaft harmonics ``k f_s``, ``k = 1 .. shaft_harmonics`` (unbalance,
      misalignment);
    * *difference* ``d``: ``r`` without, when ``shaft_hz`` is given, the sidebands ``h f_m +- k f_s``,
      ``k = 1 .. sidebands``, of every mesh harmonic (without ``shaft_hz`` the difference equals the residual);
    * *regular*: ``x - d``, the mesh harmonics, their sidebands and the shaft harmonics.

    A line at frequency ``f`` occupies the bins ``f_k`` with ``|f_k - f| <= bandwidth_hz``, and always the bin
    nearest ``f``. The default (``bandwidth_hz=None``) takes only the nearest bin, which is exact for a TSA of whole
    revolutions (every shaft order on a bin, bin spacing ``f_s``); widen it for a record whose lines leak. The DC bin
    is kept in the residual and difference (their means).

    Parameters
    ----------
    x : array_like
        Signal along ``axis``.
    fs : float
        Sampling rate (Hz).
    mesh_hz : float
        Mesh frequency f_m (Hz).
    shaft_hz : float, optional
        Rotation frequency f_s (Hz) of the averaged shaft; enables the shaft harmonics and the sidebands.
    sidebands : int
        Highest sideband order removed from the difference signal (1: first-order sidebands, as in [1]_).
    bandwidth_hz : float, optional
        Half-width (Hz) of the band removed around each line; default the nearest bin only.
    shaft_harmonics : int
        Number of shaft harmonics removed from the residual. Not all of them: in a TSA every line, including the
        mesh harmonics and their sidebands, is a shaft harmonic.
    axis : int
        Time axis.

    Returns
    -------
    regular, residual, difference : ndarray
        Same shape as ``x`` (units of ``x``); ``regular + difference == x``.

    >>> theta = 2 * np.pi * np.arange(64) / 64
    >>> x = np.cos(8 * theta) + 0.5 * np.cos(9 * theta) + 0.1 * np.cos(12 * theta)
    >>> regular, residual, difference = regular_and_difference(x, 64.0, 8.0, shaft_hz=1.0)
    >>> bool(np.allclose(difference, 0.1 * np.cos(12 * theta))), bool(np.allclose(residual - difference,
    ...                                                                         0.5 * np.cos(9 * theta)))
    (True, True)
    """
    x = np.moveaxis(np.asarray(x, dtype=float), axis, -1)
    signals = _split(x, np.fft.rfft(x, axis=-1), fs, mesh_hz, shaft_hz, sidebands, bandwidth_hz, shaft_harmonics)
    return tuple(np.moveaxis(s, -1, axis) for s in signals)  # type: ignore[return-value]


def _split(x: NDArray[np.float64], spectrum: NDArray[np.complex128], fs: float, mesh_hz: float,
           shaft_hz: float | None = None, sidebands: int = 1, bandwidth_hz: float | None = None,
           shaft_harmonics: int = 2) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """:func:`regular_and_difference` of ``x`` (time on the last axis) from its rfft ``spectrum``."""
    n = x.shape[-1]
    residual_lines, difference_lines = _removed_bins(
        n, float(fs), float(mesh_hz), None if shaft_hz is None else float(shaft_hz), int(sidebands),
        None if bandwidth_hz is None else float(bandwidth_hz), int(shaft_harmonics))
    residual = np.fft.irfft(np.where(residual_lines, 0.0, spectrum), n, axis=-1)
    if difference_lines is None:
        difference = residual
    else:
        difference = np.fft.irfft(np.where(difference_lines, 0.0, spectrum), n, axis=-1)
    return x - difference, residual, difference


@lru_cache(maxsize=64)
def _removed_bins(n: int, fs: float, mesh_hz: float, shaft_hz: float | None, sidebands: int,
                  bandwidth_hz: float | None, shaft_harmonics: int
                  ) -> tuple[NDArray[np.bool_], NDArray[np.bool_] | None]:
    """The rfft bins of ``n`` samples that :func:`regular_and_difference` zeroes for the residual and for the
    difference (None without ``shaft_hz``: the difference is the residual); read-only, computed once per
    arguments (a run's averages share them)."""
    bins = n // 2 + 1
    half = 0.0 if bandwidth_hz is None else float(bandwidth_hz) * n / fs  # half-width in bins

    def mask(lines_hz: NDArray[np.float64]) -> NDArray[np.bool_]:
        lines = lines_hz[(lines_hz > 0.0) & (lines_hz <= fs / 2.0)] * n / fs  # in bins
        first = np.clip(np.ceil(lines - half - 1e-9), 0, bins).astype(np.intp)
        last = np.clip(np.floor(lines + half + 1e-9), -1, bins - 1).astype(np.intp)
        edges = np.zeros(bins + 1, dtype=np.intp)  # +1 at each band's first bin, -1 after its last
        np.add.at(edges, first, 1)
        np.add.at(edges, last + 1, -1)
        hit = np.cumsum(edges[:-1]) > 0
        hit[np.rint(lines).astype(np.intp)] = True
        return hit

    mesh = _mesh_harmonics(fs, mesh_hz)
    removed = mask(mesh)
    if shaft_hz is not None:
        removed |= mask(shaft_hz * np.arange(1, shaft_harmonics + 1))
    residual = removed.copy()
    residual.flags.writeable = False
    if shaft_hz is None:
        return residual, None
    offsets = shaft_hz * np.arange(1, sidebands + 1)
    removed |= mask((mesh[:, None] + np.concatenate([-offsets, offsets])[None, :]).ravel())
    removed.flags.writeable = False
    return residual, removed


def energy_ratio(x: ArrayLike, fs: float, mesh_hz: float, shaft_hz: float | None = None, sidebands: int = 1,
                 bandwidth_hz: float | None = None, *, axis: int = -1) -> NDArray[np.float64] | float:
    """Energy ratio ``rms(d) / rms(regular)`` (-) of the difference and regular signals of
    :func:`regular_and_difference` (same arguments) [1]_, [2]_; rises when heavy wear spreads energy away from
    the mesh lines.

    >>> theta = 2 * np.pi * np.arange(64) / 64
    >>> round(float(energy_ratio(np.cos(8 * theta) + 0.1 * np.cos(13 * theta), 64.0, 8.0, shaft_hz=1.0)), 12)
    0.1
    """
    regular, _, difference = regular_and_difference(x, fs, mesh_hz, shaft_hz, sidebands, bandwidth_hz, axis=axis)
    return rms(difference, axis=axis) / rms(regular, axis=axis)


def sideband_energy_ratio(freqs: ArrayLike, amplitude: ArrayLike, mesh_hz: float, sideband_hz: float,
                          count: int = 6) -> float:
    """Sideband energy ratio (SER) of one mesh line (-) [3]_.

    ``SER = sum_{k=1..count} (A(f_m - k f_sb) + A(f_m + k f_sb)) / A(f_m)``, each amplitude read at the spectrum bin
    nearest its frequency: the ``count`` sidebands on each side of the mesh line over the line itself. Hanna et
    al. use ``count = 6`` on a high-resolution amplitude spectrum; a healthy mesh gives a small SER (below about
    1), a cracked or broken tooth raises it.

    Parameters
    ----------
    freqs : array_like, shape (K,)
        Uniformly spaced spectrum frequencies (Hz).
    amplitude : array_like, shape (K,)
        Amplitude spectrum (any linear amplitude unit; the ratio is dimensionless).
    mesh_hz : float
        Mesh frequency (Hz).
    sideband_hz : float
        Sideband spacing: the rotation frequency of the gear examined (Hz).
    count : int
        Sidebands per side.

    >>> f = np.arange(0.0, 200.0, 1.0)
    >>> a = np.zeros_like(f); a[100] = 2.0; a[[90, 110]] = 0.5
    >>> sideband_energy_ratio(f, a, 100.0, 10.0, count=2)
    0.5
    """
    freqs = np.asarray(freqs, dtype=float)
    amplitude = np.asarray(amplitude, dtype=float)
    lines = mesh_hz + sideband_hz * np.concatenate([-np.arange(count, 0, -1), np.arange(0, count + 1)])
    if lines[0] < freqs[0] or lines[-1] > freqs[-1]:
        raise ValueError(f"sidebands {lines[0]}..{lines[-1]} Hz fall outside the spectrum {freqs[0]}..{freqs[-1]}"
                         " Hz: lower count or extend the spectrum")
    bins = np.rint((lines - freqs[0]) / (freqs[1] - freqs[0])).astype(np.intp)
    return float((amplitude[bins[:count]].sum() + amplitude[bins[count + 1:]].sum()) / amplitude[bins[count]])


def velocity_rms(accel: ArrayLike, fs: float, band: tuple[float, float] = ISO_BAND_HZ, *, axis: int = -1
                 ) -> NDArray[np.float64] | float:
    """RMS vibration velocity (m/s) in a frequency band, from an acceleration (m/s^2) [4]_.

    The acceleration spectrum ``A_k = rfft(a)`` is integrated in the frequency domain, ``V_k = A_k / (j 2 pi f_k)``
    for ``band[0] <= f_k <= band[1]`` and 0 elsewhere (the ideal band-pass of the ISO 20816 broadband measurement,
    which also removes the integration's DC), and the RMS of ``irfft(V)`` is returned. Exact for lines on bins;
    content leaking across the band edges of a non-periodic record is cut with it.

    Parameters
    ----------
    accel : array_like
        Acceleration (m/s^2) along ``axis``.
    fs : float
        Sampling rate (Hz).
    band : (float, float)
        Velocity band (Hz); ISO 20816-1: 10 Hz to 1 kHz. Must lie below ``fs / 2``.
    axis : int
        Time axis.

    >>> t = np.arange(4000) / 4000.0
    >>> round(float(velocity_rms(2 * np.pi * 100.0 * np.sqrt(2) * np.sin(2 * np.pi * 100.0 * t), 4000.0)), 12)
    1.0
    """
    low, high = band
    if not 0.0 < low < high <= fs / 2.0:
        raise ValueError(f"band = {band!r} Hz must satisfy 0 < low < high <= fs/2 = {fs / 2.0} Hz")
    a = np.moveaxis(np.asarray(accel, dtype=float), axis, -1)
    n = a.shape[-1]
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    inside = (freqs >= low) & (freqs <= high)
    spectrum = np.fft.rfft(a, axis=-1)
    velocity = np.zeros_like(spectrum)
    velocity[..., inside] = spectrum[..., inside] / (2j * np.pi * freqs[inside])
    return rms(np.fft.irfft(velocity, n, axis=-1))


def indicators(x: ArrayLike, fs: float, *, mesh_hz: float | None = None, shaft_hz: float | None = None,
               velocity: bool = True) -> dict[str, float]:
    """Every indicator computable from one 1-D signal and the frequencies given, by name.

    Always ``rms``, ``peak``, ``crest_factor``, ``kurtosis``; ``velocity_rms`` (m/s, ``x`` taken in m/s^2) when the
    ISO band lies below ``fs / 2`` and ``velocity`` (False: not computed, two FFTs of the signal); with ``mesh_hz``: ``fm0``, ``fm4``, ``m6a``, ``m8a`` (on the difference signal)
    and ``energy_ratio``, with default masks of :func:`regular_and_difference` (plus, with ``shaft_hz``, its shaft
    harmonics and first-order sidebands); with both: ``sideband_energy_ratio`` of the first mesh line (six sidebands
    of spacing ``shaft_hz``, when they fit below ``fs / 2``).

    Parameters
    ----------
    x : array_like, shape (N,)
        Signal (a TSA for the gear indicators).
    fs : float
        Sampling rate (Hz).
    mesh_hz, shaft_hz : float, optional
        Mesh and shaft rotation frequencies (Hz).

    >>> sorted(indicators(np.sin(2 * np.pi * np.arange(100) / 10), 100.0))
    ['crest_factor', 'kurtosis', 'peak', 'rms']
    """
    x = np.asarray(x, dtype=float)
    out = {"rms": rms(x), "peak": peak(x), "crest_factor": crest_factor(x), "kurtosis": kurtosis(x)}
    if velocity and ISO_BAND_HZ[1] <= fs / 2.0:
        out["velocity_rms"] = velocity_rms(x, fs)
    if mesh_hz is not None:
        regular, _, difference = regular_and_difference(x, fs, mesh_hz, shaft_hz)
        out.update(fm0=fm0(x, fs, mesh_hz), fm4=fm4(difference), m6a=m6a(difference), m8a=m8a(difference),
                   energy_ratio=rms(difference) / rms(regular))
        if shaft_hz is not None and mesh_hz + 6 * shaft_hz <= fs / 2.0 and mesh_hz - 6 * shaft_hz >= 0.0:
            freqs, amplitude = _amplitude_spectrum(x, fs)
            out["sideband_energy_ratio"] = sideband_energy_ratio(freqs, amplitude, mesh_hz, shaft_hz)
    return {name: float(value) for name, value in out.items()}
