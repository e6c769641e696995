"""One case of a sweep: simulate, record, analyse and hash it; the function every worker runs.

:func:`run_case` is a pure function of its :class:`CaseTask` (the recording depends on the configuration and
its noise seed only). It writes the recording into ``<out>/.partial/<case>-<token>/`` under its final name,
analyses and hashes it there, then renames it into ``<out>/cases/`` (one ``os.rename`` on one filesystem, so a
case is either complete or absent: an interrupted case leaves only its ``.partial`` folder). The bag's MCAP and
``metadata.yaml`` embed the bag directory's name, which is why the scratch copy already has the final name.

Compute threads are pinned to one per case (numba and BLAS), so a recording cannot depend on how many threads a
worker has.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import shutil
import time
import uuid
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from ...config import Config
from ...gears.faults import fault_label, fault_labels
from .spec import json_ready

if TYPE_CHECKING:   # the sweep's parent process imports this module without the simulation (numba)
    from pg_analysis.readers import AccelRecord

    from ...gears.stiffness import MeshStiffnessTables
    from ...io.bags import JointStates
    from ...simulation.profiles import OperatingProfile

__all__ = ["CASES_DIR", "INDICATORS", "PARTIAL_DIR", "WORKER_MODULES", "CaseTask", "Format", "content_hash",
           "failed_row", "manifest_indicator", "output_name", "prepare_worker", "read_back", "run_case",
           "tables_key"]

Format = Literal["bag", "npz"]
CASES_DIR = "cases"
PARTIAL_DIR = ".partial"
#: Indicators of the raw record in the manifest (from :func:`pg_analysis.offline.channel_indicators`); with
#: them every TSA indicator ``planet<N>.<name>`` (:func:`manifest_indicator`).
INDICATORS = ("rms", "crest_factor", "kurtosis", "planet_fault_ratio")


def manifest_indicator(name: str) -> bool:
    """Whether the indicator ``name`` of :func:`pg_analysis.offline.channel_indicators` goes into the manifest:
    the raw record's :data:`INDICATORS` and the TSA indicators of every planet (not the dominant harmonic's
    number).

    >>> [manifest_indicator(n) for n in ("rms", "peak", "planet1.fm4", "planet1.dominant_mesh_harmonic")]
    [True, False, True, False]
    """
    return name in INDICATORS or (name.startswith("planet") and "." in name
                                  and not name.endswith("dominant_mesh_harmonic"))
#: The modules a case runs on (:func:`_run` imports from them), which this module leaves out so that the sweep's
#: parent process does without the simulation (numba) and the analysis (scipy).
WORKER_MODULES = ("pg_sim_ros.dynamics.model", "pg_sim_ros.apps.simulate", "pg_sim_ros.apps.analyze",
                  "pg_analysis.readers", "pg_analysis.offline")
_CHUNK = 1 << 20
#: TVMS table sets a worker keeps for its next cases (:func:`_shared_tables`; the paper preset's: 0.4 MB each).
_TABLES_KEPT = 8
_TABLES: dict[str, MeshStiffnessTables] = {}


@dataclass(frozen=True)
class CaseTask:
    """Everything a worker needs to run one case (picklable; no open files or simulators).

    Attributes
    ----------
    case_id : str
        Name of the recording and of the manifest row.
    base : Config
        The sweep's base configuration.
    overrides : mapping
        The case's changes to ``base`` (axis values, ``sensors.noise_seed``).
    duration, settle : float
        Recorded time, and time simulated before it and not recorded (s).
    fmt : {"bag", "npz"}
        Recording format: rosbag2 directory (MCAP) or ``.npz`` file.
    out : str
        The sweep directory (absolute; with Dask the same path on every worker: a shared filesystem).
    batch : int
        Samples per bag message.
    profile : OperatingProfile, optional
        Speed and load over the recorded time (the settle runs at its start values).
    start_ns : int
        Epoch of the case's t = 0 (ns since 1970-01-01T00:00:00Z), the same for every case of a sweep.
    """

    case_id: str
    base: Config
    overrides: Mapping[str, Any]
    duration: float
    settle: float
    fmt: Format
    out: str
    batch: int = 256
    profile: OperatingProfile | None = None
    start_ns: int = 0


@dataclass
class _Row:
    """A manifest row under construction (:meth:`as_dict` gives its JSON form)."""

    case: str
    parameters: dict[str, Any]
    status: str = "failed"
    error: str = ""
    label: str = ""
    severity: dict[str, Any] | None = None
    faults: dict[str, dict[str, Any]] = field(default_factory=dict)
    path: str = ""
    sha256: str = ""
    kinematics: dict[str, float] = field(default_factory=dict)
    indicators: dict[str, dict[str, float]] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"case": self.case, "status": self.status, "error": self.error, "label": self.label,
                "severity": self.severity, "faults": self.faults, "parameters": json_ready(self.parameters),
                "path": self.path,
                "sha256": self.sha256, "kinematics": self.kinematics, "indicators": self.indicators,
                "config": json_ready(self.config), "timing": {k: round(v, 4) for k, v in self.timing.items()}}


def output_name(case_id: str, fmt: Format) -> str:
    """File or directory name of a case's recording: ``case_0003`` (bag) or ``case_0003.npz``."""
    return case_id if fmt == "bag" else f"{case_id}.npz"


