"""A sweep case's one-pass read back (:func:`pg_sim_ros.apps.sweep.case.read_back`,
:func:`pg_sim_ros.io.bags.read_bag_streams`): the samples and shaft states written, to the bit, and the same
record and shaft stream as :func:`pg_analysis.readers.read_any` and :func:`pg_sim_ros.io.bags.read_joint_states`
reading the bag twice (which share the one-pass code, hence the comparison with what was written and with the
``mcap`` library's decoding too)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pg_analysis.readers import AccelRecord, read_any
from pg_sim_ros.apps.sweep.case import read_back
from pg_sim_ros.io.bags import ArrayStreamBagWriter, JointStates, StreamSpec, read_array_streams, read_bag_streams, \
    read_joint_states
from pg_sim_ros.io.streams import ACCEL_TOPIC, SHAFTS_TOPIC, TRUTH_TOPIC

FS = 12800.0
ACCEL = StreamSpec(ACCEL_TOPIC, ("time", "planet1_radial", "housing1"), ("s", "m/s^2", "m/s^2"), FS, start_ns=5000,
                   segment="s1", batch_size=64)
TRUTH = StreamSpec(TRUTH_TOPIC, ("time", "angle"), ("s", "rad"), FS, start_ns=5000, segment="s1", batch_size=64)
JOINTS = ("sun", "carrier")


def _bag(path: Path, batches: int = 40, shafts: bool = True, names_at: int = -1) -> Path:
    """Accelerations, truth and (``shafts``) a shaft JointState per batch, interleaved as ``pgsim simulate`` writes
    them (what was written: :func:`_written`); ``names_at``: a shaft message with other joint names."""
    rng = np.random.default_rng(3)
    with ArrayStreamBagWriter(path, [ACCEL, TRUTH], joint_state_topics=[SHAFTS_TOPIC] if shafts else []) as bag:
        for b in range(batches):
            t = (b * 64 + np.arange(64)) / FS
            bag.write(ACCEL_TOPIC, np.column_stack([t, rng.normal(size=(64, 2))]))
            bag.write(TRUTH_TOPIC, np.column_stack([t, rng.normal(size=64)]))
            if shafts:
                stamp = ACCEL.log_time_ns(float(t[0]))
                names = ("sun", "ring") if b == names_at else JOINTS
                bag.write_joint_state(SHAFTS_TOPIC, stamp, names, rng.normal(size=2), rng.normal(size=2),
                                      rng.normal(size=2))
    return path


def _written(batches: int = 40) -> tuple[np.ndarray, JointStates]:
    """The accelerations (time column first) and shaft states :func:`_bag` writes, from the same draws."""
    rng = np.random.default_rng(3)
    blocks, stamps, rows = [], [], []
    for b in range(batches):
        t = (b * 64 + np.arange(64)) / FS
        blocks.append(np.column_stack([t, rng.normal(size=(64, 2))]))
        rng.normal(size=64)
        stamps.append(ACCEL.log_time_ns(float(t[0])))
        rows.append([rng.normal(size=2) for _ in range(3)])
    position, velocity, effort = (np.array([row[i] for row in rows]) for i in range(3))
    return np.concatenate(blocks), JointStates(np.array(stamps, dtype=np.int64), JOINTS, position, velocity, effort)


def _mcap_shafts(bag: Path) -> JointStates:
    """The shaft stream as the ``mcap`` library decodes it (a reader independent of rosbags and of this package)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    stamps, rows = [], []
    with next(bag.glob("*.mcap")).open("rb") as stream:
        for _, _, message, decoded in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=[SHAFTS_TOPIC]):
            stamps.append(message.log_time)
            rows.append((tuple(decoded.name), decoded.position, decoded.velocity, decoded.effort))
    names = {row[0] for row in rows}
    assert len(names) == 1
    return JointStates(np.array(stamps, dtype=np.int64), names.pop(),
                       *(np.array([row[i] for row in rows], dtype=float) for i in (1, 2, 3)))


def _same_record(got: AccelRecord, expected: AccelRecord) -> None:
    for name in ("t", "data"):
        np.testing.assert_array_equal(getattr(got, name), getattr(expected, name))
    assert (got.names, got.fs, got.gaps, got.duplicates, got.gap_samples, got.start_ns) == \
        (expected.names, expected.fs, expected.gaps, expected.duplicates, expected.gap_samples, expected.start_ns)


