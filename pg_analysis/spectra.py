"""Amplitude-correct spectra, power spectral densities and a streaming spectrum, with their scaling documented.

Two scalings, after Heinzel, Rüdiger & Schilling [1]_:

* the **amplitude spectrum** (linear spectrum, peak scaling): ``A_k = c_k |X_k| / S1`` with the windowed DFT
  ``X_k = sum_j w_j x_j exp(-2 pi i j k / N)``, ``S1 = sum_j w_j`` and ``c_k = 2`` except ``c_0 = 1`` (DC) and,
  for even ``N``, ``c_{N/2} = 1`` (Nyquist). A sine of amplitude ``A`` reads ``A`` at its bin when it lies on a
  bin, and a constant ``c`` reads ``c`` at DC. Between bins the reading falls by the window's scalloping loss:
  up to 36 % (rectangular), 15 % (Hann), 0.11 % (flattop), so line *amplitudes* are read with ``window="flattop"``;
* the **power spectral density** (unit^2/Hz): ``P_k = c_k |X_k|^2 / (fs S2)`` with ``S2 = sum_j w_j^2``, averaged
  over Welch segments [2]_; its integral over frequency is the signal's variance (Parseval), whatever the window.

A window's equivalent noise bandwidth ``ENBW = fs S2 / S1^2`` (Hz) links the two [1]_: white noise of one-sided
density ``rho`` (unit/sqrt(Hz)) reads, power-averaged, ``rho sqrt(2 ENBW)`` in the peak-amplitude spectrum;
:class:`SpectrumInfo` carries ENBW so a reader can convert. Windows are scipy.signal.get_window names, generated
periodic ("DFT-even", ``fftbins=True``), the form whose ENBW and coherent gain are those tabulated in [1]_.

References
----------
.. [1] G. Heinzel, A. Rüdiger, R. Schilling, "Spectrum and spectral density estimation by the Discrete Fourier
   transform (DFT), including a comprehensive list of window functions and some new flat-top windows",
   Max-Planck-Institut für Gravitationsphysik (Albert-Einstein-Institut), Hannover, 2002.
   http://edoc.mpg.de/395068
.. [2] P. D. Welch, "The use of fast Fourier transform for the estimation of power spectra: a method based on
   time averaging over short, modified periodograms", IEEE Trans. Audio Electroacoust. 15(2):70-73, 1967.
   https://doi.org/10.1109/TAU.1967.1161901
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["RollingSpectrum", "SpectrumInfo", "amplitude_spectrum", "periodic_window", "psd", "window_info"]

Detrend = Literal["constant", "linear", False]
Average = Literal["exponential", "linear", "none", "peak"]


@dataclass(frozen=True)
class SpectrumInfo:
    """How a spectrum was computed, and the window constants needed to interpret it [1]_.

    Attributes
    ----------
    window : str
        scipy.signal.get_window name of the (periodic) window.
    nperseg : int
        Segment (DFT) length N (samples).
    fs : float
        Sampling frequency (Hz).
    resolution_hz : float
        Bin spacing ``fs / N`` (Hz).
    enbw_hz : float
        Equivalent noise bandwidth ``fs sum(w^2) / sum(w)^2`` (Hz).
    coherent_gain : float
        ``mean(w)`` (-): the factor by which the window scales a tone's DFT (undone in the amplitude spectrum).
    averages : int
        Number of segment spectra combined in the result.
    overlap : float
        Fraction of a segment shared with the next (-).

    References
    ----------
    .. [1] G. Heinzel, A. Rüdiger, R. Schilling, MPI report, 2002 (sums S1, S2; NENBW, ENBW).
       http://edoc.mpg.de/395068
    """

    window: str
    nperseg: int
    fs: float
    resolution_hz: float
    enbw_hz: float
    coherent_gain: float
    averages: int
    overlap: float

    @property
    def enbw_bins(self) -> float:
        """Normalised equivalent noise bandwidth ``N sum(w^2) / sum(w)^2`` (bins): 1 rectangular, 1.5 Hann."""
        return self.enbw_hz / self.resolution_hz


def window_info(window: str, n: int, fs: float, *, averages: int = 1, overlap: float = 0.0) -> SpectrumInfo:
    """Constants of the periodic ``window`` of ``n`` samples at sampling frequency ``fs`` (Hz).

    Parameters
    ----------
    window : str
        scipy.signal.get_window name.
    n : int
        Window length (samples).
    fs : float
        Sampling frequency (Hz).
    averages : int
        Number of averaged segments to record.
    overlap : float
        Segment overlap fraction to record (-).

    Returns
    -------
    SpectrumInfo

    References
    ----------
    .. [1] G. Heinzel, A. Rüdiger, R. Schilling, MPI report, 2002 (S1, S2, NENBW, ENBW). http://edoc.mpg.de/395068

    Examples
    --------
    >>> info = window_info("hann", 1024, 1024.0)
    >>> info.resolution_hz, info.enbw_bins, info.coherent_gain
    (1.0, 1.5, 0.5)
    """
    w = periodic_window(window, n)
    s1 = float(np.sum(w))
    s2 = float(np.sum(w * w))
    return SpectrumInfo(window=window, nperseg=n, fs=float(fs), resolution_hz=fs / n, enbw_hz=fs * s2 / s1**2,
                        coherent_gain=s1 / n, averages=averages, overlap=overlap)


def periodic_window(window: str, n: int) -> NDArray[np.float64]:
    """``scipy.signal.get_window(window, n, fftbins=True)``: the periodic window of ``n`` samples. The Hann window
    (the default of every spectrum here) is computed by scipy's own arithmetic (its ``general_cosine`` with
    ``a = (0.5, 0.5)`` over ``n + 1`` points, the last dropped), so to the bit the same, without importing
    scipy.signal (about 1 s of a sweep worker's start); any other name is scipy's.

    >>> periodic_window("hann", 4).tolist()
    [0.0, 0.5, 1.0, 0.5]
    """
    if window != "hann" or n <= 1:
        from scipy import signal

        return np.asarray(signal.get_window(window, n, fftbins=True), dtype=np.float64)
    fac = np.linspace(-np.pi, np.pi, n + 1, dtype=np.float64)
    w = np.zeros(n + 1, dtype=np.float64)
    for k, a in enumerate(np.asarray([0.5, 0.5], dtype=np.float64)):
        w += a * np.cos(k * fac)
    return w[:-1]


def _line_scale(n: int, s1: float) -> NDArray[np.float64]:
    """Per-bin factor ``c_k / S1`` turning ``|rfft|`` of a windowed length-``n`` segment into peak amplitude."""
    scale = np.full(n // 2 + 1, 2.0 / s1)
    scale[0] = 1.0 / s1
    if n % 2 == 0:
        scale[-1] = 1.0 / s1
    return scale


@overload
def amplitude_spectrum(x: ArrayLike, fs: float, *, window: str = ..., axis: int = ..., detrend: Detrend = ...,
                       return_info: Literal[False] = ...) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...


@overload
def amplitude_spectrum(x: ArrayLike, fs: float, *, window: str = ..., axis: int = ..., detrend: Detrend = ...,
                       return_info: Literal[True]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                            SpectrumInfo]: ...


def amplitude_spectrum(x: ArrayLike, fs: float, *, window: str = "hann", axis: int = -1,
                       detrend: Detrend = "constant", return_info: bool = False
                       ) -> (tuple[NDArray[np.float64], NDArray[np.float64]]
                             | tuple[NDArray[np.float64], NDArray[np.float64], SpectrumInfo]):
    """One-sided peak-amplitude spectrum of the whole record ``x`` (one segment, no averaging).

    ``A_k = c_k |DFT(w (x - trend))_k| / sum(w)``, ``c_k = 2`` except at DC and Nyquist (``c = 1``) [1]_.

    Parameters
    ----------
    x : array_like
        Signal (unit, e.g. m/s^2); the time axis is ``axis``.
    fs : float
        Sampling frequency (Hz).
    window : str
        scipy.signal.get_window name, generated periodic. ``"flattop"`` reads any tone's amplitude within
        0.11 %; ``"hann"`` (the default) reads on-bin tones exactly and is up to 15 % low half-way between bins.
    axis : int
        Time axis of ``x``.
    detrend : {"constant", "linear", False}
        Trend removed before windowing (scipy.signal.detrend ``type``), so a DC offset does not leak into
        the low lines; ``False`` keeps it (then DC reads the mean).
    return_info : bool
        Also return the :class:`SpectrumInfo`.

    Returns
    -------
    freqs : ndarray, shape (N // 2 + 1,)
        Bin frequencies (Hz).
    amplitude : ndarray
        Peak amplitude per bin (unit), ``x``'s shape with ``axis`` of length ``N // 2 + 1``.
    info : SpectrumInfo
        Only with ``return_info=True``.

    References
    ----------
    .. [1] G. Heinzel, A. Rüdiger, R. Schilling, MPI report, 2002 (linear spectrum "LS", peak scaling).
       http://edoc.mpg.de/395068

    Examples
    --------
    >>> t = np.arange(1000) / 1000.0
    >>> f, a = amplitude_spectrum(3.0 * np.sin(2 * np.pi * 50.0 * t), 1000.0)
    >>> float(f[50]), round(float(a[50]), 12)
    (50.0, 3.0)
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[axis]
    if detrend:
        from scipy import signal

        x = signal.detrend(x, axis=axis, type=detrend)
    w = periodic_window(window, n)
    spectrum = np.abs(np.fft.rfft(np.moveaxis(x, axis, -1) * w, axis=-1)) * _line_scale(n, float(np.sum(w)))
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    amplitude = np.moveaxis(spectrum, -1, axis)
    if return_info:
        return freqs, amplitude, window_info(window, n, fs)
    return freqs, amplitude


def psd(x: ArrayLike, fs: float, *, window: str = "hann", nperseg: int | None = None,
        noverlap: int | None = None, axis: int = -1, average: Literal["mean", "median"] = "mean",
        detrend: Detrend = "constant") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One-sided power spectral density (unit^2/Hz) by Welch's method: scipy.signal.welch, ``scaling="density"``.

    ``P_k = c_k |DFT(w x)_k|^2 / (fs sum(w^2))`` averaged over segments [1]_ [2]_; ``sum(P) * fs / nperseg``
    equals the variance of ``x`` (Parseval).

    Parameters
    ----------
    x : array_like
        Signal (unit); the time axis is ``axis``.
    fs : float
        Sampling frequency (Hz).
    window : str
        scipy.signal.get_window name (periodic).
    nperseg : int, optional
        Segment length (samples); scipy's default 256 (or the record length if shorter).
    noverlap : int, optional
        Overlapping samples between segments; default ``nperseg // 2``.
    axis : int
        Time axis of ``x``.
    average : {"mean", "median"}
        How segment periodograms are combined (scipy.signal.welch).
    detrend : {"constant", "linear", False}
        Trend removed from each segment.

    Returns
    -------
    freqs : ndarray
        Bin frequencies (Hz).
    psd : ndarray
        Power spectral density (unit^2/Hz).

    References
    ----------
    .. [1] P. D. Welch, IEEE Trans. Audio Electroacoust. 15(2):70-73, 1967. https://doi.org/10.1109/TAU.1967.1161901
    .. [2] G. Heinzel, A. Rüdiger, R. Schilling, MPI report, 2002 (power spectral density "PSD").
       http://edoc.mpg.de/395068

    Examples
    --------
    >>> x = np.random.default_rng(0).normal(0.0, 2.0, 2**16)
    >>> f, p = psd(x, 1000.0, nperseg=1024)
    >>> round(float(np.sum(p) * (f[1] - f[0])), 1)  # variance 2^2
    4.0
    """
    from scipy import signal

    return signal.welch(x, fs, window=window, nperseg=nperseg, noverlap=noverlap, detrend=detrend,
                        return_onesided=True, scaling="density", axis=axis, average=average)


class RollingSpectrum:
    """Streaming, averaged amplitude spectrum of a multichannel live signal.

    Samples are written into a preallocated ring of ``nperseg`` samples per channel. Each time ``hop = nperseg -
    round(nperseg overlap)`` new samples have arrived (the first time, ``nperseg``) the last ``nperseg`` samples
    form a segment: its mean is removed (as :func:`amplitude_spectrum`'s ``detrend="constant"``), it is windowed
    and its peak-amplitude spectrum ``A`` (same scaling as :func:`amplitude_spectrum`) is folded into the result:

    * ``"none"``: the latest ``A``;
    * ``"linear"``: power average of the last ``averages`` spectra, ``sqrt(mean(A^2))`` (rms averaging [1]_), so
      a stationary sine still reads its amplitude while noise reads its rms per line, not a biased mean of
      magnitudes;
    * ``"exponential"``: exponential power average ``P <- P + a (A^2 - P)``, ``sqrt(P)`` read out, with
      ``a = 1 / min(k, averages)`` at the ``k``-th segment: the first ``averages`` segments are averaged
      linearly (no start-up bias), then each new one weighs ``1 / averages``;
    * ``"peak"``: peak hold, the bin-wise maximum of every ``A`` since the last :meth:`reset`.

    Parameters
    ----------
    fs : float
        Sampling frequency (Hz).
    nperseg : int
        Segment (DFT) length (samples). Resolution ``fs / nperseg`` (Hz).
    overlap : float
        Overlap fraction of consecutive segments, ``0 <= overlap < 1`` (-).
    window : str
        scipy.signal.get_window name, generated periodic; ``"flattop"`` for amplitude-correct line readings.
    average : {"exponential", "linear", "none", "peak"}
        How segment spectra are combined.
    averages : int
        Number of spectra in the linear average, or the exponential time constant (segments).
    channels : int
        Number of channels (columns of every block).

    References
    ----------
    .. [1] G. Heinzel, A. Rüdiger, R. Schilling, MPI report, 2002 (scaling, averaging of power spectra,
       overlap). http://edoc.mpg.de/395068

    Examples
    --------
    >>> fs = 1024.0
    >>> rolling = RollingSpectrum(fs, nperseg=1024, window="flattop", average="linear", averages=4)
    >>> t = np.arange(4096) / fs
    >>> rolling.update(np.sin(2 * np.pi * 100.3 * t)[:, None])
    7
    >>> k = int(np.argmax(rolling.amplitude[:, 0]))
    >>> float(rolling.freqs[k]), round(float(rolling.amplitude[k, 0]), 2)
    (100.0, 1.0)
    """

    def __init__(self, fs: float, *, nperseg: int = 32768, overlap: float = 0.5, window: str = "hann",
                 average: Average = "exponential", averages: int = 4, channels: int = 1) -> None:
        if not fs > 0.0:
            raise ValueError(f"fs = {fs!r} Hz must be > 0")
        if nperseg < 2:
            raise ValueError(f"nperseg = {nperseg!r} must be an integer >= 2")
        if not 0.0 <= overlap < 1.0:
            raise ValueError(f"overlap = {overlap!r} must satisfy 0 <= overlap < 1")
        if average not in ("exponential", "linear", "none", "peak"):
            raise ValueError(f"average = {average!r} must be one of 'exponential', 'linear', 'none', 'peak'")
        if averages < 1:
            raise ValueError(f"averages = {averages!r} must be an integer >= 1")
        if channels < 1:
            raise ValueError(f"channels = {channels!r} must be an integer >= 1")
        self.fs = float(fs)
        self.nperseg = int(nperseg)
        self.overlap = float(overlap)
        self.window = window
        self.average = average
        self.averages = int(averages)
        self.channels = int(channels)
        self.hop = self.nperseg - int(round(self.nperseg * self.overlap))
        if self.hop < 1:
            raise ValueError(f"overlap = {overlap!r} leaves no new sample between segments of {nperseg}")
        w = periodic_window(window, self.nperseg)
        self._window = w[:, None]
        self._scale = _line_scale(self.nperseg, float(np.sum(w)))[:, None]
        self._freqs = np.fft.rfftfreq(self.nperseg, 1.0 / self.fs)
        bins = self._freqs.size
        self._ring = np.zeros((self.nperseg, self.channels))
        # linear: the last `averages` power spectra; exponential: the running power; none and peak: no power
        depth = {"linear": self.averages, "exponential": 1}.get(average, 0)
        self._power = np.zeros((depth, bins, self.channels))
        self._amplitude = np.full((bins, self.channels), np.nan)
        self.reset()

    def reset(self) -> None:
        """Forget every buffered sample and the averaged result."""
        self._ring.fill(0.0)
        self._pos = 0  # next write index = oldest sample once the ring is full
        self._until_segment = self.nperseg
        self._segments = 0
        self._amplitude.fill(np.nan)

    def update(self, block: ArrayLike) -> int:
        """Append ``block`` of new samples, shape ``(n, channels)`` (or ``(n,)`` with one channel), any ``n``.

        Returns
        -------
        int
            Number of segments completed (and folded into the result) by this block.
        """
        data = np.asarray(block, dtype=float)
        if data.ndim == 1 and self.channels == 1:
            data = data[:, None]
        if data.ndim != 2 or data.shape[1] != self.channels:
            raise ValueError(f"block of shape {data.shape} must be (n, {self.channels}): one column per channel")
        new = 0
        start = 0
        while start < data.shape[0]:
            take = min(data.shape[0] - start, self._until_segment)
            self._write(data[start:start + take])
            start += take
            self._until_segment -= take
            if self._until_segment == 0:
                self._fold(self._segment_amplitude())
                self._until_segment = self.hop
                new += 1
        return new

    def _write(self, data: NDArray[np.float64]) -> None:
        """Copy at most ``nperseg`` samples into the ring, wrapping once."""
        end = self._pos + data.shape[0]
        if end <= self.nperseg:
            self._ring[self._pos:end] = data
        else:
            head = self.nperseg - self._pos
            self._ring[self._pos:] = data[:head]
            self._ring[:end - self.nperseg] = data[head:]
        self._pos = end % self.nperseg

    def _segment_amplitude(self) -> NDArray[np.float64]:
        """Peak-amplitude spectrum ``(bins, channels)`` of the last ``nperseg`` samples, oldest first."""
        segment = np.concatenate((self._ring[self._pos:], self._ring[:self._pos]))
        segment -= segment.mean(axis=0)
        return np.abs(np.fft.rfft(segment * self._window, axis=0)) * self._scale

    def _fold(self, amplitude: NDArray[np.float64]) -> None:
        self._segments += 1
        if self.average == "none":
            self._amplitude = amplitude
        elif self.average == "peak":
            self._amplitude = amplitude if self._segments == 1 else np.maximum(self._amplitude, amplitude)
        elif self.average == "linear":
            self._power[(self._segments - 1) % self.averages] = amplitude**2
            self._amplitude = np.sqrt(np.mean(self._power[:min(self._segments, self.averages)], axis=0))
        else:
            # weight 1 at the first segment: the stale running power is overwritten
            self._power[0] += (amplitude**2 - self._power[0]) / min(self._segments, self.averages)
            self._amplitude = np.sqrt(self._power[0])

    @property
    def freqs(self) -> NDArray[np.float64]:
        """Bin frequencies (Hz), shape ``(nperseg // 2 + 1,)``."""
        return self._freqs.copy()

    @property
    def amplitude(self) -> NDArray[np.float64]:
        """Averaged peak amplitude per bin (unit), shape ``(bins, channels)``; NaN before the first segment."""
        return self._amplitude.copy()

    @property
    def segments(self) -> int:
        """Segments processed since construction or the last :meth:`reset`."""
        return self._segments

    @property
    def info(self) -> SpectrumInfo:
        """Window constants and the number of spectra in the current result (``averages``): the latest one
        (``"none"``), ``min(segments, averages)`` (``"linear"``, ``"exponential"``), or every segment
        (``"peak"``)."""
        if self.average == "none":
            combined = min(self._segments, 1)
        elif self.average == "peak":
            combined = self._segments
        else:
            combined = min(self._segments, self.averages)
        return window_info(self.window, self.nperseg, self.fs, averages=combined, overlap=self.overlap)
