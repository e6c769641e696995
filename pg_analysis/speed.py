"""Carrier angle tracks for the synchronous averages of :mod:`pg_analysis.tsa`: from a measured angle (the
shaft stream of a recording, a tacho), from the nominal kinematics, or tachless from the vibration.

A tacho channel (:class:`Tacho`) gives one pulse, or ``N``, per revolution of a shaft. Its pulse times are the
rising crossings of a trigger level, linearly interpolated between the two samples around it, counted by a
Schmitt trigger: a pulse counts once the signal has risen to the level plus the hysteresis after having fallen
to the level minus it, so noise on a slow edge or on the pulse's top does not count twice. The shaft angle
is ``2 pi k / N`` at pulse ``k`` and, between pulses, a cubic spline through them (not-a-knot, which reproduces a
constant acceleration exactly, :func:`pulse_angle_at`), the tacho-based angle of computed order tracking
(Fyfe & Munck [2]_).

The tachless estimate reads the mesh frequency from the vibration's amplitude spectrum: the strongest mesh
harmonic near its nominal frequency, Gaussian-interpolated (:func:`pg_analysis.lines.find_line`, Gasior &
Gonzalez [1]_), divided by its order. For a constant speed it is exact to a small fraction of a bin.

References
----------
.. [1] M. Gasior, J. L. Gonzalez, "Improving FFT frequency measurement resolution by parabolic and Gaussian
   spectrum interpolation", AIP Conf. Proc. 732:276-285, 2004. https://doi.org/10.1063/1.1831158
.. [2] K. R. Fyfe, E. D. S. Munck, "Analysis of computed order tracking", Mech. Syst. Signal Process.
   11(2):187-205, 1997. https://doi.org/10.1006/mssp.1996.0056
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kinematics import PlanetaryKinematics
from .lines import find_line
from .spectra import amplitude_spectrum

__all__ = ["TACHO_HYSTERESIS", "TACHO_SHAFTS", "Tacho", "carrier_angle_at", "estimate_mesh_hz",
           "nominal_carrier_angle", "pulse_angle_at"]

TWO_PI = 2.0 * np.pi
TACHO_SHAFTS = ("carrier", "sun")
"""The shafts a tacho may be on (:class:`Tacho`)."""
TACHO_HYSTERESIS = 0.2
"""Default hysteresis of a tacho's trigger, times the signal's span (its 0.5 to 99.5 percentiles): thresholds at
30 % and 70 % of the pulse height."""
_SPAN_PERCENTILES = (0.5, 99.5)  # a pulse of 1 % duty cycle still reaches the upper one


@dataclass(frozen=True)
class Tacho:
    """A tacho channel: ``pulses_per_rev`` pulses per revolution of ``shaft``, counted by a Schmitt trigger at
    ``level`` with ``hysteresis`` (units of the channel; default the middle of the span and
    :data:`TACHO_HYSTERESIS` of it).

    Raises
    ------
    ValueError
        For pulses per revolution that are not an integer >= 1, an unknown shaft, a negative or non-finite
        hysteresis or a non-finite level.

    >>> Tacho("keyphasor", pulses_per_rev=0)
    Traceback (most recent call last):
    ...
    ValueError: tacho 'keyphasor': pulses_per_rev = 0 must be an integer >= 1
    """

    channel: str
    pulses_per_rev: int = 1
    shaft: Literal["carrier", "sun"] = "carrier"
    level: float | None = None
    hysteresis: float | None = None

    def __post_init__(self) -> None:
        name = f"tacho {self.channel!r}"
        if isinstance(self.pulses_per_rev, bool) or not isinstance(self.pulses_per_rev, int) \
                or self.pulses_per_rev < 1:
            raise ValueError(f"{name}: pulses_per_rev = {self.pulses_per_rev!r} must be an integer >= 1")
        if self.shaft not in TACHO_SHAFTS:
            raise ValueError(f"{name}: shaft = {self.shaft!r} must be one of {', '.join(TACHO_SHAFTS)}")
        if self.level is not None and not math.isfinite(self.level):
            raise ValueError(f"{name}: level = {self.level!r} must be finite")
        if self.hysteresis is not None and not (math.isfinite(self.hysteresis) and self.hysteresis >= 0.0):
            raise ValueError(f"{name}: hysteresis = {self.hysteresis!r} must be finite and >= 0")

    def as_dict(self) -> dict[str, Any]:
        """The fields, JSON-ready (:meth:`from_dict` reads them back)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> Tacho:
        """A tacho from :meth:`as_dict` (other keys ignored)."""
        return cls(**{key: values[key] for key in ("channel", "pulses_per_rev", "shaft", "level", "hysteresis")
                      if key in values})

    def pulse_times(self, x: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
        """Times (s) of the pulses of the tacho signal ``x`` sampled at ``t`` (module docstring): the rising
        crossings of the level, interpolated, of every pulse the trigger counts. A record that starts on a pulse
        does not count it (its edge is not in the record).

        Raises
        ------
        ValueError
            For a constant signal or fewer than two pulses.

        >>> t = np.arange(1000) / 1000.0
        >>> Tacho("k", level=0.0).pulse_times(np.sin(2 * np.pi * 4.0 * t - 0.5), t).round(6).tolist()
        [0.019894, 0.269894, 0.519894, 0.769894]
        """
        x, t = np.asarray(x, dtype=float), np.asarray(t, dtype=float)
        low, high = np.percentile(x, _SPAN_PERCENTILES) if x.size else (0.0, 0.0)
        if not high > low:
            raise ValueError(f"tacho {self.channel!r}: no pulses: the signal is constant")
        level = 0.5 * (low + high) if self.level is None else self.level
        hysteresis = TACHO_HYSTERESIS * (high - low) if self.hysteresis is None else self.hysteresis
        state = np.full(x.size, np.nan)  # 1 above level + hysteresis, 0 below level - hysteresis, else held
        state[x >= level + hysteresis] = 1.0
        state[x <= level - hysteresis] = 0.0
        defined = np.flatnonzero(~np.isnan(state))
        held = state[defined]
        rises = defined[1:][(held[1:] == 1.0) & (held[:-1] == 0.0)]  # first sample high after a low one
        crossings = np.flatnonzero((x[:-1] < level) & (x[1:] >= level))
        if rises.size < 2:
            raise ValueError(f"tacho {self.channel!r}: {rises.size} pulses at level {level:.6g} with hysteresis "
                             f"{hysteresis:.6g} (signal from {low:.6g} to {high:.6g}); at least 2 are needed")
        j = crossings[np.searchsorted(crossings, rises - 1, side="right") - 1]  # the last crossing before each
        return t[j] + (level - x[j]) / (x[j + 1] - x[j]) * (t[j + 1] - t[j])

    def angle_at_pulses(self, count: int) -> NDArray[np.float64]:
        """Angle (rad) of the shaft at the first ``count`` pulses, 0 at the first: ``2 pi k / pulses_per_rev``."""
        return TWO_PI * np.arange(count) / self.pulses_per_rev


def pulse_angle_at(t: ArrayLike, times: ArrayLike, angle: ArrayLike) -> NDArray[np.float64]:
    """The angle (rad) at the times ``t`` (s) from its unwrapped values ``angle`` at the pulse times ``times``: a
    not-a-knot cubic spline through them (:class:`scipy.interpolate.CubicSpline`), which is exact for a constant
    angular acceleration; before the first pulse and after the last the end polynomials extrapolate.

    Raises
    ------
    ValueError
        For fewer than 2 pulses, non-increasing pulse times, or an angle that does not increase over ``t``.

    >>> times = np.sqrt(np.arange(1, 9.0))  # a revolution per pulse, angle = 2 pi t^2
    >>> round(float(pulse_angle_at([0.5], times, TWO_PI * np.arange(8.0))[0] / TWO_PI + 1), 9)  # t^2 at 0.5 s
    0.25
    """
    times, angle = np.asarray(times, dtype=float), np.asarray(angle, dtype=float)
    if times.size < 2 or np.any(np.diff(times) <= 0.0):
        raise ValueError(f"pulse angle track: {times.size} pulses; at least 2 with increasing times are needed")
    from scipy.interpolate import CubicSpline   # here: scipy.interpolate takes about 1 s to import

    result = CubicSpline(times, angle)(np.asarray(t, dtype=float))
    if np.any(np.diff(result) <= 0.0):
        raise ValueError("pulse angle track: the shaft angle interpolated between the pulses does not increase "
                         "over the record (pulses missing or spurious: check the level and the hysteresis)")
    return result


def nominal_carrier_angle(t: ArrayLike, carrier_hz: float) -> NDArray[np.float64]:
    """Carrier angle (rad) of a constant carrier rate ``carrier_hz`` (Hz), 0 at ``t = 0`` (s).

    >>> nominal_carrier_angle([0.0, 0.375], 8.0 / 3.0).round(12).tolist()
    [0.0, 6.28318530718]
    """
    return TWO_PI * carrier_hz * np.asarray(t, dtype=float)


def carrier_angle_at(t: ArrayLike, times: ArrayLike, wrapped_angle: ArrayLike, *, knot_interval: float
                     ) -> NDArray[np.float64]:
    """The unwrapped carrier angle (rad) at the sample times ``t`` (s) from a sparser wrapped-angle track (a shaft
    stream of one JointState per batch, a tacho), smoothed.

    The track is unwrapped (:func:`numpy.unwrap`: less than half a revolution between track points) and fitted by a
    least-squares cubic spline (:func:`scipy.interpolate.make_lsq_spline`) with interior knots every
    ``knot_interval`` seconds. A synchronous average needs a phase reference far smoother than the shaft's own
    vibration: a mesh harmonic ``k`` turns a carrier angle error ``e`` into a phase error ``k Zr e``, and the
    residual of a healthy gear is about 1e-3 of the mesh lines, so the angle must be right to 1e-5 rad. The
    measured angle holds the torsional vibration at the mesh frequency and above, which a track of one point per
    batch aliases to low frequencies; a spline through every point follows that alias, the least-squares fit with
    knots a carrier revolution apart averages it out, and still follows speed changes slower than a revolution.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times (s) at which the angle is wanted, within the track's span.
    times : array_like, shape (K,)
        Track times (s), increasing.
    wrapped_angle : array_like, shape (K,)
        Carrier angle at ``times`` (rad), wrapped.
    knot_interval : float
        Spacing of the spline's interior knots (s); e.g. one carrier revolution.

    Raises
    ------
    ValueError
        With fewer than 8 track points, non-increasing track times, or a track that does not advance.

    >>> t = np.arange(0.0, 1.0, 1e-3)
    >>> track = np.arange(0.0, 1.05, 0.02)
    >>> bool(np.allclose(carrier_angle_at(t, track, np.mod(3.0 * track + track**2, TWO_PI), knot_interval=0.25),
    ...                  3.0 * t + t**2))
    True
    """
    times = np.asarray(times, dtype=float)
    angle = np.unwrap(np.asarray(wrapped_angle, dtype=float))
    if times.size < 8 or np.any(np.diff(times) <= 0.0):
        raise ValueError(f"carrier angle track: {times.size} points; at least 8 with increasing times are needed")
    if not angle[-1] > angle[0]:
        raise ValueError("carrier angle track: the carrier does not turn forward over the record")
    span = times[-1] - times[0]
    inner = times[0] + span * np.arange(1, int(span / knot_interval)) / max(int(span / knot_interval), 1)
    knots = np.concatenate([[times[0]] * 4, inner, [times[-1]] * 4])
    from scipy.interpolate import make_lsq_spline   # here: scipy.interpolate takes about 1 s to import

    return make_lsq_spline(times, angle, knots, k=3)(np.asarray(t, dtype=float))


def estimate_mesh_hz(x: ArrayLike, fs: float, kinematics: PlanetaryKinematics, *, search: float = 0.05) -> float:
    """Tachless speed estimate: the mesh frequency (Hz) read from the vibration.

    The amplitude spectrum (Hann window, whole record) is searched within ``+- search`` (relative, at most
    ``0.4 f_m``, so never on the neighbouring harmonic) of each mesh harmonic ``k f_m`` of ``kinematics`` (the
    nominal set, its speed a first guess) below ``0.45 fs``; the strongest peak, Gaussian-interpolated (:func:`pg_analysis.lines.find_line`), divided by ``k`` is returned.
    The carrier rate follows as ``f_m / Zr`` (ring fixed). Exact to a fraction of a bin ``fs / N`` for a
    constant speed; a speed that varies within the record needs a shaft stream or a tacho.

    Raises
    ------
    ValueError
        When no mesh harmonic is found in the search bands.

    >>> from pg_analysis.kinematics import PlanetaryKinematics
    >>> k = PlanetaryKinematics(18, 27, 72, 3, 800.0)  # nominal f_m 192 Hz
    >>> t = np.arange(25600) / 12800.0
    >>> round(estimate_mesh_hz(np.sin(2 * np.pi * 3 * 195.0 * t), 12800.0, k), 2)  # 3rd harmonic at 585 Hz
    195.0
    """
    x = np.asarray(x, dtype=float)
    freqs, amplitude = amplitude_spectrum(x - x.mean(), fs)
    best = (0.0, math.nan)
    for k in range(1, int(0.45 * fs / kinematics.mesh_hz) + 1):
        centre = k * kinematics.mesh_hz
        line = find_line(freqs, amplitude, centre, tolerance_hz=min(search * centre, 0.4 * kinematics.mesh_hz))
        if math.isfinite(line.amplitude) and line.amplitude > best[0] and math.isfinite(line.detected_hz):
            best = (line.amplitude, line.detected_hz / k)
    if not math.isfinite(best[1]):
        raise ValueError(f"no mesh harmonic found within {search:.0%} of k * {kinematics.mesh_hz:g} Hz")
    return float(best[1])
