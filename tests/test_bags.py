"""rosbag2 (MCAP) array streams: round trip through rosbags and the mcap library, layout checks, errors, and
bags recorded elsewhere."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosReliability
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from pg_sim_ros.io.bags import MSGTYPE, STREAMS_KEY, ArrayStreamBagWriter, StreamData, StreamSpec, array_message_cdr, \
    joint_state_cdr, read_array_streams, read_custom_data

ACC = StreamSpec("/pg_sim/accel", ("time", "a_x", "a_y", "a_z"), ("s", "m/s^2", "m/s^2", "m/s^2"),
                 12800.0, "housing accelerometer")
SPEED = StreamSpec("/pg_sim/carrier_speed", ("time", "omega"), ("s", "rad/s"), 100.0)
CUSTOM = {"pg_sim_ros.config": json.dumps({"gears.sun_teeth": 27, "fault.type": "pit"}), "note": "é ü ✓"}
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def blocks(spec: StreamSpec, lengths: list[int], seed: int) -> list[np.ndarray]:
    """Random channels, time column increasing at 1/fs across the blocks."""
    rng = np.random.default_rng(seed)
    start = np.cumsum([0, *lengths])
    return [np.column_stack([(start[i] + np.arange(n)) / spec.sample_rate,
                             rng.normal(size=(n, len(spec.columns) - 1))]) for i, n in enumerate(lengths)]


def record(path: Path, compress: bool = True) -> dict[str, list[np.ndarray]]:
    written = {ACC.topic: blocks(ACC, [256, 1, 97, 512], seed=1), SPEED.topic: blocks(SPEED, [3, 5], seed=2)}
    with ArrayStreamBagWriter(path, [ACC, SPEED], custom_data=CUSTOM, compress=compress) as bag:
        for i in range(4):  # interleaved topics
            for topic, topic_blocks in written.items():
                if i < len(topic_blocks):
                    bag.write(topic, topic_blocks[i])
        assert bag.counts == {ACC.topic: (4, 866), SPEED.topic: (2, 8)}
    return written


def stamps(topic_blocks: list[np.ndarray]) -> np.ndarray:
    return np.array([round(b[0, 0] * 1e9) for b in topic_blocks], dtype=np.int64)


def foreign_bag(path: Path, messages: list[tuple]) -> None:
    """A bag recorded without pg_sim_ros (plain rosbags, no custom_data): messages are (dims, data[, offset])."""
    types = TYPESTORE.types
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/other/array", "std_msgs/msg/Float64MultiArray", typestore=TYPESTORE)
        writer.add_connection("/other/text", "std_msgs/msg/String", typestore=TYPESTORE)
        for i, (dims, data, *offset) in enumerate(messages):
            msg = types["std_msgs/msg/Float64MultiArray"](
                layout=types["std_msgs/msg/MultiArrayLayout"](
                    dim=[types["std_msgs/msg/MultiArrayDimension"](label=l, size=s, stride=st) for l, s, st in dims],
                    data_offset=offset[0] if offset else 0),
                data=data)
            writer.write(conn, 1000 + i, TYPESTORE.serialize_cdr(msg, "std_msgs/msg/Float64MultiArray"))


@pytest.mark.parametrize("compress", [True, False])
def test_round_trip_is_bit_exact_with_specs_counts_stamps_and_custom_data(tmp_path, compress):
    written = record(tmp_path / "bag", compress)
    streams = read_array_streams(tmp_path / "bag")
    assert set(streams) == {ACC.topic, SPEED.topic}
    for spec in (ACC, SPEED):
        got = streams[spec.topic]
        assert isinstance(got, StreamData) and got.spec == spec
        expected = np.concatenate(written[spec.topic])
        assert got.data.dtype == np.float64 and got.data.shape == expected.shape
        assert got.data.tobytes() == expected.tobytes()
        assert got.stamps_ns.dtype == np.int64
        np.testing.assert_array_equal(got.stamps_ns, stamps(written[spec.topic]))
    custom = read_custom_data(tmp_path / "bag")
    assert {k: custom[k] for k in CUSTOM} == CUSTOM and set(custom) == {*CUSTOM, STREAMS_KEY}
    described = json.loads(custom[STREAMS_KEY])
    assert described[ACC.topic] == {"columns": list(ACC.columns), "units": list(ACC.units), "sample_rate": 12800.0,
                                    "description": "housing accelerometer", "messages": 4, "samples": 866}
    assert (described[SPEED.topic]["messages"], described[SPEED.topic]["samples"]) == (2, 8)
    only = read_array_streams(tmp_path / "bag", topics=[SPEED.topic])
    assert list(only) == [SPEED.topic]


@pytest.mark.parametrize("compress", [True, False])
def test_bag_metadata_mcap_storage_compression_and_reliable_qos(tmp_path, compress):
    record(tmp_path / "bag", compress)
    (mcap_file,) = (tmp_path / "bag").glob("*.mcap")
    with mcap_file.open("rb") as f:
        compressions = {chunk.compression for chunk in make_reader(f).get_summary().chunk_indexes}
    assert compressions == ({"zstd"} if compress else {""})
    with AnyReader([tmp_path / "bag"]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {ACC.topic: 4, SPEED.topic: 2}
        for conn in reader.connections:
            assert [q.reliability for q in conn.ext.offered_qos_profiles] == [QosReliability.RELIABLE]


def test_mcap_library_decodes_the_same_numbers_and_layout(tmp_path):
    written = record(tmp_path / "bag")
    (mcap_file,) = (tmp_path / "bag").glob("*.mcap")
    decoded: dict[str, list] = {ACC.topic: [], SPEED.topic: []}
    with mcap_file.open("rb") as f:
        for schema, channel, message, msg in make_reader(f, decoder_factories=[DecoderFactory()]) \
                .iter_decoded_messages():
            assert schema.name == "std_msgs/msg/Float64MultiArray"
            decoded[channel.topic].append((message.log_time, msg))
    for topic, topic_blocks in written.items():
        assert [t for t, _ in decoded[topic]] == stamps(topic_blocks).tolist()
        for block, (_, msg) in zip(topic_blocks, decoded[topic], strict=True):
            n, cols = block.shape
            assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == \
                [("samples", n, n * cols), ("channels", cols, cols)]
            assert msg.layout.data_offset == 0
            assert isinstance(msg.data, list) and msg.data == block.ravel().tolist()


def test_exception_inside_with_block_leaves_a_readable_bag(tmp_path):
    first, second = blocks(ACC, [10, 20], seed=3)
    with pytest.raises(RuntimeError, match="simulator failed"):
        with ArrayStreamBagWriter(tmp_path / "bag", [ACC]) as bag:
            bag.write(ACC.topic, first)
            bag.write(ACC.topic, second)
            raise RuntimeError("simulator failed")
    got = read_array_streams(tmp_path / "bag")[ACC.topic]
    assert got.data.tobytes() == np.concatenate([first, second]).tobytes()
    assert got.stamps_ns.size == 2


def test_close_is_idempotent_and_write_after_close_fails(tmp_path):
    bag = ArrayStreamBagWriter(tmp_path / "bag", [SPEED], compress=False)
    bag.write(SPEED.topic, blocks(SPEED, [4], seed=4)[0], stamp_ns=42)
    bag.close()
    bag.close()
    with pytest.raises(RuntimeError, match="closed"):
        bag.write(SPEED.topic, blocks(SPEED, [4], seed=4)[0])
    got = read_array_streams(tmp_path / "bag")[SPEED.topic]
    assert got.stamps_ns.tolist() == [42] and got.data.shape == (4, 2)


def test_empty_stream_reads_with_its_columns(tmp_path):
    with ArrayStreamBagWriter(tmp_path / "bag", [ACC, SPEED]) as bag:
        bag.write(SPEED.topic, blocks(SPEED, [2], seed=5)[0])
    got = read_array_streams(tmp_path / "bag")
    assert got[ACC.topic].data.shape == (0, 4) and got[ACC.topic].stamps_ns.shape == (0,)
    assert got[ACC.topic].spec == ACC


@pytest.mark.parametrize("shape", [(5, 3), (5, 5), (20,), (0, 4), (2, 2, 4)])
def test_wrong_block_shape_names_topic_and_shapes(tmp_path, shape):
    with ArrayStreamBagWriter(tmp_path / "bag", [ACC]) as bag:
        with pytest.raises(ValueError,
                           match=rf"/pg_sim/accel: block shape \({shape[0]},.*expected \(n >= 1, 4\)"):
            bag.write(ACC.topic, np.zeros(shape))


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_values_are_refused(tmp_path, value):
    block = blocks(ACC, [8], seed=6)[0]
    block[5, 2] = value
    with ArrayStreamBagWriter(tmp_path / "bag", [ACC]) as bag:
        with pytest.raises(ValueError, match=r"/pg_sim/accel: block has 1 non-finite values, first at "
                                             r"\[row, col\] = \[5, 2\]"):
            bag.write(ACC.topic, block)
    assert read_array_streams(tmp_path / "bag")[ACC.topic].stamps_ns.size == 0


@pytest.mark.parametrize("topic", ["pg_sim/acc", "/pg_sim/", "//acc", "/pg-sim/acc", "/9acc", "/acc x", ""])
def test_bad_topic_name_is_refused(topic):
    with pytest.raises(ValueError, match=f"topic {topic!r} is not an absolute ROS topic name"):
        StreamSpec(topic, ("time",), ("s",), 1.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"units": ("s", "m/s^2")}, "need one unit per column"),
    ({"sample_rate": 0.0}, r"sample_rate = 0.0 Hz must be > 0"),
    ({"sample_rate": -5.0}, r"sample_rate = -5.0 Hz must be > 0"),
])
def test_inconsistent_spec_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        StreamSpec(**{"topic": "/a", "columns": ("time",), "units": ("s",), "sample_rate": 1.0, **kwargs})


@pytest.mark.parametrize("spec", [StreamSpec("/a", ("t", "x"), ("s", "m"), 1.0),
                                  StreamSpec("/a", ("time",), ("ms",), 1.0),
                                  StreamSpec("/a", ("time",), ("s",), math.nan)],
                         ids=["time-column", "time-unit", "nan-rate"])
def test_writer_requires_time_column_in_seconds_and_finite_rate(tmp_path, spec):
    with pytest.raises(ValueError, match="/a: column 0 must be 'time' in 's' and the sample rate finite"):
        ArrayStreamBagWriter(tmp_path / "bag", [spec])
    assert not (tmp_path / "bag").exists()


def test_existing_path_is_refused(tmp_path):
    (tmp_path / "bag").mkdir()
    with pytest.raises(FileExistsError, match=r"bag exists already, not overwriting"):
        ArrayStreamBagWriter(tmp_path / "bag", [ACC])


def test_unknown_topic_and_bad_stamps_on_write(tmp_path):
    first, second = blocks(SPEED, [2, 2], seed=7)
    with ArrayStreamBagWriter(tmp_path / "bag", [SPEED]) as bag:
        with pytest.raises(ValueError,
                           match=r"unknown topic '/pg_sim/speed'; this bag records \['/pg_sim/carrier_speed'\]"):
            bag.write("/pg_sim/speed", first)
        bag.write(SPEED.topic, second)
        with pytest.raises(ValueError,
                           match=r"carrier_speed: stamp 0 ns must be >= 0 and after the previous stamp 20000000"):
            bag.write(SPEED.topic, first)
        with pytest.raises(ValueError, match=r"stamp -1 ns must be >= 0"):
            bag.write(SPEED.topic, second, stamp_ns=-1)


@pytest.mark.parametrize("custom, match", [
    ({STREAMS_KEY: "{}"}, "'pg_sim_ros.streams' is reserved"),
    ({"pg_sim_ros.config": 3}, r"custom_data\['pg_sim_ros.config'\] = 3"),
    ({1: "x"}, r"custom_data\[1\] = 'x'"),
])
def test_bad_custom_data_is_refused(tmp_path, custom, match):
    with pytest.raises(ValueError, match=match):
        ArrayStreamBagWriter(tmp_path / "bag", [ACC], custom_data=custom)


def test_topics_missing_or_of_another_type_are_refused(tmp_path):
    record(tmp_path / "bag")
    with pytest.raises(ValueError, match=r"topic '/nope' is not in the bag, expected a std_msgs/msg/Float64Multi"):
        read_array_streams(tmp_path / "bag", topics=["/nope"])
    foreign_bag(tmp_path / "other", [])
    with pytest.raises(ValueError, match=r"topic '/other/text' is std_msgs/msg/String, expected"):
        read_array_streams(tmp_path / "other", topics=["/other/text"])


def test_bag_recorded_elsewhere_gets_generic_columns_and_estimated_rate(tmp_path):
    t = np.arange(6) / 500.0
    data = np.column_stack([t, np.sin(t)])
    foreign_bag(tmp_path / "bag", [([("samples", 2, 4), ("channels", 2, 2)], data[:2].ravel()),
                                   ([("samples", 4, 8), ("channels", 2, 2)], data[2:].ravel())])
    assert read_custom_data(tmp_path / "bag") == {}
    streams = read_array_streams(tmp_path / "bag")
    assert list(streams) == ["/other/array"]
    got = streams["/other/array"]
    assert (got.spec.columns, got.spec.units) == (("col0", "col1"), ("", ""))
    assert got.spec.sample_rate == pytest.approx(500.0, rel=1e-12)
    assert got.stamps_ns.tolist() == [1000, 1001] and got.data.tobytes() == data.tobytes()
    foreign_bag(tmp_path / "single", [([("samples", 1, 3), ("channels", 3, 3)], np.array([0.5, 1.0, 2.0]))])
    single = read_array_streams(tmp_path / "single")["/other/array"].spec
    assert single.columns == ("col0", "col1", "col2") and math.isnan(single.sample_rate)
    foreign_bag(tmp_path / "empty", [])
    empty = read_array_streams(tmp_path / "empty")["/other/array"]
    assert empty.spec.columns == () and empty.data.shape == (0, 0) and math.isnan(empty.spec.sample_rate)


@pytest.mark.parametrize("message", [
    ([("x", 2, 4), ("y", 2, 2)], np.zeros(4)),
    ([("samples", 4, 4)], np.zeros(4)),
    ([("samples", 2, 4), ("channels", 2, 2)], np.zeros(5)),
    ([("samples", 2, 2), ("channels", 2, 2)], np.zeros(4)),
    ([("samples", 2, 6), ("channels", 3, 3)], np.zeros(6)),  # three columns after a message with two
    ([("samples", 0, 0), ("channels", 2, 2)], np.zeros(0)),
    ([("samples", 2, 4), ("channels", 2, 2)], np.zeros(4), 1),
], ids=["labels", "one-dim", "length", "stride", "columns-change", "no-samples", "data-offset"])
def test_inconsistent_layout_names_topic_and_message_index(tmp_path, message):
    good = ([("samples", 1, 2), ("channels", 2, 2)], np.zeros(2))
    foreign_bag(tmp_path / "bag", [good, message])
    with pytest.raises(ValueError, match=r"/other/array message 1: layout dims"):
        read_array_streams(tmp_path / "bag")


@pytest.mark.parametrize(("field", "value", "match"), [
    ("messages", 5, r"/pg_sim/accel: pg_sim_ros.streams records 5 messages"),
    ("contract", 7, r"/pg_sim/accel: pg_sim_ros.streams declares stream contract 7; this package reads versions 1 "
                    "and 2"),
    ("contract", 2, r"/pg_sim/accel: the pg_sim_ros.streams entry .* lacks or mistypes 'start_ns'"),
])
def test_counts_and_contract_in_custom_data_are_checked(tmp_path, field, value, match):
    record(tmp_path / "bag")
    meta = tmp_path / "bag" / "metadata.yaml"
    info = yaml.safe_load(meta.read_text())
    custom = info["rosbag2_bagfile_information"]["custom_data"]
    described = json.loads(custom[STREAMS_KEY])
    described[ACC.topic][field] = value
    custom[STREAMS_KEY] = json.dumps(described)
    meta.write_text(yaml.safe_dump(info))
    with pytest.raises(ValueError, match=match):
        read_array_streams(tmp_path / "bag")


@pytest.mark.parametrize(("rows", "cols"), [(256, 4), (1, 2), (3, 5), (100, 10), (7, 1)])
def test_array_messages_are_serialized_as_rosbags_does(rows: int, cols: int) -> None:
    """The writer's own CDR of a stream block is byte for byte rosbags' serialization of the same message (every
    padding case: odd row counts, one column) and deserializes to the block."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    block = np.random.default_rng(rows * cols).standard_normal((rows, cols))
    dim = types["std_msgs/msg/MultiArrayDimension"]
    layout = types["std_msgs/msg/MultiArrayLayout"](dim=[dim(label="samples", size=rows, stride=rows * cols),
                                                         dim(label="channels", size=cols, stride=cols)],
                                                    data_offset=0)
    reference = store.serialize_cdr(types[MSGTYPE](layout=layout, data=block.reshape(-1)), MSGTYPE)
    ours = array_message_cdr(block)
    assert ours == reference
    back = store.deserialize_cdr(ours, MSGTYPE)
    np.testing.assert_array_equal(back.data.reshape(rows, cols), block)


