"""``pgsim sweep``: spec checking and expansion, labelled recordings, resume after SIGKILL, failures, and
byte-identical recordings with 1 worker, 2 workers and a local Dask cluster."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from pg_sim_ros.apps.cli import main
from pg_sim_ros.apps.sweep.case import content_hash
from pg_sim_ros.apps.sweep.runner import MANIFEST_CSV, MANIFEST_JSON, SweepError, run_sweep
from pg_sim_ros.apps.sweep.spec import NOISE_SEED_KEY, SpecError, load_spec, parse_spec
from pg_sim_ros.io.bags import read_custom_data
from pg_sim_ros.resources import loopback_dds_environment

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
GRID_EXAMPLE = EXAMPLES / "sweep_grid.yaml"
RANDOM_EXAMPLE = EXAMPLES / "sweep_random.yaml"
SHORT = {"duration": 0.25, "settle": 0.05}    # s: keeps the file fast on two loaded cores
ENV = dict(loopback_dds_environment(dict(os.environ)))


def _grid_document() -> dict[str, Any]:
    """The example's 2 x 2 x 2 grid with short cases."""
    document: dict[str, Any] = yaml.safe_load(GRID_EXAMPLE.read_text())
    return {**document, **SHORT}


def _files(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _rows(folder: Path) -> dict[str, dict[str, Any]]:
    return {row["case"]: row for row in json.loads((folder / MANIFEST_JSON).read_text())["cases"]}


def _wait_for(condition: Callable[[], bool], process: subprocess.Popen[bytes], what: str,
              timeout: float = 120.0) -> None:
    """Poll ``condition`` until it holds; fail (killing ``process``) if ``process`` exits or time runs out."""
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            pytest.fail(f"no {what}: process exited with {process.wait()} within {timeout:g} s")
        time.sleep(0.02)


def _json_or_empty(path: Path) -> dict[str, Any]:
    """The JSON object in ``path``; {} while it is missing or not yet completely written (the Dask scheduler writes
    its address file in place, so it can be read empty or partial)."""
    try:
        document = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return document if isinstance(document, dict) else {}


def _mtimes(folder: Path) -> dict[str, int]:
    return {p.relative_to(folder).as_posix(): p.stat().st_mtime_ns for p in [folder, *folder.rglob("*")]}


@pytest.fixture(scope="module")
def grid(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The grid swept once with one worker: the reference of the other tests."""
    out = tmp_path_factory.mktemp("sweep") / "grid"
    result = run_sweep(parse_spec(_grid_document()), out, workers=1)
    assert (result.cases, result.ran, result.failed) == (8, 8, 0)
    return out


# ------------------------------------------------------------------------------------------------ spec
def test_product_zip_and_grid_expand_in_order() -> None:
    spec = parse_spec({"duration": 1, "axes": {"fault.r": {"from": 0.05, "to": 0.2, "num": 4},
                                                "roughness.preset": ["A", "D"]}})
    cases = spec.cases()
    assert [c.case_id for c in cases[:2]] == ["case_0000", "case_0001"] and len(cases) == 8
    np.testing.assert_allclose([c.overrides["fault.r"] for c in cases[::2]], [0.05, 0.1, 0.15, 0.2])
    assert [c.overrides["roughness.preset"] for c in cases[:4]] == ["A", "D", "A", "D"]
    zipped = parse_spec({"duration": 1, "combine": "zip",
                         "axes": {"fault.r": [0.1, 0.2], "operating.sun_speed_rpm": [800, 1200]}}).cases()
    assert [(c.overrides["fault.r"], c.overrides["operating.sun_speed_rpm"]) for c in zipped] == [
        (0.1, 800.0), (0.2, 1200.0)]
    assert len(load_spec(GRID_EXAMPLE).cases()) == 8 and len(load_spec(RANDOM_EXAMPLE).cases()) == 6


def test_random_draws_follow_the_seed_and_the_key_only() -> None:
    def draws(seed: int, extra: dict[str, Any]) -> list[float]:
        spec = parse_spec({"duration": 1, "seed": seed, "combine": "zip",
                           "axes": {"fault.r": {"dist": "uniform", "low": 0.05, "high": 0.2, "count": 5}, **extra}})
        return [c.overrides["fault.r"] for c in spec.cases()]

    first = draws(3, {})
    assert first == draws(3, {}) and first != draws(4, {})
    assert all(0.05 <= r <= 0.2 for r in first)
    assert draws(3, {"fault.delta": {"dist": "normal", "mean": 0.4, "std": 0.05, "count": 5}}) == first
    spec = parse_spec({"duration": 1, "seed": 1, "axes": {
        "tvms.points_per_mesh": {"dist": "loguniform", "low": 16, "high": 128, "count": 3},
        "roughness.preset": {"dist": "choice", "values": ["A", "B", "C", "D"], "count": 2}}})
    assert all(isinstance(c.overrides["tvms.points_per_mesh"], int) for c in spec.cases())  # rounded
    assert {c.overrides["roughness.preset"] for c in spec.cases()} <= {"A", "B", "C", "D"}


def test_noise_seed_follows_the_case_values_not_their_position() -> None:
    forward = parse_spec({"duration": 1, "seed": 5, "axes": {"fault.r": [0.1, 0.2]}}).cases()
    backward = parse_spec({"duration": 1, "seed": 5, "axes": {"fault.r": [0.2, 0.1]}}).cases()
    seeds = {c.overrides["fault.r"]: c.overrides[NOISE_SEED_KEY] for c in forward}
    assert seeds == {c.overrides["fault.r"]: c.overrides[NOISE_SEED_KEY] for c in backward}
    assert len(set(seeds.values())) == 2
    other = parse_spec({"duration": 1, "seed": 6, "axes": {"fault.r": [0.1, 0.2]}}).cases()
    assert other[0].overrides[NOISE_SEED_KEY] != forward[0].overrides[NOISE_SEED_KEY]
    fixed = parse_spec({"duration": 1, "base": {"set": {NOISE_SEED_KEY: 9}}, "axes": {"fault.r": [0.1]}})
    assert NOISE_SEED_KEY not in fixed.cases()[0].overrides and fixed.base[NOISE_SEED_KEY] == 9


@pytest.mark.parametrize("document, key, words", [
    ({"duration": 1, "axes": {"fault.r": [0.1]}, "workers": 2}, "spec.workers", "unknown entry 'workers'"),
    ({"axes": {"fault.r": [0.1]}}, "duration", "missing"),
    ({"duration": 0, "axes": {"fault.r": [0.1]}}, "duration", "must be > 0"),
    ({"duration": 1, "axes": {"fault.radius": [0.1]}}, "axes.fault.radius", "did you mean fault.r"),
    ({"duration": 1, "axes": {}}, "axes", "at least one"),
    ({"duration": 1, "axes": {"fault.r": 0.1}}, "axes.fault.r", "expected a non-empty list"),
    ({"duration": 1, "axes": {"fault.r": {"from": 0.1, "to": 0.2}}}, "axes.fault.r", "needs from, to and num"),
    ({"duration": 1, "axes": {"fault.r": {"from": 0.1, "to": 0.2, "num": 0}}}, "axes.fault.r.num", "1 ... 10000"),
    # sizes, bounded before anything is expanded (issue 16: num 1e8 raised MemoryError)
    ({"duration": 1, "axes": {"fault.r": {"from": 0.1, "to": 0.2, "num": 10**8}}}, "axes.fault.r.num",
     r"num = 100000000 must be an integer 1 \.\.\. 10000 \(MAX_CASES\)"),
    ({"duration": 1, "axes": {"fault.r": {"dist": "uniform", "low": 0.1, "high": 0.2, "count": 10**8}}},
     "axes.fault.r.count", r"count = 100000000 must be an integer 1 \.\.\. 10000"),
    ({"duration": 1, "axes": {"fault.r": {"from": 0.1, "to": 0.2, "num": 100}, "fault.delta": [0.5] * 101,
                              "operating.sun_speed_rpm": {"dist": "uniform", "low": 600, "high": 900, "count": 1}}},
     "axes", r"axes: fault.r 100 x fault.delta 101 x operating.sun_speed_rpm 1 give 10100 cases, over the limit of "
             r"10000 \(MAX_CASES\)"),
    ({"duration": 1, "axes": {"fault.r": [0.1] * 10001}}, "axes", "give 10001 cases, over the limit"),
    ({"duration": 1, "combine": "zip", "axes": {"fault.r": [0.1] * 10001}}, "axes", "give 10001 cases"),
    ({"duration": 1e9, "axes": {"fault.r": [0.1]}}, "duration", r"must be > 0 and <= 86400 s"),
    ({"duration": 1, "settle": 1e6, "axes": {"fault.r": [0.1]}}, "settle", r"must be >= 0 and <= 86400 s"),
    ({"duration": 1, "axes": {"fault.r": [0.1, 1.5]}}, "axes.fault.r", "fault.r = 1.5 is out of range"),
    ({"duration": 1, "axes": {"fault.r": {"dist": "beta", "count": 2}}}, "axes.fault.r.dist", "one of uniform"),
    ({"duration": 1, "axes": {"fault.r": {"dist": "uniform", "low": 0.1, "count": 2}}}, "axes.fault.r",
     "missing high"),
    ({"duration": 1, "axes": {"fault.r": {"dist": "uniform", "low": 0.2, "high": 0.1, "count": 2}}},
     "axes.fault.r", "low = 0.2 must be < high = 0.1"),
    ({"duration": 1, "combine": "cross", "axes": {"fault.r": [0.1]}}, "combine", "product"),
    ({"duration": 1, "combine": "zip", "axes": {"fault.r": [0.1, 0.2], "roughness.preset": ["A", "B", "C"]}},
     "combine", "fault.r 2, roughness.preset 3"),
    ({"duration": 1, "base": {"set": {"fault.r": 0.1}}, "axes": {"fault.r": [0.2]}}, "axes.fault.r",
     "also given in base.set"),
])
def test_spec_errors_name_the_entry_and_the_rule(document: dict[str, Any], key: str, words: str) -> None:
    with pytest.raises(SpecError, match=words) as info:
        parse_spec(document)
    assert info.value.key == key


def test_bad_spec_exits_2_with_the_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "bad.yaml"
    spec.write_text("duration: 1\naxes:\n  fault.radius: [0.1]\n")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert "did you mean fault.r" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_bad_manifest_is_refused_on_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({**SHORT, "axes": {"fault.r": [0.1]}}))
    out = tmp_path / "out"
    out.mkdir()
    for text in ("{not json", "[1, 2]", '{"cases": [{"status": "ok"}]}'):
        (out / MANIFEST_JSON).write_text(text)
        assert main(["sweep", str(spec), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"pgsim sweep: error: {out / MANIFEST_JSON}: not a pgsim sweep manifest" in err


# ------------------------------------------------------------------------------------------------ runs
def test_grid_gives_8_recordings_labelled_as_their_metadata(grid: Path) -> None:
    rows = _rows(grid)
    assert sorted(p.name for p in (grid / "cases").iterdir()) == [f"case_{i:04d}" for i in range(8)]
    with (grid / MANIFEST_CSV).open() as stream:
        table = {row["case"]: row for row in csv.DictReader(stream)}
    assert sorted(table) == sorted(rows)
    settings = set()
    for case, row in rows.items():
        bag = grid / row["path"]
        meta = read_custom_data(bag)
        config = json.loads(meta["pg_sim_ros.config"])
        assert row["status"] == "ok" and row["sha256"] == content_hash(bag)
        assert row["kinematics"] == json.loads(meta["pg_sim_ros.kinematics"])
        assert row["label"] == ("healthy" if config["fault"]["type"] == "none" else "pit")
        assert row["severity"] == (None if row["label"] == "healthy" else {
            "member": "planet", "tooth": 0, **{k: config["fault"][k] for k in ("r", "delta", "planet", "flank",
                                                                               "center_offset")}})
        assert config["sensors"]["noise_seed"] == row["parameters"][NOISE_SEED_KEY] == row["config"][NOISE_SEED_KEY]
        settings.add((config["fault"]["r"], config["roughness"]["preset"], config["operating"]["sun_speed_rpm"]))
        assert set(row["indicators"]) == {"planet1_radial", "planet1_tangential", "housing1"}
        assert row["indicators"]["planet1_radial"]["rms"] > 0.0
        assert float(table[case]["kinematics.mesh_hz"]) == row["kinematics"]["mesh_hz"]
        assert table[case]["label"] == row["label"] and table[case]["sha256"] == row["sha256"]
    assert len(settings) == 8
    assert not (grid / ".partial").exists()


def test_manifest_indicators_are_those_of_pgsim_analyze(grid: Path) -> None:
    """The manifest computes only the indicators (no spectra, envelope or cepstrum): the same numbers as the full
    analysis of ``pgsim analyze`` on the same recording, channel by channel."""
    from pg_analysis.kinematics import PlanetaryKinematics
    from pg_analysis.offline import analyse
    from pg_analysis.readers import read_any
    from pg_sim_ros.apps.analyze import tsa_options
    from pg_sim_ros.apps.sweep.case import manifest_indicator

    row = _rows(grid)["case_0003"]
    bag = grid / row["path"]
    record = read_any(bag)
    kinematics = PlanetaryKinematics.from_values(row["config"])
    options = tsa_options(bag, record, kinematics, "auto")
    for channel in record.names:
        full = analyse(record, channel, kinematics=kinematics, **options).indicators
        expected = {k: v for k, v in full.items() if manifest_indicator(k)}
        assert row["indicators"][channel].keys() == expected.keys()
        np.testing.assert_array_equal([row["indicators"][channel][k] for k in expected], list(expected.values()))


def test_rerun_changes_nothing(grid: Path) -> None:
    before = _mtimes(grid)
    result = run_sweep(parse_spec(_grid_document()), grid, workers=1)
    assert (result.skipped, result.ran, result.failed) == (8, 0, 0)
    assert _mtimes(grid) == before


def test_another_spec_in_the_same_folder_is_refused(grid: Path) -> None:
    with pytest.raises(SweepError, match="another spec or format"):
        run_sweep(parse_spec({**_grid_document(), "duration": 0.3}), grid)
    with pytest.raises(SweepError, match="another spec or format"):
        run_sweep(parse_spec(_grid_document()), grid, fmt="npz")


def test_two_workers_write_the_same_bytes(grid: Path, tmp_path: Path) -> None:
    result = run_sweep(parse_spec(_grid_document()), tmp_path / "two", workers=2)
    assert (result.ran, result.failed) == (8, 0)
    assert _files(tmp_path / "two" / "cases") == _files(grid / "cases")


def test_killed_sweep_resumes_to_the_same_hashes(grid: Path, tmp_path: Path) -> None:
    spec_file = tmp_path / "grid.yaml"
    spec_file.write_text(yaml.safe_dump(_grid_document(), sort_keys=False))   # the axes in order
    out = tmp_path / "killed"
    sweep = subprocess.Popen([sys.executable, "-m", "pg_sim_ros.apps.cli", "sweep", str(spec_file), "--out", str(out),
                              "--workers", "1"], env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _wait_for(lambda: (out / MANIFEST_JSON).exists() and bool(_rows(out)), sweep, "a first complete case")
    sweep.send_signal(signal.SIGKILL)                 # the sweep only: its worker dies with it
    sweep.wait(timeout=30)
    done = set(_rows(out))
    assert 1 <= len(done) < 8, "the sweep finished before it was killed"
    result = run_sweep(parse_spec(_grid_document()), out, workers=1)
    assert (result.skipped, result.ran, result.failed) == (len(done), 8 - len(done), 0)
    assert {c: r["sha256"] for c, r in _rows(out).items()} == {c: r["sha256"] for c, r in _rows(grid).items()}
    assert _files(out / "cases") == _files(grid / "cases")
    assert not (out / ".partial").exists()


def test_a_failing_case_is_recorded_and_the_others_complete(tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "planets.yaml"
    spec.write_text(yaml.safe_dump({**SHORT, "axes": {"fault.planet": [1, 4, 2]}}))   # the paper set has 3
    out = tmp_path / "planets"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--format", "npz"]) == 1
    assert "1 failed" in capsys.readouterr().out
    rows = _rows(out)
    assert [rows[c]["status"] for c in sorted(rows)] == ["ok", "failed", "ok"]
    assert "fault.planet = 4 must be 1 ... gears.planet_count = 3" in rows["case_0001"]["error"]
    assert rows["case_0002"]["severity"]["planet"] == 2 and (out / rows["case_0002"]["path"]).is_file()
    assert sorted(p.name for p in (out / "cases").iterdir()) == ["case_0000.npz", "case_0002.npz"]
    with np.load(out / "cases" / "case_0000.npz") as archive:
        assert json.loads(str(archive["kinematics_json"])) == rows["case_0000"]["kinematics"]


def test_local_dask_cluster_writes_the_same_bytes(grid: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed", reason="Dask distributed not installed: pip install .[distributed]")
    address_file = tmp_path / "scheduler.json"
    logs = [(tmp_path / f"{name}.log").open("w") for name in ("scheduler", "worker")]
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", str(address_file)],
                                 env=ENV, stdout=logs[0], stderr=subprocess.STDOUT)
    worker = None
    try:
        _wait_for(lambda: "address" in _json_or_empty(address_file), scheduler, "the Dask scheduler's address file")
        address = json.loads(address_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
                                   "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"],
                                  env=ENV, stdout=logs[1], stderr=subprocess.STDOUT)
        result = run_sweep(parse_spec(_grid_document()), tmp_path / "dask", scheduler=address)
        assert (result.ran, result.failed) == (8, 0), _rows(tmp_path / "dask")
        assert _files(tmp_path / "dask" / "cases") == _files(grid / "cases")
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                process.wait(timeout=30)
        for log in logs:
            log.close()


# ------------------------------------------------------------------------------------------------ profiles
RUN_UP = {"speed_rpm": {"run_up": {"from": 800, "to": 1000, "start_s": 0.05, "ramp_s": 0.15}}}


def test_a_profile_drives_every_case_and_its_truth_is_recorded(tmp_path: Path) -> None:
    spec = parse_spec({"duration": 0.3, "settle": 0.05, "profile": RUN_UP, "axes": {"fault.r": [0.05, 0.2]}})
    result = run_sweep(spec, tmp_path / "runup", workers=1)
    assert (result.cases, result.ran, result.failed) == (2, 2, 0)
    rows = _rows(tmp_path / "runup")
    for row in rows.values():
        meta = read_custom_data(tmp_path / "runup" / row["path"])
        profile = json.loads(meta["pg_sim_ros.profile"])
        assert profile == json.loads(json.dumps(spec.profile.as_dict()))
        events = json.loads(meta["pg_sim_ros.ground_truth"])
        assert events, "ground-truth events recorded"
    from pg_sim_ros.io.bags import read_array_streams

    bag = tmp_path / "runup" / rows["case_0000"]["path"]
    truth = read_array_streams(bag, topics=["/pg_sim/truth"])["/pg_sim/truth"]
    mesh_hz = truth.data[:, truth.spec.columns.index("mesh_hz")]
    # 800 -> 1000 r/min: f_m = 72 * (18 / 90) * rpm / 60 = 192 -> 240 Hz, ramping between 0.05 and 0.2 s
    assert mesh_hz[0] == pytest.approx(192.0, rel=1e-9) and mesh_hz[-1] == pytest.approx(240.0, rel=1e-9)
    assert np.all(np.diff(mesh_hz) >= 0.0) and np.ptp(mesh_hz) == pytest.approx(48.0, rel=1e-9)
    # the profile's own description is part of the sweep's identity: another profile is another sweep
    other = parse_spec({"duration": 0.3, "settle": 0.05, "profile": {"speed_rpm": 900},
                        "axes": {"fault.r": [0.05, 0.2]}})
    with pytest.raises(SweepError):
        run_sweep(other, tmp_path / "runup", workers=1)


def test_a_profile_and_a_speed_axis_are_refused() -> None:
    with pytest.raises(SpecError, match="the profile drives operating.sun_speed_rpm") as info:
        parse_spec({"duration": 1, "profile": RUN_UP, "axes": {"operating.sun_speed_rpm": [800, 900]}})
    assert info.value.key == "axes.operating.sun_speed_rpm"
    with pytest.raises(SpecError, match="profile = 3"):
        parse_spec({"duration": 1, "profile": 3, "axes": {"fault.r": [0.1]}})


@pytest.mark.parametrize("tamper", ["path", "symlink"])
def test_a_resume_does_not_trust_the_path_in_its_manifest(grid: Path, tmp_path: Path, tamper: str) -> None:
    """A manifest is a file in a writable folder: a row pointing outside ``cases/`` (here at a valid copy of the
    recording, with its right hash) or a recording replaced by a link must not count as complete; the case is
    run again into ``cases/`` and what the row or the link pointed at is neither read as the dataset nor deleted."""
    import shutil

    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere" / "case_0000"
    shutil.copytree(grid, out)
    shutil.copytree(out / "cases" / "case_0000", elsewhere)
    shutil.rmtree(out / "cases" / "case_0000")
    if tamper == "path":
        document = json.loads((out / MANIFEST_JSON).read_text())
        document["cases"][0]["path"] = "../elsewhere/case_0000"
        (out / MANIFEST_JSON).write_text(json.dumps(document))
    else:
        (out / "cases" / "case_0000").symlink_to(elsewhere, target_is_directory=True)
    assert content_hash(elsewhere) == _rows(grid)["case_0000"]["sha256"]  # the outside copy would pass the hash
    result = run_sweep(parse_spec(_grid_document()), out, workers=1)
    assert (result.skipped, result.ran, result.failed) == (7, 1, 0)
    assert _rows(out)["case_0000"]["path"] == "cases/case_0000"
    assert not (out / "cases" / "case_0000").is_symlink()
    assert _files(out / "cases") == _files(grid / "cases")
    assert _files(elsewhere) == _files(grid / "cases" / "case_0000")  # untouched


def test_a_sweep_start_time_is_fixed_so_recordings_stay_identical(tmp_path: Path) -> None:
    from pg_sim_ros.io.bags import read_array_streams

    document = {**SHORT, "start_time": "2025-06-01T00:00:00Z", "axes": {"fault.r": [0.1]}}
    hashes = []
    for name in ("one", "two"):
        result = run_sweep(parse_spec(document), tmp_path / name, workers=1)
        assert (result.ran, result.failed) == (1, 0)
        hashes.append(_rows(tmp_path / name)["case_0000"]["sha256"])
    assert hashes[0] == hashes[1]
    stamps = read_array_streams(tmp_path / "one" / "cases" / "case_0000")["/pg_sim/accel"].stamps_ns
    assert stamps[0] == 1_748_736_000_000_000_000 + round(SHORT["settle"] * 1e9)
    with pytest.raises(SpecError, match="start_time: '2025-06-01' has no time zone"):
        parse_spec({**document, "start_time": "2025-06-01"})


def test_cases_of_a_worker_share_tvms_tables_across_keys_they_do_not_depend_on(tmp_path: Path) -> None:
    """A worker's cases that differ in the speed only take the first one's TVMS tables (the same object), cases of
    another pit compute their own, and a case records the same bytes with shared tables as with its own."""
    from pg_sim_ros.apps.sweep import case as case_module
    from pg_sim_ros.apps.sweep.case import CaseTask, run_case

    spec = parse_spec({"duration": 0.1, "settle": 0.0, "seed": 3,
                       "axes": {"fault.r": [0.1, 0.2], "operating.sun_speed_rpm": [800, 1100]}})
    assert [c.overrides["fault.r"] for c in spec.cases()] == [0.1, 0.1, 0.2, 0.2]

    def run(index: int, out: Path) -> tuple[str, Any]:
        (out / "cases").mkdir(parents=True, exist_ok=True)
        case = spec.cases()[index]
        row = run_case(CaseTask(case_id=case.case_id, base=spec.base, overrides=case.overrides,
                                duration=spec.duration, settle=spec.settle, fmt="bag", out=str(out)))
        assert row["status"] == "ok", row["error"]
        return row["sha256"], list(case_module._TABLES.values())[-1]

    case_module._TABLES.clear()
    _, first = run(0, tmp_path / "shared")
    shared_hash, shared = run(1, tmp_path / "shared")   # 1100 r/min, the same pit: the tables of case 0
    _, other = run(2, tmp_path / "shared")              # another pit: its own tables
    assert shared is first and other is not first and len(case_module._TABLES) == 2
    case_module._TABLES.clear()
    alone_hash, alone = run(1, tmp_path / "alone")      # the same case computing its tables itself
    assert alone is not first
    np.testing.assert_array_equal(alone.pieces.coefficients, first.pieces.coefficients)
    assert shared_hash == alone_hash
    assert _files(tmp_path / "shared" / "cases" / "case_0001") == _files(tmp_path / "alone" / "cases" / "case_0001")
