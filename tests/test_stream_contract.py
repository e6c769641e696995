"""The stream contract (version 2): exact sample times since a segment start carried in integer ns, the declared
description, continuity by sample count; bags of both versions (the old one built here with the old layout) read
by rosbags, mcap, our readers and ``pgsim analyze`` / ``compare``; NaN and inf refused by every reader."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from pg_analysis.readers import SampleCounter, count_samples, from_block, read_accel_bag, read_any
from pg_sim_ros.apps.cli import main
from pg_sim_ros.io.bags import (STREAMS_KEY, ArrayStreamBagWriter, StreamSpec, describe_segment,
                                read_array_streams, read_custom_data, segment_specs)
from pg_sim_ros.io.contract import CONTRACT_VERSION, StreamInfo, StreamLayout, info_topic, sample_time_ns

FS = 12800.0
BATCH = 1280
START_NS = 1_790_000_000_123_456_789  # 2026-09-21, about the epoch value of the measurement
TEN_DAYS = 10 * 86400 * int(FS)  # samples
NAMES = ("planet1_radial", "housing1")
V2 = StreamSpec("/pg_sim/accel", ("time", *NAMES), ("s", "m/s^2", "m/s^2"), FS, "test", start_ns=START_NS,
                segment=f"/pg_sim@{START_NS}", batch_size=BATCH)
V1 = StreamSpec("/pg_sim/accel", ("time", *NAMES), ("s", "m/s^2", "m/s^2"), FS, "recorded before the contract")
TONE_HZ = 192.0


def signal_block(first: int, n: int) -> np.ndarray:
    """Samples first .. first + n - 1 of a 192 Hz tone (channel 1) and its half (channel 2), no time column."""
    k = first + np.arange(n)
    tone = np.sin(2 * np.pi * TONE_HZ * k / FS)
    return np.column_stack([tone, 0.5 * tone])


def v2_batch(k0: int, n: int = BATCH) -> np.ndarray:
    return np.column_stack([(k0 + np.arange(n)) / FS, signal_block(k0, n)])


def old_batch(k0: int, n: int = BATCH) -> np.ndarray:
    """The layout before the contract: column 0 epoch seconds, as the live node wrote them."""
    return np.column_stack([START_NS * 1e-9 + (k0 + np.arange(n)) / FS, signal_block(k0, n)])


# ------------------------------------------------------------------------------------------ the time column
def test_relative_times_stay_exact_after_ten_days_where_epoch_seconds_do_not() -> None:
    """The issue's failure: the rate estimated from epoch-second steps is 12787.5 Hz, not 12800; the mesh line
    then reads 191.81 Hz. Times since the segment start give every sample index back exactly after 10 days."""
    k = TEN_DAYS + np.arange(BATCH)
    relative = k / FS
    np.testing.assert_array_equal(np.rint(relative * FS).astype(np.int64), k)
    assert float(np.max(np.abs(relative - k / FS))) == 0.0 and relative[0] * FS == k[0]
    assert count_samples(relative, FS) == (0, 0, 0)
    epoch = START_NS * 1e-9 + k / FS
    steps = np.diff(epoch)
    assert abs(1.0 / float(np.median(steps)) - FS) > 10.0  # what diff(t) of epoch seconds gives
    assert from_block(np.column_stack([epoch, k])).fs != pytest.approx(FS, rel=1e-4)
    # the stamps: exact integer ns (rational arithmetic: no float rounding at 1.1e10 samples, for any rate)
    exact = sample_time_ns(START_NS, TEN_DAYS + 1, FS)
    assert exact == START_NS + 864_000 * 10**9 + 78_125
    assert sample_time_ns(0, 3, 3.0) == 10**9 and sample_time_ns(0, 1, 3.0) == 333_333_333


@pytest.mark.parametrize("fs", [12800.0, 2e9, 4e9 / 3, 12800.3, 0.1, 44100.0, 1e-3])
def test_sample_times_are_the_exactly_rounded_fraction(fs: float) -> None:
    """Integer arithmetic equals rounding the exact fraction k 1e9 / fs (halves to even: fs 2e9 and 4e9 / 3 give
    exact halves), from 0 to beyond 1e10 samples."""
    from fractions import Fraction

    ks = [0, 1, 2, 3, 5, 7, 11, 255, 256, 12_799, 10**6 + 1, 11_059_200_001, 2**40 + 3,
          *np.random.default_rng(5).integers(0, 2**45, 200).tolist()]
    ours = [sample_time_ns(7, k, fs) for k in ks]
    assert ours == [7 + round(Fraction(k * 10**9) / Fraction(fs)) for k in ks]
    if fs == 2e9:   # k / 2: 0.5 -> 0, 1.5 -> 2, 2.5 -> 2
        assert [sample_time_ns(0, k, fs) for k in (1, 3, 5)] == [0, 2, 2]


def test_sample_counter_counts_gaps_overlaps_and_off_grid_batches() -> None:
    counter = SampleCounter(FS)
    assert counter.admit(np.arange(0, BATCH) / FS) == 0
    assert counter.admit(np.arange(BATCH + 50, 2 * BATCH + 50) / FS) == 0  # 50 samples lost
    assert counter.admit(np.arange(2 * BATCH, 3 * BATCH) / FS) == 50  # overlaps the last 50: the rest is new
    assert counter.admit(np.arange(100, 200) / FS) is None  # a repeat
    jitter = np.arange(3 * BATCH, 4 * BATCH) / FS
    jitter[7] += 0.3 / FS
    assert counter.admit(jitter) is None  # not k / fs: rejected whole
    assert counter.admit(np.arange(3 * BATCH, 4 * BATCH)[::-1] / FS) is None  # k not advancing by one
    assert (counter.gaps, counter.missing_samples, counter.duplicates, counter.repeated_samples,
            counter.off_grid) == (1, 50, 2, 150, 2)
    assert (counter.first_sample, counter.last_sample, counter.batches) == (0, 3 * BATCH - 1, 3)
    # reported loss = actual loss: every sample between the first and the last is received or counted missing
    assert counter.last_sample - counter.first_sample + 1 == counter.samples + counter.missing_samples
    legacy = SampleCounter(FS, exact=False)  # version 1: epoch seconds, step by step, every batch admitted
    assert [legacy.admit(old_batch(k0)[:, 0]) for k0 in (0, BATCH, 2 * BATCH + 5)] == [0, 0, 0]
    assert (legacy.gaps, legacy.missing_samples, legacy.duplicates) == (1, 5, 0)


@pytest.mark.parametrize(("change", "message"), [
    ({"contract": 3}, "reads versions 1 and 2"),
    ({"start_ns": -1}, "start_ns = -1 must be an integer >= 0"),
    ({"start_ns": 1.5}, "start_ns = 1.5 must be an integer"),
    ({"segment": ""}, "segment = '' must be a non-empty string"),
    ({"streams": {}}, "must name at least one role"),
    ({"streams": {"accel": {"sample_rate": 0, "columns": ["time"], "units": ["s"]}}},
     r"streams.accel: stream: column 0 must be 'time' in 's' and the sample rate finite and > 0"),
    ({"streams": {"accel": {"sample_rate": 1.0, "columns": ["t", "a"], "units": ["s", "g"]}}}, "column 0 must be"),
    ({"streams": {"accel": {"sample_rate": 1.0, "columns": ["time"], "units": ["s"], "batch_size": -2}}},
     "batch_size = -2"),
])
def test_stream_info_is_checked_field_by_field(change: dict, message: str) -> None:
    document = json.loads(describe_segment([V2], "/pg_sim").to_json())
    document.update(change)
    with pytest.raises(ValueError, match=message):
        StreamInfo.from_json(json.dumps(document))
    for text, reason in (("{", "not JSON"), ("[1]", "must be a JSON object"), ('{"contract": 2}', "lacks")):
        with pytest.raises(ValueError, match=reason):
            StreamInfo.from_json(text)


def test_stream_info_and_bag_specs_describe_each_other() -> None:
    truth = StreamSpec("/pg_sim/truth", ("time", "mesh_hz"), ("s", "Hz"), FS, "test", start_ns=START_NS,
                       segment=V2.segment, batch_size=BATCH)
    info = describe_segment([V2, truth], "/pg_sim")
    assert info.contract == CONTRACT_VERSION and info.exact and info.start_ns == START_NS
    assert info.streams["accel"] == StreamLayout(FS, V2.columns, V2.units, BATCH)
    assert json.loads(info.to_json())["streams"]["truth"]["columns"] == ["time", "mesh_hz"]
    specs = segment_specs(StreamInfo.from_json(info.to_json()), info_topic(V2.topic), "test")
    assert specs == {V2.topic: V2, truth.topic: truth}
    legacy = describe_segment([V1], "/bag")  # a replayed old bag declares version 1, start 0
    assert (legacy.contract, legacy.start_ns, legacy.exact) == (1, 0, False)
    assert segment_specs(legacy, "/pg_sim/stream_info")[V1.topic].start_ns is None
    with pytest.raises(ValueError, match="do not share one segment"):
        describe_segment([V2, V1], "/pg_sim")


# -------------------------------------------------------------------------------------------------- bags
def write(path: Path, spec: StreamSpec, batches: list[np.ndarray]) -> None:
    with ArrayStreamBagWriter(path, [spec], custom_data={"pg_sim_ros.version": '"0.1.0"'}) as bag:
        for block in batches:
            bag.write(spec.topic, block)


def test_a_version_2_bag_declares_its_segment_and_logs_exact_first_sample_times(tmp_path: Path) -> None:
    batches = [v2_batch(TEN_DAYS + k * BATCH) for k in range(3)] + [v2_batch(TEN_DAYS + 4 * BATCH)]  # one lost
    write(tmp_path / "bag", V2, batches)
    entry = json.loads(read_custom_data(tmp_path / "bag")[STREAMS_KEY])[V2.topic]
    assert {k: entry[k] for k in ("contract", "start_ns", "segment", "batch_size", "sample_rate")} == {
        "contract": 2, "start_ns": START_NS, "segment": V2.segment, "batch_size": BATCH, "sample_rate": FS}
    stream = read_array_streams(tmp_path / "bag")[V2.topic]
    assert stream.spec == V2
    expected = [sample_time_ns(START_NS, TEN_DAYS + k * BATCH, FS) for k in (0, 1, 2, 4)]
    assert stream.stamps_ns.tolist() == expected
    with (tmp_path / "bag").joinpath(next(p.name for p in (tmp_path / "bag").glob("*.mcap"))).open("rb") as f:
        assert [m.log_time for _, _, m in make_reader(f).iter_messages()] == expected  # the mcap library agrees
    record = read_accel_bag(tmp_path / "bag")
    assert record.start_ns == START_NS and record.fs == FS and record.t[0] == TEN_DAYS / FS
    assert (record.gaps, record.duplicates, record.gap_samples) == (1, 0, BATCH)
    spec = StreamSpec("/pg_sim/accel", V2.columns, V2.units, FS, start_ns=0)  # batch size from the first message
    write(tmp_path / "open", spec, [v2_batch(0, 100), v2_batch(100, 40)])
    assert json.loads(read_custom_data(tmp_path / "open")[STREAMS_KEY])[V2.topic]["batch_size"] == 100


def old_bag(path: Path, gap_after: int | None = None) -> list[np.ndarray]:
    """A recorder bag as written before the contract: epoch seconds in column 0, no contract in the streams entry,
    log times round(t0 * 1e9)."""
    batches, k0 = [], 0
    for index in range(30):
        batches.append(old_batch(k0))
        k0 += BATCH + (7 if index == gap_after else 0)
    write(path, V1, batches)
    entry = json.loads(read_custom_data(path)[STREAMS_KEY])[V1.topic]
    assert "contract" not in entry and "start_ns" not in entry  # the old entry, as old bags hold it
    return batches


def test_old_bags_still_read_with_their_declared_rate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    batches = old_bag(tmp_path / "old", gap_after=9)
    stream = read_array_streams(tmp_path / "old")[V1.topic]
    assert stream.spec == V1 and stream.spec.contract == 1 and stream.spec.start_ns is None
    assert stream.stamps_ns.tolist() == [round(b[0, 0] * 1e9) for b in batches]
    record = read_any(tmp_path / "old")
    assert record.fs == FS and record.start_ns is None  # the declared rate, not 1 / median(diff(epoch))
    assert (record.gaps, record.duplicates, record.gap_samples) == (1, 0, 7)  # step by step on epoch seconds
    assert main(["analyze", str(tmp_path / "old"), "--out", str(tmp_path / "an"), "--json"]) == 0
    analysis = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert analysis["fs"] == FS and analysis["spectrum_peaks"][0]["hz"] == pytest.approx(TONE_HZ, abs=0.01)
    write(tmp_path / "new", V2, [v2_batch(k * BATCH) for k in range(30)])
    assert main(["compare", str(tmp_path / "new"), str(tmp_path / "old"), "--parallel", "18:72", "--shaft-hz",
                 "13.3333", "--out", str(tmp_path / "cmp"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert report["rmse"]["spectrum"] == pytest.approx(0.0, abs=0.02)  # the same tone, old and new layout


# ---------------------------------------------------------------------------------------------- NaN, inf
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_readers_refuse_non_finite_samples_and_analyze_exits_2(tmp_path: Path, value: float,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    block = v2_batch(0, 4000)
    block[1234, 1] = value   # channel 'a', the one analysed by default
    np.savetxt(tmp_path / "bad.csv", block, delimiter=",", header="time,a,b", comments="", fmt="%.17g")
    with pytest.raises(ValueError, match=rf"bad.csv: channel 'a' sample 1234 \(t = 0.09640625 s\) is {value}; "
                                         "1 non-finite samples.*channels with a signal: b"):
        read_any(tmp_path / "bad.csv")
    for command in (["analyze", str(tmp_path / "bad.csv"), "--out", str(tmp_path / "an")],
                    ["compare", str(tmp_path / "bad.csv"), str(tmp_path / "bad.csv"), "--out", str(tmp_path / "c")]):
        assert main(command) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "channel 'a' sample 1234" in err[0] and "non-finite" in err[0] and \
            "channels with a signal: b" in err[0], err
    assert not (tmp_path / "an" / "analysis.json").exists()
    times = block.copy()
    times[5, 0] = value
    with pytest.raises(ValueError, match=f"time column sample 5 is {value}"):
        from_block(times)
