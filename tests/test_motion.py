"""The nominal motion (:class:`pg_sim_ros.simulation.schedules.Motion`), evaluated by one compiled loop, is the
numpy formulas it replaced bit for bit: the sun turns ``tau (hz + rate tau / 2)`` and the planet rotation, the
carrier and sun angles modulo a turn and the speeds derived from them, for constant speeds and ramps in either
direction, from the run's start and from a later segment start.

Reference: the whole-array numpy expressions of the motion as they were written before (``np.mod`` for the angles).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pg_analysis.kinematics import PlanetaryKinematics
from pg_sim_ros.simulation.schedules import Motion

KIN = PlanetaryKinematics(18, 27, 72, 3, 800.0)


def _bits(values: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=float).view(np.uint64)


def _numpy_motion(m: Motion, times: np.ndarray) -> dict[str, np.ndarray]:
    kin = m.kinematics
    tau = np.asarray(times, dtype=float) - m.t0
    turns = tau * (m.hz + 0.5 * m.rate * tau)
    sun_hz = m.hz + m.rate * (np.asarray(times, dtype=float) - m.t0)
    return {"theta": m.theta0 + 2.0 * math.pi * turns * (kin.planet_relative_hz / kin.sun_hz),
            "carrier": np.mod(m.carrier0 + turns * (kin.carrier_hz / kin.sun_hz), 1.0),
            "sun": np.mod(m.sun0 + turns, 1.0), "sun_hz": sun_hz,
            "carrier_hz": sun_hz * (kin.carrier_hz / kin.sun_hz),
            "carrier_rad": 2.0 * math.pi * np.mod(m.carrier0 + tau * (m.hz + 0.5 * m.rate * tau)
                                                  * (kin.carrier_hz / kin.sun_hz), 1.0)}


@pytest.mark.parametrize("t0, theta0, carrier0, sun0, hz, rate", [
    (0.0, 0.0, 0.0, 0.0, 800.0 / 60.0, 0.0),
    (0.0, 0.0, 0.0, 0.0, 1234.0 / 60.0, 0.0),
    (0.53125, 17.25, 0.9999999, 0.25, 400.0 / 60.0, 4.4444),
    (2.0078125, 1234.5, 0.5, 0.75, 1200.0 / 60.0, -4.4444),
    (0.1, -0.0, 0.0, 0.0, 7.5, 1e-9)])
def test_the_compiled_motion_is_the_numpy_formulas_bit_for_bit(t0: float, theta0: float, carrier0: float,
                                                              sun0: float, hz: float, rate: float) -> None:
    m = Motion(KIN, t0=t0, theta0=theta0, carrier0=carrier0, sun0=sun0, hz=hz, rate=rate)
    rng = np.random.default_rng(11)
    times = np.concatenate([[t0], t0 + np.arange(1, 3000) / 12800.0, t0 + rng.uniform(0.0, 3.0, 500),
                            [t0 + 1e-300, t0 + 3.0]])
    expected = _numpy_motion(m, times)
    phase = m.at(times)
    for name in ("theta", "carrier", "sun", "sun_hz", "carrier_hz"):
        np.testing.assert_array_equal(_bits(getattr(phase, name)), _bits(expected[name]), err_msg=name)
    np.testing.assert_array_equal(_bits(m.planet(times)), _bits(expected["theta"]))
    np.testing.assert_array_equal(_bits(m.carrier(times)), _bits(expected["carrier_rad"]))
    np.testing.assert_array_equal(phase.sun_acceleration, np.full(times.size, 2.0 * math.pi * rate))
    strided = np.repeat(times, 2)[::2]                              # any layout
    np.testing.assert_array_equal(_bits(m.planet(strided)), _bits(expected["theta"]))
    assert m.at(times[:0]).theta.shape == (0,)


def test_segment_runs_are_the_segments_holding_each_time() -> None:
    """Each time in the run of the last segment that starts at or before it (the first segment for earlier
    times), the reference being the index of that segment found for each time on its own."""
    from types import SimpleNamespace

    from pg_sim_ros.simulation.engine import PointEngine

    rng = np.random.default_rng(5)
    for trial in range(200):
        starts = np.sort(np.round(rng.uniform(0.0, 1.0, rng.integers(1, 5)), 2))
        times = np.sort(np.concatenate([np.round(rng.uniform(-0.1, 1.1, rng.integers(0, 30)), 2),
                                        starts[rng.integers(0, starts.size, 2)]]))
        segments = [SimpleNamespace(motion=SimpleNamespace(t0=float(t0)), name=i) for i, t0 in enumerate(starts)]
        runs = PointEngine.segment_runs(SimpleNamespace(segments=segments), times)  # type: ignore[arg-type]
        found = np.full(times.size, -1)
        for segment, rows in runs:
            assert isinstance(rows, slice)
            assert np.all(found[rows] == -1)
            found[rows] = segment.name
        expected = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, starts.size - 1)
        np.testing.assert_array_equal(found, expected, err_msg=f"trial {trial}: {starts} {times}")
        assert all(rows != slice(0, 0) for _, rows in runs)
