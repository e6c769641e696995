"""Virtual sensors: the anti-alias filter against scipy's Butterworth design, the transfer-path window and the
channel layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from pg_sim_ros.config import resolve_config
from pg_sim_ros.simulation.sensors import (SensorLayout, butterworth_state_space, group_delay, hann_path_gain,
                                          housing_signal, noise_std)


@pytest.mark.parametrize("order", [2, 4, 8, 12])
def test_filter_response_is_scipys_analog_butterworth(order: int) -> None:
    cutoff = 5120.0
    a, b, c = butterworth_state_space(order, cutoff)
    num, den = signal.butter(order, 2 * math.pi * cutoff, analog=True)
    w = 2 * math.pi * np.array([10.0, 1000.0, 4000.0, 5120.0, 6400.0, 13000.0, 20000.0])
    ours = np.array([c @ np.linalg.solve(1j * wk * np.eye(order) - a, b) for wk in w])
    _, reference = signal.freqs(num, den, worN=w)
    np.testing.assert_allclose(ours, reference, rtol=1e-9)
    assert abs(ours[3]) == pytest.approx(1 / math.sqrt(2), rel=1e-9)  # -3 dB at the cut-off


def test_group_delay_matches_the_phase_slope() -> None:
    a, b, c = butterworth_state_space(8, 5120.0)
    dw = 2 * math.pi * 1.0
    phase = [np.angle(c @ np.linalg.solve(1j * w * np.eye(8) - a, b)) for w in (dw, 2 * dw)]
    assert -(phase[1] - phase[0]) / dw == pytest.approx(group_delay(8, 5120.0), rel=1e-4)


def test_odd_order_is_rejected() -> None:
    with pytest.raises(ValueError, match="even"):
        butterworth_state_space(5, 1000.0)


def test_hann_path_window() -> None:
    width = math.radians(180.0)
    d = np.radians([0.0, 45.0, 89.9, 90.0, 180.0, -45.0, 360.0 + 45.0])
    expected = [1.0, 0.5, 0.5 * (1 + math.cos(2 * math.pi * math.radians(89.9) / width)), 0.0, 0.0, 0.5, 0.5]
    np.testing.assert_allclose(hann_path_gain(d, width), expected, atol=1e-12)


def test_noise_std_from_density() -> None:
    assert noise_std(2e-3, 12800.0) == pytest.approx(2e-3 * 80.0)


def test_layout_from_config_names_channels() -> None:
    layout = SensorLayout.from_values(resolve_config("paper", overrides={"sensors.planets": "1,3",
                                                                         "sensors.housing_angles_deg": "0,90"}))
    assert layout.channel_names == ("planet1_radial", "planet1_tangential", "planet3_radial", "planet3_tangential",
                                    "housing1", "housing2")
    assert layout.housing_angles == pytest.approx((0.0, math.pi / 2))
    assert "90 deg" in layout.channel_descriptions[-1]


@pytest.mark.parametrize("width_deg", [1.0, 20.0, 180.0, 360.0])
def test_housing_signal_against_the_path_gain_at_every_point(width_deg: float) -> None:
    """The compiled housing signal (cosines carried from point to point by rotation, the window tested by a
    cosine) equals the ring's radial projection plus the Hann path gains of :func:`hann_path_gain` evaluated
    afresh at every point: on a fine uniform carrier track through several turns (angles wrapped to
    [0, 2 pi)), and on random jumps."""
    rng = np.random.default_rng(3)
    psi = np.array([0.0, 2.0, 4.0, 5.5])
    width = math.radians(width_deg)
    ring_mass = 5.9
    tracks = {"uniform": np.mod(0.3 + 3.1e-4 * np.arange(60000), 2 * math.pi),
              "jumps": rng.uniform(0.0, 2 * math.pi, 3000)}
    for name, carrier in tracks.items():
        ring = rng.standard_normal((carrier.size, 2))
        forces = rng.standard_normal((carrier.size, psi.size)) * 100.0
        out = np.empty(carrier.size)
        sensor = 0.7
        housing_signal(ring, forces, carrier, sensor, psi, width, ring_mass, out)
        local = sensor - carrier
        gains = hann_path_gain(psi[None, :] - local[:, None], width)
        expected = ring[:, 0] * np.cos(local) + ring[:, 1] * np.sin(local) + (gains * forces).sum(axis=1) / ring_mass
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-11, err_msg=name)
