"""``pgsim sweep``: run every case of a sweep spec (:mod:`.spec`) into one folder with a manifest.

Layout of the output folder ``DIR``::

    DIR/cases/case_0000/          one recording per case (rosbag2 MCAP directory, or case_0000.npz)
    DIR/manifest.json             the spec (axes expanded) and one row per case
    DIR/manifest.csv              the same rows, flattened (one column per JSON path, joined by dots)
    DIR/.partial/                 cases in flight (removed when a sweep ends or starts)

Resumable: a case whose recording exists with the content hash of its ``ok`` row is skipped; every other case
runs (again). Outputs are written atomically (a recording is renamed into ``cases/`` when complete; the
manifest files are replaced whole after each finished case), so an interrupted sweep (Ctrl-C, SIGKILL) loses
at most the cases in flight. A folder belongs to one spec and format: re-running it with another is refused.
One sweep at a time per folder (a lock on ``DIR/.lock``).

Execution: the cases are independent, pure functions of their parameters (:func:`.case.run_case`), run
on a local process pool (``spawn``; default one worker per core) or on a Dask distributed cluster
(``scheduler="tcp://host:port"``; needs ``pip install .[distributed]``). Workers write the recordings
themselves; the client writes the manifest. With Dask, ``DIR`` must therefore be on a filesystem every worker
mounts at the same path (NFS, a cluster filesystem); the client checks each recording is there.
"""

from __future__ import annotations

import csv
import fcntl
import hashlib
import io
import json
import math
import multiprocessing
import os
import shutil
import signal
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from ...errors import PgSimError
from ..process_exit import exit_now_at_exit
from .case import (CASES_DIR, PARTIAL_DIR, CaseTask, Format, content_hash, failed_row, output_name, prepare_worker,
                   run_case, tables_key)
from .spec import SweepSpec, json_ready

__all__ = ["MANIFEST_CSV", "MANIFEST_JSON", "SweepError", "SweepResult", "run_sweep"]

MANIFEST_JSON = "manifest.json"
MANIFEST_CSV = "manifest.csv"
_LOCK = ".lock"
_MANIFEST_VERSION = 1
_MANIFEST_MAX_BYTES = 256 << 20  # a manifest of MAX_CASES rows is about 50 MB


class SweepError(PgSimError, RuntimeError):
    """The sweep cannot run into this folder (another spec's folder, a sweep running there, no scheduler)."""