def content_hash(path: str | Path) -> str:
    """SHA-256 of a recording: for each file (the path itself, or every file below the directory), sorted by
    its path relative to ``path``'s parent, that path (UTF-8), a NUL byte, the size (8 bytes, big-endian) and
    the bytes."""
    path = Path(path)
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    digest = hashlib.sha256()
    for file in files:
        digest.update(file.relative_to(path.parent).as_posix().encode() + b"\0")
        digest.update(file.stat().st_size.to_bytes(8, "big"))
        with file.open("rb") as stream:
            while chunk := stream.read(_CHUNK):
                digest.update(chunk)
    return digest.hexdigest()


def run_case(task: CaseTask) -> dict[str, Any]:
    """Run one case and move its recording into ``<out>/cases``.

    Returns
    -------
    dict
        The manifest row: ``status`` ``"ok"``, or ``"failed"`` with ``error`` (the exception's type and message;
        a failure never raises, so one bad case cannot stop a sweep).
    """
    started = time.perf_counter()
    row = _Row(case=task.case_id, parameters=dict(task.overrides))
    scratch = Path(task.out) / PARTIAL_DIR / f"{task.case_id}-{uuid.uuid4().hex}"
    try:
        with _one_thread():
            _run(task, scratch, row)
        row.status = "ok"
    except Exception as exc:  # noqa: BLE001 - recorded in the manifest; the sweep goes on
        row.error = f"{type(exc).__name__}: {exc}"
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    row.timing["total_s"] = time.perf_counter() - started
    return row.as_dict()


def prepare_worker() -> None:
    """Import :data:`WORKER_MODULES`: a worker started ahead of its first case does it (about 2 s) while the
    sweep's parent groups the cases (:func:`tables_key`)."""
    for name in WORKER_MODULES:
        importlib.import_module(name)


def failed_row(task: CaseTask, error: str) -> dict[str, Any]:
    """The manifest row of a case that could not run at all (e.g. its worker died)."""
    return _Row(case=task.case_id, parameters=dict(task.overrides), error=error).as_dict()


def _run(task: CaseTask, scratch: Path, row: _Row) -> None:
    """The steps of :func:`run_case`, filling ``row`` as they go (a failure keeps what was known)."""
    from pg_analysis.offline import channel_indicators

    from ..analyze import tsa_options

    from ...dynamics.model import DynamicModel
    from ..simulate import settled_simulator, simulate

    config = task.base.updated(task.overrides)
    row.config = dict(config)
    row.label, row.severity = fault_label(config)
    row.faults = fault_labels(config)
    start = _start_values(task, config)
    with _timed(row, "model_s"):      # mesh stiffness (TVMS) tables and the dynamic model
        model = DynamicModel.from_values(start, _shared_tables(start))
    row.kinematics = model.kinematics.as_dict()
    with _timed(row, "settle_s"):     # start-up transient, not recorded
        sim = settled_simulator(config, task.settle, task.profile, model=model)
    scratch.mkdir(parents=True)
    name = output_name(task.case_id, task.fmt)
    written = scratch / name
    with _timed(row, "record_s"):     # integration and writing
        simulate(sim, task.duration, profile=task.profile, bag=written if task.fmt == "bag" else None,
                 npz=written if task.fmt == "npz" else None, batch=task.batch, start_ns=task.start_ns)
    row.timing["tables_s"] = float(sim.describe()["table_build_s"])   # part of settle_s and record_s
    with _timed(row, "analysis_s"):
        record, shafts = read_back(written)
        options = tsa_options(written, record, model.kinematics, "auto", recorded=config, shafts=shafts)
        for channel in record.names:
            row.indicators[channel] = channel_indicators(record, channel, kinematics=model.kinematics,
                                                         keep=manifest_indicator, **options)
    with _timed(row, "hash_s"):
        row.sha256 = content_hash(written)
    os.rename(written, Path(task.out) / CASES_DIR / name)
    row.path = f"{CASES_DIR}/{name}"


