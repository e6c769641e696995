"""The TSA's fast paths against straightforward references: the same numbers, to the last bit.

:func:`pg_analysis.tsa._spline_at` replaces :class:`scipy.interpolate.CubicSpline` in the angular resampling,
:func:`pg_analysis.tsa._upsampling_taps` the FIR design inside :func:`scipy.signal.resample_poly`, and
:func:`pg_analysis.indicators.tsa_indicators` takes the average's spectrum, line masks and moments once instead of
once per indicator. The references below are the plain formulations (scipy's own spline and filter design, one
public indicator function per value), which the fast code must reproduce exactly (it does the same arithmetic).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal
from scipy.interpolate import CubicSpline

from pg_analysis.condition import channel_planets, window_indicators
from pg_analysis.features import fm0, kurtosis, m6a, m8a, na4, regular_and_difference, rms
from pg_analysis.indicators import gear_signals, nb4, sideband_level_factor, tsa_indicators
from pg_analysis.kinematics import PlanetaryKinematics
from pg_analysis.speed import nominal_carrier_angle
from pg_analysis.tsa import OVERSAMPLING, _spline_at, planet_average

FS = 12800.0
KIN = PlanetaryKinematics(18, 27, 72, 3, 950.0)  # samples per relative revolution 1516 = 4 x 379 (no power of 2)


def reference_resample(x: np.ndarray, t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The angular resampling as first written: scipy's default resample_poly filter, then scipy's CubicSpline."""
    pad = min(32, x.size - 1)
    fine = signal.resample_poly(np.pad(x, pad, mode="reflect"), OVERSAMPLING, 1)
    step = (t[-1] - t[0]) / (t.size - 1) / OVERSAMPLING
    return CubicSpline(t[0] + step * (np.arange(fine.size) - pad * OVERSAMPLING), fine)(times)


@pytest.mark.parametrize("seed", range(6))
def test_spline_equals_scipy_cubic_spline(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 4000))
    knots = np.cumsum(rng.uniform(0.05, 2.0, n)) + rng.normal(0.0, 100.0)
    if seed % 2:  # uniform knots, as the oversampled record's
        knots = knots[0] + 0.37 * np.arange(n)
    y = rng.normal(size=n)
    at = np.sort(rng.uniform(knots[0] - 2.0, knots[-1] + 2.0, int(rng.integers(1, 6000))))  # some extrapolated
    at = np.concatenate([at, knots[:3], knots[-2:]])  # exactly on knots, the last one included
    np.testing.assert_array_equal(_spline_at(knots, y, at), CubicSpline(knots, y)(at))


def test_spline_of_few_knots_is_scipys() -> None:
    knots, y = np.array([0.0, 1.0, 3.0]), np.array([1.0, -1.0, 2.0])
    at = np.linspace(-1.0, 4.0, 11)
    np.testing.assert_array_equal(_spline_at(knots, y, at), CubicSpline(knots, y)(at))


@pytest.fixture(scope="module")
def record() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """1.1 s of a planet signal with noise, a pit pulse and a slowly varying carrier speed (non-uniform angles)."""
    t = np.arange(int(1.1 * FS)) / FS
    theta = nominal_carrier_angle(t, KIN.carrier_hz) + 0.05 * np.sin(2 * np.pi * 1.3 * t)
    phi = theta * KIN.ring_teeth / KIN.planet_teeth
    rng = np.random.default_rng(7)
    pulse = np.exp(-0.5 * (np.angle(np.exp(1j * (phi - 1.0))) / 0.02) ** 2)
    x = np.cos(27 * phi) + 0.3 * np.cos(54 * phi + 0.2) + 0.4 * pulse + rng.normal(0.0, 0.1, t.size)
    return x, t, theta