@pytest.mark.parametrize("names", [(), ("sun",), ("sun", "carrier", "planet1", "planet2", "planet3"), ("ab", "abc")])
def test_joint_state_cdr_is_rosbags_serialization(names: tuple[str, ...]) -> None:
    """The writer's own CDR of a JointState is byte for byte rosbags' serialization (every string length modulo
    4, empty sequences) and deserializes to the values."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    rng = np.random.default_rng(len(names))
    values = [rng.standard_normal(len(names)) for _ in range(3)]
    stamp_ns = 1_765_000_000_123_456_789 + len(names)
    stamp = types["builtin_interfaces/msg/Time"](sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    message = types["sensor_msgs/msg/JointState"](header=types["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
                                                  name=list(names), position=values[0], velocity=values[1],
                                                  effort=values[2])
    ours = joint_state_cdr(stamp_ns, names, *values)
    assert ours == store.serialize_cdr(message, "sensor_msgs/msg/JointState")
    back = store.deserialize_cdr(ours, "sensor_msgs/msg/JointState")
    assert list(back.name) == list(names) and back.header.stamp.nanosec == stamp_ns % 1_000_000_000
    np.testing.assert_array_equal(back.effort, values[2])


def test_writer_records_jazzy_definitions_and_type_hashes(tmp_path) -> None:
    """The writer's small typestore gives the message definitions and RIHS01 hashes of rosbags' whole Jazzy store,
    and a bag written with it carries them (what ros2 bag and Foxglove match the types by)."""
    from pg_sim_ros.io.cdr import JOINT_STATE, writer_typestore

    ours = writer_typestore()
    for msgtype in (MSGTYPE, JOINT_STATE):
        assert ours.generate_msgdef(msgtype, ros_version=2) == TYPESTORE.generate_msgdef(msgtype, ros_version=2)
        assert ours.hash_rihs01(msgtype) == TYPESTORE.hash_rihs01(msgtype)
    with ArrayStreamBagWriter(tmp_path / "bag", [ACC], joint_state_topics=["/pg_sim/shafts"]) as bag:
        bag.write(ACC.topic, blocks(ACC, [4], seed=3)[0])
    with AnyReader([tmp_path / "bag"], default_typestore=TYPESTORE) as reader:
        digests = {c.msgtype: (c.digest, c.msgdef.data) for c in reader.connections}
    assert digests == {m: (TYPESTORE.hash_rihs01(m), TYPESTORE.generate_msgdef(m, ros_version=2)[0])
                       for m in (MSGTYPE, JOINT_STATE)}


def test_a_bag_with_other_type_hashes_is_read_by_anyreader_as_before(tmp_path) -> None:
    """Bags of this package (Jazzy type hashes) are read without building a typestore per open; a bag whose
    Float64MultiArray carries another hash goes to rosbags' AnyReader, which checks it against the bag's own
    definition (and refuses this one, as it always did)."""
    from rosbags.highlevel import AnyReaderError

    from pg_sim_ros.io.bag_open import KnownTypesReader, open_bag
    from pg_sim_ros.io.mcap_reader import McapBag

    record(tmp_path / "ours")
    metadata = yaml.safe_load((tmp_path / "ours" / "metadata.yaml").read_text())
    with open_bag(tmp_path / "ours", metadata) as reader:
        assert isinstance(reader, KnownTypesReader) and reader.messages.__self__.__class__ is McapBag
    with open_bag(tmp_path / "ours", {}) as reader:   # without its metadata: rosbags' rosbag2 reader
        assert isinstance(reader, KnownTypesReader) and reader.messages.__self__.__class__ is not McapBag
    msgdef, _ = TYPESTORE.generate_msgdef(MSGTYPE, ros_version=2)
    with Writer(tmp_path / "other", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/other/array", MSGTYPE, msgdef=msgdef, rihs01="RIHS01_" + "0" * 64)
        writer.write(conn, 1, array_message_cdr(np.zeros((2, 2))))
    with pytest.raises(AnyReaderError, match="hash mismatch"):
        read_array_streams(tmp_path / "other")


@pytest.mark.parametrize("kind", ["missing", "empty folder", "file"])
def test_what_rosbags_cannot_open_fails_as_anyreader_says(tmp_path, kind) -> None:
    """A path that is no rosbag2 directory gets AnyReader's own error (it tries every format), not the rosbag2
    reader's."""
    from rosbags.highlevel import AnyReader

    from pg_sim_ros.io.bags import read_joint_states

    path = tmp_path / "bag"
    if kind == "empty folder":
        path.mkdir()
    elif kind == "file":
        path.write_bytes(b"#ROSBAG V2.0\n")
    with pytest.raises(Exception) as direct:
        with AnyReader([path], default_typestore=TYPESTORE):
            pass
    with pytest.raises(type(direct.value)) as ours:
        read_joint_states(path, "/pg_sim/shafts")
    assert str(ours.value) == str(direct.value)


