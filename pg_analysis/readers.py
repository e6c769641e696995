"""Acceleration records from bags, messages, ``.npz``, CWRU ``.mat`` and ``.csv`` files, with a time-column check.

Every reader returns an :class:`AccelRecord`: the sample times (s), one column per channel (m/s^2 for the
simulator's streams; whatever the source recorded otherwise), the channel names, the sample rate (Hz) and what
the continuity check found in the time column (gaps, duplicates, missing samples). Records are not
repaired: a gap or a duplicate is reported, so the analysis can decide whether to resample, split or reject. A
NaN or infinite sample is refused (``ValueError`` naming the source, the channel and the sample): no reader returns
one, so no analysis computes a NaN result from it.

The message layout is the one of :mod:`pg_sim_ros.io.bags`: a ``std_msgs/msg/Float64MultiArray`` block of ``n``
samples with ``dim = [("samples", n, n*cols), ("channels", cols, cols)]``, column 0 the time. Streams of the
stream contract version 2 (:mod:`pg_sim_ros.io.contract`: column 0 = k / fs since the segment start, the rate
declared) are checked by sample count (:func:`count_samples`, :class:`SampleCounter`); older streams and files
step by step (:func:`check_time_column`). ROS is not imported here; :func:`read_accel_bag` uses
:mod:`pg_sim_ros.io.bags` (rosbags only).

References
----------
.. [1] ``std_msgs/msg/MultiArrayLayout``, https://github.com/ros2/common_interfaces
.. [2] rosbag2 bag format and ``metadata.yaml``, https://github.com/ros2/rosbag2
"""

from __future__ import annotations

import importlib
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .signal_check import refuse_non_finite

__all__ = ["DEFAULT_ACCEL_TOPIC", "AccelRecord", "SampleCounter", "check_time_column", "count_samples",
           "from_block", "from_messages", "message_block", "read_accel_bag", "read_any", "read_npz",
           "stream_record"]

#: Topic of the simulator's acceleration stream (:data:`pg_sim_ros.io.streams.ACCEL_TOPIC`).
DEFAULT_ACCEL_TOPIC = "/pg_sim/accel"
_LABELS = ("samples", "channels")
_NPZ_KEYS = ("time", "acceleration", "channels", "sample_rate")
_CWRU_CHANNELS = ("drive_end", "fan_end", "base")
#: Largest distance (samples) of ``t fs`` from an integer for a time column on the sample grid ``k / fs``.
GRID_TOLERANCE = 1e-3


