"""rosbag2 (MCAP storage) recording and reading of sampled array streams.

A block of ``n`` samples is a float64 array of shape ``(n, cols)``: column 0 is the sample time (s), the other
columns are channels (e.g. accelerations in m/s^2). Each block is one ``std_msgs/msg/Float64MultiArray``
message with the layout::

    dim[0] = (label="samples",  size=n,    stride=n*cols)
    dim[1] = (label="channels", size=cols, stride=cols)
    data_offset = 0, data = block in row-major (C) order

No metadata is carried in the labels or in ``data_offset``; column names, units (SI), sample rate (Hz) and the
message and sample counts of every stream are stored as JSON under the bag's ``custom_data`` key
``pg_sim_ros.streams``, one entry per topic (:meth:`StreamSpec.entry`). A stream of the stream contract version 2
(:mod:`pg_sim_ros.io.contract`) adds ``contract`` (2), ``start_ns`` (its segment start, integer ns), ``segment``
(its id) and ``batch_size``: its column 0 is then ``k / fs``, the time since ``start_ns``, and a message's log time
``start_ns + round(k 1e9 / fs)`` of its first sample. An entry without ``contract`` is version 1 (written before the
contract): column 0 in seconds on the writer's clock. Bags are written with rosbags (rosbag2 format version 9,
MCAP storage, optional zstd chunk compression), offer reliable QoS, and can be opened by ``ros2 bag``, the ``mcap``
library and Foxglove; the messages' CDR and the writers' typestore are those of :mod:`pg_sim_ros.io.cdr`.

References
----------
.. [1] rosbag2 bag format and ``metadata.yaml``, https://github.com/ros2/rosbag2
.. [2] MCAP file format specification, https://mcap.dev/spec
.. [3] ``std_msgs/msg/MultiArrayLayout``, https://github.com/ros2/common_interfaces
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

from .bag_open import open_bag
from .cdr import JOINT_STATE, MSGTYPE, array_message_cdr, array_message_parts, joint_state_cdr, writer_typestore
from .cdr import LABELS as _LABELS
from .mcap_records import write_mcap_message, writes_in_parts
from .contract import (CONTRACT_VERSION, LEGACY_CONTRACT, StreamInfo, StreamLayout, check_layout, sample_time_ns,
                       stream_topic)
from .writer_lock import WriterLock

__all__ = ["ArrayStreamBagWriter", "JointStates", "StreamData", "StreamSpec", "array_message_cdr", "describe_segment",
           "joint_state_cdr", "read_array_streams", "read_bag_streams", "read_custom_data", "read_joint_states",
           "segment_specs"]

STREAMS_KEY = "pg_sim_ros.streams"
#: zstd level of the MCAP chunks :class:`ArrayStreamBagWriter` writes (rosbags' own is zstd's default, 3). On a
#: ``pgsim simulate`` bag (paper preset, 1234 r/min: accelerations, shafts, ground truth) level 1 compresses to
#: 0.36 of the message bytes at 270 MB/s, level 3 to 0.33 at 110 MB/s: 10 % larger bags for 2.3 times less CPU
#: (level 3 was a seventh of the recording's time). Any zstd reader decodes every level.
ZSTD_LEVEL = 1
_TOPIC_RE = re.compile(r"(/[A-Za-z_][A-Za-z0-9_]*)+")
_INFINITE = QosTime(9223372036, 854775807)  # rmw's "infinite" duration, as rosbag2 (Jazzy) writes it
_RELIABLE = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, _INFINITE,
                _INFINITE, QosLiveliness.AUTOMATIC, _INFINITE, False)
#: PyYAML's safe loader, its C (LibYAML) version where built: the same documents 15 times faster (a bag's
#: ``metadata.yaml`` with its custom data: 3 ms against 42 ms).
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclass(frozen=True)
class StreamSpec:
    """Description of one recorded stream (one topic).

    Parameters
    ----------
    topic : str
        Absolute ROS topic name, e.g. ``"/pg_sim/accel"``.
    columns : tuple of str
        Column names; the writer requires ``columns[0] == "time"``.
    units : tuple of str
        Unit of each column (SI, e.g. ``"m/s^2"``); the writer requires ``units[0] == "s"``.
    sample_rate : float
        Sample rate (Hz), > 0; ``nan`` only for a stream of a foreign bag whose rate cannot be estimated.
    description : str
        Free text.
    start_ns : int, optional
        Segment start (ns since the epoch; 0 for simulation time) of a stream of contract version 2, whose column
        0 is the time since it (sample k at k / fs); None for version 1 (column 0 on the writer's own clock).
    segment : str
        Segment id (version 2; :func:`pg_sim_ros.io.contract.segment_id`).
    batch_size : int
        Samples per message (version 2; 0: not fixed, or taken from the first message by the writers).
    """

    topic: str
    columns: tuple[str, ...]
    units: tuple[str, ...]
    sample_rate: float
    description: str = ""
    start_ns: int | None = None
    segment: str = ""
    batch_size: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.topic, str) or not _TOPIC_RE.fullmatch(self.topic):
            raise ValueError(f"topic {self.topic!r} is not an absolute ROS topic name: it must start with '/' "
                             "and every segment must match [A-Za-z_][A-Za-z0-9_]*")
        object.__setattr__(self, "columns", tuple(self.columns))
        object.__setattr__(self, "units", tuple(self.units))
        if len(self.units) != len(self.columns):
            raise ValueError(f"{self.topic}: need one unit per column, got columns {self.columns} and units "
                             f"{self.units}")
        if not (self.sample_rate > 0 or math.isnan(self.sample_rate)):
            raise ValueError(f"{self.topic}: sample_rate = {self.sample_rate!r} Hz must be > 0")
        if self.start_ns is not None and (isinstance(self.start_ns, bool) or not isinstance(self.start_ns, int)
                                          or self.start_ns < 0):
            raise ValueError(f"{self.topic}: start_ns = {self.start_ns!r} must be an integer >= 0 (ns) or None")
        if isinstance(self.batch_size, bool) or not isinstance(self.batch_size, int) or self.batch_size < 0:
            raise ValueError(f"{self.topic}: batch_size = {self.batch_size!r} must be an int >= 0")

    @property
    def contract(self) -> int:
        """Stream contract version: 2 with a segment start, else 1 (:mod:`pg_sim_ros.io.contract`)."""
        return LEGACY_CONTRACT if self.start_ns is None else CONTRACT_VERSION

    def check_writable(self) -> None:
        """Raise ValueError unless the writers can record this stream (column 0 'time' in 's', finite rate)."""
        check_layout(self.topic, self.columns, self.units, self.sample_rate)

    def log_time_ns(self, first_time: float) -> int:
        """Log time (ns) of a message whose first sample is at ``first_time`` (s, column 0): under version 2
        ``start_ns + round(k 1e9 / fs)`` with ``k = round(first_time fs)``, under version 1
        ``round(first_time 1e9)``."""
        if self.start_ns is None:
            return round(first_time * 1e9)
        return sample_time_ns(self.start_ns, round(first_time * self.sample_rate), self.sample_rate)

    def entry(self, messages: int, samples: int, batch_size: int = 0) -> dict[str, Any]:
        """The ``pg_sim_ros.streams`` entry of this stream with its counts (``batch_size``: the one written, when the
        spec leaves it open)."""
        entry: dict[str, Any] = {"columns": list(self.columns), "units": list(self.units),
                                 "sample_rate": self.sample_rate, "description": self.description,
                                 "messages": messages, "samples": samples}
        if self.start_ns is not None:
            entry.update(contract=CONTRACT_VERSION, start_ns=self.start_ns, segment=self.segment,
                         batch_size=self.batch_size or batch_size)
        return entry

    @classmethod
    def from_entry(cls, topic: str, entry: Mapping[str, Any]) -> StreamSpec:
        """The spec of a ``pg_sim_ros.streams`` entry (version 1 without ``contract``).

        Raises
        ------
        ValueError
            For a contract version this package does not read, or an entry that breaks the rules above.
        """
        contract = entry.get("contract", LEGACY_CONTRACT)
        if contract not in (LEGACY_CONTRACT, CONTRACT_VERSION):
            raise ValueError(f"{topic}: {STREAMS_KEY} declares stream contract {contract!r}; this package reads "
                             f"versions {LEGACY_CONTRACT} and {CONTRACT_VERSION}")
        exact = contract == CONTRACT_VERSION
        try:
            return cls(topic, tuple(entry["columns"]), tuple(entry["units"]), entry["sample_rate"],
                       entry.get("description", ""), entry["start_ns"] if exact else None,
                       str(entry.get("segment", "")) if exact else "", int(entry.get("batch_size", 0)) if exact else 0)
        except (KeyError, TypeError) as exc:
            raise ValueError(f"{topic}: the {STREAMS_KEY} entry {entry} lacks or mistypes {exc}; a version "
                             f"{contract} entry has columns, units, sample_rate"
                             + (", start_ns, segment, batch_size" if exact else "")) from None


def describe_segment(specs: Sequence[StreamSpec], source: str) -> StreamInfo:
    """The live description (``stream_info``) of the streams of one segment, by role (a topic's last name).

    Raises
    ------
    ValueError
        Without specs, or when they do not share one segment start and id.
    """
    starts = {(spec.start_ns, spec.segment) for spec in specs}
    if len(starts) != 1:
        raise ValueError(f"streams {[spec.topic for spec in specs]} do not share one segment start and id: {starts}")
    ((start_ns, segment),) = starts
    layouts = {spec.topic.rpartition("/")[2]: StreamLayout(spec.sample_rate, spec.columns, spec.units,
                                                           spec.batch_size) for spec in specs}
    return StreamInfo(segment or f"{source}@{start_ns or 0}", start_ns or 0, layouts, source,
                      LEGACY_CONTRACT if start_ns is None else CONTRACT_VERSION)


def segment_specs(info: StreamInfo, topic: str, description: str = "") -> dict[str, StreamSpec]:
    """The stream specs (by topic) that the description ``info`` received on the topic ``topic`` declares."""
    exact = info.contract >= CONTRACT_VERSION
    return {stream_topic(topic, role): StreamSpec(stream_topic(topic, role), layout.columns, layout.units,
                                                  layout.sample_rate, description, info.start_ns if exact else None,
                                                  info.segment if exact else "", layout.batch_size if exact else 0)
            for role, layout in info.streams.items()}


@dataclass(frozen=True)
class StreamData:
    """One stream read back from a bag.

    Attributes
    ----------
    spec : StreamSpec
        The stream description (estimated for a bag recorded without ``pg_sim_ros.streams``).
    stamps_ns : ndarray of int64, shape (messages,)
        Log time of each message (ns).
    data : ndarray of float64, shape (samples, cols)
        All blocks concatenated in order; column 0 is the time (s).
    """

    spec: StreamSpec
    stamps_ns: NDArray[np.int64]
    data: NDArray[np.float64]


class ArrayStreamBagWriter:
    """Record array streams into a new rosbag2 directory (MCAP storage); a context manager.

    Parameters
    ----------
    path : str or os.PathLike
        Bag directory to create; it must not exist.
    streams : sequence of StreamSpec
        One per topic; column 0 must be ``"time"`` in ``"s"`` and the sample rate finite (Hz). A spec of contract
        version 2 without a batch size gets its first message's.
    custom_data : mapping of str to str, optional
        Extra ``custom_data`` entries of the bag (e.g. ``pg_sim_ros.config``); ``pg_sim_ros.streams`` is reserved.
    compress : bool
        zstd compression of the MCAP chunks, at level :data:`ZSTD_LEVEL`.
    joint_state_topics : sequence of str
        Topics of ``sensor_msgs/msg/JointState`` messages (:meth:`write_joint_state`), e.g. shaft angles.

    Raises
    ------
    FileExistsError
        If ``path`` exists.
    ValueError
        If a stream breaks the rules above, a topic repeats, or custom_data is not str to str.

    Examples
    --------
    >>> import tempfile
    >>> spec = StreamSpec("/pg_sim/accel", ("time", "a_x"), ("s", "m/s^2"), 12800.0)
    >>> block = np.column_stack([np.arange(4) / 12800.0, [0.1, -0.2, 0.3, 0.0]])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     with ArrayStreamBagWriter(f"{tmp}/bag", [spec]) as bag:
    ...         bag.write("/pg_sim/accel", block)
    ...     read = read_array_streams(f"{tmp}/bag")["/pg_sim/accel"]
    >>> bool(np.array_equal(read.data, block)), read.spec == spec
    (True, True)
    """

    def __init__(self, path: str | os.PathLike[str], streams: Sequence[StreamSpec], *,
                 custom_data: Mapping[str, str] | None = None, compress: bool = True,
                 joint_state_topics: Sequence[str] = ()) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists already, not overwriting; choose a new bag directory")
        self._specs: dict[str, StreamSpec] = {}
        for spec in streams:
            spec.check_writable()
            if spec.topic in self._specs:
                raise ValueError(f"topic {spec.topic!r} is given twice in streams")
            self._specs[spec.topic] = spec
        self._custom = dict(custom_data or {})
        for key, value in self._custom.items():
            if not isinstance(key, str) or not isinstance(value, str) or key == STREAMS_KEY:
                raise ValueError(f"custom_data[{key!r}] = {value!r}: keys and values must be str and "
                                 f"{STREAMS_KEY!r} is reserved")
        self._counts = {topic: [0, 0, 0] for topic in self._specs}  # messages, samples, first message's samples
        self._last_stamp: dict[str, int] = {}
        writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.open()
        if compress and getattr(writer.storage, "compression", "") == "zstd":   # rosbags' MCAP storage: its level
            writer.storage.compressor = partial(writer.storage.compressor, level=ZSTD_LEVEL)
        self._in_parts = writes_in_parts(writer.storage)   # messages handed over in parts: faster, the same bytes
        if self._in_parts:
            writer.storage.write = partial(write_mcap_message, writer.storage)
        self._lock = WriterLock(self.path)  # a repair leaves the bag alone while this writer lives
        self._lock.acquire()
        self._writer: Writer | None = writer
        self._connections = {topic: writer.add_connection(topic, MSGTYPE, typestore=writer_typestore(),
                                                          offered_qos_profiles=[_RELIABLE])
                             for topic in self._specs}
        for topic in joint_state_topics:
            if topic in self._connections or not _TOPIC_RE.fullmatch(topic):
                raise ValueError(f"joint state topic {topic!r} repeats a topic or is not an absolute ROS name")
            self._connections[topic] = writer.add_connection(topic, JOINT_STATE, typestore=writer_typestore(),
                                                             offered_qos_profiles=[_RELIABLE])

    @property
    def counts(self) -> dict[str, tuple[int, int]]:
        """Messages and samples written so far, per topic: ``{topic: (messages, samples)}``."""
        return {topic: (messages, samples) for topic, (messages, samples, _) in self._counts.items()}

    def write(self, topic: str, block: ArrayLike, stamp_ns: int | None = None) -> None:
        """Write one block of samples as one message.

        Parameters
        ----------
        topic : str
            One of the stream topics.
        block : array_like, shape (n, cols)
            Finite samples, n >= 1; column 0 is the time (s). Converted to float64.
        stamp_ns : int, optional
            Log time (ns), >= 0 and increasing per topic; defaults to the first sample's time,
            :meth:`StreamSpec.log_time_ns` (``round(block[0, 0] * 1e9)`` for a stream of contract version 1).

        Raises
        ------
        ValueError
            Unknown topic, wrong shape, non-finite values, or a stamp not after the previous one of the topic.
        RuntimeError
            If the bag is closed.
        """
        if self._writer is None:
            raise RuntimeError(f"bag {self.path} is closed; open a new ArrayStreamBagWriter to write more")
        if topic not in self._specs:
            raise ValueError(f"unknown topic {topic!r}; this bag records {sorted(self._specs)}")
        spec = self._specs[topic]
        array = np.ascontiguousarray(block, dtype=np.float64)
        cols = len(spec.columns)
        if array.ndim != 2 or array.shape[0] < 1 or array.shape[1] != cols:
            raise ValueError(f"{topic}: block shape {array.shape} does not match expected (n >= 1, {cols}) "
                             f"for columns {spec.columns}")
        if not np.isfinite(array).all():
            bad = np.argwhere(~np.isfinite(array))
            raise ValueError(f"{topic}: block has {len(bad)} non-finite values, first at [row, col] = "
                             f"{bad[0].tolist()}: {array[tuple(bad[0])]}")
        stamp = spec.log_time_ns(float(array[0, 0])) if stamp_ns is None else int(stamp_ns)
        last = self._last_stamp.get(topic, -1)
        if stamp <= last:
            raise ValueError(f"{topic}: stamp {stamp} ns must be >= 0 and after the previous stamp {last} ns")
        n = array.shape[0]
        self._writer.write(self._connections[topic], stamp, self._message(array))
        self._last_stamp[topic] = stamp
        counts = self._counts[topic]
        counts[2] = counts[2] or n
        counts[0] += 1
        counts[1] += n

    def write_joint_state(self, topic: str, stamp_ns: int, names: Sequence[str], positions: Sequence[float],
                          velocities: Sequence[float], efforts: Sequence[float]) -> None:
        """Write one ``sensor_msgs/msg/JointState`` (header stamp = log time = ``stamp_ns``; rad, rad/s, N m)."""
        if self._writer is None:
            raise RuntimeError(f"bag {self.path} is closed; open a new ArrayStreamBagWriter to write more")
        if topic not in self._connections or topic in self._specs:
            raise ValueError(f"{topic!r} is not a joint state topic of this bag")
        self._writer.write(self._connections[topic], int(stamp_ns),
                           joint_state_cdr(stamp_ns, names, positions, velocities, efforts))

    def _message(self, array: NDArray[np.float64]) -> bytes | tuple[bytes, NDArray[np.float64]]:
        """The serialized message of a block: in parts for the MCAP storage (:func:`_write_mcap_message`), else
        as bytes."""
        return array_message_parts(array) if self._in_parts else array_message_cdr(array)

    def set_custom_data(self, key: str, value: str) -> None:
        """Add or replace one ``custom_data`` entry (written on :meth:`close`), e.g. what is known only at the end.

        Raises
        ------
        ValueError
            If ``key`` or ``value`` is not a str or ``key`` is ``pg_sim_ros.streams``.
        RuntimeError
            If the bag is closed.
        """
        if self._writer is None:
            raise RuntimeError(f"bag {self.path} is closed; custom_data can only be set before close()")
        if not isinstance(key, str) or not isinstance(value, str) or key == STREAMS_KEY:
            raise ValueError(f"custom_data[{key!r}] = {value!r}: keys and values must be str and {STREAMS_KEY!r} "
                             "is reserved")
        self._custom[key] = value

    def close(self) -> None:
        """Write the stream descriptions (with counts) and ``custom_data``, then close the bag; idempotent."""
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        streams = {topic: spec.entry(*self._counts[topic]) for topic, spec in self._specs.items()}
        for key, value in {**self._custom, STREAMS_KEY: json.dumps(streams)}.items():
            writer.set_custom_data(key, value)
        writer.close()
        self._lock.release()

    def __enter__(self) -> ArrayStreamBagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()  # also on an exception, so that the messages written so far stay readable


@dataclass(frozen=True)
class JointStates:
    """``sensor_msgs/msg/JointState`` messages of one topic: names and (messages, joints) arrays."""

    stamps_ns: NDArray[np.int64]
    names: tuple[str, ...]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]


def read_joint_states(path: str | os.PathLike[str], topic: str) -> JointStates:
    """Read the JointState messages of ``topic`` (all with the same joint names) from a rosbag2 directory."""
    joints = read_bag_streams(path, (), [topic])[1]
    if topic not in joints:
        raise ValueError(f"{path}: no {JOINT_STATE} topic {topic!r}")
    return joints[topic]


def read_custom_data(path: str | os.PathLike[str]) -> dict[str, str]:
    """Return the ``custom_data`` of a rosbag2 directory (``{}`` if it has none).

    Read from ``metadata.yaml`` (``rosbag2_bagfile_information.custom_data``): rosbags' ``AnyReader`` does
    not expose it.

    Raises
    ------
    FileNotFoundError
        If ``path/metadata.yaml`` does not exist.
    """
    return _custom_data(_metadata(path))


def _metadata(path: str | os.PathLike[str]) -> Any:
    """The parsed ``metadata.yaml`` of a rosbag2 directory (:data:`_SAFE_LOADER`)."""
    return yaml.load((Path(path) / "metadata.yaml").read_text(encoding="utf-8"), Loader=_SAFE_LOADER)  # noqa: S506


def _custom_data(metadata: Any) -> dict[str, str]:
    """The ``custom_data`` of a parsed ``metadata.yaml``."""
    return {str(k): str(v) for k, v in (metadata["rosbag2_bagfile_information"].get("custom_data") or {}).items()}


def read_array_streams(path: str | os.PathLike[str], topics: Sequence[str] | None = None) -> dict[str, StreamData]:
    """Read ``Float64MultiArray`` streams of a rosbag2 directory into arrays.

    Parameters
    ----------
    path : str or os.PathLike
        Bag directory (with ``metadata.yaml``).
    topics : sequence of str, optional
        Topics to read; default the streams the bag describes (``pg_sim_ros.streams``) or, without that
        description, every ``std_msgs/msg/Float64MultiArray`` topic of the bag.

    Returns
    -------
    dict of str to StreamData
        Per topic. Without ``pg_sim_ros.streams`` (a bag recorded elsewhere) the columns are named
        ``("col0", ...)``, the units are ``""`` and the sample rate (Hz) is the inverse of the median step of
        column 0 (``nan`` with fewer than two samples or a non-increasing column 0).

    Raises
    ------
    ValueError
        A requested topic is missing or of another type; a message's layout is not the samples/channels layout
        above (labels, sizes, strides, data length, column count); the counts in ``pg_sim_ros.streams`` disagree.
    """
    return read_bag_streams(path, topics)[0]


def read_bag_streams(path: str | os.PathLike[str], topics: Sequence[str] | None = None,
                     joint_topics: Sequence[str] = ()) -> tuple[dict[str, StreamData], dict[str, JointStates]]:
    """Read array streams and ``sensor_msgs/msg/JointState`` topics of a rosbag2 directory in one pass: the bag
    opened once and each chunk decompressed once (a sweep case's accelerations and shaft stream), with the
    results of :func:`read_array_streams` (``topics``: its argument) and :func:`read_joint_states`.

    Returns
    -------
    (dict of str to StreamData, dict of str to JointStates)
        The array streams by topic, and the JointState topics of ``joint_topics`` the bag has, by topic (a topic
        it lacks, or has with another type, is left out; :func:`read_joint_states` refuses it).

    Raises
    ------
    ValueError
        As :func:`read_array_streams`; a JointState message whose joint names differ from its topic's first.
    """
    arrays = topics is None or bool(topics) or not joint_topics   # the description: for array streams only
    try:
        metadata = _metadata(path)
    except (OSError, yaml.YAMLError):
        if arrays:
            raise
        metadata = {}   # rosbags says what is wrong with the bag
    described = json.loads(_custom_data(metadata).get(STREAMS_KEY, "{}")) if arrays else {}
    with open_bag(path, metadata) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        if topics is not None:
            wanted = list(topics)
        elif described:  # other array topics (e.g. a recorded analyzer spectrum) have other layouts
            wanted = [t for t in described if types.get(t) == MSGTYPE]
        else:
            wanted = [t for t, m in types.items() if m == MSGTYPE]
        for topic in wanted:
            if types.get(topic) != MSGTYPE:
                raise ValueError(f"topic {topic!r} is {'not in the bag' if topic not in types else types[topic]}"
                                 f", expected a {MSGTYPE} topic; the bag has {sorted(types)}")
        stamps: dict[str, list[int]] = {topic: [] for topic in wanted}
        blocks: dict[str, list[NDArray[np.float64]]] = {topic: [] for topic in wanted}
        cols = {topic: len(described[topic]["columns"]) for topic in wanted if topic in described}
        joints = {c.topic: _JointRows() for c in reader.connections
                  if c.topic in joint_topics and c.msgtype == JOINT_STATE}
        connections = [c for c in reader.connections if c.topic in stamps
                       or c.topic in joints and c.msgtype == JOINT_STATE]
        for connection, stamp, raw in reader.messages(connections=connections) if connections else ():
            topic = connection.topic
            if connection.msgtype == JOINT_STATE and topic in joints:
                joints[topic].add(stamp, reader.deserialize(raw, JOINT_STATE), topic)
                continue
            message = reader.deserialize(raw, MSGTYPE)
            blocks[topic].append(_block(topic, len(stamps[topic]), message, cols.get(topic, -1)))
            cols[topic] = blocks[topic][-1].shape[1]
            stamps[topic].append(stamp)
    result: dict[str, StreamData] = {}
    for topic in wanted:
        data = np.concatenate(blocks[topic]) if blocks[topic] else np.empty((0, cols.get(topic, 0)))
        if topic in described:
            entry = described[topic]
            if (entry["messages"], entry["samples"]) != (len(stamps[topic]), data.shape[0]):
                raise ValueError(f"{topic}: {STREAMS_KEY} records {entry['messages']} messages and "
                                 f"{entry['samples']} samples, the bag holds {len(stamps[topic])} and "
                                 f"{data.shape[0]}")
            spec = StreamSpec.from_entry(topic, entry)
        else:
            step = float(np.median(np.diff(data[:, 0]))) if data.shape[0] > 1 else math.nan
            spec = StreamSpec(topic, tuple(f"col{i}" for i in range(data.shape[1])), ("",) * data.shape[1],
                              1.0 / step if step > 0 else math.nan)
        result[topic] = StreamData(spec, np.asarray(stamps[topic], dtype=np.int64), data)
    return result, {topic: rows.states() for topic, rows in joints.items()}


class _JointRows:
    """The JointState messages of one topic as they are read (:meth:`states`: the arrays)."""

    def __init__(self) -> None:
        self.stamps: list[int] = []
        self.rows: dict[str, list[Any]] = {"position": [], "velocity": [], "effort": []}
        self.names: tuple[str, ...] = ()

    def add(self, stamp: int, message: Any, topic: str) -> None:
        index = len(self.stamps)
        if index == 0:
            self.names = tuple(message.name)
        elif tuple(message.name) != self.names:
            raise ValueError(f"{topic} message {index}: joint names {list(message.name)} differ from {self.names}")
        self.stamps.append(stamp)
        for field, rows in self.rows.items():
            rows.append(np.asarray(getattr(message, field), dtype=float))

    def states(self) -> JointStates:
        empty = np.zeros((0, len(self.names)))
        return JointStates(stamps_ns=np.array(self.stamps, dtype=np.int64), names=self.names,
                           **{f: np.vstack(v) if v else empty for f, v in self.rows.items()})


def _block(topic: str, index: int, message: Any, cols: int) -> NDArray[np.float64]:
    """Check the layout of one message (``cols = -1``: any column count) and return its block (a view)."""
    layout, data = message.layout, message.data
    dims = [(d.label, d.size, d.stride) for d in layout.dim]
    labels_ok = len(dims) == 2 and (dims[0][0], dims[1][0]) == _LABELS
    n, width = (dims[0][1], dims[1][1]) if labels_ok else (0, 0)
    if (not labels_ok or layout.data_offset != 0 or cols not in (-1, width) or n * width != len(data)
            or (dims[0][2], dims[1][2]) != (n * width, width) or min(n, width) < 1):
        c = cols if cols >= 0 else "c"
        raise ValueError(f"{topic} message {index}: layout dims {dims} (label, size, stride), data_offset "
                         f"{layout.data_offset}, {len(data)} values; expected [('samples', n, n*{c}), "
                         f"('channels', {c}, {c})], data_offset 0 and n*{c} values with n, c >= 1")
    return np.asarray(data, dtype=np.float64).reshape(n, width)