def read_back(written: Path) -> tuple[AccelRecord, JointStates | None]:
    """A case's recording as its analysis reads it: the accelerations (:func:`pg_analysis.readers.read_any`'s
    record) and, of a bag, its shaft stream (:func:`pg_sim_ros.io.bags.read_joint_states`'s, None when the bag has
    none), the bag opened once and read in one pass (:func:`pg_sim_ros.io.bags.read_bag_streams`).

    Raises
    ------
    ValueError, FileNotFoundError
        As :func:`~pg_analysis.readers.read_any`.
    """
    from pg_analysis.readers import DEFAULT_ACCEL_TOPIC, read_any, stream_record

    from ...io.bags import read_bag_streams
    from ...io.streams import SHAFTS_TOPIC

    if not written.is_dir():
        return read_any(written), None
    streams, joints = read_bag_streams(written, [DEFAULT_ACCEL_TOPIC], [SHAFTS_TOPIC])
    return stream_record(streams[DEFAULT_ACCEL_TOPIC], written), joints.get(SHAFTS_TOPIC)


def tables_key(task: CaseTask) -> str:
    """What a case's TVMS tables depend on (the values of the keys by which
    :meth:`~pg_sim_ros.simulation.solver.Simulator.update` keeps them, at the start of the profile): cases of
    equal keys share their tables on a worker (:func:`_shared_tables`), so the local pool gives them to one worker.

    Raises
    ------
    ConfigError
        When the case's values break a rule (the case itself then fails with it).
    """
    return _values_key(_start_values(task, task.base.updated(task.overrides)))


def _start_values(task: CaseTask, config: Config) -> Config:
    """The case's values at the start of its profile (its own values without a profile)."""
    return config if task.profile is None else config.updated(task.profile.start_values())


def _values_key(values: Config) -> str:
    from ...gears.stiffness import TVMS_PREFIXES

    return repr(sorted((k, v) for k, v in values.items() if k.startswith(TVMS_PREFIXES)))


def _shared_tables(values: Config) -> MeshStiffnessTables:
    """The TVMS tables of ``values``, shared by the cases a worker runs whose values agree in every key the tables
    depend on (e.g. a speed axis): the tables are a function of those keys alone (the rule by which
    :meth:`~pg_sim_ros.simulation.solver.Simulator.update` keeps them), so a case gets the same tables, and the
    same recording, as when it computes them itself. The last :data:`_TABLES_KEPT` are kept."""
    from ...gears.stiffness import mesh_stiffness_tables

    key = _values_key(values)
    tables = _TABLES.pop(key, None) or mesh_stiffness_tables(values)
    _TABLES[key] = tables             # the most recently used last
    while len(_TABLES) > _TABLES_KEPT:
        del _TABLES[next(iter(_TABLES))]
    return tables


@contextmanager
def _timed(row: _Row, name: str) -> Iterator[None]:
    started = time.perf_counter()
    try:
        yield
    finally:
        row.timing[name] = time.perf_counter() - started


@contextmanager
def _one_thread() -> Iterator[None]:
    """numba and BLAS/OpenMP on one thread for the duration (restored afterwards)."""
    import numba
    from threadpoolctl import threadpool_limits

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        with threadpool_limits(limits=1):
            yield
    finally:
        numba.set_num_threads(threads)