@dataclass(frozen=True, eq=False)
class AccelRecord:
    """A multichannel acceleration record.

    Parameters
    ----------
    t : ndarray of float64, shape (n,)
        Sample times (s).
    data : ndarray of float64, shape (n, C)
        One column per channel (m/s^2 unless the source says otherwise).
    names : tuple of str
        Channel names, C of them, unique.
    fs : float
        Sample rate (Hz), finite and > 0.
    gaps : int
        Time steps longer than 1.5 / fs (see :func:`check_time_column`).
    duplicates : int
        Time steps shorter than 0.5 / fs, zero or backwards.
    gap_samples : int
        Samples missing in all the gaps together.
    start_ns : int, optional
        Segment start (ns since the epoch) of a stream of contract version 2, whose ``t`` is the time since it
        (sample k at ``t = k / fs``); None for other sources (``t`` on the source's own clock).

    Raises
    ------
    ValueError
        Inconsistent shapes, names or sample rate.

    Examples
    --------
    >>> record = from_block(np.column_stack([np.arange(4) / 100.0, np.ones(4), np.zeros(4)]), names=("x", "y"))
    >>> record.fs, record.names, record.channel("x").tolist(), record.gaps
    (100.0, ('x', 'y'), [1.0, 1.0, 1.0, 1.0], 0)
    """

    t: NDArray[np.float64]
    data: NDArray[np.float64]
    names: tuple[str, ...]
    fs: float
    gaps: int = 0
    duplicates: int = 0
    gap_samples: int = 0
    start_ns: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", np.asarray(self.t, dtype=np.float64))
        object.__setattr__(self, "data", np.asarray(self.data, dtype=np.float64))
        object.__setattr__(self, "names", tuple(str(name) for name in self.names))
        if self.t.ndim != 1 or self.data.ndim != 2 or self.data.shape[0] != self.t.shape[0]:
            raise ValueError(f"t of shape {self.t.shape} and data of shape {self.data.shape} do not match: expected "
                             "t (n,) and data (n, C)")
        if len(self.names) != self.data.shape[1] or len(set(self.names)) != len(self.names):
            raise ValueError(f"names {self.names} must be {self.data.shape[1]} unique names, one per data column")
        if not (math.isfinite(self.fs) and self.fs > 0):
            raise ValueError(f"fs = {self.fs!r} Hz must be finite and > 0")

    @property
    def samples(self) -> int:
        """Number of samples n."""
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Record length n / fs (s)."""
        return self.samples / self.fs

    def channel(self, name: str) -> NDArray[np.float64]:
        """The column of channel ``name`` (a view), shape (n,).

        Raises
        ------
        ValueError
            If there is no such channel; the message lists the names.
        """
        if name not in self.names:
            raise ValueError(f"no channel {name!r}; this record has {list(self.names)}")
        return self.data[:, self.names.index(name)]


def check_time_column(t: ArrayLike, fs: float) -> tuple[int, int, int]:
    """Count gaps, duplicates and missing samples in a time column.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times (s).
    fs : float
        Nominal sample rate (Hz), > 0.

    Returns
    -------
    gaps : int
        Steps longer than 1.5 / fs.
    duplicates : int
        Steps shorter than 0.5 / fs (repeated or backward times).
    missing_samples : int
        Sum over the gaps of ``round(step fs) - 1``.

    Examples
    --------
    >>> t = np.r_[0:10, 15:20, 19] / 1000.0  # 5 samples missing after t = 9 ms, then 19 ms repeated
    >>> check_time_column(t, 1000.0)
    (1, 1, 5)
    """
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"fs = {fs!r} Hz must be finite and > 0")
    times = np.asarray(t, dtype=np.float64)
    if times.ndim != 1:
        raise ValueError(f"time column of shape {times.shape} must be one-dimensional")
    steps = np.diff(times)
    long = steps > 1.5 / fs
    missing = int(np.sum(np.rint(steps[long] * fs).astype(np.int64) - 1))
    return int(np.count_nonzero(long)), int(np.count_nonzero(steps < 0.5 / fs)), missing


def count_samples(t: ArrayLike, fs: float) -> tuple[int, int, int]:
    """Count gaps, duplicates and missing samples of a time column on the sample grid, by sample count.

    For a stream of contract version 2 (:mod:`pg_sim_ros.io.contract`), whose sample ``k`` is at ``t = k / fs``:
    ``k = round(t fs)`` must advance by one from each sample to the next.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times (s) since the segment start.
    fs : float
        Declared sample rate (Hz), > 0.

    Returns
    -------
    gaps : int
        Steps of k by more than one.
    duplicates : int
        Steps of k by less than one (a repeated or backward sample).
    missing_samples : int
        Sum over the gaps of the step minus one.

    Examples
    --------
    >>> k = np.r_[0:10, 15:20, 19]  # samples 10..14 missing, then 19 repeated
    >>> count_samples(k / 12800.0, 12800.0)
    (1, 1, 5)
    """
    return _index_steps(_sample_index(t, fs))


def _sample_index(t: ArrayLike, fs: float) -> NDArray[np.int64]:
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"fs = {fs!r} Hz must be finite and > 0")
    times = np.asarray(t, dtype=np.float64)
    if times.ndim != 1:
        raise ValueError(f"time column of shape {times.shape} must be one-dimensional")
    return np.rint(times * fs).astype(np.int64)


def _index_steps(k: NDArray[np.int64]) -> tuple[int, int, int]:
    steps = np.diff(k)
    long = steps > 1
    return int(np.count_nonzero(long)), int(np.count_nonzero(steps < 1)), int(np.sum(steps[long] - 1))


@dataclass
class SampleCounter:
    """Continuity of a batched stream, batch after batch: what was received, lost, repeated or malformed.

    Parameters
    ----------
    fs : float
        Declared sample rate (Hz), > 0.
    exact : bool
        The stream follows contract version 2 (column 0 = k / fs since the segment start): continuity by sample
        count, ``k = round(t fs)`` advancing by one per sample within a batch and across batches. Otherwise
        (version 1: seconds on the publisher's clock, epoch times or a rig log's jittering clock) step by step as
        :func:`check_time_column` counts, every batch admitted whole.

    Attributes
    ----------
    batches, samples : int
        Batches and samples admitted (the new samples of partly overlapping batches).
    gaps, missing_samples : int
        Jumps forward between batches and the samples they skip (with ``exact``; else steps over 1.5 / fs).
    duplicates : int
        With ``exact``, batches starting before the next expected sample (a repeat or a step back); else steps under
        0.5 / fs.
    repeated_samples : int
        Samples of overlapping batches already received (``exact``), skipped.
    off_grid : int
        Batches whose time column is not ``k / fs`` with k advancing by one (``exact``), rejected whole.
    first_sample, last_sample : int or None
        k of the first and last admitted samples (``exact``).

    Examples
    --------
    >>> counter = SampleCounter(1000.0)
    >>> [counter.admit(np.arange(a, b) / 1000.0) for a, b in ((0, 10), (15, 20), (18, 25), (10, 12))]
    [0, 0, 2, None]
    >>> counter.gaps, counter.missing_samples, counter.duplicates, counter.repeated_samples, counter.last_sample
    (1, 5, 2, 4, 24)
    >>> counter.first_sample + counter.samples + counter.missing_samples - 1 == counter.last_sample
    True
    """

    fs: float
    exact: bool = True
    batches: int = 0
    samples: int = 0
    gaps: int = 0
    missing_samples: int = 0
    duplicates: int = 0
    repeated_samples: int = 0
    off_grid: int = 0
    first_sample: int | None = None
    last_sample: int | None = None
    _last_time: float | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fs) and self.fs > 0):
            raise ValueError(f"fs = {self.fs!r} Hz must be finite and > 0")

    def admit(self, times: ArrayLike) -> int | None:
        """Check one batch's time column (s); return the row from which its samples are new (0: all of them), or
        None when the batch is to be skipped (off the sample grid, or wholly received already)."""
        t = np.asarray(times, dtype=np.float64)
        if t.size == 0:
            return None
        if not self.exact:
            joined = t if self._last_time is None else np.concatenate([[self._last_time], t])
            gaps, duplicates, missing = check_time_column(joined, self.fs)
            self._count(gaps, missing, t.size)
            self.duplicates += duplicates
            self._last_time = float(t[-1])
            return 0
        k = _sample_index(t, self.fs)
        if np.any(np.abs(t * self.fs - k) > GRID_TOLERANCE) or np.any(np.diff(k) != 1):
            self.off_grid += 1
            return None
        expected = None if self.last_sample is None else self.last_sample + 1
        if expected is not None and int(k[0]) < expected:
            self.duplicates += 1
            skip = min(expected - int(k[0]), t.size)
            self.repeated_samples += skip
            if skip == t.size:
                return None
            self._count(0, 0, t.size - skip)
            self.last_sample = int(k[-1])
            return skip
        if self.first_sample is None:
            self.first_sample = int(k[0])
        jump = 0 if expected is None else int(k[0]) - expected
        self._count(int(jump > 0), jump, t.size)
        self.last_sample = int(k[-1])
        return 0

    def _count(self, gaps: int, missing: int, samples: int) -> None:
        self.gaps += gaps
        self.missing_samples += missing
        self.batches += 1
        self.samples += samples


def _record(t: NDArray[np.float64], data: NDArray[np.float64], names: Sequence[str] | None,
            fs: float | None, source: str, start_ns: int | None = None) -> AccelRecord:
    """Build a record, refusing non-finite times, estimating fs from the median step when not given and checking
    the time column (by sample count for a stream of contract version 2, ``start_ns`` given)."""
    if names is None:
        names = tuple(f"ch{i + 1}" for i in range(data.shape[1]))
    refuse_non_finite(t, data, names, source)
    if fs is None:
        step = float(np.median(np.diff(t))) if t.shape[0] > 1 else math.nan
        if not step > 0:
            raise ValueError(f"{source}: cannot estimate the sample rate from {t.shape[0]} sample times (median "
                             f"step {step!r} s); pass fs in Hz")
        fs = 1.0 / step
    count = check_time_column if start_ns is None else count_samples
    gaps, duplicates, missing = count(t, float(fs))
    return AccelRecord(t=t, data=data, names=tuple(names), fs=float(fs), gaps=gaps, duplicates=duplicates,
                       gap_samples=missing, start_ns=start_ns)


def from_block(block: ArrayLike, names: Sequence[str] | None = None, fs: float | None = None, *,
               source: str = "block") -> AccelRecord:
    """Record of a block whose column 0 is the time.

    Parameters
    ----------
    block : array_like, shape (n, 1 + C)
        Column 0 the sample time (s), then C >= 1 channels.
    names : sequence of str, optional
        Channel names; default ``ch1 .. chC``.
    fs : float, optional
        Sample rate (Hz); default the inverse of the median time step.
    source : str
        What the block is, for error messages (e.g. the file it was read from).

    Returns
    -------
    AccelRecord
        ``t`` and ``data`` are contiguous float64 copies of the block's columns.

    Raises
    ------
    ValueError
        A block of the wrong shape, a NaN or infinite value, or no sample rate to estimate.
    """
    array = np.asarray(block, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] < 2 or array.shape[0] < 1:
        raise ValueError(f"block of shape {array.shape}: expected (n >= 1, 1 + C) with column 0 the time (s) and "
                         "C >= 1 channels")
    return _record(np.ascontiguousarray(array[:, 0]), np.ascontiguousarray(array[:, 1:]), names, fs, source)


def message_block(message: Any, cols: int = -1, index: int = 0) -> NDArray[np.float64]:
    """The (n, cols) block of one ``Float64MultiArray``-like message (``cols = -1``: any width >= 2), a view.

    Raises
    ------
    ValueError
        When the layout is not ``[("samples", n), ("channels", c)]`` with ``n * c`` values (strides and
        ``data_offset`` checked when present) or the width is not ``cols``; the message names message ``index``.
    """
    try:
        dims = list(message.layout.dim)
        data = np.asarray(message.data, dtype=np.float64).reshape(-1)
        labels = tuple(str(d.label) for d in dims)
        sizes = tuple(int(d.size) for d in dims)
    except (AttributeError, TypeError, ValueError) as error:
        raise ValueError(f"message {index}: not a Float64MultiArray-like message (needs layout.dim[i].label, "
                         f".size and .data): {error}") from error
    expected = f"labels {_LABELS}, sizes (n >= 1, c >= 2{'' if cols < 0 else f', c = {cols}'}), n*c values"
    if labels != _LABELS or min(sizes) < 1 or sizes[1] < 2 or cols not in (-1, sizes[1]):
        raise ValueError(f"message {index}: layout labels {labels} and sizes {sizes}; expected {expected}")
    n, width = sizes
    strides = tuple(getattr(d, "stride", None) for d in dims)
    offset = getattr(message.layout, "data_offset", 0)
    if data.size != n * width or offset != 0 or strides not in ((None, None), (n * width, width)):
        raise ValueError(f"message {index}: {data.size} values, data_offset {offset}, strides {strides} for sizes "
                         f"{sizes}; expected {n * width} values, data_offset 0, strides ({n * width}, {width})")
    return data.reshape(n, width)


def from_messages(messages: Sequence[Any], names: Sequence[str] | None = None,
                  fs: float | None = None) -> AccelRecord:
    """Record of ``std_msgs/msg/Float64MultiArray``-like messages, concatenated in order.

    Parameters
    ----------
    messages : sequence
        Objects with ``.layout.dim`` (two entries with ``.label`` ``"samples"`` / ``"channels"`` and ``.size``;
        ``.stride`` and ``.layout.data_offset`` are checked when present) and ``.data`` (row-major block, column
        0 the time in s): rclpy messages, rosbags-deserialized messages or plain stand-ins.
    names : sequence of str, optional
        Channel names (C of them); default ``ch1 .. chC``.
    fs : float, optional
        Sample rate (Hz); default the inverse of the median time step.

    Returns
    -------
    AccelRecord

    Raises
    ------
    ValueError
        No messages, or a message whose layout is not the one above or whose width differs from the first
        message's; the message names the message index.

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> def msg(block):
    ...     dims = [NS(label="samples", size=len(block)), NS(label="channels", size=len(block[0]))]
    ...     return NS(layout=NS(dim=dims), data=[v for row in block for v in row])
    >>> record = from_messages([msg([[0.0, 1.0], [0.5, 2.0]]), msg([[1.0, 3.0]])], names=("a",))
    >>> record.t.tolist(), record.channel("a").tolist(), record.fs
    ([0.0, 0.5, 1.0], [1.0, 2.0, 3.0], 2.0)
    """
    blocks: list[NDArray[np.float64]] = []
    for index, message in enumerate(messages):
        blocks.append(message_block(message, blocks[0].shape[1] if blocks else -1, index))
    if not blocks:
        raise ValueError("no messages: need at least one Float64MultiArray block")
    array = np.concatenate(blocks)
    return _record(np.ascontiguousarray(array[:, 0]), np.ascontiguousarray(array[:, 1:]), names, fs, "messages")


def read_accel_bag(path: str | os.PathLike[str], topic: str = DEFAULT_ACCEL_TOPIC) -> AccelRecord:
    """Read one acceleration stream of a rosbag2 directory.

    Parameters
    ----------
    path : str or os.PathLike
        Bag directory (with ``metadata.yaml``).
    topic : str
        ``std_msgs/msg/Float64MultiArray`` topic, column 0 the time (s).

    Returns
    -------
    AccelRecord
        Names from the stream's columns after ``time``; fs from the recorded sample rate, else from the median
        time step (a bag recorded without ``pg_sim_ros.streams``); for a stream of contract version 2 its
        ``start_ns``, ``t`` the time since it and the continuity counted by sample count.

    Raises
    ------
    ValueError
        Missing topic or bad layout (from :func:`pg_sim_ros.io.bags.read_array_streams`), an empty stream,
        channels recorded in a unit other than m/s^2, or a NaN or infinite sample.
    """
    from pg_sim_ros.io.bags import read_array_streams

    return stream_record(read_array_streams(path, [topic])[topic], path)


def stream_record(stream: Any, path: str | os.PathLike[str]) -> AccelRecord:
    """The record of an acceleration stream read from the bag ``path`` (a
    :class:`pg_sim_ros.io.bags.StreamData`): what :func:`read_accel_bag` returns for it, with its checks (e.g.
    of a stream read together with others, :func:`pg_sim_ros.io.bags.read_bag_streams`).

    Raises
    ------
    ValueError
        As :func:`read_accel_bag`.
    """
    spec, data, topic = stream.spec, stream.data, stream.spec.topic
    if data.shape[0] < 1 or data.shape[1] < 2:
        raise ValueError(f"{path}: topic {topic} holds {data.shape[0]} samples of {data.shape[1]} columns; expected "
                         "at least one sample of a time column and one channel")
    wrong = {c: u for c, u in zip(spec.columns[1:], spec.units[1:]) if u not in ("", "m/s^2")}
    if wrong:
        raise ValueError(f"{path}: topic {topic} records channels {wrong} (column: unit); expected m/s^2")
    fs = spec.sample_rate if math.isfinite(spec.sample_rate) else None
    return _record(np.ascontiguousarray(data[:, 0]), np.ascontiguousarray(data[:, 1:]), spec.columns[1:], fs,
                   f"{path} {topic}", spec.start_ns)


def read_npz(path: str | os.PathLike[str]) -> AccelRecord:
    """Read the ``.npz`` written by ``pgsim simulate --npz`` (:func:`pg_sim_ros.apps.simulate.simulate`).

    Parameters
    ----------
    path : str or os.PathLike
        File with arrays ``time`` (n,) (s), ``acceleration`` (n, C) (m/s^2), ``channels`` (C,) of str and
        ``sample_rate`` (Hz); other arrays (``shaft``, ``config_json``, ...) are ignored.

    Returns
    -------
    AccelRecord

    Raises
    ------
    ValueError
        A required array is missing or the shapes disagree.
    """
    with np.load(path, allow_pickle=False) as archive:
        missing = [key for key in _NPZ_KEYS if key not in archive.files]
        if missing:
            raise ValueError(f"{path}: missing arrays {missing}; a pgsim .npz has {list(_NPZ_KEYS)} (it holds "
                             f"{archive.files})")
        t = np.asarray(archive["time"], dtype=np.float64)
        data = np.asarray(archive["acceleration"], dtype=np.float64)
        names = tuple(str(name) for name in np.atleast_1d(archive["channels"]))
        fs = float(archive["sample_rate"])
    if data.ndim == 1:
        data = data[:, None]
    return _record(t, data, names, fs, str(path))


def _read_csv(path: Path) -> AccelRecord:
    """Comma-separated columns, column 0 the time (s); an optional header row names the channels."""
    with path.open(encoding="utf-8") as handle:
        first = handle.readline().strip()
    fields = [f.strip() for f in first.split(",")]
    try:
        [float(f) for f in fields]
        header = None
    except ValueError:
        header = fields[1:]
    block = np.loadtxt(path, delimiter=",", skiprows=0 if header is None else 1, ndmin=2, dtype=np.float64)
    if header is not None and block.shape[1] != len(header) + 1:
        raise ValueError(f"{path}: header names {len(header) + 1} columns, the rows have {block.shape[1]}")
    return from_block(block, names=header, source=str(path))


def _read_mat(path: Path) -> AccelRecord:
    """CWRU bearing data via :func:`pg_analysis.cwru.read_cwru` (t = arange(n) / fs; values in g, unconverted)."""
    try:
        cwru = importlib.import_module("pg_analysis.cwru")
    except ModuleNotFoundError as error:
        if error.name != "pg_analysis.cwru":
            raise
        raise ValueError(f"{path}: reading .mat files needs pg_analysis.cwru (CWRU bearing data), which is not "
                         "installed") from error
    record = cwru.read_cwru(path)
    present = [(name, np.asarray(getattr(record, name), dtype=np.float64).reshape(-1)) for name in _CWRU_CHANNELS
               if getattr(record, name, None) is not None]
    if not present:
        raise ValueError(f"{path}: no {', '.join(_CWRU_CHANNELS)} channel in the CWRU record")
    lengths = {name: column.size for name, column in present}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"{path}: CWRU channels differ in length {lengths}; cannot build one record")
    fs = float(record.fs)
    n = present[0][1].size
    return _record(np.arange(n) / fs, np.column_stack([column for _, column in present]),
                   tuple(name for name, _ in present), fs, str(path))


def read_any(path: str | os.PathLike[str], topic: str | None = None) -> AccelRecord:
    """Read an acceleration record, choosing the reader from the path.

    Parameters
    ----------
    path : str or os.PathLike
        A rosbag2 directory (has ``metadata.yaml``; :func:`read_accel_bag`), a ``.npz`` (:func:`read_npz`), a
        CWRU ``.mat`` (:func:`pg_analysis.cwru.read_cwru`; channels ``drive_end``, ``fan_end``, ``base`` as
        present, t = arange(n) / fs, values in g as CWRU records them, not converted) or a ``.csv`` (column 0
        the time in s, optional header row of names, values as written).
    topic : str, optional
        Bag topic; default :data:`DEFAULT_ACCEL_TOPIC`. Only for bags.

    Returns
    -------
    AccelRecord

    Raises
    ------
    ValueError
        Unknown kind of path, or ``topic`` given for a file that is not a bag.
    FileNotFoundError
        If ``path`` does not exist.
    """
    source = Path(path)
    if not source.exists():
        raise FileNotFoundError(f"{source} does not exist")
    if source.is_dir():
        if not (source / "metadata.yaml").is_file():
            raise ValueError(f"{source} is a directory without metadata.yaml, not a rosbag2 bag")
        return read_accel_bag(source, DEFAULT_ACCEL_TOPIC if topic is None else topic)
    if topic is not None:
        raise ValueError(f"topic = {topic!r} applies to bags only; {source} is a file")
    suffix = source.suffix.lower()
    if suffix == ".npz":
        return read_npz(source)
    if suffix == ".mat":
        return _read_mat(source)
    if suffix == ".csv":
        return _read_csv(source)
    raise ValueError(f"{source}: unknown kind {suffix!r}; expected a bag directory, .npz, .mat or .csv")
