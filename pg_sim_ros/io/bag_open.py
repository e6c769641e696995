"""Opening a rosbag2 directory for reading: the reader :mod:`pg_sim_ros.io.bags` reads its streams with.

A bag whose array and joint state connections carry the Jazzy type hashes of the writers' typestore
(:func:`pg_sim_ros.io.cdr.writer_typestore`; every bag of this package) is read with that typestore: from its MCAP
file directly when it has the layout this package writes (:func:`~pg_sim_ros.io.mcap_reader.open_mcap_bag`: the
same messages as rosbags' ``Reader`` without its second, pure-Python parse of the metadata), else with rosbags'
rosbag2 ``Reader``; any other with ``AnyReader``, which builds a typestore from the bag's own definitions and
checks their hashes at every open (about 25 ms: half the time of reading a 2-s recording).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from contextlib import ExitStack, contextmanager
from functools import cache
from pathlib import Path
from typing import Any

from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from .cdr import JOINT_STATE, MSGTYPE, writer_typestore
from .mcap_reader import open_mcap_bag

__all__ = ["KnownTypesReader", "open_bag", "reader_typestore"]


@cache
def reader_typestore() -> Typestore:
    """rosbags' ROS 2 Jazzy typestore (every common_interfaces type), for reading any bag."""
    return get_typestore(Stores.ROS2_JAZZY)


class KnownTypesReader:
    """A reader of a bag of known types (rosbags' rosbag2 ``Reader`` or a
    :class:`~pg_sim_ros.io.mcap_reader.McapBag`) with the messages deserialized by the writers' typestore: the
    interface of ``AnyReader`` that the readers of :mod:`pg_sim_ros.io.bags` use (``connections``, ``messages``,
    ``deserialize``)."""

    def __init__(self, reader: Any) -> None:
        self.connections = reader.connections
        self.messages = reader.messages
        self.deserialize = writer_typestore().deserialize_cdr


@contextmanager
def open_bag(path: str | os.PathLike[str], metadata: Mapping[str, Any]) -> Iterator[Any]:
    """An open reader of the rosbag2 directory ``path`` (module docstring), given its ``metadata.yaml`` parsed
    (``{}`` when it has none or it cannot be read: rosbags then says what is wrong with the bag)."""
    store = writer_typestore()

    def known(reader: Any) -> bool:
        return all(c.digest == store.hash_rihs01(c.msgtype) for c in reader.connections
                   if c.msgtype in (MSGTYPE, JOINT_STATE))

    direct = open_mcap_bag(path, metadata)
    if direct is not None and known(direct):
        yield KnownTypesReader(direct)
        return
    with ExitStack() as stack:
        try:
            reader = stack.enter_context(Reader(Path(path)))
        except (ReaderError, OSError):   # no rosbag2 directory: AnyReader tries the other formats or says why
            reader = None
        if reader is not None and known(reader):
            yield KnownTypesReader(reader)
            return
    from rosbags.highlevel import AnyReader   # with the readers of every format: loaded when needed only

    with AnyReader([Path(path)], default_typestore=reader_typestore()) as any_reader:
        yield any_reader
