"""The recorder: log times, split recording and bag repair without DDS; then the ``pg_recorder`` node over real
Fast DDS on loopback, the simulator and the recorder in their own processes.

The test process listens with its own rclpy context on the run's ``ROS_DOMAIN_ID`` and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``; the simulator runs in its own namespace at ``realtime_factor`` 20.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from pg_analysis.readers import check_time_column, count_samples
from pg_sim_ros.io.bags import (
    MSGTYPE,
    STREAMS_KEY,
    ArrayStreamBagWriter,
    StreamSpec,
    read_array_streams,
    read_custom_data,
    read_joint_states,
)
from pg_sim_ros.io.recording import SIDECAR, BagRecorder, LayoutMismatch, MessageInfo, inspect_message
from pg_sim_ros.io.repair import REPAIR_KEY, BagRepairError, repair_bag
from pg_sim_ros.io.contract import sample_time_ns
from pg_sim_ros.io.writer_lock import LOCK_FILE, STALE_AFTER_S
from tests.ros_helpers import ros_env, spin_until, start_node, stop_node

FS = 12800.0
BATCH = 1280
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
ACCEL = StreamSpec("/pg_sim/accel", ("time", "a", "b", "c"), ("s", "m/s^2", "m/s^2", "m/s^2"), FS, "test stream")
SHAFTS = "/pg_sim/shafts"
EPOCH = 1.7e9  # s: stream times are epoch times, as the live node's


# ------------------------------------------------------------------------------------------------ messages
def array_message(block: np.ndarray, labels: tuple[str, str] = ("samples", "channels")) -> bytes:
    types = TYPESTORE.types
    dim = types["std_msgs/msg/MultiArrayDimension"]
    n, cols = block.shape
    layout = types["std_msgs/msg/MultiArrayLayout"](
        dim=[dim(label=labels[0], size=n, stride=n * cols), dim(label=labels[1], size=cols, stride=cols)],
        data_offset=0)
    return bytes(TYPESTORE.serialize_cdr(types[MSGTYPE](layout=layout, data=block.reshape(-1)), MSGTYPE))


def joint_message(stamp_ns: int, little_endian: bool = True) -> bytes:
    types = TYPESTORE.types
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](
        sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000), frame_id="base")
    message = types["sensor_msgs/msg/JointState"](header=header, name=["sun"], position=np.array([0.5]),
                                                  velocity=np.array([83.8]), effort=np.array([20.0]))
    return bytes(TYPESTORE.serialize_cdr(message, "sensor_msgs/msg/JointState", little_endian=little_endian))


def batch(k: int, rng: np.random.Generator) -> np.ndarray:
    """Batch ``k`` of a contiguous 12.8 kHz stream: time column, then 3 channels."""
    return np.column_stack([EPOCH + (k * BATCH + np.arange(BATCH)) / FS, rng.standard_normal((BATCH, 3))])


def test_log_time_is_the_first_sample_the_header_stamp_or_the_receive_time() -> None:
    block = batch(3, np.random.default_rng(0))
    info = inspect_message(array_message(block), MSGTYPE, receive_ns=42)
    assert info.log_time_ns == round(block[0, 0] * 1e9) and info.block is not None
    np.testing.assert_array_equal(info.block, block)
    # the analyzer's spectra have another layout: receive time, no samples
    assert inspect_message(array_message(block[:, :2], ("bins", "columns")), MSGTYPE, 42) == MessageInfo(42, None)
    zero = block.copy()
    zero[0, 0] = 0.0  # no usable sample time
    assert inspect_message(array_message(zero), MSGTYPE, 42).log_time_ns == 42
    stamp = 1_797_000_000_123_456_789
    for little in (True, False):
        assert inspect_message(joint_message(stamp, little), "sensor_msgs/msg/JointState", 42).log_time_ns == stamp
    assert inspect_message(joint_message(0), "sensor_msgs/msg/JointState", 42).log_time_ns == 42
    text = TYPESTORE.serialize_cdr(TYPESTORE.types["std_msgs/msg/String"](data="hello"), "std_msgs/msg/String")
    assert inspect_message(text, "std_msgs/msg/String", 42).log_time_ns == 42


# -------------------------------------------------------------------------------------- bags without DDS
def write_reference_bag(path: Path, batches: int) -> list[np.ndarray]:
    """A bag of ``batches`` accel blocks and one JointState after each (all log times distinct, increasing)."""
    rng = np.random.default_rng(1)
    blocks = [batch(k, rng) for k in range(batches)]
    with ArrayStreamBagWriter(path, [ACCEL], custom_data={"pg_sim_ros.config": '{"gears": {"sun_teeth": 18}}'},
                              joint_state_topics=[SHAFTS]) as bag:
        for block in blocks:
            bag.write(ACCEL.topic, block)
            bag.write_joint_state(SHAFTS, round(block[0, 0] * 1e9) + 1, ["sun"], [0.0], [1.0], [2.0])
    return blocks


def chunks(mcap_file: Path) -> list[tuple[int, int, int]]:
    """(start and end offsets in the file, last log time) of every chunk record of a complete MCAP file."""
    with mcap_file.open("rb") as stream:
        indexes = make_reader(stream).get_summary().chunk_indexes
    return [(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length, c.message_end_time) for c in indexes]


@pytest.mark.parametrize("where", ["inside chunk 3", "right after chunk 2", "inside the first chunk"])
def test_repair_of_a_truncated_bag_keeps_every_complete_chunk(tmp_path: Path, where: str) -> None:
    bag = tmp_path / "bag"
    blocks = write_reference_bag(bag, 110)  # 4 chunks of about 1 MiB
    (mcap_file,) = bag.glob("*.mcap")
    records = chunks(mcap_file)
    assert len(records) >= 4
    cut = {"inside chunk 3": (records[1][1] + records[2][1]) // 2, "right after chunk 2": records[1][1],
           "inside the first chunk": records[0][1] // 2}[where]
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[:cut])  # what a SIGKILL leaves: no summary, no footer...
    (bag / "metadata.yaml").unlink()  # ... and no metadata.yaml
    if where == "inside the first chunk":
        with pytest.raises(BagRepairError, match="before its first chunk"):
            repair_bag(bag)
        assert mcap_file.read_bytes() == data[:cut] and not (tmp_path / "bag.damaged").exists()
        return
    report = repair_bag(bag)
    last_time = records[1][2]  # the last complete chunk is chunk 2 either way
    expected = sum(round(b[0, 0] * 1e9) <= last_time for b in blocks)
    joints = sum(round(b[0, 0] * 1e9) + 1 <= last_time for b in blocks)
    assert report.topics == {ACCEL.topic: expected, SHAFTS: joints} and expected - joints in (0, 1)
    assert report.messages_recovered == expected + joints and report.path == bag
    # the partial chunk 3 (its message indexes follow it: chunk 2's are complete records and kept)
    assert report.bytes_dropped == (cut - records[2][0] if where == "inside chunk 3" else 0)
    assert (report.damaged / mcap_file.name).read_bytes() == data[:cut]
    got = read_array_streams(bag)[ACCEL.topic]
    np.testing.assert_array_equal(got.data, np.concatenate(blocks[:expected]))
    assert got.stamps_ns.tolist() == [round(b[0, 0] * 1e9) for b in blocks[:expected]]
    assert read_joint_states(bag, SHAFTS).stamps_ns.tolist() == (got.stamps_ns[:joints] + 1).tolist()
    with AnyReader([bag]) as reader:  # type, definition and QoS survive
        for connection in reader.connections:
            assert [q.reliability.name for q in connection.ext.offered_qos_profiles] == ["RELIABLE"]
            assert connection.digest == TYPESTORE.hash_rihs01(connection.msgtype)
    # the custom data lived in the lost end of the file; the repair says what it did
    assert json.loads(read_custom_data(bag)[REPAIR_KEY]) == {
        "damaged": "bag.damaged", "messages_recovered": expected + joints, "bytes_dropped": report.bytes_dropped,
        "custom_data_from": "none"}


def test_repair_of_a_complete_mcap_without_metadata_yaml_restores_the_custom_data(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    blocks = write_reference_bag(bag, 30)
    before = read_custom_data(bag)
    (bag / "metadata.yaml").unlink()  # killed between closing the MCAP file and writing metadata.yaml
    report = repair_bag(bag)
    assert report.bytes_dropped == 0 and report.topics == {ACCEL.topic: 30, SHAFTS: 30}
    after = read_custom_data(bag)
    assert json.loads(after.pop(REPAIR_KEY))["custom_data_from"] == "mcap metadata"
    assert after == before
    got = read_array_streams(bag)[ACCEL.topic]
    assert got.spec == ACCEL and np.array_equal(got.data, np.concatenate(blocks))


def test_repair_of_a_killed_bag_recorder_takes_the_custom_data_from_its_sidecar(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    blocks = [batch(k, rng) for k in range(80)]
    with BagRecorder(tmp_path / "live", custom_data={"pg_sim_ros.version": '"0.1.0"'}) as recorder:
        recorder.add_topic(ACCEL.topic, MSGTYPE)
        recorder.describe(ACCEL)
        for k, block in enumerate(blocks):
            recorder.write(ACCEL.topic, array_message(block), receive_ns=k)
        sidecar = json.loads((tmp_path / "live" / SIDECAR).read_text())
        assert json.loads(sidecar[STREAMS_KEY])[ACCEL.topic]["columns"] == list(ACCEL.columns)
        shutil.copytree(tmp_path / "live", tmp_path / "killed")  # the files as a SIGKILL now would leave them
        with pytest.raises(BagRepairError, match=f"is still being written by PID {os.getpid()} on this host"):
            repair_bag(tmp_path / "killed")  # the lock's writer (this process) is alive
        assert not (tmp_path / "killed.damaged").exists()
    assert not (tmp_path / "live" / SIDECAR).exists() and not (tmp_path / "live" / LOCK_FILE).exists()
    lock = json.loads((tmp_path / "killed" / LOCK_FILE).read_text())
    lock["pid"] = dead_pid()  # as a SIGKILL leaves it: the writer is gone, its lock stale
    (tmp_path / "killed" / LOCK_FILE).write_text(json.dumps(lock))
    report = repair_bag(tmp_path / "killed")
    recovered = report.topics[ACCEL.topic]
    assert 0 < recovered < 80 and 80 - recovered <= 2**20 // len(array_message(blocks[0])) + 1
    got = read_array_streams(tmp_path / "killed")[ACCEL.topic]
    assert got.spec == ACCEL and np.array_equal(got.data, np.concatenate(blocks[:recovered]))
    custom = read_custom_data(tmp_path / "killed")
    assert custom["pg_sim_ros.version"] == '"0.1.0"'
    repair = json.loads(custom[REPAIR_KEY])
    assert repair["custom_data_from"] == "sidecar" and json.loads(repair["stale_lock"])["pid"] == lock["pid"]


def dead_pid() -> int:
    """The PID of a process that has exited."""
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid


def test_locks_of_writers_on_other_hosts_hold_while_their_heartbeat_is_fresh(tmp_path: Path) -> None:
    bag = tmp_path / "shared"
    write_reference_bag(bag, 20)
    (bag / "metadata.yaml").unlink()
    lock = bag / LOCK_FILE
    lock.write_text(json.dumps({"pid": 1, "host": "another-host", "boot_id": "", "process_start": ""}))
    with pytest.raises(BagRepairError, match="being written by PID 1 on host another-host .*heartbeat"):
        repair_bag(bag)
    old = time.time() - STALE_AFTER_S - 1
    os.utime(lock, (old, old))  # no heartbeat for longer than STALE_AFTER_S: that writer is gone
    assert repair_bag(bag).messages_recovered == 40
    for text in ("{", json.dumps({"pid": 1, "host": socket.gethostname(), "boot_id": "another boot"})):
        other = tmp_path / f"bag_{len(text)}"
        write_reference_bag(other, 5)
        (other / "metadata.yaml").unlink()
        (other / LOCK_FILE).write_text(text)
        if text == "{":  # unreadable and fresh: kept; old: stale
            with pytest.raises(BagRepairError, match="an unreadable lock"):
                repair_bag(other)
            os.utime(other / LOCK_FILE, (old, old))
        assert repair_bag(other).messages_recovered == 10  # PID 1 of a boot before this one is not the writer


@pytest.mark.parametrize("limit", [{"max_bytes": 300_000}, {"max_seconds": 2.0}])
def test_split_recording_is_a_series_of_complete_bags(tmp_path: Path, limit: dict[str, float]) -> None:
    rng = np.random.default_rng(3)
    blocks = [batch(k, rng) for k in range(20)]
    with BagRecorder(tmp_path / "run", compress=False, **limit) as recorder:  # type: ignore[arg-type]
        recorder.add_topic(ACCEL.topic, MSGTYPE)
        recorder.add_topic(SHAFTS, "sensor_msgs/msg/JointState")
        recorder.describe(ACCEL)
        for k, block in enumerate(blocks):
            recorder.write(ACCEL.topic, array_message(block), receive_ns=k * 500_000_000)  # 2 per second
            recorder.write(SHAFTS, joint_message(round(block[0, 0] * 1e9)), receive_ns=k * 500_000_000)
    bags = sorted(tmp_path.iterdir())
    assert bags == recorder.paths == [tmp_path / f"run_{i}" for i in range(len(bags))] and len(bags) >= 3
    parts = [read_array_streams(path)[ACCEL.topic] for path in bags]  # each with its own consistent counts
    np.testing.assert_array_equal(np.concatenate([p.data for p in parts]), np.concatenate(blocks))
    assert [json.loads(read_custom_data(p)["pg_sim_ros.split"])["index"] for p in bags] == list(range(len(bags)))
    assert recorder.messages == {ACCEL.topic: 20, SHAFTS: 20}
    with pytest.raises(BagRepairError, match="closed properly"):
        repair_bag(bags[0])


def test_a_new_segment_or_layout_starts_the_next_bag_never_two_layouts_in_one_topic(tmp_path: Path) -> None:
    first = StreamSpec(ACCEL.topic, ACCEL.columns, ACCEL.units, FS, "a", start_ns=1_790_000_000_000_000_000,
                       segment="/pg_sim@1", batch_size=BATCH)
    wider = StreamSpec(ACCEL.topic, (*ACCEL.columns, "d"), (*ACCEL.units, "m/s^2"), FS, "b",
                       start_ns=1_790_000_100_000_000_000, segment="/pg_sim@2", batch_size=BATCH)
    rng = np.random.default_rng(4)

    def relative(k: int, channels: int) -> np.ndarray:
        return np.column_stack([(k * BATCH + np.arange(BATCH)) / FS, rng.standard_normal((BATCH, channels))])

    with BagRecorder(tmp_path / "run") as recorder:
        recorder.add_topic(ACCEL.topic, MSGTYPE)
        recorder.add_topic("/other/array", MSGTYPE)
        assert not recorder.describe(first)
        for k in range(3):
            recorder.write(ACCEL.topic, array_message(relative(k, 3)), receive_ns=k)
        with pytest.raises(LayoutMismatch, match="a message of 5 columns; its description has 4"):
            recorder.write(ACCEL.topic, array_message(relative(3, 4)), receive_ns=3)
        assert recorder.describe(wider) and recorder.path == tmp_path / "run_1"  # the restarted simulator
        for k in range(2):
            recorder.write(ACCEL.topic, array_message(relative(k, 4)), receive_ns=10 + k)
        recorder.write("/other/array", array_message(batch(0, rng)), receive_ns=20)  # undescribed, 4 columns
        recorder.write("/other/array", array_message(batch(1, rng)[:, :3]), receive_ns=21)  # then 3
    assert recorder.paths == [tmp_path / "run", tmp_path / "run_1", tmp_path / "run_2"]
    streams = [read_array_streams(path, [ACCEL.topic])[ACCEL.topic] for path in recorder.paths]
    assert [s.spec for s in streams] == [first, wider, wider] and [s.data.shape[0] for s in streams] == [
        3 * BATCH, 2 * BATCH, 0]
    assert streams[0].stamps_ns.tolist() == [first.start_ns + k * 100_000_000 for k in range(3)]  # exact
    for path in recorder.paths:  # each readable by rosbags and by the mcap library
        with AnyReader([path]) as reader:
            assert sum(1 for _ in reader.messages()) == {"run": 3, "run_1": 3, "run_2": 1}[path.name]
        with next(path.glob("*.mcap")).open("rb") as f:
            assert len(list(make_reader(f).iter_messages())) == {"run": 3, "run_1": 3, "run_2": 1}[path.name]
    others = [read_array_streams(path, ["/other/array"])["/other/array"].data.shape for path in recorder.paths[1:]]
    assert others == [(BATCH, 4), (BATCH, 3)]
    started = [json.loads(read_custom_data(path)["pg_sim_ros.split"])["started_by"] for path in recorder.paths[1:]]
    assert started == ["new stream segment /pg_sim@2 on /pg_sim/accel",
                       "another layout on /other/array: 3 columns after 4"]
    assert "pg_sim_ros.split" not in read_custom_data(recorder.paths[0])


def test_messages_that_overtake_their_description_are_held_then_written_with_exact_log_times(tmp_path: Path) -> None:
    from pg_sim_ros.io.contract import StreamInfo, StreamLayout
    from pg_sim_ros.nodes.intake import HOLD_S
    from pg_sim_ros.nodes.recorder_streams import RecordedStreams

    start = 1_790_000_000_000_000_000
    info = StreamInfo(f"/pg_sim@{start}", start, {"accel": StreamLayout(FS, ACCEL.columns, ACCEL.units, BATCH)})
    rng = np.random.default_rng(5)
    relative = [np.column_stack([(k * BATCH + np.arange(BATCH)) / FS, rng.standard_normal((BATCH, 3))])
                for k in range(4)]
    with BagRecorder(tmp_path / "bag") as recorder:
        recorder.add_topic(ACCEL.topic, MSGTYPE)
        recorder.add_topic("/legacy/accel", MSGTYPE)
        streams = RecordedStreams(recorder)
        streams.write(ACCEL.topic, MSGTYPE, array_message(relative[0]), receive_ns=1, now=0.0)  # before its info
        streams.write("/legacy/accel", MSGTYPE, array_message(batch(0, rng)), receive_ns=2, now=0.0)
        assert streams.held == 2 and recorder.messages[ACCEL.topic] == 0
        assert streams.describe(info, "/pg_sim/stream_info", "test") == [ACCEL.topic]
        assert streams.held == 1 and recorder.messages[ACCEL.topic] == 1
        for k in (1, 3):  # batch 2 lost on the way
            streams.write(ACCEL.topic, MSGTYPE, array_message(relative[k]), receive_ns=3 + k, now=0.1 * k)
        streams.write(ACCEL.topic, MSGTYPE, array_message(batch(4, rng)[:, :2]), receive_ns=9, now=0.5)  # 2 columns
        streams.expire(0.5 + HOLD_S + 0.1)  # no description came for the legacy stream nor for 2 columns
        assert streams.held == 0 and streams.rejected == {ACCEL.topic: 1}
        assert streams.undescribed == ["/legacy/accel"]
        counter = streams.counters()[ACCEL.topic]
        assert (counter.gaps, counter.missing_samples) == (1, BATCH)
    got = read_array_streams(tmp_path / "bag", [ACCEL.topic])[ACCEL.topic]
    assert got.spec.start_ns == start and got.data.shape == (3 * BATCH, 4)
    assert got.stamps_ns.tolist() == [start + k * 100_000_000 for k in (0, 1, 3)]
    legacy = read_array_streams(tmp_path / "bag", ["/legacy/accel"])["/legacy/accel"]
    assert legacy.stamps_ns.tolist() == [round(EPOCH * 1e9)]  # undescribed: column 0 as before the contract


# ---------------------------------------------------------------------------------------------- live nodes
class Diagnostics:
    """The ``/diagnostics`` statuses of the simulator and of the recorder, in the test process."""

    def __init__(self, namespace: str) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(ros_env()["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node(f"listener_{uuid.uuid4().hex[:8]}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.names = {"simulator": f"pg_sim: /{namespace}/pg_sim", "recorder": f"pg_recorder: /{namespace}/pg_recorder"}
        self.reports: dict[str, list[tuple[dict[str, str], int]]] = {"simulator": [], "recorder": []}
        #: When set, only the recorder reports of this output are kept (:func:`_record`).
        self.recorder_output: str | None = None
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 50)

    def _on_diagnostics(self, msg: object) -> None:
        for status in msg.status:  # type: ignore[attr-defined]
            values = {kv.key: kv.value for kv in status.values}
            for who, name in self.names.items():
                if status.name == name and (who != "recorder" or self.recorder_output in (None, values.get("output"))):
                    self.reports[who].append((values, status.level[0]))

    def spin_until(self, condition: Callable[[], bool], timeout: float) -> bool:
        return spin_until(self.executor, condition, timeout)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


@pytest.fixture(scope="module")
def simulator() -> Iterator[tuple[str, Diagnostics]]:
    """One simulator at realtime_factor 20 for the live tests, and the test's diagnostics listener."""
    pytest.importorskip("rclpy")
    namespace = f"rec_{uuid.uuid4().hex[:8]}"
    node = start_node("simulator", namespace, "realtime_factor:=20.0")
    listener = Diagnostics(namespace)
    try:
        assert listener.spin_until(lambda: len(listener.reports["simulator"]) >= 1, 60.0), "simulator silent"
        yield namespace, listener
    finally:
        listener.close()
        code, output = stop_node(node)
        assert code == 0, output


