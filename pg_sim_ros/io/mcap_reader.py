"""The messages of a rosbag2 MCAP bag read straight from its one MCAP file, without rosbags' ``Reader``.

rosbags' ``Reader`` parses a bag's ``metadata.yaml`` with ruamel.yaml (pure Python: about 5 ms for a sweep
case's bag with its custom data) and every topic's QoS profiles with it again, then reads the MCAP summary; a
sweep case reads its bag once for its analysis, and that open was a third of the read. :func:`open_mcap_bag`
takes the metadata already parsed (LibYAML, :func:`pg_sim_ros.io.bags.read_custom_data`'s loader) and, for a bag
of the layout this package writes (rosbag2 version <= 9, MCAP storage, one file, no file or message compression,
CDR), scans the MCAP file's data section once: its chunks (decompressed and checked as rosbags does: size and
CRC) and the schema, channel and message records in and out of them. The messages come as rosbags yields them:
by log time, the ties in file order (rosbags sorts each chunk by log time and merges the chunks by log time and
chunk offset; of a file with chunks only the chunks' messages, as rosbags reads them from the chunk index), each
``(connection, log time, bytes)`` (``tests/test_bags.py`` compares both readers on bags of
this package's writer, in one chunk and several, compressed or not, with joint states and stamps tied or out of
order, and on a bag written by rosbags alone). It holds the file and its messages in memory while it reads, so
only an MCAP file of at most :data:`MAX_DIRECT_BYTES` is read so (a 2-s sweep case's is 1.4 MB); a larger one, for
which the open costs little, and any other bag: None, and the caller opens it with rosbags (which decompresses
one chunk at a time).

References
----------
.. [1] MCAP file format specification, https://mcap.dev/spec
.. [2] rosbags, ``rosbags.rosbag2.reader`` and ``rosbags.rosbag2.storage_mcap``, https://gitlab.com/ternaris/rosbags
"""

from __future__ import annotations

import struct
from binascii import crc32
from collections.abc import Collection, Iterator, Mapping
from pathlib import Path, PurePath
from typing import Any, NamedTuple

__all__ = ["MAX_DIRECT_BYTES", "McapBag", "McapConnection", "open_mcap_bag"]

#: Largest MCAP file read directly (bytes): its bytes and its decompressed messages are held while it is read
#: (about 4 times its size with zstd).
MAX_DIRECT_BYTES = 32 * 2**20

_MAGIC = b"\x89MCAP0\r\n"
_FOOTER = 37                      # opcode, length, summary start, summary offset start, CRC; then the magic
_RECORD = struct.Struct("<BQ")    # opcode, content length
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQI")   # message start and end time, uncompressed size, uncompressed CRC
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _DATA_END = 0x03, 0x04, 0x05, 0x06, 0x0F


class McapConnection(NamedTuple):
    """One topic of the bag (``metadata.yaml``'s ``topics_with_message_count``, in order; ``id`` from 1 as rosbags
    numbers them)."""

    id: int
    topic: str
    msgtype: str
    digest: str


class McapBag:
    """The connections of a bag and its messages (:meth:`messages`), from its MCAP file's bytes."""

    def __init__(self, path: Path, connections: list[McapConnection]) -> None:
        self.path = path
        self.connections = connections

    def messages(self, connections: Collection[McapConnection]) -> Iterator[tuple[McapConnection, int, bytes]]:
        """``(connection, log time (ns), serialized message)`` of the messages of ``connections``, by log time, the
        ties in file order.

        Raises
        ------
        ValueError
            A file that is not a complete MCAP file of the ros2 profile, an unknown compression, a chunk whose size
            or CRC does not match.
        """
        wanted = {(c.topic, c.msgtype): c for c in connections}
        chunked: list[tuple[int, McapConnection, bytes]] = []
        loose: list[tuple[int, McapConnection, bytes]] = []
        schemas: dict[int, str] = {}
        channels: dict[int, McapConnection | None] = {}
        chunks = 0
        data = memoryview(self.path.read_bytes())
        start, end = _data_section(data, self.path)
        for opcode, body in _records(data, start, end, self.path):
            if opcode == _CHUNK:
                chunks += 1
                for inner, record in _records(_chunk_records(body, self.path), 0, None, self.path):
                    _record(inner, record, schemas, channels, wanted, chunked)
            else:
                _record(opcode, body, schemas, channels, wanted, loose)
        if not chunks and any(a[0] > b[0] for a, b in zip(loose, loose[1:])):   # rosbags' rule for such a file
            raise ValueError(f"{self.path}: unindexed MCAP messages are not in timestamp order")
        found = sorted(chunked, key=lambda message: message[0]) if chunks else loose   # stable: ties in file order
        for stamp, connection, raw in found:
            yield connection, stamp, raw