@pytest.mark.parametrize("compress", [True, False])
def test_messages_written_in_parts_give_rosbags_bytes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                     compress: bool) -> None:
    """The writer's own MCAP message records (blocks handed over in parts) are byte for byte rosbags' own, over
    several chunks, with joint states and two streams interleaved: every file of the bag directory is equal."""
    from pg_sim_ros.io import mcap_records

    rng = np.random.default_rng(5)
    shafts = "/pg_sim/shafts"

    def write(path: Path) -> None:
        with ArrayStreamBagWriter(path, [ACC, SPEED], custom_data=CUSTOM, compress=compress,
                                  joint_state_topics=[shafts]) as bag:
            for k, block in enumerate(blocks(ACC, [256] * 300 + [7], seed=3)):   # 2.5 MB: three chunks
                stamp = round(float(block[0, 0]) * 1e9)
                bag.write(ACC.topic, block, stamp)
                bag.write_joint_state(shafts, stamp, ("sun", "carrier"), rng.normal(size=2), [0.5, k], [1.0, 2.0])
                if k % 50 == 0:
                    bag.write(SPEED.topic, np.array([[k / 100.0, 0.25 * k]]))

    parts, whole = tmp_path / "parts" / "bag", tmp_path / "whole" / "bag"   # the same name: it is in the files
    write(parts)
    monkeypatch.setattr(mcap_records, "McapWriter", type(None))     # rosbags' generic path: whole messages
    rng = np.random.default_rng(5)
    write(whole)
    names = sorted(p.name for p in parts.iterdir())
    assert names == sorted(p.name for p in whole.iterdir()) == ["bag.mcap", "metadata.yaml"]
    for name in names:
        assert (parts / name).read_bytes() == (whole / name).read_bytes(), name
    with (parts / "bag.mcap").open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 3
    assert np.array_equal(read_array_streams(parts)[ACC.topic].data,
                          np.concatenate(blocks(ACC, [256] * 300 + [7], seed=3)))