def _record(namespace: str, output: Path, listener: Diagnostics) -> subprocess.Popen[str]:
    # an earlier recorder of the same name may still have reports in flight (its last one, with its counts, can
    # arrive after it stopped): only this recorder's, by its output, from here on
    listener.recorder_output = str(output)
    listener.reports["recorder"].clear()
    base = f"/{namespace}/pg_sim"
    return start_node("recorder", namespace, f"topics:=[{base}/accel,{base}/shafts,/diagnostics]",
                  f"output:={output}", f"simulator_node:={base}")


def _recording(listener: Diagnostics, accel: str, at_least: int, timeout: float = 30.0) -> dict[str, str]:
    """The first recorder report with at least ``at_least`` accel messages."""
    reports = listener.reports["recorder"]
    assert listener.spin_until(
        lambda: bool(reports) and int(reports[-1][0].get(f"messages.{accel}", 0)) >= at_least, timeout), reports
    return reports[-1][0]


def test_recording_at_realtime_factor_20_is_lossless(simulator: tuple[str, Diagnostics], tmp_path: Path) -> None:
    namespace, listener = simulator
    accel, shafts = f"/{namespace}/pg_sim/accel", f"/{namespace}/pg_sim/shafts"
    bag = tmp_path / "run"
    recorder = _record(namespace, bag, listener)
    try:
        _recording(listener, accel, 1)
        started = time.monotonic()
        listener.spin_until(lambda: False, 30.0)  # 30 s of wall time: 10 min of stream at factor 20
        wall = time.monotonic() - started
        last = listener.reports["recorder"][-1]
        achieved = float(listener.reports["simulator"][-1][0]["realtime_factor_achieved"])
    finally:
        code, output = stop_node(recorder)
    assert code == 0 and "Traceback" not in output, output
    assert last[1] == 0 and last[0]["stream_gaps"] == "0" and last[0]["missing_samples"] == "0"
    # published minus received since the simulator's first report: the batches in flight and queued (loss shows
    # in the time column, checked above), a few tens at 200 batches/s on 2 cores and above 100 when the machine is
    # busy; kept under 2 s of stream, well inside the subscription queue (QUEUE_DEPTH 1000): the recorder keeps up
    assert abs(int(last[0]["batches_behind_simulator"])) <= 400

    stream = read_array_streams(bag)[accel]  # the counts in pg_sim_ros.streams are checked on reading
    assert stream.data.shape[0] == BATCH * stream.stamps_ns.size
    spec = stream.spec  # from the simulator's stream_info: contract 2, its segment start in ns
    assert spec.contract == 2 and spec.segment == f"/{namespace}/pg_sim@{spec.start_ns}" and spec.batch_size == BATCH
    assert count_samples(stream.data[:, 0], FS) == (0, 0, 0)  # every batch from the first recorded one on
    k = np.rint(stream.data[:, 0] * FS).astype(np.int64)
    np.testing.assert_array_equal(stream.data[:, 0], k / FS)  # exact: k / fs since the segment start
    span = stream.data[-1, 0] - stream.data[0, 0]
    print(f"\nrecorded {span:.1f} s of stream in {wall:.1f} s of wall time (simulator reports factor {achieved})")
    assert span > 2.0 * wall  # faster than real time; the factor itself is a benchmark's (bench_recorder.py)
    assert stream.stamps_ns.tolist() == [sample_time_ns(spec.start_ns, int(i), FS) for i in k[::BATCH]]
    joints = read_joint_states(bag, shafts)  # subscribed a few batches later than the accel (discovery)
    assert set(np.diff(joints.stamps_ns).tolist()) == {round(BATCH / FS * 1e9)}  # no JointState lost either
    assert set(joints.stamps_ns.tolist()) <= set(stream.stamps_ns.tolist())  # the same exact ns stamps
    assert joints.stamps_ns.size >= stream.stamps_ns.size - 40

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    with Reader(bag) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == counts
    seen = dict.fromkeys(counts, 0)
    factory, decoders = DecoderFactory(), {}
    with next(bag.glob("*.mcap")).open("rb") as f:  # the mcap library: every message, decoded but 99 % of accel
        for schema, channel, message in make_reader(f).iter_messages():
            index, seen[channel.topic] = seen[channel.topic], seen[channel.topic] + 1
            if channel.topic != accel or index % 100 == 0:  # mcap_ros2 decodes arrays into lists: 2 ms a batch
                decode = decoders.setdefault(schema.id, factory.decoder_for(channel.message_encoding, schema))
                decoded = decode(message.data)
                if channel.topic == accel:
                    assert decoded.data == stream.data[index * BATCH:(index + 1) * BATCH].ravel().tolist()
    assert seen == counts and counts[accel] == stream.stamps_ns.size and counts["/diagnostics"] >= 25
    assert not (bag / SIDECAR).exists()

    custom = read_custom_data(bag)
    assert json.loads(custom["pg_sim_ros.config"])["gears"]["sun_teeth"] == 18
    assert json.loads(custom["pg_sim_ros.version"]) == "0.1.0"
    described = json.loads(custom[STREAMS_KEY])[accel]
    assert described["columns"] == ["time", "planet1_radial", "planet1_tangential", "housing1"]
    assert described["units"] == ["s", "m/s^2", "m/s^2", "m/s^2"] and described["sample_rate"] == FS
    assert json.loads(custom["pg_sim_ros.recorder"])["simulator_parameters"]["realtime_factor"] == 20.0


