"""MCAP message records written straight into the open chunk of rosbags' MCAP storage.

:class:`~pg_sim_ros.io.bags.ArrayStreamBagWriter` hands a block's message over in two parts (the CDR head and the
samples, :func:`~pg_sim_ros.io.cdr.array_message_parts`); :func:`write_mcap_message` takes the place of
``McapWriter.write`` of rosbags and writes the record with its head packed at once and the samples copied once,
straight from the block. It reproduces that method's private chunk state, so it is used only with the rosbags
releases it was checked against (:data:`PARTS_ROSBAGS_RELEASES`; ``tests/test_bags.py`` compares the bags byte
for byte), and the writer hands whole messages to rosbags with any other.

References
----------
.. [1] MCAP file format specification, https://mcap.dev/spec
.. [2] rosbags, ``rosbags.rosbag2.storage_mcap.McapWriter``, https://gitlab.com/ternaris/rosbags
"""

from __future__ import annotations

import importlib.metadata
import struct
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.interfaces import Connection
from rosbags.rosbag2.storage_mcap import McapWriter

__all__ = ["PARTS_ROSBAGS_RELEASES", "write_mcap_message", "writes_in_parts"]

#: MCAP message record head: opcode 0x05, record length, channel id, sequence (0, as rosbags writes it), log time
#: and publish time (both the log time) [1]_.
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
#: Bytes of a message record's content before the message data (channel id, sequence and the two times).
_MESSAGE_FIELDS = 22
#: rosbags' uncompressed MCAP chunk size after which it closes the chunk (``McapWriter.write``).
_CHUNK_BYTES = 2**20
#: rosbags releases whose ``McapWriter.write`` :func:`write_mcap_message` reproduces, as version prefixes (the
#: pinned 0.11.9 is tested byte for byte).
PARTS_ROSBAGS_RELEASES = ("0.11.",)


def writes_in_parts(storage: Any) -> bool:
    """Whether messages can go to ``storage`` through :func:`write_mcap_message`: rosbags' own MCAP storage, of a
    release in :data:`PARTS_ROSBAGS_RELEASES`."""
    return type(storage) is McapWriter and _rosbags_release().startswith(PARTS_ROSBAGS_RELEASES)


@cache
def _rosbags_release() -> str:
    """The installed rosbags version (read once: the package metadata lookup takes milliseconds)."""
    return importlib.metadata.version("rosbags")


def write_mcap_message(storage: McapWriter, connection: Connection, timestamp: int,
                       data: bytes | memoryview | tuple[bytes, NDArray[np.float64]]) -> None:
    """``McapWriter.write`` of rosbags (0.11) for a message given whole or in the two parts of
    :func:`~pg_sim_ros.io.cdr.array_message_parts`: the same message record, chunk index entries and statistics,
    byte for byte (tested), with the record's head packed at once and the samples copied once, straight from the
    block, into the chunk (instead of the message bytes built, then copied into a record buffer and from there
    into the chunk) [2]_."""
    parts = data if isinstance(data, tuple) else (data,)
    size = sum(part.nbytes if isinstance(part, np.ndarray) else len(part) for part in parts)
    cid = connection.id
    storage.message_start_time = min(timestamp, storage.message_start_time)
    storage.message_end_time = max(timestamp, storage.message_end_time)
    storage.channel_stats[cid] += 1
    chunk = storage.chunk
    chunk.message_start_time = min(timestamp, chunk.message_start_time)
    chunk.message_end_time = max(timestamp, chunk.message_end_time)
    bio = chunk.bio
    chunk.msgs[cid].append((timestamp, bio.tell()))
    bio.write(_MESSAGE_HEAD.pack(0x05, _MESSAGE_FIELDS + size, cid, 0, timestamp, timestamp))
    for part in parts:
        bio.write(part)
    if bio.tell() > _CHUNK_BYTES:
        storage.close_chunk()