@pytest.mark.parametrize("release, in_parts", [("0.11.9", True), ("0.11.12", True), ("0.12.0", False),
                                               ("0.10.4", False), ("1.0.0", False)])
def test_messages_go_in_parts_only_with_the_rosbags_releases_checked(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                    release: str, in_parts: bool) -> None:
    """The writer replaces rosbags' message write (its private chunk state) only for the releases it reproduces;
    with any other it hands whole messages to rosbags, and the bag reads back the same either way."""
    from pg_sim_ros.io import mcap_records

    monkeypatch.setattr(mcap_records, "_rosbags_release", lambda: release)
    path = tmp_path / "bag"
    data = np.concatenate(blocks(ACC, [256, 7], seed=4))
    with ArrayStreamBagWriter(path, [ACC], custom_data=CUSTOM) as bag:
        assert bag._in_parts is in_parts
        for block in blocks(ACC, [256, 7], seed=4):
            bag.write(ACC.topic, block, round(float(block[0, 0]) * 1e9))
    assert np.array_equal(read_array_streams(path)[ACC.topic].data, data)


def _rosbags_messages(path: Path) -> list[tuple[str, str, int, bytes]]:
    from rosbags.rosbag2 import Reader

    with Reader(path) as reader:
        return [(c.topic, c.msgtype, stamp, bytes(raw)) for c, stamp, raw in reader.messages()]


