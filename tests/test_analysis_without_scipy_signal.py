"""What a sweep case's analysis runs on without scipy.signal, scipy.stats and scipy.interpolate (about 1.5 s of a
worker's start): the same numbers as scipy's functions, to the bit, and the imports kept out.

- :func:`pg_analysis.spectra.periodic_window` for ``scipy.signal.get_window(name, n, fftbins=True)``;
- :func:`pg_analysis.tsa._upsample` and its stored taps for ``scipy.signal.resample_poly(x, 4, 1)``;
- :meth:`pg_analysis.monitor.GearboxMonitor.report` without the line measurements (``lines=False``: no peak
  search) for the indicators of the full report;
- :func:`pg_sim_ros.apps.analyze.tsa_options` given the recorded configuration for the one it reads.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from pg_analysis.kinematics import PlanetaryKinematics
from pg_analysis.monitor import GearboxMonitor
from pg_analysis.spectra import periodic_window
from pg_analysis.tsa import _upsample, _upsampling_taps

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 256, 1517, 32768, 65536])
def test_the_hann_window_is_scipys(n: int) -> None:
    np.testing.assert_array_equal(periodic_window("hann", n), signal.get_window("hann", n, fftbins=True))


def test_no_window_of_no_samples() -> None:
    with pytest.raises(ValueError, match="not a positive integer"):
        periodic_window("hann", 0)


def test_other_windows_are_scipys() -> None:
    np.testing.assert_array_equal(periodic_window("flattop", 1000), signal.get_window("flattop", 1000, fftbins=True))


def test_the_stored_taps_are_firwins() -> None:
    np.testing.assert_array_equal(_upsampling_taps(), signal.firwin(81, 0.25, window=("kaiser", 5.0)))


@pytest.mark.parametrize("n", [2, 3, 20, 21, 22, 41, 64, 4137, 25600])
def test_the_upsampling_is_resample_polys(n: int) -> None:
    x = np.random.default_rng(n).normal(size=n) * 10.0 ** np.random.default_rng(n + 1).uniform(-6, 6)
    np.testing.assert_array_equal(_upsample(x), signal.resample_poly(x, 4, 1, window=_upsampling_taps()))


def test_a_report_without_lines_has_the_same_indicators_and_level() -> None:
    fs, kinematics = 12800.0, PlanetaryKinematics(18, 27, 72, 3, 950.0)
    t = np.arange(2 ** 15) / fs
    x = (np.cos(2 * np.pi * kinematics.mesh_hz * t) * (1 + 0.3 * np.cos(2 * np.pi * kinematics.planet_fault_hz * t))
         + 0.05 * np.random.default_rng(0).normal(size=t.size))
    monitor = GearboxMonitor(fs, 1, kinematics, nperseg=2 ** 14, average="linear", averages=4)
    monitor.update(x[:, None])
    full, alone = monitor.report(0), monitor.report(0, lines=False)
    assert full.lines and full.sidebands and not alone.lines and not alone.sidebands
    assert "planet_fault_ratio" in full.indicators
    assert alone.indicators == full.indicators and alone.level == full.level
    np.testing.assert_array_equal(alone.amplitude, full.amplitude)


def test_tsa_options_with_the_recorded_configuration_equal_the_read_ones(tmp_path: Path) -> None:
    from pg_analysis.compare import recorded_config, recorded_kinematics
    from pg_analysis.readers import read_any
    from pg_sim_ros.apps.analyze import tsa_options
    from pg_sim_ros.apps.simulate import settled_simulator, simulate
    from pg_sim_ros.config import resolve_config

    config = resolve_config("paper", overrides={"sensors.housing_angles_deg": [37.5]})
    bag = tmp_path / "bag"
    simulate(settled_simulator(config, 0.05, None), 0.4, bag=bag)
    record, kinematics = read_any(bag), recorded_kinematics(bag)
    read = tsa_options(bag, record, kinematics, "auto")
    given = tsa_options(bag, record, kinematics, "auto", recorded=config)
    assert recorded_config(bag) is not None and read["housing_angles_deg"] == (37.5,)
    assert given["housing_angles_deg"] == read["housing_angles_deg"]
    assert (given["carrier"].source, given["carrier"].use) == (read["carrier"].source, read["carrier"].use)
    np.testing.assert_array_equal(given["carrier"].times, read["carrier"].times)
    np.testing.assert_array_equal(given["carrier"].angle, read["carrier"].angle)


def test_a_sweep_case_runs_without_scipy_signal_stats_or_interpolate(tmp_path: Path) -> None:
    """A whole case (simulation, bag, analysis, hash) in a fresh interpreter: its row is complete and the modules
    that take a worker's start from about 1.5 s to nothing are not imported."""
    script = textwrap.dedent(f"""
        import json, sys
        sys.path.insert(0, {str(REPO)!r})
        from pathlib import Path
        from pg_sim_ros.apps.sweep.case import CASES_DIR, CaseTask, run_case
        from pg_sim_ros.config import resolve_config
        out = Path({str(tmp_path)!r})
        (out / CASES_DIR).mkdir()
        row = run_case(CaseTask("case_0000", resolve_config("paper"), {{"fault.r": 0.15}}, 0.8, 0.05, "bag",
                                str(out)))
        print(json.dumps({{"row": row, "modules": sorted(sys.modules)}}))
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True, cwd=REPO)
    answer = json.loads(result.stdout.strip().splitlines()[-1])
    row, modules = answer["row"], set(answer["modules"])
    assert row["status"] == "ok", row["error"]
    assert {"planet1.fm4", "planet_fault_ratio", "rms"} <= set(row["indicators"]["planet1_radial"])
    assert {"planet3.fm4"} <= set(row["indicators"]["housing1"])
    assert "pg_analysis.offline" in modules
    assert sorted(m for m in modules if m.split(".")[:2] in (["scipy", "signal"], ["scipy", "stats"],
                                                              ["scipy", "interpolate"])) == []