@pytest.mark.parametrize("sensor_angle", [None, 0.4])
def test_planet_average_equals_the_reference_resampling(record, sensor_angle) -> None:
    x, t, theta = record
    m = channel_planets("housing1", KIN, FS).samples_per_rev
    average = planet_average(x, t, theta, KIN, m, sensor_angle=sensor_angle, planet=2)
    # the reference: the same grid and weights, the resampling of reference_resample
    phi = theta * KIN.ring_teeth / KIN.planet_teeth
    if sensor_angle is None:
        first = int(np.ceil(phi[0] / (2 * np.pi))) * m
        count = (int(np.floor(phi[-1] / (2 * np.pi))) - first // m) * m
    else:
        first = int(np.ceil(phi[0] / (2 * np.pi) * m))
        count = int(np.floor(phi[-1] / (2 * np.pi) * m)) - first + 1
    index = first + np.arange(count)
    grid = 2 * np.pi * index / m
    values = reference_resample(x, t, CubicSpline(phi, t)(grid))
    if sensor_angle is None:
        weights = np.ones_like(values)
    else:
        distance = np.angle(np.exp(1j * (grid * KIN.planet_teeth / KIN.ring_teeth + 2 * np.pi / 3 - sensor_angle)))
        weights = np.where(np.abs(distance) < 2 * np.pi / 3, 0.5 * (1 + np.cos(2 * np.pi * distance / (4 * np.pi / 3))),
                           0.0)
    coverage = np.bincount(index % m, weights, minlength=m)
    expected = np.bincount(index % m, weights * values, m) / coverage
    assert average.complete
    np.testing.assert_array_equal(average.coverage, coverage)
    np.testing.assert_array_equal(average.signal, expected)


def reference_indicators(records: list[np.ndarray], teeth: int, max_order: float) -> dict[str, float]:
    """The indicators of the last of ``records`` (one revolution each) from the public functions, one per value."""
    m = records[-1].size

    def split(x: np.ndarray) -> tuple[np.ndarray, ...]:
        spectrum = np.fft.rfft(x)
        spectrum[int(np.floor(max_order)) + 1:] = 0.0
        limited = np.fft.irfft(spectrum, m)
        harmonics = np.arange(1, int(max_order // teeth) + 1)
        k = int(harmonics[np.argmax(np.abs(spectrum[harmonics * teeth]))])
        band = np.zeros(spectrum.size, dtype=bool)
        band[max(1, k * teeth - teeth // 2):min(spectrum.size, k * teeth + teeth // 2 + 1)] = True
        analytic = np.zeros(m, dtype=complex)
        analytic[:spectrum.size] = np.where(band, 2.0 * spectrum, 0.0)
        return (limited, *regular_and_difference(limited, float(m), float(teeth), 1.0),
                np.abs(np.fft.ifft(analytic)), k)

    parts = [split(x) for x in records]
    average, regular, residual, difference, _, k = parts[-1]
    return {"fm0": float(fm0(average, float(m), float(teeth), int((m // 2) // teeth))),
            "fm4": float(kurtosis(difference)), "m6a": float(m6a(difference)), "m8a": float(m8a(difference)),
            "energy_ratio": float(rms(difference) / rms(regular)),
            "na4": float(na4([p[2] for p in parts])[-1]), "nb4": float(nb4([p[4] for p in parts])[-1]),
            "sideband_level_factor": sideband_level_factor(average, teeth, k), "dominant_mesh_harmonic": float(k)}


def test_tsa_indicators_equal_the_reference(record) -> None:
    x, t, theta = record
    setup = channel_planets("planet1_radial", KIN, FS)
    averages = [planet_average(x[i:i + 7000], t[i:i + 7000], theta[i:i + 7000], KIN, setup.samples_per_rev).signal
                for i in (0, 3000, 6000)]
    history = []
    for count, average in enumerate(averages, start=1):
        signals = gear_signals(average, 27, setup.max_order)
        fast = tsa_indicators(signals, history=history)
        history.append(signals)
        expected = reference_indicators(averages[:count], 27, setup.max_order)
        assert fast.keys() == expected.keys()
        for name, value in expected.items():  # NA4 and NB4 by their own formulas: to rounding
            assert fast[name] == (pytest.approx(value, rel=1e-13) if name in ("na4", "nb4") else value), name


def test_window_indicators_with_the_masks_of_other_arguments_in_between(record) -> None:
    """The cached line masks belong to their arguments: a window analysis gives the same values before and after
    other splits, and the masks cannot be written to."""
    x, t, theta = record
    setup = channel_planets("housing1", KIN, FS, housing_angles_deg=[30.0])
    before = window_indicators(x, t, theta, setup).values
    other = regular_and_difference(np.cos(np.arange(64.0)), 64.0, 8.0, shaft_hz=1.0, bandwidth_hz=1.0)
    assert np.isfinite(other[0]).all()
    assert window_indicators(x, t, theta, setup).values == before
    from pg_analysis.features import _removed_bins

    residual, difference = _removed_bins(setup.samples_per_rev, float(setup.samples_per_rev), 27.0, 1.0, 1, None, 2)
    assert difference is not None and not residual.flags.writeable and not difference.flags.writeable


def test_measure_lines_equals_find_line_per_line() -> None:
    """measure_lines checks the spectrum and finds its local maxima once for all lines: the same measurements as
    find_line line by line (a band with a peak, one without, one at the edge)."""
    from pg_analysis.lines import find_line, measure_lines
    from pg_analysis.spectra import amplitude_spectrum

    t = np.arange(4096) / FS
    rng = np.random.default_rng(2)
    f, a = amplitude_spectrum(np.cos(2 * np.pi * 510.3 * t) + 0.2 * np.cos(2 * np.pi * 1210.0 * t)
                              + rng.normal(0.0, 0.01, t.size), FS)
    lines = {"mesh": 510.0, "second": 1212.0, "low": 3.0, "top": 6390.0}
    expected = [find_line(f, a, hz, tolerance_hz=5.0, name=name, amplitude_correction=True)
                for name, hz in lines.items()]
    assert measure_lines(f, a, lines, tolerance_hz=5.0, amplitude_correction=True) == expected
