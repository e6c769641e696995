"""The virtual sensor's front end: the analog prefilter integrated with the model, the internal points and the
band-limited resampler (the digital decimation filter), judged as a vibration DAQ is (alias rejection, pass-band flatness, delay).

References are independent of the code under test: the filter response is the DTFT of its taps (and scipy's
``freqz`` of them), the prefilter's phase comes from scipy's analog Butterworth design, and the alias check
reads a simulated healthy run, whose true lines are known from the kinematics alone.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from pg_sim_ros.config import resolve_config
from pg_sim_ros.simulation.resampler import PASS_EDGE, STOP_EDGE, ResamplingKernel, resample
from pg_sim_ros.simulation.sensors import group_delay
from pg_sim_ros.simulation.solver import Simulator

FS = 12800.0


@pytest.mark.parametrize(("ratio", "attenuation"), [(2.0, 100.0), (4.0, 120.0), (8.0, 120.0), (4.0, 150.0),
                                                 (3.37, 120.0)])
def test_resampling_kernel_meets_its_band_edges(ratio: float, attenuation: float) -> None:
    """As an FIR decimator of points at ``ratio`` per sample (any ratio: the points need not be commensurate
    with the samples), judged by scipy's ``freqz`` of its taps."""
    kernel = ResamplingKernel.design(FS, attenuation_db=attenuation, ratio=ratio)
    weights, j = kernel.taps(ratio, offset=0.3)
    assert weights.sum() == pytest.approx(1.0, abs=2 * 10 ** (-attenuation / 20))
    freq = np.linspace(0.0, ratio * FS / 2, 40001)
    _, h = signal.freqz(weights, worN=freq, fs=ratio * FS)
    passband, stopband = np.abs(h[freq <= PASS_EDGE * FS]), np.abs(h[freq >= STOP_EDGE * FS])
    ripple = 10 ** (-attenuation / 20) * 2  # a Kaiser design's pass-band ripple is its stop-band level
    assert np.all(np.abs(passband - 1.0) <= ripple)
    assert 20 * np.log10(stopband.max()) <= -attenuation + 0.5   # 0.5 dB: freqz's grid against the design's


def test_kaiser_window_and_its_slope_agree_with_scipy_bessel_functions() -> None:
    """The kernel's window ``I0(x) / I0(beta)`` and its exact slope (through ``I1(x) / x``, the module's own
    series) against scipy.special's Bessel functions and against a central difference of the kernel."""
    from scipy import special

    from pg_sim_ros.simulation.resampler import _i1_over_x, _kaiser_sinc

    x = np.linspace(0.0, 50.0, 5001)
    reference = np.where(x > 0.0, special.i1(x) / np.where(x > 0.0, x, 1.0), 0.5)
    np.testing.assert_allclose(_i1_over_x(x), reference, rtol=1e-14, atol=0.0)
    half, beta = 6.5, 12.3
    u = np.linspace(-half + 1e-3, half - 1e-3, 1201)
    value, slope = _kaiser_sinc(u, half, beta)
    argument = beta * np.sqrt(1.0 - (u / half) ** 2)
    np.testing.assert_allclose(value, np.sinc(u) * special.i0(argument) / special.i0(beta), rtol=1e-13, atol=1e-16)
    step = 1e-6
    central = (_kaiser_sinc(u + step, half, beta)[0] - _kaiser_sinc(u - step, half, beta)[0]) / (2 * step)
    np.testing.assert_allclose(slope, central, rtol=0.0, atol=1e-8)


def test_farrow_weights_agree_with_the_kernel() -> None:
    """The polynomial weights of uniform points (the resampler's fast path) against the kernel itself."""
    kernel = ResamplingKernel.design(FS)
    for spacing in (0.25, 1 / 3.37, 0.2):
        coefficients = kernel.polynomial(spacing)
        for mu in (0.0, 0.123, 0.5, 0.999):
            n = np.arange(coefficients.shape[1])
            u = kernel.half - (mu + n) * spacing
            reach = np.abs(u) <= kernel.half   # the taps of the points in reach (the resampler uses no other)
            np.testing.assert_allclose(np.polyval(coefficients, 2 * mu - 1)[reach], kernel.value(u[reach]) * spacing,
                                       atol=1e-8 * spacing)


def test_the_stop_band_check_equals_the_direct_response() -> None:
    """The design's stop-band check sums the response on its dense grid by blocks (one phase turn per block):
    equal to the direct sum of :meth:`ResamplingKernel.response` at the same frequencies, to rounding."""
    kernel = ResamplingKernel.design(FS)
    for ratio in (2.0, 4.32, 8.0):
        grid = np.linspace(STOP_EDGE * FS, 0.5 * ratio * FS, 1000)
        blocked = kernel._uniform_response(grid[0], grid[1] - grid[0], grid.size, ratio)
        direct = kernel.response(grid, ratio)
        assert np.abs(blocked - direct).max() < 1e-13, ratio


def test_resampler_takes_back_the_prefilter_delay() -> None:
    """A sinusoid through the analog prefilter and the resampling kernel comes out in phase with the input (to
    the prefilter's group-delay variation), and with the prefilter's gain."""
    order, cutoff = 10, 0.8 * FS
    num, den = signal.butter(order, 2 * math.pi * cutoff, analog=True)
    kernel = ResamplingKernel.design(FS, delay=group_delay(order, cutoff))
    for hz in (50.0, 640.0, 0.4 * FS):
        _, prefilter = signal.freqs(num, den, worN=[2 * math.pi * hz])
        total = prefilter[0] * kernel.response(np.array([hz]))[0]
        assert abs(abs(total) - 1.0) < 1e-4
        assert abs(np.angle(total)) < (1e-3 if hz < 700 else 0.11)   # residual: 10 us of delay at 0.4 fs


