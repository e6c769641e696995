"""CDR serialization of the messages the bag writers record, and the small typestore they record them with.

The writers (:class:`pg_sim_ros.io.bags.ArrayStreamBagWriter`) build the CDR bytes of the stream blocks
(``std_msgs/msg/Float64MultiArray`` in the ``[samples, channels]`` layout) and of the shaft ``JointState``
directly, byte for byte what rosbags' generic serializer writes (tested), and register only the ROS 2 Jazzy types
they record (:func:`writer_typestore`), with the same message definitions and RIHS01 hashes as rosbags' whole
Jazzy store (tested).

References
----------
.. [1] OMG, "Extensible and Dynamic Topic Types for DDS" 1.3, section 7.4 (CDR encapsulation),
   https://www.omg.org/spec/DDS-XTypes/1.3
.. [2] ``std_msgs/msg/MultiArrayLayout``, ``sensor_msgs/msg/JointState``, https://github.com/ros2/common_interfaces
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from functools import cache, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ["JOINT_STATE", "LABELS", "MSGTYPE", "array_message_cdr", "array_message_parts", "joint_state_cdr",
           "writer_typestore"]

MSGTYPE = "std_msgs/msg/Float64MultiArray"
JOINT_STATE = "sensor_msgs/msg/JointState"
#: Labels of the two dimensions of a stream block's layout.
LABELS = ("samples", "channels")
_CDR_LE = b"\x00\x01\x00\x00"   # encapsulation header: plain CDR, little endian

#: The ROS 2 Jazzy messages the writers record, as ``.msg`` fields (the definitions of common_interfaces and
#: rcl_interfaces without their comments): the writers' typestore (:func:`writer_typestore`) gives the same
#: message definitions and RIHS01 type hashes as rosbags' Jazzy store (tested), which takes 16 times longer to
#: load (0.22 s against 0.014 s of CPU), a fixed cost of every ``pgsim simulate``; the readers load the whole
#: store when they first read.
_WRITER_TYPES = {
    "builtin_interfaces/msg/Time": "int32 sec\nuint32 nanosec",
    "std_msgs/msg/Header": "builtin_interfaces/Time stamp\nstring frame_id",
    "std_msgs/msg/MultiArrayDimension": "string label\nuint32 size\nuint32 stride",
    "std_msgs/msg/MultiArrayLayout": "MultiArrayDimension[] dim\nuint32 data_offset",
    MSGTYPE: "MultiArrayLayout layout\nfloat64[] data",
    JOINT_STATE: "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort",
}


@cache
def writer_typestore() -> Typestore:
    """A typestore of :data:`_WRITER_TYPES` only (what :class:`~pg_sim_ros.io.bags.ArrayStreamBagWriter` records)."""
    store = get_typestore(Stores.EMPTY)
    types = {}
    for name, fields in _WRITER_TYPES.items():
        types.update(get_types_from_msg(fields, name))
    store.register(types)
    return store


def array_message_cdr(array: NDArray[np.float64]) -> bytes:
    """The CDR serialization of the ``std_msgs/msg/Float64MultiArray`` of the (n, cols) block ``array`` with the
    stream layout ``[("samples", n, n cols), ("channels", cols, cols)]``, data offset 0, row-major data.

    Byte for byte what rosbags' ``serialize_cdr`` writes (tested), built directly: a little-endian CDR header,
    the sequence of two dimensions (each a string with its NUL, padded to 4 bytes, then size and stride as
    uint32), the data offset, the data length, padding to 8 bytes (counted from after the header) and the
    float64 data. It is about 20 times faster on a 256 x 4 block.
    """
    head, data = array_message_parts(array)
    return head + data.tobytes()


def array_message_parts(array: NDArray[np.float64]) -> tuple[bytes, NDArray[np.float64]]:
    """:func:`array_message_cdr` in two parts, without copying the samples: the bytes before the data and the
    block as a C-contiguous little-endian float64 array (whose buffer is the rest of the message)."""
    n, cols = array.shape
    return _array_head(n, cols), np.ascontiguousarray(array, dtype="<f8")


@lru_cache(maxsize=256)
def _array_head(n: int, cols: int) -> bytes:
    """Everything of :func:`array_message_cdr` before the data (the same for every block of a shape)."""
    head = struct.pack("<4sI", _CDR_LE, 2) + _dimension_cdr(LABELS[0], n, n * cols) + \
        _dimension_cdr(LABELS[1], cols, cols) + struct.pack("<II", 0, n * cols)
    return head + b"\x00" * (-(len(head) - len(_CDR_LE)) % 8)


def joint_state_cdr(stamp_ns: int, names: Sequence[str], positions: ArrayLike, velocities: ArrayLike,
                    efforts: ArrayLike) -> bytes:
    """The CDR serialization of a ``sensor_msgs/msg/JointState`` with header stamp ``stamp_ns`` and an empty frame
    id, byte for byte what rosbags' ``serialize_cdr`` writes (tested), built directly as
    :func:`array_message_cdr` is: every field aligned to its size counted from after the encapsulation header
    (strings as uint32 length with the NUL, then the bytes; sequences as uint32 count, doubles from an 8-byte
    boundary, none for an empty one). About 10 times faster than the generic serializer for the shaft stream's
    messages; everything but the stamp and the values depends on the names only and is built once per names."""
    fields = [np.asarray(values, dtype="<f8").reshape(-1) for values in (positions, velocities, efforts)]
    gaps = _joint_state_gaps(tuple(names), tuple(values.size for values in fields))
    out = [_CDR_LE, struct.pack("<iI", int(stamp_ns // 1_000_000_000), int(stamp_ns % 1_000_000_000))]
    for gap, values in zip(gaps, fields):
        out += (gap, values.tobytes())
    return b"".join(out)


@lru_cache(maxsize=64)
def _joint_state_gaps(names: tuple[str, ...], sizes: tuple[int, int, int]) -> tuple[bytes, bytes, bytes]:
    """The bytes of a JointState between its stamp and its positions, and before its velocities and efforts
    (frame id, names, sequence counts and paddings), for these names and sequence lengths."""
    out = bytearray(8)   # the stamp
    out += _string_cdr("", len(out))
    out += b"\x00" * (-len(out) % 4) + struct.pack("<I", len(names))
    for name in names:
        out += _string_cdr(name, len(out))
    gaps, mark = [], 8
    for size in sizes:
        out += b"\x00" * (-len(out) % 4) + struct.pack("<I", size)
        if size:   # an empty sequence has no element to align
            out += b"\x00" * (-len(out) % 8)
        gaps.append(bytes(out[mark:]))
        out += bytes(8 * size)
        mark = len(out)
    return gaps[0], gaps[1], gaps[2]


def _string_cdr(text: str, offset: int) -> bytes:
    """A CDR string (uint32 length with its NUL, the bytes, the NUL) at ``offset`` bytes after the header."""
    data = text.encode() + b"\x00"
    return b"\x00" * (-offset % 4) + struct.pack("<I", len(data)) + data


def _dimension_cdr(label: str, size: int, stride: int) -> bytes:
    """One ``std_msgs/msg/MultiArrayDimension`` in CDR (at a 4-byte aligned offset)."""
    text = label.encode() + b"\x00"
    return struct.pack("<I", len(text)) + text + b"\x00" * (-len(text) % 4) + struct.pack("<II", size, stride)
