"""The disk cache of the TVMS pieces (:mod:`pg_sim_ros.gears.piece_cache`, used by
:func:`~pg_sim_ros.gears.stiffness.mesh_stiffness_tables`): a second model of the same configuration reads its
pieces instead of computing them, and its tables are those computed afresh bit for bit, for every kind of fault
set; another configuration gets another file; a damaged file is ignored and replaced; ``PG_SIM_ROS_CACHE=off``
writes nothing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pg_sim_ros.config import resolve_config
from pg_sim_ros.gears import piece_cache, stiffness
from pg_sim_ros.gears.pieces import PiecewiseStiffness
from pg_sim_ros.gears.stiffness import MeshModel, mesh_stiffness_tables

#: Fault sets whose pieces have different shapes: one planet pit (``alone`` is the combined pieces), no fault
#: (``alone`` empty), uniform wear (a wear excitation), a sun crack (a period of several revolutions) with a
#: planet spall (two faults: ``alone`` per fault).
CASES = {
    "planet pit": {},
    "healthy": {"fault.type": "none"},
    "wear": {"fault.type": "none", "wear.member": "planet"},
    "sun crack and planet spall": {"fault.type": "crack", "fault.member": "sun", "fault2.type": "spall"},
}


def _computed(overrides: dict[str, object]) -> stiffness.MeshStiffnessTables:
    return MeshModel.from_values(resolve_config("paper", overrides=overrides)).tables()


def _assert_same(read: stiffness.MeshStiffnessTables, computed: stiffness.MeshStiffnessTables) -> None:
    """Every array of the tables and of their pieces equal bit for bit (and the same Nones and counts)."""
    for name in ("theta", "sun", "ring", "sun_healthy", "ring_healthy"):
        np.testing.assert_array_equal(getattr(read, name), getattr(computed, name), strict=True)
    assert (read.points_per_mesh, read.contact_ratios, read.pit_planet, read.pit_flank, read.faults) == \
        (computed.points_per_mesh, computed.contact_ratios, computed.pit_planet, computed.pit_flank, computed.faults)
    pairs = [(read.pieces, computed.pieces), (read.healthy_pieces, computed.healthy_pieces),
             (read.healthy_rows, computed.healthy_rows), (read.wear, computed.wear)]
    assert len(read.alone) == len(computed.alone)
    pairs += list(zip(read.alone, computed.alone))
    for a, b in pairs:
        assert (a is None) == (b is None)
        if a is not None:
            assert isinstance(a, PiecewiseStiffness)
            np.testing.assert_array_equal(a.breaks, b.breaks, strict=True)
            np.testing.assert_array_equal(a.coefficients, b.coefficients, strict=True)
    if len(computed.faults) == 1:
        assert read.alone[0] is read.pieces
    for mesh in ("sun", "ring"):
        assert read.fault_windows(mesh) == computed.fault_windows(mesh)


@pytest.mark.parametrize("name", list(CASES))
def test_pieces_are_read_back_bit_for_bit(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PG_SIM_ROS_CACHE", str(tmp_path))
    values = resolve_config("paper", overrides=CASES[name])
    computed = _computed(CASES[name])
    stored = mesh_stiffness_tables(values)                 # computed and stored
    files = list((tmp_path / "tvms").glob("*.npz"))
    assert len(files) == 1
    _assert_same(stored, computed)

    def refuse(self: MeshModel) -> None:
        raise AssertionError("the pieces were computed, not read")

    monkeypatch.setattr(MeshModel, "pieces", refuse)
    _assert_same(mesh_stiffness_tables(values), computed)   # read


def test_other_configurations_other_files_damaged_ignored(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PG_SIM_ROS_CACHE", str(tmp_path))
    folder = tmp_path / "tvms"
    values = resolve_config("paper")
    computed = _computed({})
    mesh_stiffness_tables(values)
    mesh_stiffness_tables(resolve_config("paper", overrides={"operating.sun_speed_rpm": 1234.0}))   # same pieces
    assert len(list(folder.glob("*.npz"))) == 1
    mesh_stiffness_tables(resolve_config("paper", overrides={"operating.input_torque": 21.0}))      # another load
    assert len(list(folder.glob("*.npz"))) == 2
    mesh_stiffness_tables(resolve_config("paper", overrides={"fault.r": 0.1500000001}))             # a last digit
    assert len(list(folder.glob("*.npz"))) == 3

    path = piece_cache.pieces_file(MeshModel.from_values(values))
    assert path is not None and path.exists()
    path.write_bytes(b"not a pieces file")                 # damaged: ignored, computed, replaced
    _assert_same(mesh_stiffness_tables(values), computed)
    with np.load(path) as stored:
        assert stored["combined.coefficients"].ndim == 3
    with np.load(path) as stored:                          # a file without pieces the model needs: computed
        kept = {k: stored[k] for k in stored.files if not k.startswith("healthy_rows.")}
    np.savez(path, **kept)
    _assert_same(mesh_stiffness_tables(values), computed)
    with np.load(path) as stored:
        assert "healthy_rows.breaks" in stored.files      # and replaced


def test_cache_off_writes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PG_SIM_ROS_CACHE", "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    _assert_same(mesh_stiffness_tables(resolve_config("paper")), _computed({}))
    assert not any(tmp_path.rglob("*.npz"))


def test_a_failed_write_leaves_no_file_and_the_run_goes_on(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A write that fails half way (here: the disk full while the arrays are saved) leaves neither the cache file
    nor its temporary behind, and the tables are still those computed."""
    monkeypatch.setenv("PG_SIM_ROS_CACHE", str(tmp_path))

    def disk_full(*args: object, **kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(piece_cache.np, "savez", disk_full)
    _assert_same(mesh_stiffness_tables(resolve_config("paper")), _computed({}))
    assert (tmp_path / "tvms").is_dir()
    assert not any((tmp_path / "tvms").iterdir())


def test_fingerprint_is_exact() -> None:
    model = MeshModel.from_values(resolve_config("paper"))
    text = piece_cache.fingerprint(model)
    assert float(model.mesh_load).hex() in text and "Pit(" in text and "center_half_thickness=" in text
    nudged = MeshModel.from_values(resolve_config("paper", overrides={"material.poisson_ratio": 0.30000000000000004}))
    assert piece_cache.fingerprint(nudged) != text
    with pytest.raises(TypeError):
        piece_cache.fingerprint({"a": 1})