def test_resampling_across_a_change_of_spacing() -> None:
    """Where the points change their spacing (a new speed on the rotation grid, a bridging point) the
    resampler's weights are the centred spacings (second order): an in-band sinusoid comes out to 1e-5 a kernel
    length away from the change and to 5e-3 next to it, whatever path (Farrow or table) each output takes."""
    kernel = ResamplingKernel.design(FS)
    cases = {"step": np.concatenate([np.full(400, 0.25), np.full(400, 0.3)]),
             "bridge": np.concatenate([np.full(400, 0.25), [0.11], np.full(400, 0.25)])}
    for name, spacing in cases.items():
        times = np.concatenate([[0.0], np.cumsum(spacing)[:-1]]) - 40.0
        change = times[400]
        weights = np.concatenate([spacing[:1], 0.5 * (spacing[1:] + spacing[:-1])])
        out_times = np.arange(-20.0, 120.0)
        for hz in (0.05 * FS, 0.39 * FS):
            values = np.cos(2 * math.pi * hz * times / FS)[:, None]
            out = np.empty((out_times.size, 1))
            resample(times, weights, values, out_times, (kernel.table, kernel.half, kernel.density),
                     (kernel.polynomial(0.25), 0.25), out)
            error = np.abs(out[:, 0] - np.cos(2 * math.pi * hz * out_times / FS))
            far = np.abs(out_times - change) > kernel.half
            assert error[far].max() < 1e-5 and error.max() < 5e-3, (name, hz, error[far].max(), error.max())


def test_resampling_equals_the_kernel_sum_for_any_channel_count() -> None:
    """The compiled resampler (Farrow weights on uniform points, the tabulated kernel elsewhere, the dot products
    three channels at a time) equals the convolution sum with the exact kernel, for 1 to 7 channels, on uniform
    points and on points whose spacing changes."""
    kernel = ResamplingKernel.design(FS)
    rng = np.random.default_rng(7)
    grids = {"uniform": np.full(900, 0.23), "changing": np.concatenate([np.full(450, 0.23), np.full(450, 0.31)])}
    for name, spacing in grids.items():
        times = np.concatenate([[0.0], np.cumsum(spacing)[:-1]]) - 30.0
        weights = np.concatenate([spacing[:1], 0.5 * (spacing[1:] + spacing[:-1])])
        out_times = np.arange(-8.0, 170.0) + 0.37
        for channels in range(1, 8):
            values = rng.standard_normal((times.size, channels))
            out = np.empty((out_times.size, channels))
            resample(times, weights, values, out_times, (kernel.table, kernel.half, kernel.density),
                     (kernel.polynomial(0.23), 0.23), out)
            u = out_times[:, None] - times[None, :]
            exact = np.where(np.abs(u) <= kernel.half, kernel.value(np.clip(u, -kernel.half, kernel.half)), 0.0)
            expected = (exact * weights) @ values
            np.testing.assert_allclose(out, expected, rtol=0, atol=1e-7, err_msg=f"{name}, {channels} channels")


def _spectrum(overrides: dict[str, object]) -> tuple[Simulator, np.ndarray, np.ndarray]:
    """Amplitude spectrum of 1.125 s (three carrier revolutions, 216 mesh periods: every line on a bin) of a
    healthy run at 800 r/min after 1 s of settling."""
    sim = Simulator(resolve_config("paper-healthy", overrides={"sensors.path_window_deg": 360.0, **overrides}))
    sim.advance(round(1.0 * FS))
    n = round(1.125 * FS)
    x = sim.advance(n).acceleration
    return sim, np.fft.rfftfreq(n, 1 / FS), np.abs(np.fft.rfft(x, axis=0)) * 2 / n


def _worst_between_lines(sim: Simulator, freq: np.ndarray, amplitude: np.ndarray) -> list[float]:
    """Per channel, the largest bin in the usable band (to 0.4 fs) off the gear set's own lines, relative to
    the channel's strongest line. Planet channels (carrier frame): k f_m. The housing channel with a 360 deg
    path window: k f_m + n f_c, |n| <= 2 (the window and the ring's projection each modulate by one f_c)."""
    kin = sim.model.kinematics
    band = (freq > 0) & (freq <= PASS_EDGE * FS)
    worst = []
    for c, name in enumerate(sim.channel_names):
        shifts = range(-2, 3) if name.startswith("housing") else range(1)
        lines = np.zeros(freq.size, dtype=bool)
        for n in shifts:
            k = (freq - n * kin.carrier_hz) / kin.mesh_hz
            lines |= np.abs(k - np.round(k)) * kin.mesh_hz < 1e-6
        off = band & ~lines
        worst.append(float(amplitude[off, c].max() / amplitude[band, c].max()))
    return worst


def test_a_healthy_run_has_nothing_between_the_gear_lines() -> None:
    """The signal-fidelity requirement: no bin between the gear set's own lines in the usable band above 1e-5
    of the strongest line, on every channel (aliases of the mesh harmonics above the Nyquist frequency would
    sit at multiples of 64 Hz off them)."""
    sim, freq, amplitude = _spectrum({})
    assert sim.channel_names == ("planet1_radial", "planet1_tangential", "housing1")
    assert max(_worst_between_lines(sim, freq, amplitude)) < 1e-5


def test_the_alias_check_sees_a_weak_front_end() -> None:
    """The same check on a DAQ with a 4th-order prefilter and 40 dB of decimation rejection fails: the test can
    fail, and it fails on aliases."""
    sim, freq, amplitude = _spectrum({"solver.antialias_order": 4, "solver.alias_rejection_db": 40.0})
    assert max(_worst_between_lines(sim, freq, amplitude)) > 1e-3