def _direct_messages(path: Path) -> list[tuple[str, str, int, bytes]]:
    from pg_sim_ros.io.mcap_reader import open_mcap_bag

    bag = open_mcap_bag(path, yaml.safe_load((path / "metadata.yaml").read_text()))
    assert bag is not None
    return [(c.topic, c.msgtype, stamp, raw) for c, stamp, raw in bag.messages(bag.connections)]


def _chunked_bag(path: Path, compress: bool) -> None:
    """Over 1 MiB of accelerations (several chunks), joint states with stamps tied with and behind the arrays'."""
    rng = np.random.default_rng(11)
    with ArrayStreamBagWriter(path, [ACC, SPEED], joint_state_topics=["/pg_sim/shafts"], compress=compress) as bag:
        for i in range(80):
            block = np.column_stack([(i * 512 + np.arange(512)) / ACC.sample_rate, rng.normal(size=(512, 3))])
            bag.write(ACC.topic, block)
            bag.write(SPEED.topic, np.array([[i / SPEED.sample_rate, rng.normal()]]))
            stamp = ACC.log_time_ns(float(block[0, 0])) - (i % 3) * 1000   # ties and stamps behind
            bag.write_joint_state("/pg_sim/shafts", max(stamp, 0), ("sun", "carrier"), rng.normal(size=2),
                                  rng.normal(size=2), rng.normal(size=2))


