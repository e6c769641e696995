"""The windows of a record analysed together (:func:`pg_analysis.indicators.gear_signals_of`: the FFTs of every
window's average in one call) against the straightforward per-window code they replace: the same numbers, to the
last bit (numpy's pocketfft transforms each row of a batch as it transforms the row alone)."""

from __future__ import annotations

import numpy as np
import pytest

from pg_analysis.condition import (WindowIndicators, _edges, averaged_span, channel_planets, window_indicators,
                                   window_samples)
from pg_analysis.features import _split
from pg_analysis.indicators import GearSignals, gear_signals, gear_signals_of, tsa_indicators
from pg_analysis.kinematics import PlanetaryKinematics
from pg_analysis.speed import nominal_carrier_angle
from pg_analysis.tsa import planet_average

FS = 12800.0


def reference_gear_signals(average: np.ndarray, teeth: int, max_order: float) -> GearSignals:
    """gear_signals of one average as written before the batch (one 1-D FFT after the other)."""
    x = np.asarray(average, dtype=float)
    m = x.size
    if not teeth <= max_order <= m / 2:
        raise ValueError(f"max_order = {max_order:g} must lie between the mesh order {teeth} and the Nyquist order "
                         f"{m / 2:g}")
    spectrum = np.fft.rfft(x)
    spectrum[int(np.floor(max_order)) + 1:] = 0.0
    x = np.fft.irfft(spectrum, m)
    limited = np.fft.rfft(x)
    regular, residual, difference = _split(x, limited, float(m), float(teeth), 1.0)
    harmonics = np.arange(1, int(max_order // teeth) + 1)
    k = int(harmonics[np.argmax(np.abs(spectrum[harmonics * teeth]))])
    band = np.zeros(spectrum.size, dtype=bool)
    band[max(1, k * teeth - teeth // 2):min(spectrum.size, k * teeth + teeth // 2 + 1)] = True
    analytic = np.zeros(m, dtype=complex)
    analytic[:spectrum.size] = np.where(band, 2.0 * spectrum, 0.0)
    envelope = np.abs(np.fft.ifft(analytic))
    return GearSignals(average=x, regular=regular, residual=residual, difference=difference, envelope=envelope,
                       teeth=int(teeth), dominant_harmonic=k, spectrum=limited)


def reference_window_indicators(x: np.ndarray, t: np.ndarray, theta: np.ndarray, setup) -> WindowIndicators:
    """window_indicators as written before the batch: each window's signals and indicators in turn."""
    result = WindowIndicators(setup)
    for planet in setup.planets:
        edges = _edges(theta, 2.0 * np.pi * setup.window_revolutions, setup, planet)
        history: list[GearSignals] = []
        for start, stop in zip(edges[:-1], edges[1:]):
            inside = window_samples(theta, start, stop)
            average = planet_average(x[inside], t[inside], theta[inside], setup.kinematics, setup.samples_per_rev,
                                     sensor_angle=setup.sensor_angle, planet=planet,
                                     span=averaged_span(theta[inside], start, stop))
            if not average.complete:
                result.skipped += 1
                continue
            signals = reference_gear_signals(average.signal, average.teeth, setup.max_order)
            result.values.setdefault(planet, []).append(tsa_indicators(signals, history=history))
            history.append(signals)
            result.residual_variance.setdefault(planet, []).append(float(np.var(signals.residual)))
    return result


def assert_same_signals(fast: GearSignals, expected: GearSignals) -> None:
    for name in ("average", "regular", "residual", "difference", "envelope", "spectrum"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(expected, name), err_msg=name)
    assert (fast.teeth, fast.dominant_harmonic) == (expected.teeth, expected.dominant_harmonic)


@pytest.mark.parametrize("m", [960, 1167, 1516, 2057])   # the paper set at 1500, 1234, 950 and 700 r/min
def test_batched_signals_equal_one_average_at_a_time(m: int) -> None:
    rng = np.random.default_rng(m)
    phi = 2 * np.pi * np.arange(m) / m
    rows = []
    for k in range(7):   # the dominant mesh harmonic differs from row to row: each row's own envelope band
        harmonic = 1 + k % 4
        rows.append(np.cos(27 * harmonic * phi) + 0.3 * np.cos(27 * phi + 0.2 * k) + 0.05 * rng.normal(size=m))
    averages = np.array(rows)
    max_order = min(m / 2, 0.39 * m)
    batch = gear_signals_of(averages, 27, max_order)
    assert len({s.dominant_harmonic for s in batch}) == 4
    for row, fast in zip(averages, batch):
        assert_same_signals(fast, reference_gear_signals(row, 27, max_order))
        assert_same_signals(gear_signals(row, 27, max_order), reference_gear_signals(row, 27, max_order))


def test_batched_signals_refuse_a_band_below_the_mesh_order() -> None:
    with pytest.raises(ValueError, match="max_order = 20 must lie between the mesh order 27"):
        gear_signals_of(np.zeros((2, 960)), 27, 20.0)


@pytest.fixture(scope="module", params=[700.0, 950.0, 1234.0])
def record(request):
    """1.5 s of a planet signal: mesh harmonics, a pit pulse once per relative planet revolution, noise, and a
    slowly varying carrier speed."""
    kinematics = PlanetaryKinematics(18, 27, 72, 3, request.param)
    t = np.arange(int(1.5 * FS)) / FS
    theta = nominal_carrier_angle(t, kinematics.carrier_hz) + 0.04 * np.sin(2 * np.pi * 1.3 * t)
    phi = theta * kinematics.ring_teeth / kinematics.planet_teeth
    rng = np.random.default_rng(int(request.param))
    x = (np.cos(27 * phi) + 0.4 * np.cos(54 * phi + 0.3) + 2.0 * np.exp(-((np.mod(phi, 2 * np.pi) - 1.0) / 0.02) ** 2)
         + 0.1 * rng.normal(size=t.size))
    return kinematics, x, t, theta


@pytest.mark.parametrize("channel", ["planet1_radial", "housing1", "accel"])
def test_window_indicators_equal_the_per_window_code(record, channel: str) -> None:
    kinematics, x, t, theta = record
    setup = channel_planets(channel, kinematics, FS, housing_angles_deg=(30.0,))
    fast = window_indicators(x, t, theta, setup)
    expected = reference_window_indicators(x, t, theta, setup)
    assert fast.windows > 0 and sorted(fast.values) == sorted(expected.values)
    assert fast.skipped == expected.skipped
    np.testing.assert_equal(fast.values, expected.values)            # NaN == NaN, otherwise bit for bit
    np.testing.assert_equal(fast.residual_variance, expected.residual_variance)
    assert fast.medians() == expected.medians()
