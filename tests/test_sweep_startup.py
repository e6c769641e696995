"""The sweep's start-up: the parent process plans a sweep without the simulation's and the analysis' heavy imports
(numba, scipy), and a worker imports them ahead of its first case (pg_sim_ros.apps.sweep.case.prepare_worker)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

from pg_sim_ros.apps.sweep.case import WORKER_MODULES

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("numba", "scipy", "pg_sim_ros.simulation.solver", "pg_analysis.offline")


def imported_after(code: str) -> set[str]:
    """The modules a fresh interpreter (this checkout first on its path) has imported after running ``code``."""
    script = textwrap.dedent(f"""
        import json, sys
        sys.path.insert(0, {str(REPO)!r})
        {code}
        print(json.dumps(sorted(sys.modules)))
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True, cwd=REPO)
    return set(json.loads(result.stdout.strip().splitlines()[-1]))


def heavy(modules: set[str]) -> list[str]:
    return sorted(m for m in modules if m.split(".")[0] in HEAVY or m in HEAVY)


def test_the_parent_loads_a_spec_and_its_cases_without_numba_or_scipy(tmp_path: Path) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text("base: {preset: paper}\nduration: 0.5\naxes:\n  fault.r: [0.05, 0.1]\n", encoding="utf-8")
    modules = imported_after(f"""
        from pg_sim_ros.apps.sweep.runner import run_sweep
        from pg_sim_ros.apps.sweep.spec import load_spec
        from pg_sim_ros.apps.sweep.case import CaseTask
        spec = load_spec({str(spec)!r})
        tasks = [CaseTask(c.case_id, spec.base, c.overrides, spec.duration, spec.settle, "bag", "/nonexistent")
                 for c in spec.cases()]
        assert len(tasks) == 2
        from pg_sim_ros.apps.sweep.case import tables_key
        keys = set(map(tables_key, tasks))
        assert len(keys) == 2                            # the dispatch's grouping by TVMS tables
    """)
    assert "pg_sim_ros.apps.sweep.runner" in modules     # the check itself ran
    assert heavy(modules) == []


def test_a_spec_with_a_profile_still_loads_it(tmp_path: Path) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text("base: {preset: paper}\nduration: 0.5\nprofile: {speed_rpm: {run_up: {from: 700, to: 900, start_s: 0.1, ramp_s: 0.3}}}\n"
                    "axes:\n  fault.r: [0.05]\n", encoding="utf-8")
    modules = imported_after(f"""
        from pg_sim_ros.apps.sweep.spec import load_spec
        spec = load_spec({str(spec)!r})
        assert spec.profile is not None and spec.profile.start_values()
    """)
    assert "pg_sim_ros.simulation.profiles" in modules


def test_prepare_worker_imports_what_a_case_runs_on() -> None:
    modules = imported_after("from pg_sim_ros.apps.sweep.case import prepare_worker; prepare_worker()")
    assert set(WORKER_MODULES) <= modules
    assert {"numba", "pg_sim_ros.simulation.solver", "pg_analysis.offline"} <= modules