@pytest.mark.parametrize("kind", ["record", "record uncompressed", "chunked", "chunked uncompressed", "foreign"])
def test_the_direct_mcap_reader_yields_rosbags_messages(tmp_path: Path, kind: str) -> None:
    """The bag's MCAP file read directly (:mod:`pg_sim_ros.io.mcap_reader`) gives rosbags' ``Reader``'s messages:
    the same topics, types, log times and bytes, in the same order (by log time, ties in file order), over
    several chunks, compressed or not, and on a bag written by rosbags alone."""
    path = tmp_path / "bag"
    if kind.startswith("record"):
        record(path, compress=kind == "record")
    elif kind.startswith("chunked"):
        _chunked_bag(path, compress=kind == "chunked")
    else:
        foreign_bag(path, [([("samples", 2, 4), ("channels", 2, 2)], np.array([0.0, 1.0, 0.5, 2.0]))] * 3)
    expected = _rosbags_messages(path)
    assert len(expected) > 2
    if kind.startswith("chunked"):
        with next(path.glob("*.mcap")).open("rb") as stream:
            assert len(make_reader(stream).get_summary().chunk_indexes) > 1
    assert _direct_messages(path) == expected


def test_bags_of_another_layout_go_to_rosbags(tmp_path: Path) -> None:
    """A bag the direct reader does not know (another storage, file compression, several files) is left to
    rosbags (None), and read as before."""
    from pg_sim_ros.io.mcap_reader import open_mcap_bag

    record(tmp_path / "bag")
    metadata = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    assert open_mcap_bag(tmp_path / "bag", metadata) is not None
    info = metadata["rosbag2_bagfile_information"]
    for change in ({"storage_identifier": "sqlite3"}, {"compression_mode": "file", "compression_format": "zstd"},
                   {"relative_file_paths": [*info["relative_file_paths"], "more.mcap"]}, {"version": 10},
                   {"relative_file_paths": ["missing.mcap"]}):
        assert open_mcap_bag(tmp_path / "bag", {"rosbag2_bagfile_information": {**info, **change}}) is None
    assert open_mcap_bag(tmp_path / "bag", {}) is None