def test_sigkill_then_repair_recovers_all_but_the_last_chunk(simulator: tuple[str, Diagnostics],
                                                            tmp_path: Path) -> None:
    namespace, listener = simulator
    accel = f"/{namespace}/pg_sim/accel"
    bag = tmp_path / "killed"
    recorder = _record(namespace, bag, listener)
    try:
        _recording(listener, accel, 300)
        with pytest.raises(BagRepairError, match=f"is still being written by PID {recorder.pid} on this host"):
            repair_bag(bag)  # the recorder is alive: the bag stays where it is
        assert bag.is_dir() and not (tmp_path / "killed.damaged").exists()
        count = len(listener.reports["recorder"])
        assert listener.spin_until(lambda: len(listener.reports["recorder"]) > count, 5.0)
        recorder.kill()  # right after a report: the recorder wrote at least what it reported
        reported = listener.reports["recorder"][-1][0]
    finally:
        code, output = stop_node(recorder)
    assert code == -signal.SIGKILL, output
    assert not (bag / "metadata.yaml").exists() and (bag / SIDECAR).exists()

    decodable = 0  # the mcap library's own non-seeking reader, until the damaged end
    with next(bag.glob("*.mcap")).open("rb") as f:
        try:
            for _ in NonSeekingReader(f).iter_messages(log_time_order=False):
                decodable += 1
        except Exception:  # whatever the truncated last chunk raises (a zstd frame error, the end of the file)
            pass
    report = repair_bag(bag)
    assert report.messages_recovered == decodable > 0
    assert (report.damaged / SIDECAR).exists()
    with AnyReader([bag]) as reader:
        recovered_bytes = sum(len(raw) for _, _, raw in reader.messages())
    assert int(reported["bytes_written"]) - recovered_bytes <= 2**20  # what the last, unwritten chunk held
    assert report.topics[accel] >= int(reported[f"messages.{accel}"]) - 2**20 // (BATCH * 4 * 8)

    stream = read_array_streams(bag)[accel]  # the recounted stream counts agree with the bag
    assert stream.stamps_ns.size == report.topics[accel]
    # repair adds no hole: the recovered stream has no more gaps than the recorder itself reported (none on an
    # idle machine; the lossless test above is the one that demands zero)
    gaps, duplicates, _ = check_time_column(stream.data[:, 0], FS)
    assert duplicates == 0 and gaps <= int(reported["stream_gaps"])
    custom = read_custom_data(bag)
    assert json.loads(custom["pg_sim_ros.config"])["gears"]["sun_teeth"] == 18
    assert json.loads(custom[STREAMS_KEY])[accel]["sample_rate"] == FS
    assert json.loads(custom[REPAIR_KEY])["custom_data_from"] == "sidecar"


