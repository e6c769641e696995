"""Offline analysis of a recorded channel: the numbers behind ``pgsim analyze`` (figures in :mod:`.figures`).

:func:`analyse` runs, on one channel of an :class:`~pg_analysis.readers.AccelRecord`:

- the amplitude spectrum of the whole record (Hann window, peak amplitude per line) and its 10 strongest peaks;
- the envelope spectrum (band given, chosen by :func:`~pg_analysis.envelope.choose_band` or, with
  ``envelope_band="kurtogram"``, by the fast kurtogram, :mod:`~pg_analysis.kurtogram`) and its 10 strongest peaks;
- the time-domain indicators of the raw record (:func:`~pg_analysis.features.indicators`: RMS, peak, crest factor,
  kurtosis, ISO velocity RMS);
- with a gear set, the characteristic lines and the planet fault indicator through the same
  :class:`~pg_analysis.monitor.GearboxMonitor` the live analyzer runs (linear average over the record's
  segments of ``nperseg`` = the largest power of two up to 65 536 samples that fits twice);
- with a gear set, the real cepstrum's first rahmonics at its characteristic periods (planet fault interval,
  carrier, sun, mesh; :func:`~pg_analysis.cepstrum.rahmonic_readout`);
- with a planetary set (ring fixed), the gear indicators on planet-separated synchronous averages, window by
  window (:func:`~pg_analysis.condition.window_indicators`; keys ``planet<N>.<name>`` in ``indicators``, the
  windows under ``tsa``), on the carrier angle of the recording's shaft stream, else of the mesh line
  (:func:`~pg_analysis.speed.estimate_mesh_hz`), and the alarm level: against a learnt :class:`~.baseline.Baseline`
  (``|z|`` of each indicator), or absolute thresholds; with neither, a planet's own channel is judged by the
  default thresholds of its FM4 (:data:`DEFAULT_PLANET_THRESHOLDS`), any other channel is ``NO_BASELINE`` (no
  judgement: never OK, never an alarm).

Only a channel that carries a signal is analysed (:func:`signal_channel`): every sample finite and within
:data:`MAX_ABS_SAMPLE`, and a standard deviation of at least :data:`MIN_SIGNAL_STD`; otherwise the error says
why and which channels of the record do carry one. A result that is still undefined for such a signal (a line
the spectrum does not show, a ratio over a zero noise floor) is written as ``null`` in ``analysis.json`` and
listed under ``undefined`` (:func:`finite_document`), never as NaN.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from .baseline import Baseline, threshold_level, z_level
from .condition import WindowIndicators, channel_planets, window_indicators
from .features import indicators
from .kinematics import ParallelPairKinematics, PlanetaryKinematics
from .monitor import ChannelReport, GearboxMonitor
from .readers import AccelRecord
from .signal_check import MAX_ABS_SAMPLE, MIN_SIGNAL_STD, signal_problem
from .speed import carrier_angle_at, estimate_mesh_hz, nominal_carrier_angle, pulse_angle_at

if TYPE_CHECKING:  # the envelope, cepstrum and peak search import scipy.signal (about 1 s): where they are used
    from .envelope import BandChoice

__all__ = ["MAX_ABS_SAMPLE", "MIN_SIGNAL_STD", "NO_BASELINE", "Analysis", "CarrierTrack", "analyse",
           "channel_indicators", "finite_document", "signal_channel", "signal_problem"]

MAX_SEGMENT = 65536
NO_BASELINE = "NO_BASELINE"
#: The level of a planet's own channel (carrier frame, one planet averaged) analysed without a baseline or
#: thresholds: FM4, the kurtosis of the synchronous average's difference signal, is 3 for a healthy gear whose
#: difference signal is Gaussian-like and grows with a localised tooth fault (Stewart 1977; Zakrajsek, Townsend
#: & Decker 1993, NASA TM-105950); WARN at twice that, ERROR above three times. Measured on 2-s records of the
#: paper preset at 800 r/min: healthy 3.0 (tangential) and 3.9 (radial), the 15 % pit 52 and 60. A housing
#: sensor's average (all planets, windowed) has no such level (healthy FM4 7.3): it needs a baseline.
DEFAULT_PLANET_THRESHOLDS = {"fm4": (6.0, 10.0)}
"""The level without a baseline or thresholds: no judgement (neither OK nor an alarm)."""


@dataclass(frozen=True)
class CarrierTrack:
    """A measured carrier angle: ``times`` (s, on the record's time axis) and the wrapped angle (rad) at them, where
    it comes from (e.g. ``"/pg_sim/shafts"``) and how it is used: ``"spline"`` follows it (a least-squares spline,
    :func:`~pg_analysis.speed.carrier_angle_at`); ``"phase"`` takes only its phase, the least-squares offset of a
    rotation at the nominal carrier rate (a constant-speed run whose phase reference must not carry the shaft's
    torsional vibration; the housing sensors' planet windows need the absolute carrier angle); ``"pulses"``
    interpolates a tacho's pulses, ``angle`` then unwrapped (:func:`~pg_analysis.speed.pulse_angle_at`)."""

    times: NDArray[np.float64]
    angle: NDArray[np.float64]
    source: str
    use: Literal["spline", "phase", "pulses"] = "spline"


@dataclass(frozen=True)
class Analysis:
    """Results of :func:`analyse`; :meth:`as_json` gives ``analysis.json``."""

    channel: str
    fs: float
    t: NDArray[np.float64]
    x: NDArray[np.float64]
    freqs: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    envelope_band: tuple[float, float]
    envelope_freqs: NDArray[np.float64]
    envelope_amplitude: NDArray[np.float64]
    indicators: dict[str, float]
    report: ChannelReport | None
    kinematics: PlanetaryKinematics | ParallelPairKinematics | None
    gaps: int
    missing_samples: int
    tsa: WindowIndicators | None = None
    angle_source: str = ""
    alarm: dict[str, Any] | None = None
    envelope_choice: dict[str, Any] | None = None
    cepstrum: dict[str, Any] | None = None

    @property
    def level(self) -> str | None:
        """The alarm level: OK, WARN, ERROR, :data:`NO_BASELINE`; None without a planetary gear set."""
        return None if self.alarm is None else str(self.alarm["level"])

    def baseline(self) -> Baseline | None:
        """This record's windows as a baseline (None without synchronous averages or without a finite indicator)."""
        if self.tsa is None or not self.tsa.values:
            return None
        try:
            return Baseline.learn(self.tsa, source=f"analysis of {self.channel}", channel=self.channel)
        except ValueError:  # every indicator undefined (a step, an impulse): nothing to learn
            return None

    def as_json(self) -> dict[str, Any]:
        """The ``analysis.json`` document (SI units: Hz, s, the stream's amplitude unit)."""
        from .lines import strongest_peaks

        def peaks(freqs: NDArray[np.float64], amplitude: NDArray[np.float64]) -> list[dict[str, float]]:
            return [{"hz": float(f), "amplitude": float(a)} for f, a in strongest_peaks(freqs, amplitude, 10)]

        out: dict[str, Any] = {
            "fs": self.fs, "channel": self.channel, "duration_s": float(self.x.size / self.fs),
            "samples": int(self.x.size), "stream_gaps": self.gaps, "missing_samples": self.missing_samples,
            "spectrum_peaks": peaks(self.freqs, self.amplitude),
            "envelope_band": list(self.envelope_band),
            "envelope_band_choice": dict(self.envelope_choice or {"method": "given"}),
            "envelope_peaks": peaks(self.envelope_freqs, self.envelope_amplitude),
            "indicators": dict(self.indicators),
        }
        if self.kinematics is not None:
            out["kinematics"] = self.kinematics.as_dict()
        if self.report is not None:
            out["lines"] = [m.as_dict() for m in self.report.lines]
        if self.cepstrum is not None:
            out["cepstrum"] = self.cepstrum
        if self.tsa is not None:
            out["tsa"] = {**self.tsa.setup.describe(), "angle_source": self.angle_source,
                          "windows": self.tsa.windows, "incomplete": self.tsa.skipped,
                          "per_window": {f"planet{p}": rows for p, rows in self.tsa.values.items()}}
        if self.alarm is not None:
            out["alarm"] = self.alarm
            out["level"] = self.alarm["level"]
        return finite_document(out)


def analyse(record: AccelRecord, channel: str | None = None, *,
            kinematics: PlanetaryKinematics | ParallelPairKinematics | None = None,
            envelope_band: BandChoice | None = None,
            carrier: CarrierTrack | Literal["kinematics", "tachless"] = "tachless",
            housing_angles_deg: tuple[float, ...] | None = None, baseline: Baseline | None = None,
            thresholds: dict[str, tuple[float, float]] | None = None, z_limits: tuple[float, float] | None = None,
            window_revolutions: int = 1) -> Analysis:
    """Analyse one channel of ``record`` (default: the first).

    Parameters
    ----------
    record : AccelRecord
        The recording.
    channel : str, optional
        Channel name (default the first).
    kinematics : PlanetaryKinematics or ParallelPairKinematics, optional
        The gear set: lines, the fault indicator and, for a planetary set with the ring fixed, the synchronous
        averages.
    envelope_band : (float, float), "psd" or "kurtogram", optional
        Envelope band (Hz), or its rule (:func:`~pg_analysis.envelope.select_band`); default ``"psd"``
        (:func:`~pg_analysis.envelope.choose_band`).
    carrier : CarrierTrack, "kinematics" or "tachless"
        The carrier angle of the synchronous averages: a measured track (followed, its phase only, or a tacho's
        pulses interpolated); the
        nominal speed of ``kinematics`` from angle 0 at the first sample; or (default) the speed of the mesh line
        (tachless, constant over the record, angle 0 at the first sample). Without a measured phase the housing
        sensors' planet windows fall at the wrong carrier angles: pass a track for them.
    housing_angles_deg : tuple of float, optional
        Angles of the housing sensors ``housing1 ...`` (deg): McFadden's windows for those channels.
    baseline : Baseline, optional
        Healthy statistics of this channel: the level is that of the deviations ``z``.
    thresholds : dict of str to (float, float), optional
        Absolute (WARN, ERROR) levels by indicator name (``fm4``, ``planet_fault_ratio``, ...), used without a
        baseline.
    z_limits : (float, float), optional
        ``|z|`` of WARN and ERROR (default :data:`~pg_analysis.baseline.Z_WARN`, ``Z_ERROR``).
    window_revolutions : int
        Carrier revolutions per synchronous-average window.

    Raises
    ------
    ValueError
        For an unknown channel name, a channel without a signal (:func:`signal_channel`), non-finite sample
        times, a record too short for a spectrum (fewer than 256 samples), or a baseline of another channel.
    """
    from .cepstrum import characteristic_periods, rahmonic_readout
    from .envelope import envelope_spectrum, select_band
    from .spectra import amplitude_spectrum

    name = channel if channel is not None else record.names[0]
    x = _checked_channel(record, name)
    if baseline is not None and baseline.channel != name:
        raise ValueError(f"the baseline ({baseline.source}) is of channel {baseline.channel!r}, not {name!r}")
    fs = record.fs
    freqs, amplitude = amplitude_spectrum(x, fs)
    band, band_choice = select_band(x, fs, envelope_band)
    env_freqs, env_amplitude = envelope_spectrum(x, fs, band)
    cepstrum = rahmonic_readout(x, fs, characteristic_periods(kinematics)) if kinematics is not None else None
    gear = _GearIndicators.of(x, record.t, fs, name, kinematics, carrier, housing_angles_deg, window_revolutions,
                              baseline, lines=True)
    alarm = None
    if gear.tsa is not None:
        alarm = _alarm(gear.values, gear.tsa, baseline, thresholds, z_limits)
        if gear.tsa_problem:
            alarm["tsa_problem"] = gear.tsa_problem
    return Analysis(channel=name, fs=fs, t=record.t, x=x, freqs=freqs, amplitude=amplitude,
                    envelope_band=(float(band[0]), float(band[1])), envelope_freqs=env_freqs,
                    envelope_amplitude=env_amplitude, indicators=gear.values, report=gear.report,
                    kinematics=kinematics, gaps=record.gaps, missing_samples=record.gap_samples, tsa=gear.tsa,
                    angle_source=gear.source, alarm=alarm, envelope_choice=band_choice, cepstrum=cepstrum)


def channel_indicators(record: AccelRecord, channel: str, *,
                       kinematics: PlanetaryKinematics | ParallelPairKinematics | None = None,
                       carrier: CarrierTrack | Literal["kinematics", "tachless"] = "tachless",
                       housing_angles_deg: tuple[float, ...] | None = None, window_revolutions: int = 1,
                       keep: Callable[[str], bool] | None = None) -> dict[str, float]:
    """The ``indicators`` of :func:`analyse` (same arguments) without its spectra, envelope and cepstrum: what a
    sweep's manifest keeps, at a fraction of the cost. ``keep``: the names to return (default every one); the raw
    record's ``velocity_rms`` (two FFTs of the record) is computed only when kept.

    Raises
    ------
    ValueError
        As :func:`analyse`.
    """
    x = _checked_channel(record, channel)
    values = _GearIndicators.of(x, record.t, record.fs, channel, kinematics, carrier, housing_angles_deg,
                                window_revolutions, None, lines=False,
                                velocity=keep is None or keep("velocity_rms")).values
    return values if keep is None else {name: value for name, value in values.items() if keep(name)}


def _checked_channel(record: AccelRecord, name: str) -> NDArray[np.float64]:
    """The samples of ``name`` (:func:`signal_channel`), with finite sample times and enough of them."""
    x = signal_channel(record, name)
    if not np.isfinite(record.t).all():
        bad = int(np.argmax(~np.isfinite(record.t)))
        raise ValueError(f"time column: sample {bad} is {record.t[bad]}; every sample time must be finite")
    if x.size < 256:
        raise ValueError(f"channel {name!r} has {x.size} samples; at least 256 are needed")
    return x


@dataclass(frozen=True)
class _GearIndicators:
    """The indicators of one channel (raw record, gear monitor, synchronous averages) and what they came from."""

    values: dict[str, float]
    report: Any
    tsa: WindowIndicators | None
    source: str
    tsa_problem: str

    @classmethod
    def of(cls, x: NDArray[np.float64], t: NDArray[np.float64], fs: float, name: str,
           kinematics: PlanetaryKinematics | ParallelPairKinematics | None,
           carrier: CarrierTrack | Literal["kinematics", "tachless"], housing_angles_deg: tuple[float, ...] | None,
           window_revolutions: int, baseline: Baseline | None, *, lines: bool,
           velocity: bool = True) -> _GearIndicators:
        """The indicators, with the monitor's whole report when ``lines`` (:func:`analyse`: its line measurements
        and its window's time-domain indicators, on which no value here depends; the record's own take their
        names); ``velocity``: with the record's ``velocity_rms``."""
        values = {k: float(v) for k, v in indicators(x, fs, velocity=velocity).items()}
        report = None
        if kinematics is not None:
            nperseg = min(MAX_SEGMENT, 1 << int(np.log2(x.size // 2 if x.size >= 512 else x.size)))
            monitor = GearboxMonitor(fs, 1, kinematics, nperseg=nperseg, average="linear",
                                     averages=max(1, 2 * x.size // nperseg))
            with np.errstate(divide="ignore", invalid="ignore"):  # undefined results are flagged, not warned about
                monitor.update(x[:, None])
                report = monitor.report(0, lines=lines, time_domain=lines)
            values.update({k: v for k, v in report.indicators.items() if k not in values})
        if not (isinstance(kinematics, PlanetaryKinematics) and kinematics.fixed == "ring"):
            return cls(values=values, report=report, tsa=None, source="", tsa_problem="")
        setup = channel_planets(name, kinematics, fs, housing_angles_deg=housing_angles_deg,
                                window_revolutions=window_revolutions)
        source, problem = "", ""
        try:
            theta, source = _carrier_angle(x, t, fs, kinematics, carrier)
            with np.errstate(divide="ignore", invalid="ignore"):  # undefined indicators are left out, not warned
                tsa = window_indicators(x, t, theta, setup, baseline_residual_variance=None
                                        if baseline is None else baseline.residual_variance)
        except ValueError as exc:  # no mesh line, or too short for a window: no synchronous average, said so
            problem = str(exc)
            tsa = WindowIndicators(setup)
        values.update(tsa.medians())
        return cls(values=values, report=report, tsa=tsa, source=source, tsa_problem=problem)


def _carrier_angle(x: NDArray[np.float64], t: NDArray[np.float64], fs: float, kinematics: PlanetaryKinematics,
                   carrier: CarrierTrack | Literal["kinematics", "tachless"]) -> tuple[NDArray[np.float64], str]:
    """The unwrapped carrier angle at ``t`` and its source (see :func:`analyse`)."""
    if carrier == "kinematics":
        return (nominal_carrier_angle(t - t[0], kinematics.carrier_hz),
                f"kinematics: nominal carrier {kinematics.carrier_hz:.6g} Hz")
    if isinstance(carrier, CarrierTrack) and carrier.use == "phase":
        rate = 2.0 * np.pi * kinematics.carrier_hz
        offset = np.angle(np.mean(np.exp(1j * (np.asarray(carrier.angle) - rate * np.asarray(carrier.times)))))
        return (offset + rate * t, f"kinematics: nominal carrier {kinematics.carrier_hz:.6g} Hz, phase from "
                                   f"{carrier.source}")
    if isinstance(carrier, CarrierTrack) and carrier.use == "pulses":
        return pulse_angle_at(t, carrier.times, carrier.angle), carrier.source
    if isinstance(carrier, CarrierTrack):
        return (carrier_angle_at(t, carrier.times, carrier.angle, knot_interval=1.0 / kinematics.carrier_hz),
                carrier.source)
    mesh_hz = estimate_mesh_hz(x, fs, kinematics)
    return (nominal_carrier_angle(t - t[0], mesh_hz / kinematics.ring_teeth),
            f"tachless: mesh line at {mesh_hz:.4f} Hz (nominal {kinematics.mesh_hz:.4f} Hz)")


def _alarm(values: dict[str, float], tsa: WindowIndicators, baseline: Baseline | None,
           thresholds: dict[str, tuple[float, float]] | None, z_limits: tuple[float, float] | None
           ) -> dict[str, Any]:
    """The ``alarm`` document: reference, level, the indicator that set it and, with a baseline, every ``z``."""
    if baseline is not None:
        deviations = baseline.deviations(tsa.medians(), tsa.windows)
        limits = {} if z_limits is None else {"warn": z_limits[0], "error": z_limits[1]}
        level, worst = z_level(deviations, **limits)
        undefined = sorted(set(baseline.stats) - set(deviations))
        if undefined and level == "OK":  # an indicator the baseline knows is undefined here: never OK
            level, worst = "WARN", undefined[0]
        return {"reference": f"baseline: {baseline.source}", "level": level, "worst": worst,
                "deviations": deviations, "undefined_indicators": undefined}
    reference = "absolute thresholds"
    if not thresholds and len(tsa.setup.planets) == 1 and f"planet{tsa.setup.planets[0]}.fm4" in values:
        thresholds = dict(DEFAULT_PLANET_THRESHOLDS)
        reference = "default absolute thresholds (planet channel; give a baseline for a real measurement chain)"
    if thresholds:
        level, worst = threshold_level(values, thresholds)
        return {"reference": reference, "level": level, "worst": worst,
                "thresholds": {k: list(v) for k, v in thresholds.items()}}
    return {"reference": None, "level": NO_BASELINE, "worst": None}


def signal_channel(record: AccelRecord, name: str) -> NDArray[np.float64]:
    """The samples of channel ``name`` of ``record``, checked to carry a signal (:func:`signal_problem`).

    Raises
    ------
    ValueError
        For an unknown channel, or one without a signal; the message says why and names the channels of the
        record that carry a signal.

    Examples
    --------
    >>> from pg_analysis.readers import from_block
    >>> t = np.arange(4) / 100.0
    >>> signal_channel(from_block(np.column_stack([t, np.zeros(4), [1, -1, 1, -1.0]]), names=("x", "y")), "x")
    Traceback (most recent call last):
    ...
    ValueError: channel 'x': no signal: every sample is 0; channels with a signal: y
    """
    x = np.asarray(record.channel(name), dtype=float)
    problem = signal_problem(x)
    if problem is not None:
        usable = [n for n in record.names if n != name and signal_problem(record.channel(n)) is None]
        others = f"channels with a signal: {', '.join(usable)}" if usable else "no channel of this record has one"
        raise ValueError(f"channel {name!r}: {problem}; {others}")
    return x


def finite_document(document: dict[str, Any]) -> dict[str, Any]:
    """``document`` with every non-finite number replaced by None and their places listed, in order, under
    ``"undefined"`` (dotted paths; a list item with a ``name`` is named by it), so the JSON is valid and no NaN
    passes unnoticed.

    >>> finite_document({"a": 1.0, "lines": [{"name": "f_m", "hz": float("nan")}], "b": {"c": float("inf")}})
    {'a': 1.0, 'lines': [{'name': 'f_m', 'hz': None}], 'b': {'c': None}, 'undefined': ['lines.f_m.hz', 'b.c']}
    """
    undefined: list[str] = []

    def clean(value: Any, path: str) -> Any:
        if isinstance(value, dict):
            return {k: clean(v, f"{path}{k}.") for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v, f"{path}{v['name'] if isinstance(v, dict) and 'name' in v else i}.")
                    for i, v in enumerate(value)]
        if isinstance(value, float) and not np.isfinite(value):
            undefined.append(path[:-1])
            return None
        return value

    cleaned = clean(document, "")
    if undefined:
        cleaned["undefined"] = undefined
    return cleaned