def _same_joints(got: JointStates, expected: JointStates) -> None:
    assert got.names == expected.names
    for name in ("stamps_ns", "position", "velocity", "effort"):
        np.testing.assert_array_equal(getattr(got, name), getattr(expected, name))
        assert getattr(got, name).dtype == getattr(expected, name).dtype


def test_read_back_equals_the_two_reads_of_before(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "bag")
    record, shafts = read_back(bag)
    _same_record(record, read_any(bag))
    data, joints = _written()
    np.testing.assert_array_equal(np.column_stack([record.t, record.data]), data)
    assert shafts is not None
    _same_joints(shafts, joints)
    _same_joints(shafts, _mcap_shafts(bag))
    _same_joints(shafts, read_joint_states(bag, SHAFTS_TOPIC))


def test_one_pass_reads_every_stream_as_the_single_readers(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "bag")
    streams, joints = read_bag_streams(bag, None, [SHAFTS_TOPIC, "/not/there"])
    alone = read_array_streams(bag)
    assert streams.keys() == alone.keys() == {ACCEL_TOPIC, TRUTH_TOPIC} and joints.keys() == {SHAFTS_TOPIC}
    for topic, stream in streams.items():
        assert stream.spec == alone[topic].spec
        np.testing.assert_array_equal(stream.stamps_ns, alone[topic].stamps_ns)
        np.testing.assert_array_equal(stream.data, alone[topic].data)


def test_a_bag_without_shafts_reads_back_without_them(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "bag", shafts=False)
    record, shafts = read_back(bag)
    assert shafts is None
    _same_record(record, read_any(bag))
    with pytest.raises(ValueError, match=f"no sensor_msgs/msg/JointState topic '{SHAFTS_TOPIC}'"):
        read_joint_states(bag, SHAFTS_TOPIC)


def test_joint_names_that_change_are_refused_in_the_one_pass_too(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "bag", names_at=7)
    for read in (lambda: read_joint_states(bag, SHAFTS_TOPIC), lambda: read_back(bag)):
        with pytest.raises(ValueError, match=r"/pg_sim/shafts message 7: joint names \['sun', 'ring'\] differ"):
            read()


def test_an_npz_recording_reads_back_as_read_any(tmp_path: Path) -> None:
    path = tmp_path / "case.npz"
    t = np.arange(512) / FS
    np.savez(path, time=t, acceleration=np.sin(t)[:, None], channels=np.array(["housing1"]), sample_rate=FS)
    record, shafts = read_back(path)
    assert shafts is None
    _same_record(record, read_any(path))



def test_tsa_options_take_the_shafts_read_and_look_for_no_tacho(tmp_path: Path,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """With the recorded configuration (a simulated recording: no ``pgsim import`` tacho to look for) and the shaft
    stream read in the pass, the options are those read from the bag, without reading it again."""
    import pg_sim_ros.apps.analyze as analyze
    from pg_analysis.kinematics import PlanetaryKinematics

    bag = _bag(tmp_path / "bag")
    record, shafts = read_back(bag)
    kinematics, recorded = PlanetaryKinematics(18, 27, 72, 3, 800.0), {"sensors.housing_angles_deg": [30.0]}
    expected = analyze.tsa_options(bag, record, kinematics, "auto", recorded=recorded)
    track = analyze._carrier_track

    def no_tacho(source: Path) -> None:
        raise AssertionError(f"looked for a tacho in {source}")

    def given_shafts(source: Path, record: AccelRecord, given: JointStates | None = None) -> tuple:
        assert given is not None, "read the shafts again"
        return track(source, record, given)

    monkeypatch.setattr(analyze, "_import_tacho", no_tacho)
    monkeypatch.setattr(analyze, "_carrier_track", given_shafts)
    got = analyze.tsa_options(bag, record, kinematics, "auto", recorded=recorded, shafts=shafts)
    assert got["housing_angles_deg"] == expected["housing_angles_deg"] == (30.0,)
    assert (got["carrier"].source, got["carrier"].use) == (expected["carrier"].source, "phase")
    for name in ("times", "angle"):
        np.testing.assert_array_equal(getattr(got["carrier"], name), getattr(expected["carrier"], name))
