"""The disk cache of what a set-up derives besides the maps: the resampling kernels
(:func:`pg_sim_ros.simulation.map_cache.load_kernel`) are read bit for bit as designed with their Farrow
polynomials, another design gets another file, a damaged file is ignored and replaced, ``PG_SIM_ROS_CACHE=off``
writes nothing, the subfolder keeps its own size bound; the largest mesh stiffnesses of the stiffness pieces are
read back bit for bit, per pieces.

References: :meth:`ResamplingKernel.design <pg_sim_ros.simulation.resampler.ResamplingKernel.design>`,
:meth:`~pg_sim_ros.simulation.resampler.ResamplingKernel.polynomial` and
:meth:`PiecewiseStiffness.extremes <pg_sim_ros.gears.pieces.PiecewiseStiffness.extremes>` called directly.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from pg_sim_ros.config import resolve_config
from pg_sim_ros.dynamics.model import DynamicModel
from pg_sim_ros.gears.pieces import PiecewiseStiffness
from pg_sim_ros.simulation import map_cache, solver_setup
from pg_sim_ros.simulation.resampler import ResamplingKernel
from pg_sim_ros.simulation.sensors import group_delay

DELAY = group_delay(10, 0.8 * 6400.0)
DESIGNS = [(12800.0, 120.0, DELAY, 4.0, 0.25), (12800.0, 100.0, DELAY, 4.0, 0.25),
           (12800.0, 120.0, DELAY, 4.32, 1.0 / 4.32)]   # two attenuations, the time grid and a rotation grid's


def _reference(design: tuple[float, ...]) -> tuple[ResamplingKernel, np.ndarray]:
    rate, attenuation, delay, ratio, spacing = design
    kernel = ResamplingKernel.design(rate, attenuation_db=attenuation, delay=delay, ratio=ratio)
    return kernel, kernel.polynomial(spacing)


def _assert_same(found: tuple[ResamplingKernel, np.ndarray], expected: tuple[ResamplingKernel, np.ndarray]) -> None:
    (kernel, farrow), (reference, reference_farrow) = found, expected
    for name in ("half", "beta", "delay", "attenuation_db", "sample_rate", "density"):
        assert getattr(kernel, name) == getattr(reference, name)
        assert type(getattr(kernel, name)) is type(getattr(reference, name))
    np.testing.assert_array_equal(kernel.table, reference.table)
    np.testing.assert_array_equal(farrow, reference_farrow)
    assert kernel.table.flags.c_contiguous and farrow.flags.c_contiguous


def _fresh() -> None:
    solver_setup._resampling.cache_clear()
    solver_setup._kernel.cache_clear()


def test_kernels_are_read_back_bit_for_bit_by_design(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PG_SIM_ROS_CACHE", str(tmp_path))
    references = [_reference(design) for design in DESIGNS]
    _fresh()
    for design, reference in zip(DESIGNS, references):
        _assert_same(solver_setup._resampling(*design), reference)        # designed and stored
    files = sorted((tmp_path / "kernels").glob("*.npz"))
    assert len(files) == len(DESIGNS)
    assert not list(tmp_path.glob("*.npz"))                               # beside the maps, not among them

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the kernel was designed, not read")

    monkeypatch.setattr(ResamplingKernel, "design", refuse)
    _fresh()
    for design, reference in zip(reversed(DESIGNS), reversed(references)):
        _assert_same(solver_setup._resampling(*design), reference)        # read
    monkeypatch.undo()

    monkeypatch.setenv("PG_SIM_ROS_CACHE", str(tmp_path))
    for path in files:
        path.write_bytes(b"not a kernel file")                            # damaged: ignored, designed, replaced
    _fresh()
    _assert_same(solver_setup._resampling(*DESIGNS[0]), references[0])
    assert sum(np.load(path)["table"].ndim == 2 for path in files if path.stat().st_size > 100) == 1


def test_cache_off_writes_no_kernel(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PG_SIM_ROS_CACHE", "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    _fresh()
    _assert_same(solver_setup._resampling(*DESIGNS[1]), _reference(DESIGNS[1]))
    assert not list(tmp_path.rglob("*"))


def test_the_largest_mesh_stiffnesses_are_read_back_bit_for_bit(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                                                 ) -> None:
    monkeypatch.setenv("PG_SIM_ROS_CACHE", str(tmp_path))
    models = [DynamicModel.from_values(resolve_config("paper", overrides={"operating.input_torque": torque}))
              for torque in (20.0, 26.0)]
    expected = [model.mesh_pieces.extremes()[1] for model in models]
    assert not np.array_equal(*expected)
    for model, k_max in zip(models, expected):
        np.testing.assert_array_equal(solver_setup._stiffest(model.mesh_pieces), k_max)      # sampled, stored
    assert len(list((tmp_path / "kmax").glob("*.npz"))) == 2

    def refuse(self: PiecewiseStiffness, points: int = 64) -> None:
        raise AssertionError("the extremes were sampled, not read")

    monkeypatch.setattr(PiecewiseStiffness, "extremes", refuse)
    for model, k_max in zip(reversed(models), reversed(expected)):
        np.testing.assert_array_equal(solver_setup._stiffest(model.mesh_pieces), k_max)      # read
    monkeypatch.undo()
    monkeypatch.setenv("PG_SIM_ROS_CACHE", "off")
    np.testing.assert_array_equal(solver_setup._stiffest(models[0].mesh_pieces), expected[0])


def test_the_kernels_subfolder_keeps_its_own_bound(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PG_SIM_ROS_CACHE", str(tmp_path))
    _fresh()
    solver_setup._resampling(*DESIGNS[0])
    (first,) = (tmp_path / "kernels").glob("*.npz")
    os.utime(first, (1.0e9, 1.0e9))                                   # the least recently used
    monkeypatch.setattr(map_cache, "MAX_SMALL_BYTES", int(1.5 * first.stat().st_size))
    solver_setup._resampling(*DESIGNS[1])
    assert len(list((tmp_path / "kernels").glob("*.npz"))) == 1 and not first.exists()


def test_pruning_spares_another_writers_file_in_progress(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A sweep's workers share the cache: a temporary file still being written (old, larger than the bound) is
    not another entry to prune, while a whole file beyond the bound still goes."""
    in_progress = tmp_path / ".cache-other-writer.npz"
    in_progress.write_bytes(b"\0" * 4096)
    os.utime(in_progress, (1.0e9, 1.0e9))
    old = tmp_path / ("0" * 64 + ".npz")
    map_cache.write_arrays(tmp_path, old.stem, {"a": np.zeros(64)})
    os.utime(old, (1.0e9, 1.0e9))
    map_cache.write_arrays(tmp_path, "1" * 64, {"a": np.ones(64)}, limit=int(1.5 * old.stat().st_size))
    assert in_progress.exists() and in_progress.stat().st_size == 4096
    assert not old.exists() and (tmp_path / ("1" * 64 + ".npz")).exists()