def test_ground_truth_is_published_on_request_and_recorded_with_its_description(tmp_path: Path) -> None:
    """``publish_truth:=true``: ``~/truth`` carries the ground truth of the accel samples (same time column); the
    recorder's defaults take it, describe it and the bag reads back with the truth's columns."""
    pytest.importorskip("rclpy")
    from pg_sim_ros.simulation.ground_truth import TRUTH_CHANNELS

    namespace = f"truth_{uuid.uuid4().hex[:8]}"
    base = f"/{namespace}/pg_sim"
    node = start_node("simulator", namespace, "realtime_factor:=5.0", "publish_truth:=true")
    bag = tmp_path / "truth"
    listener = Diagnostics(namespace)
    recorder = start_node("recorder", namespace, f"topics:=[{base}/accel,{base}/truth]", f"output:={bag}",
                          f"simulator_node:={base}")
    try:
        assert listener.spin_until(lambda: bool(listener.reports["recorder"]) and int(
            listener.reports["recorder"][-1][0].get(f"messages.{base}/truth", 0)) >= 40, 60.0), \
            listener.reports["recorder"][-1:]
    finally:
        listener.close()
        code, output = stop_node(recorder)
        sim_code, sim_output = stop_node(node)
    assert code == 0 and "Traceback" not in output, output
    assert sim_code == 0, sim_output
    streams = read_array_streams(bag)  # both described: counts checked on reading
    accel, truth = streams[f"{base}/accel"], streams[f"{base}/truth"]
    assert truth.spec.columns == ("time", *TRUTH_CHANNELS) and truth.spec.sample_rate == FS
    assert check_time_column(truth.data[:, 0], FS) == (0, 0, 0)
    accel_index = {stamp: i for i, stamp in enumerate(accel.stamps_ns.tolist())}
    shared = [(j, accel_index[stamp]) for j, stamp in enumerate(truth.stamps_ns.tolist()) if stamp in accel_index]
    assert len(shared) >= 30
    for j, i in shared:  # the truth of a batch has the batch's own sample times
        np.testing.assert_array_equal(truth.data[j * BATCH:(j + 1) * BATCH, 0],
                                      accel.data[i * BATCH:(i + 1) * BATCH, 0])
    column = {name: truth.data[:, 1 + i] for i, name in enumerate(TRUTH_CHANNELS)}
    np.testing.assert_allclose(column["mesh_hz"], 192.0, rtol=1e-12)   # the paper set at 800 r/min
    np.testing.assert_allclose(np.diff(column["planet_rotation"]), 2 * np.pi * 192.0 / 27 / FS, rtol=1e-9)
    window = column["pit_fault_window"]
    # the pit lowers the stiffness over the tooth's whole engagement at r = 15 %: 1.5797 x 360 / 27 degrees
    assert window.mean() == pytest.approx(1.5797 / 27, rel=0.02)
    assert np.mean(column["pit_sun_mesh"][window > 0]) > 0.99  # inside the engagement, to a table point