def open_mcap_bag(path: str | Path, metadata: Mapping[str, Any]) -> McapBag | None:
    """The bag ``path`` to read with :class:`McapBag`, from its parsed ``metadata.yaml`` (``metadata``); None when
    it is not of the layout above or its MCAP file is over :data:`MAX_DIRECT_BYTES` (the caller then opens it with
    rosbags)."""
    try:
        info = metadata["rosbag2_bagfile_information"]
        files = info["relative_file_paths"]
        if (info["version"] > 9 or info["storage_identifier"] != "mcap" or len(files) != 1
                or info.get("compression_mode", "") not in ("", "none") or info.get("compression_format", "")):
            return None
        topics = [entry["topic_metadata"] for entry in info["topics_with_message_count"]]
        if any(topic["serialization_format"] != "cdr" for topic in topics):
            return None
        connections = [McapConnection(index + 1, topic["name"], topic["type"],
                                      topic.get("type_description_hash", "")) for index, topic in enumerate(topics)]
    except (KeyError, TypeError, AttributeError):
        return None
    file = Path(path) / PurePath(files[0]).name
    return McapBag(file, connections) if file.is_file() and file.stat().st_size <= MAX_DIRECT_BYTES else None


def _data_section(data: memoryview, path: Path) -> tuple[int, int]:
    """Offsets of the first record after the header and of the summary (or footer): rosbags' checks of the magic,
    the ros2 profile and the footer."""
    if len(data) < 2 * len(_MAGIC) + _FOOTER or data[:8] != _MAGIC or data[-8:] != _MAGIC:
        raise ValueError(f"{path}: not a complete MCAP file (magic)")
    opcode, length = _RECORD.unpack_from(data, 8)
    (profile_length,) = _U32.unpack_from(data, 17)
    if opcode != 0x01 or bytes(data[21:21 + profile_length]) != b"ros2":
        raise ValueError(f"{path}: not an MCAP file of the ros2 profile")
    footer = len(data) - _FOOTER
    if bytes(data[footer:footer + 9]) != b"\x02\x14\x00\x00\x00\x00\x00\x00\x00":
        raise ValueError(f"{path}: invalid MCAP footer")
    (summary,) = _U64.unpack_from(data, footer + 9)
    start = 17 + length
    if summary and not start <= summary <= footer:
        raise ValueError(f"{path}: invalid MCAP summary offset {summary}")
    return start, summary or footer


def _records(data: memoryview | bytes, start: int, end: int | None, path: Path) -> Iterator[tuple[int, memoryview]]:
    """``(opcode, content)`` of the records from ``start`` to ``end`` (the end of ``data`` when None), up to a
    data end record."""
    view = memoryview(data)
    end = len(view) if end is None else end
    at = start
    while at < end:
        opcode, length = _RECORD.unpack_from(view, at)
        at += 9
        if opcode == _DATA_END:
            return
        if at + length > end:
            raise ValueError(f"{path}: MCAP record 0x{opcode:02x} at {at - 9} runs past the end of its section")
        yield opcode, view[at:at + length]
        at += length


def _chunk_records(body: memoryview, path: Path) -> bytes:
    """The decompressed records of a chunk, checked as rosbags checks them (size; CRC when not 0)."""
    _, _, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
    (name_length,) = _U32.unpack_from(body, 28)
    compression = bytes(body[32:32 + name_length]).decode()
    at = 32 + name_length
    (length,) = _U64.unpack_from(body, at)
    compressed = body[at + 8:at + 8 + length]
    if compression == "zstd":
        raw = _zstd().decompress(compressed)
    elif compression == "":
        raw = bytes(compressed)
    else:
        raise ValueError(f"{path}: unsupported MCAP chunk compression {compression!r}")
    if len(raw) != size or (crc and crc32(raw) != crc):
        raise ValueError(f"{path}: MCAP chunk of {len(raw)} bytes, expected {size} (or a CRC mismatch)")
    return raw


def _record(opcode: int, body: memoryview, schemas: dict[int, str], channels: dict[int, McapConnection | None],
            wanted: Mapping[tuple[str, str], McapConnection], found: list[tuple[int, McapConnection, bytes]]) -> None:
    """Take in one schema, channel or message record (any other is skipped)."""
    if opcode == _MESSAGE:
        channel, _, stamp, _ = _MESSAGE_HEAD.unpack_from(body, 0)
        connection = channels.get(channel)
        if connection is not None:
            found.append((stamp, connection, bytes(body[22:])))
    elif opcode == _SCHEMA:
        (key,) = _U16.unpack_from(body, 0)
        schemas[key] = _string(body, 2)[0]
    elif opcode == _CHANNEL:
        key, schema = struct.unpack_from("<HH", body, 0)
        topic, _ = _string(body, 4)
        channels[key] = wanted.get((topic, schemas.get(schema, "__schemaless__")))


def _string(body: memoryview, at: int) -> tuple[str, int]:
    """The length-prefixed UTF-8 string at ``at`` and the offset after it."""
    (length,) = _U32.unpack_from(body, at)
    return bytes(body[at + 4:at + 4 + length]).decode(), at + 4 + length


def _zstd() -> Any:
    """The zstd module rosbags decompresses with (Python 3.14's ``compression.zstd``, else ``backports.zstd``)."""
    try:
        from compression import zstd   # type: ignore[import-not-found]
    except ImportError:
        from backports import zstd
    return zstd
