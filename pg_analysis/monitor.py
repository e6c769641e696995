"""Rolling condition monitoring of a gearbox stream: spectra, characteristic lines, fault indicators, alarm level.

:class:`GearboxMonitor` is what the analyzer node runs live and ``pgsim analyze`` runs offline: it feeds every
block of samples into a :class:`~pg_analysis.spectra.RollingSpectrum` (all channels), keeps the latest window
of each channel for the time-domain indicators, and on each new spectrum measures the characteristic lines of
the gear set (:meth:`PlanetaryKinematics.characteristic_lines`) and the planet fault indicator.

Planet fault indicator (``planet_fault_ratio``): the sideband energy ratio around the dominant mesh harmonic
with the planet fault spacing f_pc (six sidebands a side, Hanna et al.'s SER), each sideband first reduced by
the local noise floor (the median amplitude within +- 6.5 f_pc, where most bins hold no line): the energy a
once-per-planet-revolution modulation adds next to the mesh line, relative to that line. On the planet
channels of the paper set (noise-free, 800 r/min, 2.56-s windows) a healthy run gives 7e-5 on planet 1's
radial channel (the same at a quarter of the RK4 step: not numerics) and up to 1.3e-4 in a live window that
holds the start-up transient, the pitted preset 2.4e-3 (radial) and 7.8e-4 (tangential); on a housing channel
the carrier-rate (planet-pass) sidebands, 0.9 Hz from the f_pc ones, dominate the ratio (~8e-3 healthy or
pitted), so it is not a planet indicator there. The alarm level compares it with configurable thresholds; the
defaults :data:`DEFAULT_THRESHOLDS` (5e-4, 1e-2: WARN between the healthy and the pitted planet channels) suit
the noise-free simulator and must be set from a baseline for real data.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .features import crest_factor, kurtosis, peak, rms, sideband_energy_ratio
from .kinematics import ParallelPairKinematics, PlanetaryKinematics
from .lines import LineMeasurement, measure_lines, strongest_peaks
from .spectra import RollingSpectrum

DEFAULT_THRESHOLDS = (5e-4, 1e-2)
"""WARN and ERROR levels of ``planet_fault_ratio`` [-] (see the module docstring for the measured values)."""

__all__ = ["ChannelReport", "GearboxMonitor", "Level"]

Level = Literal["OK", "WARN", "ERROR"]


@dataclass(frozen=True)
class ChannelReport:
    """The analysis of one channel at one spectrum update.

    Attributes
    ----------
    freqs, amplitude : ndarray
        Rolling amplitude spectrum (Hz, peak amplitude in the stream's unit, e.g. m/s^2).
    lines : list of LineMeasurement
        The gear set's characteristic lines (empty without a gear set).
    indicators : dict
        ``rms``, ``peak``, ``crest_factor``, ``kurtosis`` of the latest window and, with a planetary set,
        ``planet_fault_ratio`` (see the module docstring) and ``dominant_mesh_harmonic``.
    sidebands : list of (hz, amplitude)
        The strongest spectral peaks within +- 6 f_pc of the dominant mesh harmonic (excluding it), strongest
        first.
    level : {"OK", "WARN", "ERROR"}
        Alarm level of ``planet_fault_ratio`` against the thresholds; WARN when the ratio is not finite.
    """

    freqs: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    lines: list[LineMeasurement]
    indicators: dict[str, float]
    sidebands: list[tuple[float, float]]
    level: Level


@dataclass
class GearboxMonitor:
    """Rolling analysis of a multi-channel acceleration stream against a gear set.

    Parameters
    ----------
    fs : float
        Sample rate (Hz).
    channels : int
        Number of channels in each block.
    kinematics : PlanetaryKinematics or ParallelPairKinematics, optional
        The gear set; without it only spectra and time-domain indicators are produced.
    nperseg, overlap, window, average, averages
        Rolling-spectrum settings (:class:`~pg_analysis.spectra.RollingSpectrum`).
    tolerance_bins : float
        Half-width of the search band of each characteristic line, in spectral bins.
    thresholds : (float, float)
        WARN and ERROR levels of ``planet_fault_ratio``.
    """

    fs: float
    channels: int
    kinematics: PlanetaryKinematics | ParallelPairKinematics | None = None
    nperseg: int = 32768
    overlap: float = 0.5
    window: str = "hann"
    average: Literal["exponential", "linear", "none", "peak"] = "exponential"
    averages: int = 4
    tolerance_bins: float = 2.0
    thresholds: tuple[float, float] = DEFAULT_THRESHOLDS
    spectrum: RollingSpectrum = field(init=False)
    _latest: NDArray[np.float64] = field(init=False)
    _filled: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        if not self.thresholds[0] <= self.thresholds[1]:
            raise ValueError(f"thresholds = {self.thresholds}: the WARN level must not exceed the ERROR level")
        self.spectrum = RollingSpectrum(self.fs, nperseg=self.nperseg, overlap=self.overlap, window=self.window,
                                        average=self.average, averages=self.averages, channels=self.channels)
        self._latest = np.zeros((self.nperseg, self.channels))

    def update(self, block: ArrayLike) -> int:
        """Feed a (n, channels) block of new samples; returns the number of new spectra (0 most of the time)."""
        data = np.asarray(block, dtype=float).reshape(-1, self.channels)
        n = data.shape[0]
        if n >= self.nperseg:
            self._latest[:] = data[-self.nperseg:]
        else:
            self._latest = np.roll(self._latest, -n, axis=0)
            self._latest[-n:] = data
        self._filled = min(self.nperseg, self._filled + n)
        return self.spectrum.update(data)

    @property
    def ready(self) -> bool:
        """Whether a first spectrum exists."""
        return self.spectrum.segments > 0

    def report(self, channel: int = 0, *, lines: bool = True, time_domain: bool = True) -> ChannelReport:
        """The analysis of ``channel`` (0-based) from the latest spectrum and window.

        Parameters
        ----------
        channel : int
            Channel (0-based).
        lines : bool
            Measure the characteristic lines and the strongest sidebands; False: the indicators and the level
            alone (which do not depend on them), ``lines`` and ``sidebands`` empty.
        time_domain : bool
            The time-domain indicators of the latest window (``rms``, ``peak``, ``crest_factor``, ``kurtosis``);
            False: without them (a caller that has them of a whole record), the others unchanged.

        Raises
        ------
        RuntimeError
            Before the first complete window (``nperseg`` samples).
        """
        if not self.ready:
            raise RuntimeError(f"no spectrum yet: {self._filled} of {self.nperseg} samples of the first window")
        freqs, amplitude = self.spectrum.freqs, self.spectrum.amplitude[:, channel]
        x = self._latest[-self._filled:, channel]
        indicators = {"rms": rms(x), "peak": peak(x), "crest_factor": crest_factor(x), "kurtosis": kurtosis(x)} \
            if time_domain else {}
        measured: list[LineMeasurement] = []
        sidebands: list[tuple[float, float]] = []
        level: Level = "OK"
        kin = self.kinematics
        if kin is not None and lines:
            nyquist = 0.5 * self.fs
            theory = {k: v for k, v in kin.characteristic_lines().items() if 0.0 < v < nyquist}
            measured = measure_lines(freqs, amplitude, theory, tolerance_hz=self.tolerance_bins * freqs[1])
        if isinstance(kin, PlanetaryKinematics):
            spacing = kin.planet_fault_hz
            harmonics = np.arange(1, int((0.5 * self.fs - 7 * spacing) // kin.mesh_hz) + 1)
            if harmonics.size:
                at = np.rint(harmonics * kin.mesh_hz / freqs[1]).astype(int)
                k = int(harmonics[np.argmax(amplitude[at])])
                centre = k * kin.mesh_hz
                near = np.abs(freqs - centre) <= 6.5 * spacing
                floor = float(np.median(amplitude[near]))  # local noise floor: most bins hold no line
                ratio = sideband_energy_ratio(freqs, np.maximum(amplitude - floor, 0.0), centre, spacing, count=6)
                indicators["planet_fault_ratio"] = float(ratio)
                indicators["dominant_mesh_harmonic"] = float(k)
                if lines:
                    outside = (np.abs(freqs - centre) > 6.5 * spacing) | (np.abs(freqs - centre) < 0.5 * spacing)
                    sidebands = strongest_peaks(freqs, np.where(outside, 0.0, amplitude), 3)
                warn, error = self.thresholds
                # an undefined ratio (a silent or constant channel: 0 / 0) is never OK
                level = "ERROR" if ratio >= error else "WARN" if ratio >= warn or not np.isfinite(ratio) else "OK"
        return ChannelReport(freqs=freqs, amplitude=amplitude, lines=measured, indicators=indicators,
                             sidebands=sidebands, level=level)