def test_a_stopped_simulator_is_reported_stale_and_a_restart_with_another_layout_starts_a_new_bag(
        tmp_path: Path) -> None:
    """The recorder with its defaults in the simulator's namespace: when the simulator dies the recorder reports
    STALE within a few batch periods; the simulator restarted with another channel count is a new segment, recorded
    into the next bag, and every bag reads back with rosbags, mcap and our reader."""
    pytest.importorskip("rclpy")
    namespace = f"seg_{uuid.uuid4().hex[:8]}"
    accel = f"/{namespace}/pg_sim/accel"
    listener = Diagnostics(namespace)
    first = start_node("simulator", namespace, "realtime_factor:=5.0")
    bag = tmp_path / "run"
    recorder = start_node("recorder", namespace, f"output:={bag}")
    second = None
    try:
        _recording(listener, accel, 30, timeout=60.0)
        stopped = time.monotonic()
        code, output = stop_node(first)
        assert code == 0, output
        reports = listener.reports["recorder"]
        assert listener.spin_until(lambda: reports[-1][1] == 3, 10.0), reports[-1]  # STALE
        stale_after, stale = time.monotonic() - stopped, reports[-1][0]
        second = start_node("simulator", namespace, "realtime_factor:=5.0", "sensors.housing_angles_deg:=[0.0,90.0]")
        assert listener.spin_until(lambda: reports[-1][0].get("bags") == "2" and reports[-1][1] != 3, 60.0), \
            reports[-1]
        assert listener.spin_until(lambda: int(reports[-1][0][f"messages.{accel}"]) >= 60, 60.0)
        assert listener.spin_until(lambda: "simulator" in reports[-1][0] and reports[-1][0]["simulator"]
                                   .startswith("configuration read"), 30.0)
    finally:
        code, output = stop_node(recorder)
        results = [stop_node(p) for p in (first, second) if p is not None]
        listener.close()
    assert code == 0 and "Traceback" not in output, output
    assert all(c == 0 for c, _ in results), results
    assert stale_after < 5.0 and stale["stale_streams"] == accel  # a few batch periods, not an "OK" forever
    paths = [bag, tmp_path / "run_1"]
    assert sorted(tmp_path.iterdir()) == paths
    widths, segments = [], []
    for path in paths:
        stream = read_array_streams(path, [accel])[accel]  # one layout per topic and bag, as described
        assert count_samples(stream.data[:, 0], FS) == (0, 0, 0) and stream.data.shape[0] > 0
        widths.append(stream.data.shape[1])
        segments.append(stream.spec.segment)
        with AnyReader([path]) as reader:
            assert {c.topic for c in reader.connections} >= {accel, f"/{namespace}/pg_sim/stream_info"}
        with next(path.glob("*.mcap")).open("rb") as f:
            assert sum(1 for _ in make_reader(f).iter_messages()) == sum(
                t["message_count"] for t in yaml.safe_load((path / "metadata.yaml").read_text())[
                    "rosbag2_bagfile_information"]["topics_with_message_count"])
        assert not (path / LOCK_FILE).exists()
    assert widths == [4, 5] and segments[0] != segments[1]
    custom = read_custom_data(paths[1])
    assert json.loads(custom["pg_sim_ros.split"])["started_by"].startswith("new stream segment")
    config = json.loads(custom["pg_sim_ros.config"])  # read again from the restarted simulator
    assert config["sensors"]["housing_angles_deg"] == [0.0, 90.0]


