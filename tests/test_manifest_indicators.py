"""The manifest's indicators computed without what it drops (:func:`pg_analysis.offline.channel_indicators` with
``keep``): the same values, to the bit, as the whole set filtered, with the record's ISO velocity RMS and the gear
monitor's time-domain indicators of its window left uncomputed."""

from __future__ import annotations

import numpy as np
import pytest

from pg_analysis.features import indicators
from pg_analysis.kinematics import PlanetaryKinematics
from pg_analysis.monitor import GearboxMonitor
from pg_analysis.offline import analyse, channel_indicators
from pg_analysis.readers import from_block
from pg_sim_ros.apps.sweep.case import manifest_indicator

FS = 12800.0
KINEMATICS = PlanetaryKinematics(18, 27, 72, 3, 950.0)
TIME_DOMAIN = ("rms", "peak", "crest_factor", "kurtosis")


def _signal(n: int = 2 ** 15) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) / FS
    x = (np.cos(2 * np.pi * KINEMATICS.mesh_hz * t) * (1 + 0.3 * np.cos(2 * np.pi * KINEMATICS.planet_fault_hz * t))
         + 0.05 * np.random.default_rng(0).normal(size=t.size))
    return t, x


def test_indicators_without_the_velocity_rms_are_the_others() -> None:
    _, x = _signal()
    full, without = indicators(x, FS), indicators(x, FS, velocity=False)
    assert "velocity_rms" in full and without == {k: v for k, v in full.items() if k != "velocity_rms"}


def test_a_report_without_its_time_domain_indicators_keeps_the_others() -> None:
    _, x = _signal()
    monitor = GearboxMonitor(FS, 1, KINEMATICS, nperseg=2 ** 14, average="linear", averages=4)
    monitor.update(x[:, None])
    full, without = monitor.report(0, lines=False), monitor.report(0, lines=False, time_domain=False)
    assert set(TIME_DOMAIN) <= full.indicators.keys() and "planet_fault_ratio" in without.indicators
    assert without.indicators == {k: v for k, v in full.indicators.items() if k not in TIME_DOMAIN}
    assert without.level == full.level


@pytest.mark.parametrize("channel", ["planet1_radial", "housing1"])
def test_the_kept_indicators_are_those_of_the_whole_analysis(channel: str) -> None:
    t, x = _signal()
    record = from_block(np.column_stack([t, x, 0.5 * x[::-1]]), names=("planet1_radial", "housing1"), fs=FS)
    options = {"kinematics": KINEMATICS, "carrier": "kinematics", "housing_angles_deg": (0.0,)}
    full = analyse(record, channel, **options).indicators
    kept = channel_indicators(record, channel, keep=manifest_indicator, **options)
    expected = {k: v for k, v in full.items() if manifest_indicator(k)}
    assert any(k.startswith("planet") for k in expected) and "velocity_rms" in full
    assert kept.keys() == expected.keys()
    np.testing.assert_array_equal(list(kept.values()), list(expected.values()))
    assert channel_indicators(record, channel, **options) == full
