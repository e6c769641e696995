"""Bad input, as an attacker would give it (issue 16, items 4, 6 and 10): every case exits 2 with one line on
stderr, ``pgsim <command>: error: <input>: <rule>``, no traceback, and leaves nothing behind. Then the flags of
results that are undefined for a valid signal (never NaN in a JSON document)."""

from __future__ import annotations

import json
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat, wavfile

from pg_sim_ros.apps.cli import main
from pg_sim_ros.config import YAML_MAX_BYTES

FS = 12800.0
LAUGHS = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 10)}]\n" for i in range(8))


def _csv(path: Path, *columns: np.ndarray, header: str = "time,a,b") -> Path:
    t = np.arange(columns[0].size) / FS
    rows = np.column_stack([t, *columns])
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.9g}" for v in row) for row in rows) + "\n")
    return path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Good and bad input files, made once; the tests never write here."""
    root = tmp_path_factory.mktemp("inputs")
    t = np.arange(20000) / FS
    tone, noise = np.sin(2 * np.pi * 192.0 * t), np.random.default_rng(0).standard_normal(t.size)
    _csv(root / "good.csv", tone, noise)
    _csv(root / "zero.csv", np.zeros_like(t), noise)
    nan = tone.copy()
    nan[1234] = np.nan
    _csv(root / "nan.csv", nan, noise)
    _csv(root / "inf.csv", np.where(t > 1.0, np.inf, tone), np.ones_like(t))
    _csv(root / "huge.csv", 1e200 * tone, noise)
    _csv(root / "short.csv", tone[:100], noise[:100])
    (root / "ragged.csv").write_text((root / "good.csv").read_text() + "1.5625,0.1\n")
    (root / "binary.csv").write_bytes(bytes(range(256)) * 40)
    (root / "noext").write_text("0,1\n1,2\n")
    (root / "folder").mkdir()
    (root / "junk.mat").write_text("not a mat file " * 20)
    savemat(root / "rig.mat", {"acc": np.zeros((500, 2))})
    (root / "cut.mat").write_bytes((root / "rig.mat").read_bytes()[:300])
    np.savez(root / "good.npz", time=t, acceleration=tone[:, None], channels=np.array(["a"]), sample_rate=FS)
    (root / "cut.npz").write_bytes((root / "good.npz").read_bytes()[:2000])
    np.savez(root / "pickled.npz", time=np.array([None], dtype=object))
    with zipfile.ZipFile(root / "bomb.npz", "w") as archive:
        from numpy.lib import format as npy
        import io
        header = io.BytesIO()
        npy.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (10**10,)})
        archive.writestr("acceleration.npy", header.getvalue() + bytes(64))
    wavfile.write(root / "mic.wav", 8000, (np.sin(np.arange(1000) / 5.0) * 2e4).astype(np.int16))
    (root / "cut.wav").write_bytes((root / "mic.wav").read_bytes()[:-1000])
    (root / "laughs.yaml").write_text(LAUGHS)
    (root / "deep.yaml").write_text("[" * 100000 + "\n")
    (root / "bigint.yaml").write_text("fault.r: " + "9" * 5000 + "\n")
    (root / "binary.yaml").write_bytes(b"\xff\xfe\x00\x01")
    (root / "huge.yaml").write_text("#" * (YAML_MAX_BYTES + 1))
    (root / "bad_profile.yaml").write_text("speed_rpm: {steps: [[0, 800], [1, banana]]}\n")
    (root / "big_sweep.yaml").write_text("duration: 1\naxes:\n  fault.r: {from: 0.05, to: 0.2, num: 100000000}\n")
    (root / "product_sweep.yaml").write_text("duration: 1\naxes:\n  fault.r: {from: 0.05, to: 0.2, num: 1000}\n"
                                             "  fault.delta: {from: 0.1, to: 0.6, num: 1000}\n")
    assert main(["import", str(root / "good.csv"), "--out", str(root / "bag")]) == 0
    for name, edit in (("cut_bag", None), ("laughs_bag", LAUGHS), ("list_bag", "[]\n"), ("json_bag", "json")):
        target = root / name
        target.mkdir()
        for file in (root / "bag").iterdir():
            (target / file.name).write_bytes(file.read_bytes())
        if name == "cut_bag":
            mcap = target / "bag.mcap"
            mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
        elif edit == "json":
            meta = target / "metadata.yaml"
            meta.write_text(meta.read_text().replace("custom_data:", "custom_data:\n    pg_sim_ros.config: '{broken'",
                                                     1))
        else:
            (target / "metadata.yaml").write_text(edit)
    return root


#: (arguments, the words the error line must hold); ``{in}`` is the inputs folder, ``{out}`` a fresh folder.
CASES: list[tuple[str, str]] = [
    # pgsim analyze: unreadable, truncated, oversized, foreign files
    ("analyze {in}/missing.csv --out {out}/a", "{in}/missing.csv: does not exist"),
    ("analyze {in}/noext --out {out}/a", "{in}/noext: unknown kind ''"),
    ("analyze {in}/folder --out {out}/a", "{in}/folder: is a directory without metadata.yaml"),
    ("analyze {in}/binary.csv --out {out}/a", "{in}/binary.csv: 'utf-8' codec can't decode"),
    ("analyze {in}/junk.mat --out {out}/a", "{in}/junk.mat: not a readable MATLAB .mat file"),
    ("analyze {in}/cut.mat --out {out}/a", "{in}/cut.mat: not a readable MATLAB .mat file"),
    ("analyze {in}/cut.npz --out {out}/a", "{in}/cut.npz: not a .npz (zip) archive"),
    ("analyze {in}/pickled.npz --out {out}/a", "{in}/pickled.npz: missing arrays ['acceleration'"),
    ("analyze {in}/bomb.npz --out {out}/a", "{in}/bomb.npz: member 'acceleration.npy': shape (10000000000,) is "
                                            "7.629e+04 MiB as float64, over the limit of 1024 MiB"),
    ("analyze {in}/cut_bag --out {out}/a", "{in}/cut_bag: bag.mcap: not a readable MCAP file"),
    ("analyze {in}/laughs_bag --out {out}/a", "{in}/laughs_bag: metadata.yaml: YAML anchor 'a' at line 1"),
    ("analyze {in}/list_bag --out {out}/a", "{in}/list_bag: metadata.yaml: not rosbag2 metadata"),
    ("analyze {in}/json_bag --out {out}/a", "{in}/json_bag: custom data pg_sim_ros.config:"),
    ("analyze {in}/short.csv --out {out}/a", "{in}/short.csv: channel 'a' has 100 samples; at least 256 are needed"),
    ("analyze {in}/good.csv --channel c --out {out}/a", "{in}/good.csv: no channel 'c'; this record has ['a', 'b']"),
    ("analyze {in}/bag --topic /nope --out {out}/a", "{in}/bag: topic '/nope' is not in the bag"),
    ("analyze {in}/good.csv --topic /nope --out {out}/a", "topic = '/nope' applies to bags only"),
    ("analyze {in}/good.csv --envelope-band 5000:9000 --out {out}/a", "{in}/good.csv: "),
    ("analyze {in}/good.csv --envelope-band 9:x --out {out}/a", "argument --envelope-band: '9:x' must be LO:HI"),
    ("analyze {in}/good.csv --parallel 0:5 --shaft-hz 5 --out {out}/a", "argument --parallel: '0:5' must be Z1:Z2"),
    ("analyze {in}/good.csv --parallel 20:30 --out {out}/a", "--parallel: a gear pair needs --shaft-hz F"),
    ("analyze {in}/good.csv --parallel 20:30 --shaft-hz nan --out {out}/a", "argument --shaft-hz: nan is not a "
                                                                          "finite number"),
    ("analyze {in}/good.csv --out {in}/good.csv", "{in}/good.csv: exists and is not a folder"),
    ("analyze {in}/good.csv --out {in}/good.csv/a", "{in}/good.csv/a: Not a directory"),
    ("analyze {in}/good.csv --out /proc/pgsim_test/a", "/proc/pgsim_test: No such file or directory"),  # unwritable
    ("tvms --out /proc/pgsim_test", "/proc/pgsim_test: No such file or directory"),
    ("analyze {in}/good.csv --config {in}/laughs.yaml --out {out}/a", "--config {in}/laughs.yaml: YAML anchor 'a'"),
    # NaN and inf never pass (item 4), and the error names the channels that carry a signal
    ("analyze {in}/nan.csv --out {out}/a", "{in}/nan.csv: channel 'a' sample 1234 (t = 0.09640625 s) is nan; 1 "
                                           "non-finite samples: every sample must be a finite number (a sensor fault "
                                           "or a damaged file?); channels with a signal: b"),
    ("analyze {in}/inf.csv --out {out}/a", "channel 'a' sample 12801 (t = 1.00007812 s) is inf; 7199 non-finite "
                                           "samples: every sample must be a finite number (a sensor fault or a "
                                           "damaged file?); no channel of this record has one"),
    ("analyze {in}/zero.csv --out {out}/a", "channel 'a': no signal: every sample is 0; channels with a signal: b"),
    ("analyze {in}/huge.csv --out {out}/a", "channel 'a': sample 50 is -1e+200, beyond the largest magnitude analysed"),
    ("analyze {in}/good.npz --channel b --out {out}/a", "{in}/good.npz: no channel 'b'"),
    # pgsim compare
    ("compare {in}/good.csv {in}/missing.csv --out {out}/c", "RIG {in}/missing.csv: does not exist"),
    ("compare {in}/good.csv {in}/nan.csv --out {out}/c", "RIG {in}/nan.csv: channel 'a' sample 1234 (t = "
                                                         "0.09640625 s) is nan; 1 non-finite samples: every sample "
                                                         "must be a finite number (a sensor fault or a damaged "
                                                         "file?); channels with a signal: b"),
    ("compare {in}/zero.csv {in}/good.csv --out {out}/c", "sim record {in}/zero.csv: channel 'a': no signal"),
    ("compare {in}/good.csv {in}/good.csv --baseline {in}/cut.mat --out {out}/c", "--baseline {in}/cut.mat: not a "
                                                                                  "readable MATLAB"),
    ("compare {in}/good.csv {in}/short.csv --out {out}/c", "the shortest record"),
    ("compare {in}/good.csv {in}/good.csv --envelope-band 1:2 --out {out}/c", "envelope band 1-2 Hz is 1 Hz wide"),
    ("compare {in}/good.csv {in}/good.csv --rig-channel c --out {out}/c", "rig record {in}/good.csv: no channel 'c'"),
    ("compare {in}/good.csv {in}/good.csv --preset nope --out {out}/c", "--preset 'nope' is unknown"),
    # pgsim simulate: numbers outside their limits, files, the configuration
    ("simulate --duration inf --out {out}/b", "argument --duration: inf is not a finite number"),
    ("simulate --duration nan --out {out}/b", "argument --duration: nan is not a finite number"),
    ("simulate --duration -1 --out {out}/b", "argument --duration: -1 s is outside 0 < S <= 86400 s"),
    ("simulate --duration 1e9 --out {out}/b", "argument --duration: 1e+09 s is outside 0 < S <= 86400 s"),
    ("simulate --duration ten --out {out}/b", "argument --duration: 'ten' is not a number"),
    ("simulate --duration 1 --batch 0 --out {out}/b", "argument --batch: 0 is outside 1 ... 65536"),
    ("simulate --duration 1 --batch 100000000 --out {out}/b", "argument --batch: 100000000 is outside 1 ... 65536"),
    ("simulate --duration 1 --batch 1.5 --out {out}/b", "argument --batch: '1.5' is not a whole number 1 ... 65536"),
    ("simulate --duration 1 --batch " + "9" * 5000 + " --out {out}/b", "argument --batch: '99999999999999999999"),
    ("simulate --duration 1 --settle -1 --out {out}/b", "argument --settle: -1 s is outside 0 <= S <= 86400 s"),
    ("simulate --duration 1 --start-time 2025-06-01T12:00:00 --out {out}/b", "argument --start-time: "
                                                                             "'2025-06-01T12:00:00' has no time zone"),
    ("simulate --duration 1 --start-time 1e999999999 --out {out}/b", "argument --start-time: 1e999999999 is outside "
                                                                     "1970-01-01T00:00:00Z ... 2200-01-01T00:00:00Z"),
    ("simulate --duration 1 --start-time yesterday --out {out}/b", "argument --start-time: 'yesterday' is neither"),
    ("simulate --duration 1 --out {in}", "{in}: exists already; not overwriting"),
    ("simulate --duration 1 --out {in}/good.csv/bag", "{in}/good.csv/bag: Not a directory"),
    ("simulate --duration 1 --npz {in}/folder", "{in}/folder: is a folder; give a file name"),
    ("simulate --duration 1 --out {out}/b --npz {out}/b/run.npz", "{out}/b/run.npz: overlaps {out}/b, another output"),
    ("simulate --duration 1", "--out/--npz: give --out DIR"),
    ("simulate --out {out}/b", "--duration: give --duration S"),
    ("simulate --duration 1 --config {in}/laughs.yaml --out {out}/b", "anchors and aliases (&name, *name, <<: *name)"),
    ("simulate --duration 1 --config {in}/deep.yaml --out {out}/b", "nesting deeper than 32 levels"),
    ("simulate --duration 1 --config {in}/bigint.yaml --out {out}/b", "a value cannot be read (Exceeds the limit"),
    ("simulate --duration 1 --config {in}/binary.yaml --out {out}/b", "not UTF-8 text"),
    ("simulate --duration 1 --config {in}/huge.yaml --out {out}/b", "larger than the limit of 1048576 bytes"),
    ("simulate --duration 1 --config /dev/zero --out {out}/b", "--config /dev/zero: larger than the limit"),
    ("simulate --duration 1 --config {in}/folder --out {out}/b", "cannot read the file (Is a directory)"),
    ("simulate --duration 1 --set gears.ring_teeth=70 --out {out}/b", "Zr = Zs + 2 Zp"),
    ("simulate --duration 1 --set gears.sun_teeth=" + "9" * 5000 + " --out {out}/b", "gears.sun_teeth = '999"),
    ("simulate --duration 1 --set gears.sun_teth=20 --out {out}/b", "unknown parameter 'gears.sun_teth'"),
    ("simulate --duration 1 --set fault.r --out {out}/b", "expected key=value"),
    ("simulate --speed-trace {in}/missing.csv --out {out}/b", "{in}/missing.csv: No such file or directory"),
    ("simulate --profile {in}/laughs.yaml --out {out}/b", "YAML anchor 'a'"),
    ("simulate --profile {in}/bad_profile.yaml --out {out}/b", "banana"),
    ("simulate --set solver.table_memory_mb=0 --duration 3000 --npz {out}/run.npz", "--npz: 38400000 samples of 23 "
                                                                                    "columns are 6738 MiB"),
    # pgsim import
    ("import {in}/good.csv --resample 1e9 --out {out}/i", "argument --resample: 1e+09 Hz is outside 0 < HZ <= 1e+07"),
    ("import {in}/rig.mat --fs 10 --resample 9e6 --out {out}/i", "{in}/rig.mat: resample_hz: shape (450000000, 3) is "
                                                                 "1.03e+04 MiB as float64, over the limit"),
    ("import {in}/good.csv --fs 0 --out {out}/i", "argument --fs: 0 Hz is outside 0 < HZ"),
    ("import {in}/good.csv --fs inf --out {out}/i", "argument --fs: inf is not a finite number"),
    ("import {in}/good.csv --batch 0 --out {out}/i", "argument --batch: 0 is outside 1 ... 65536"),
    ("import {in}/ragged.csv --out {out}/i", "{in}/ragged.csv: line 20002: 2 fields; every data line must have 3"),
    ("import {in}/binary.csv --out {out}/i", "{in}/binary.csv: not UTF-8 text (byte 128)"),
    ("import {in}/cut.wav --units g --out {out}/i", "{in}/cut.wav: data: truncated"),
    ("import {in}/mic.wav --out {out}/i", "unit 'full scale'"),
    ("import {in}/good.csv --time-column " + "9" * 5000 + " --out {out}/i", "time_column: no column '999"),
    ("import {in}/good.csv --units g --units m/s2 --out {out}/i", "--units: give --units UNIT once"),
    ("import {in}/noext --out {out}/i", "format: unknown suffix ''"),
    ("import {in}/missing.csv --out {out}/i", "{in}/missing.csv does not exist"),
    ("import {in}/good.csv --out {in}/bag", "{in}/bag: exists already; not overwriting"),
    ("import {in}/bomb.npz --fs 10 --out {out}/i", "over the limit of 1024 MiB"),
    ("import {in}/rig.mat --fs 10 --channel nope --out {out}/i", "channels: ['nope'] must name distinct channels"),
    # the other commands
    ("tvms --out {in}/good.csv", "{in}/good.csv: exists and is not a folder"),
    ("tvms --config {in}/laughs.yaml --out {out}/t", "YAML anchor"),
    ("info --config {in}/deep.yaml", "nesting deeper than 32 levels"),
    ("info {in}/missing.yaml", "--config {in}/missing.yaml: cannot read the file (No such file or directory)"),
    ("modal --set bodies.sun.mass=-1", "bodies.sun.mass = -1 kg is out of range"),
    ("paper --duration 1e6 --out {out}/p", "argument --duration: 1e+06 s is outside 0 < S <= 60 s"),
    ("paper --settle inf --out {out}/p", "argument --settle: inf is not a finite number"),
    ("demo --duration 0", "argument --duration: 0 s is outside 0 < S <= 86400 s"),
    ("demo --duration 1e300", "argument --duration: 1e+300 s is outside"),
    ("sweep {in}/missing.yaml --out {out}/s", "sweep spec {in}/missing.yaml: cannot read the file"),
    ("sweep {in}/laughs.yaml --out {out}/s", "sweep spec {in}/laughs.yaml: YAML anchor"),
    ("sweep {in}/big_sweep.yaml --out {out}/s", "axes.fault.r.num = 100000000 must be an integer 1 ... 10000"),
    ("sweep {in}/product_sweep.yaml --out {out}/s", "axes: fault.r 1000 x fault.delta 1000 give 1000000 cases, "
                                                    "over the limit of 10000"),
    ("sweep {in}/good.csv --workers 0 --out {out}/s", "argument --workers: 0 is outside 1 ..."),
    ("sweep {in}/good.csv --workers 1000000 --out {out}/s", "argument --workers: 1000000 is outside 1 ..."),
    ("sweep {in}/good.csv --format mat --out {out}/s", "argument --format: invalid choice: 'mat'"),
    ("bag repair {in}/missing", "{in}/missing is not a rosbag2 directory"),
    ("bag repair {in}/good.csv", "{in}/good.csv is not a rosbag2 directory"),
    ("nonsense", "argument COMMAND: invalid choice: 'nonsense'"),
]


def _run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exit_info:  # argparse
        return int(exit_info.code or 0)


@pytest.mark.parametrize("arguments, words", CASES, ids=[c[0].split(" {out}")[0][:60] for c in CASES])
def test_bad_input_is_one_line_and_exit_2_and_leaves_nothing(inputs: Path, tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str], arguments: str,
                                                             words: str) -> None:
    def fill(text: str) -> str:
        return text.replace("{in}", str(inputs)).replace("{out}", str(tmp_path))

    argv = [fill(a) for a in arguments.split(" ")]
    before = sorted(p.relative_to(inputs) for p in inputs.rglob("*"))
    code = _run(argv)
    out, err = capsys.readouterr()
    command = " ".join(a for a in argv[:2] if not a.startswith(("-", "/"))) if argv[0] == "bag" else argv[0]
    prefix = f"pgsim {command}: error: " if argv[0] != "nonsense" else "pgsim: error: "
    assert code == 2, (out, err)
    assert err.count("\n") == 1 and err.startswith(prefix) and "Traceback" not in err, err
    assert fill(words) in err, err
    assert out == ""
    assert list(tmp_path.iterdir()) == [], "output left behind"
    assert sorted(p.relative_to(inputs) for p in inputs.rglob("*")) == before, "an input was changed"


def _no_nan(text: str) -> dict:
    def refuse(constant: str) -> None:
        raise AssertionError(f"{constant} in a JSON document")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.filterwarnings("error::UserWarning")   # nor a warning from its figures (a flat spectrum's axis)
@pytest.mark.parametrize("signal", ["step", "impulse", "square", "noise"])
def test_analysis_json_holds_no_nan_and_lists_what_is_undefined(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                                 signal: str) -> None:
    n = 30000
    shapes: dict[str, Callable[[np.ndarray], np.ndarray]] = {
        "step": lambda k: (k >= n // 2).astype(float), "impulse": lambda k: (k == n // 3).astype(float),
        "square": lambda k: np.sign(np.sin(2 * np.pi * 50.0 * k / FS) + 1e-9),
        "noise": lambda k: np.random.default_rng(1).standard_normal(k.size)}
    source = _csv(tmp_path / "record.csv", shapes[signal](np.arange(n)), np.ones(n))
    assert main(["analyze", str(source), "--preset", "paper", "--out", str(tmp_path / "a")]) == 0
    document = _no_nan((tmp_path / "a" / "analysis.json").read_text())
    for path in document.get("undefined", []):  # each flagged value is a null at its place
        node = document
        for key in path.split("."):
            if isinstance(node, list):  # a list item is named by its "name", else by its index
                node = node[int(key)] if key.isdigit() else next(m for m in node if m.get("name") == key)
            else:
                node = node[key]
        assert node is None
    assert ("undefined" in document) == ("values undefined" in capsys.readouterr().out)