def test_without_a_simulator_the_recorder_records_anyway_and_says_so(tmp_path: Path) -> None:
    pytest.importorskip("rclpy")
    namespace = f"alone_{uuid.uuid4().hex[:8]}"
    bag = tmp_path / "alone"
    listener = Diagnostics(namespace)
    recorder = start_node("recorder", namespace, "topics:=[/diagnostics]", f"output:={bag}",
                          f"simulator_node:=/{namespace}/pg_sim", "simulator_timeout:=1.0")
    try:  # its own 1 Hz diagnostics are the only messages; the verdict comes 1 s after it is up, however slow that is
        assert listener.spin_until(lambda: sum(r[0]["simulator"].startswith("unreachable")
                                               for r in listener.reports["recorder"]) >= 2, 60.0)
    finally:
        listener.close()
        code, output = stop_node(recorder, signal.SIGTERM)
    assert code == 0 and "Traceback" not in output, output
    custom = read_custom_data(bag)
    assert json.loads(custom["pg_sim_ros.recorder"])["simulator"].startswith(f"unreachable: no parameters of "
                                                                            f"/{namespace}/pg_sim within 1 s")
    assert "pg_sim_ros.config" not in custom and STREAMS_KEY not in custom
    with Reader(bag) as reader:
        assert [(c.topic, c.msgtype) for c in reader.connections] == [("/diagnostics",
                                                                       "diagnostic_msgs/msg/DiagnosticArray")]
        assert reader.message_count >= 2

    invalid = start_node("recorder", namespace, "compression:=lz4", f"output:={tmp_path / 'never'}")
    output, _ = invalid.communicate(timeout=60)
    assert invalid.returncode == 2 and "compression = 'lz4' must be 'zstd' or 'none'" in output, output
    assert not (tmp_path / "never").exists()