@dataclass(frozen=True)
class SweepResult:
    """What one :func:`run_sweep` call did.

    Attributes
    ----------
    out : Path
        The sweep folder.
    cases, skipped, ran, failed : int
        Cases of the spec; complete already; run now; failed in the manifest (now or before).
    simulated_s : float
        Recorded seconds of the cases that succeeded now.
    wall_s : float
        Wall time of the call (s).
    """

    out: Path
    cases: int
    skipped: int
    ran: int
    failed: int
    simulated_s: float
    wall_s: float

    @property
    def throughput(self) -> float:
        """Recorded simulated seconds per wall second of this call."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else 0.0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"out": str(self.out), "cases": self.cases, "skipped": self.skipped, "ran": self.ran,
                "failed": self.failed, "simulated_s": self.simulated_s, "wall_s": round(self.wall_s, 3),
                "throughput": round(self.throughput, 3)}


def run_sweep(spec: SweepSpec, out: str | os.PathLike[str], *, workers: int | None = None,
              scheduler: str | None = None, fmt: Format = "bag", batch: int = 256,
              progress: TextIO | None = None) -> SweepResult:
    """Run the cases of ``spec`` not yet complete in ``out``; keep the manifest up to date.

    Parameters
    ----------
    spec : SweepSpec
        The checked spec (:func:`pg_sim_ros.apps.sweep.spec.load_spec`).
    out : path
        Sweep folder (created if missing).
    workers : int, optional
        Local worker processes (default ``os.cpu_count()``, at most one per case to run); not with
        ``scheduler``.
    scheduler : str, optional
        Address of a Dask distributed scheduler, e.g. ``tcp://10.0.0.5:8786``: run the cases on its workers.
    fmt : {"bag", "npz"}
        Recording format.
    batch : int
        Samples per bag message.
    progress : text stream, optional
        Where to print one line per finished case with the ETA (``pgsim sweep``: stderr).

    Raises
    ------
    SweepError
        ``out`` holds another spec's sweep or a running sweep; the scheduler cannot be reached.
    ValueError
        For a bad ``workers``, ``fmt`` or ``batch``.
    """
    if fmt not in ("bag", "npz"):
        raise ValueError(f"format = {fmt!r} must be bag or npz")
    if workers is not None and (scheduler is not None or workers < 1):
        raise ValueError(f"workers = {workers!r} must be >= 1, and is for the local pool only (not with a "
                         "scheduler)")
    if batch < 1:
        raise ValueError(f"batch = {batch} must be >= 1 sample")
    started = time.perf_counter()
    folder = Path(out).resolve()
    folder.mkdir(parents=True, exist_ok=True)
    cases = spec.cases()
    tasks = [CaseTask(case_id=c.case_id, base=spec.base, overrides=c.overrides, duration=spec.duration,
                      settle=spec.settle, fmt=fmt, out=str(folder), batch=batch, profile=spec.profile,
                      start_ns=spec.start_ns) for c in cases]
    header = {"version": _MANIFEST_VERSION, "fingerprint": _fingerprint(tasks), "format": fmt,
              "spec": spec.as_dict()}
    with _locked(folder):
        rows = _read_manifest(folder, header)
        _remove(folder / PARTIAL_DIR)                                 # cases in flight when a sweep was killed
        if (folder / CASES_DIR).is_symlink() or (folder / CASES_DIR).exists() and not (folder / CASES_DIR).is_dir():
            raise SweepError(f"{folder / CASES_DIR}: is not a folder of this sweep (a link or a file); remove it")
        (folder / CASES_DIR).mkdir(exist_ok=True)
        pending = [t for t in tasks if not _complete(folder, t, rows.get(t.case_id))]
        for task in pending:   # a recording without its row, or not matching it: from a killed sweep
            _remove(folder / CASES_DIR / output_name(task.case_id, fmt))
            if rows.get(task.case_id, {}).get("status") == "ok":
                del rows[task.case_id]
        report = _Progress(progress, len(tasks), len(pending))
        simulated = 0.0
        for row in _results(pending, workers, scheduler):
            if row["status"] == "ok" and not (folder / row["path"]).exists():
                row.update(status="failed", error=f"recording {folder / row['path']} not found by the client: the "
                                                  "sweep folder must be one filesystem shared by every worker")
            rows[row["case"]] = row
            _write_manifest(folder, header, [rows[t.case_id] for t in tasks if t.case_id in rows])
            simulated += spec.duration if row["status"] == "ok" else 0.0
            report.case(row)
        if pending:
            _remove(folder / PARTIAL_DIR)                               # the cases' emptied scratch folders
    failed = sum(1 for row in rows.values() if row["status"] != "ok")
    return SweepResult(out=folder, cases=len(tasks), skipped=len(tasks) - len(pending), ran=len(pending),
                       failed=failed, simulated_s=simulated, wall_s=time.perf_counter() - started)


def _fingerprint(tasks: Sequence[CaseTask]) -> str:
    """SHA-256 of everything a sweep's recordings depend on: base, cases, times, format, batch, profile, start."""
    document = [{"case": t.case_id, "base": dict(t.base), "overrides": dict(t.overrides), "duration": t.duration,
                 "settle": t.settle, "format": t.fmt, "batch": t.batch,
                 "profile": None if t.profile is None else t.profile.as_dict(), "start_ns": t.start_ns}
                for t in tasks]
    text = json.dumps(json_ready(document), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


@contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``DIR/.lock`` (released by the OS if the process dies; the file is never
    rewritten, so a sweep with nothing to do changes nothing)."""
    fd = os.open(folder / _LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"{folder}: another pgsim sweep is running into this folder") from None
        yield
    finally:
        os.close(fd)


def _read_manifest(folder: Path, header: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Rows of an existing manifest by case id ({} without one); refuses another spec's or format's folder, and a
    manifest that is not one (too large, not JSON, rows without a case id)."""
    path = folder / MANIFEST_JSON
    if not path.exists():
        return {}
    try:
        if path.stat().st_size > _MANIFEST_MAX_BYTES:
            raise ValueError(f"larger than {_MANIFEST_MAX_BYTES} bytes")
        document = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(document, dict):
            raise ValueError("not a JSON object")
        rows = {str(row["case"]): row for row in document["cases"] if isinstance(row, dict)}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SweepError(f"{path}: not a pgsim sweep manifest ({' '.join(str(exc).split())[:200]}); give a new "
                         "--out, or remove the file to start the sweep again") from None
    if document.get("fingerprint") != header["fingerprint"]:
        raise SweepError(f"{folder} holds a sweep of another spec or format ({path} differs in its cases, base "
                         "configuration, duration, settle or format); give a new --out, or the spec and "
                         "--format it was made with")
    return rows


def _complete(folder: Path, task: CaseTask, row: Mapping[str, Any] | None) -> bool:
    """Whether a case's row is ``ok`` and its recording exists with the recorded content hash.

    The recording's place follows from the case id and the format, never from the row: a manifest is a file in
    a writable folder, so its ``path`` is only accepted when it names that place (not ``../..``, an absolute
    path or ``/dev/zero``), and a recording that is, or holds, a symbolic link is not complete.
    """
    expected = f"{CASES_DIR}/{output_name(task.case_id, task.fmt)}"
    if row is None or row.get("status") != "ok" or row.get("path") != expected:
        return False
    path = folder / expected
    links = path.is_symlink() or (path.is_dir() and any(p.is_symlink() for p in path.rglob("*")))
    return path.exists() and not links and content_hash(path) == str(row.get("sha256"))


def _remove(path: Path) -> None:
    """Delete a file or folder; a symbolic link itself, never what it points to."""
    if path.is_symlink() or path.is_file():
        path.unlink()
    elif path.is_dir():
        shutil.rmtree(path)


def _write_manifest(folder: Path, header: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> None:
    """``manifest.json`` and ``manifest.csv``, each written to a temporary file and renamed over the old one."""
    document = {**header, "cases": list(rows)}
    flat = [dict(_flatten(row)) for row in rows]
    columns = list(dict.fromkeys(name for row in flat for name in row))
    table = io.StringIO()
    writer = csv.DictWriter(table, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(flat)
    _replace(folder / MANIFEST_CSV, table.getvalue())
    _replace(folder / MANIFEST_JSON, json.dumps(document, indent=1) + "\n")


def _replace(path: Path, text: str) -> None:
    temporary = path.with_name(f".{path.name}.tmp")
    temporary.write_text(text)
    os.replace(temporary, path)


def _flatten(row: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    """CSV cells of a row: nested keys joined by dots; lists as JSON, None as empty."""
    for key, value in row.items():
        if isinstance(value, Mapping):
            yield from _flatten(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", json.dumps(value) if isinstance(value, list) else value


def _results(tasks: Sequence[CaseTask], workers: int | None, scheduler: str | None) -> Iterator[dict[str, Any]]:
    """Manifest rows of ``tasks`` as they finish, on the local pool or the Dask cluster."""
    if not tasks:
        return iter(())
    if scheduler is not None:
        return _dask_results(tasks, scheduler)
    return _local_results(tasks, min(workers or os.cpu_count() or 1, len(tasks)))


def _local_results(tasks: Sequence[CaseTask], workers: int,
                   run: Callable[[CaseTask], dict[str, Any]] = run_case) -> Iterator[dict[str, Any]]:
    """Rows of ``tasks`` run by ``run`` on ``workers`` local processes, each fed one case at a time by a
    :class:`_Dispatch` (the cases of one TVMS table set to one worker). A worker that dies fails its case; the
    cases it would have run go to the others (all fail only when every worker has died). The workers start, and
    import what a case needs (:func:`~.case.prepare_worker`), while the cases are grouped."""
    context = multiprocessing.get_context("spawn")
    running: dict[Future[dict[str, Any]], tuple[int, CaseTask]] = {}
    with ExitStack() as stack:
        pools = [stack.enter_context(ProcessPoolExecutor(max_workers=1, mp_context=context,
                                                         initializer=_start_worker)) for _ in range(workers)]
        for pool in pools:   # a failure shows with the worker's first case (BrokenProcessPool, or its error)
            pool.submit(prepare_worker)
        dispatch = _Dispatch(tasks, workers)

        def submit(worker: int) -> None:
            task = dispatch.next_for(worker)
            if task is None:
                return
            try:
                running[pools[worker].submit(run, task)] = (worker, task)
            except BrokenProcessPool:  # the worker died with its last case: the others take its cases
                dispatch.retire(worker, task)
                for other in range(workers):
                    if other not in {w for w, _ in running.values()}:
                        submit(other)

        try:
            for worker in range(workers):
                submit(worker)
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    worker, task = running.pop(future)
                    submit(worker)   # before the row is handed on: the worker runs while the manifest is written
                    yield _row(future, task)
            for task in dispatch.unassigned():  # every worker died
                yield failed_row(task, "worker failed: every worker process of the sweep died")
        finally:
            for future in running:
                future.cancel()


class _Dispatch:
    """Which case each local worker runs next: the cases grouped by the TVMS tables they share
    (:func:`~pg_sim_ros.apps.sweep.case.tables_key`; in spec order within a group), a group to one worker, so a
    worker builds each table set once, whatever the order of the axes. A worker whose group is done takes the next
    group; when none is left it takes the second half of the largest remaining group (balance over table
    builds). A case whose values break a rule is a group of its own (it fails on its worker with its error)."""

    def __init__(self, tasks: Sequence[CaseTask], workers: int) -> None:
        groups: dict[str, deque[CaseTask]] = {}
        for task in tasks:
            try:
                key = tables_key(task)
            except Exception:  # noqa: BLE001 - the case fails in its worker, with its error in the manifest
                key = f"case {task.case_id}"
            groups.setdefault(key, deque()).append(task)
        self._waiting = deque(groups.values())
        self._current: list[deque[CaseTask]] = [deque() for _ in range(workers)]
        self._retired: set[int] = set()

    def next_for(self, worker: int) -> CaseTask | None:
        """The next case of ``worker`` (None: nothing left for it)."""
        if worker in self._retired:
            return None
        if not self._current[worker]:
            if self._waiting:
                self._current[worker] = self._waiting.popleft()
            else:
                largest = max(self._current, key=len)
                if len(largest) < 2:   # one case left at most: its own worker runs it
                    return None
                half = deque(largest.pop() for _ in range(len(largest) // 2))
                half.reverse()
                self._current[worker] = half
        return self._current[worker].popleft()

    def retire(self, worker: int, task: CaseTask) -> None:
        """``worker`` has died before ``task``: give that case and the rest of its group to the other workers."""
        self._retired.add(worker)
        self._current[worker].appendleft(task)
        self._waiting.appendleft(self._current[worker])
        self._current[worker] = deque()

    def unassigned(self) -> list[CaseTask]:
        """The cases no worker has taken."""
        return [task for group in (*self._waiting, *self._current) for task in group]


def _dask_results(tasks: Sequence[CaseTask], scheduler: str) -> Iterator[dict[str, Any]]:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise SweepError("--scheduler needs Dask distributed: pip install 'pg_sim_ros[distributed]'") from None
    try:
        client = Client(scheduler, timeout="20s")  # type: ignore[no-untyped-call]
    except OSError as exc:
        raise SweepError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({exc})") from None
    with client:
        futures = {client.submit(run_case, task, pure=False): task for task in tasks}
        try:
            for future in dask_completed(list(futures)):  # type: ignore[no-untyped-call]
                yield _row(future, futures[future])
        finally:
            client.cancel(list(futures))  # type: ignore[no-untyped-call]


def _row(future: Any, task: CaseTask) -> dict[str, Any]:
    """The row a finished future returned, or a failed row when the worker itself failed (killed, lost)."""
    try:
        row: dict[str, Any] = future.result()
        return row
    except Exception as exc:  # noqa: BLE001 - the worker died or was lost: record it, the sweep goes on
        return failed_row(task, f"worker failed: {type(exc).__name__}: {exc}")


def _start_worker() -> None:
    """Local worker initializer: on Linux, die (SIGKILL) when the sweep process dies, so that no orphan writes
    into the folder after a SIGKILL of the sweep; and exit without the interpreter's teardown once the pool is done
    with the worker (:func:`~pg_sim_ros.apps.process_exit.exit_now_at_exit`: the pool waits for that exit, about
    0.25 s each with the kernels loaded)."""
    exit_now_at_exit()
    if sys.platform.startswith("linux"):
        import ctypes

        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)


class _Progress:
    """One stderr line per finished case: count, case, status, failures, elapsed time and ETA."""

    def __init__(self, stream: TextIO | None, total: int, pending: int) -> None:
        self.stream, self.pending, self.done, self.failed = stream, pending, 0, 0
        self.started = time.perf_counter()
        self._print(f"sweep: {total} cases, {total - pending} complete already, {pending} to run")

    def case(self, row: Mapping[str, Any]) -> None:
        self.done += 1
        self.failed += row["status"] != "ok"
        elapsed = time.perf_counter() - self.started
        eta = elapsed / self.done * (self.pending - self.done)
        status = "ok" if row["status"] == "ok" else f"FAILED ({row['error']})"
        self._print(f"sweep: [{self.done}/{self.pending}] {row['case']} {status}; {self.failed} failed, elapsed "
                    f"{_clock(elapsed)}, ETA {_clock(eta)}")

    def _print(self, text: str) -> None:
        if self.stream is not None:
            print(text, file=self.stream, flush=True)


def _clock(seconds: float) -> str:
    """``m:ss`` (or ``h:mm:ss``)."""
    total = int(math.ceil(seconds))
    hours, rest = divmod(total, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else f"{rest // 60}:{rest % 60:02d}"