def test_a_large_mcap_file_goes_to_rosbags(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Over MAX_DIRECT_BYTES (the file and its messages held in memory) the bag is read by rosbags, chunk by chunk,
    to the same streams."""
    from pg_sim_ros.io import mcap_reader

    record(tmp_path / "bag")
    metadata = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    size = next((tmp_path / "bag").glob("*.mcap")).stat().st_size
    direct = read_array_streams(tmp_path / "bag")
    monkeypatch.setattr(mcap_reader, "MAX_DIRECT_BYTES", size)
    assert mcap_reader.open_mcap_bag(tmp_path / "bag", metadata) is not None
    monkeypatch.setattr(mcap_reader, "MAX_DIRECT_BYTES", size - 1)
    assert mcap_reader.open_mcap_bag(tmp_path / "bag", metadata) is None
    by_rosbags = read_array_streams(tmp_path / "bag")
    for topic, stream in direct.items():
        np.testing.assert_array_equal(stream.data, by_rosbags[topic].data)
        np.testing.assert_array_equal(stream.stamps_ns, by_rosbags[topic].stamps_ns)


def test_a_damaged_chunk_is_refused_by_the_direct_reader(tmp_path: Path) -> None:
    """A chunk whose bytes do not decompress to its size (here: the file cut short) is an error naming the file."""
    record(tmp_path / "bag", compress=False)
    (mcap_file,) = (tmp_path / "bag").glob("*.mcap")
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[:len(data) // 2] + data[-37:])
    with pytest.raises(ValueError, match=str(mcap_file)):
        _direct_messages(tmp_path / "bag")