def test_bag_repair_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from pg_sim_ros.apps.cli import main

    bag = tmp_path / "bag"
    write_reference_bag(bag, 20)
    (bag / "metadata.yaml").unlink()
    assert main(["bag", "repair", str(bag), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["messages_recovered"] == 40 and report["bytes_dropped"] == 0
    assert read_array_streams(bag)[ACCEL.topic].data.shape[0] == 20 * BATCH
    assert main(["bag", "repair", str(tmp_path / "missing")]) == 2


def test_a_start_up_cut_short_still_leaves_a_readable_bag(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """SIGINT (or any error) after the bag is open but before the node is built: the bag is finished anyway."""
    rclpy = pytest.importorskip("rclpy")
    from rclpy.parameter import Parameter

    from pg_sim_ros.nodes.recorder import RecorderNode

    def interrupted(self: RecorderNode, topics: list[str]) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(RecorderNode, "_start", interrupted)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env()["ROS_DOMAIN_ID"]))
    try:
        with pytest.raises(KeyboardInterrupt):
            RecorderNode(context=context, parameter_overrides=[Parameter("output", value=str(tmp_path / "cut"))])
    finally:
        rclpy.try_shutdown(context=context)
    with Reader(tmp_path / "cut") as reader:
        assert reader.message_count == 0
