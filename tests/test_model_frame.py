"""The speed- and torque-independent part of :meth:`DynamicModel.from_values` (its frame), remembered by the values
it read (:class:`pg_sim_ros.dynamics.reads.ReadMemo`): a model built from a remembered frame is the model built
afresh, bit for bit, and a frame is reused only by configurations that agree on every key it read.

References: :meth:`DynamicModel.from_values` with the memory emptied before each build (the computation as it
was before the frame was remembered), and the rules of :func:`pg_sim_ros.dynamics.reads.same_value` written out.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from pg_sim_ros.config import resolve_config
from pg_sim_ros.dynamics import model as model_module
from pg_sim_ros.dynamics.model import DynamicModel
from pg_sim_ros.dynamics.reads import ReadKeys, ReadMemo, same_value
from pg_sim_ros.simulation.changes import updated_config
from pg_sim_ros.simulation.solver import SPEED_KEY

TORQUE_KEY = "operating.input_torque"


def _assert_same_model(a: DynamicModel, b: DynamicModel) -> None:
    """Every array field equal bit for bit (dtype, shape, bytes), every other field equal."""
    for field in dataclasses.fields(DynamicModel):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), field.name
        elif field.name == "mesh_pieces":
            assert x.breaks.tobytes() == y.breaks.tobytes() and x.coefficients.tobytes() == y.coefficients.tobytes()
        elif field.name not in ("tables", "wear_pieces", "geometry", "values"):
            assert x == y, field.name


def _fresh(values: Any, tables: Any) -> DynamicModel:
    model_module._FRAMES.clear()
    return DynamicModel.from_values(values, tables)


@pytest.mark.parametrize("preset", ["paper", "paper-healthy"])
def test_a_speed_refresh_reuses_the_frame_and_gives_the_fresh_model(preset: str) -> None:
    base = resolve_config(preset)
    tables = DynamicModel.from_values(base).tables
    first = _fresh(base, tables)
    for rpm in (400.0, 777.77, 1234.0, 1500.0):
        config, _ = updated_config(base, {SPEED_KEY: rpm})
        reused = DynamicModel.from_values(config, tables)
        assert reused.params is first.params and reused.mesh_rows is first.mesh_rows   # the frame was reused
        _assert_same_model(reused, _fresh(config, tables))
        first = DynamicModel.from_values(base, tables)


def test_the_frame_reads_neither_the_speed_nor_the_torque() -> None:
    config = resolve_config("paper")
    reads = ReadKeys(config)
    model_module._frame(reads, DynamicModel.from_values(config).tables)
    assert not reads.iterated and {"gears.sun_teeth", "mesh.sun_planet.backlash"} <= set(reads.read)
    assert SPEED_KEY not in reads.read and TORQUE_KEY not in reads.read


@pytest.mark.parametrize("changes", [{"bodies.support_damping_ratio": 0.03}, {"mesh.ring_planet.backlash": 2e-5},
                                     {"mesh.sun_planet.error_phase_deg": 30.0}, {"bodies.sun.mass": 1.5},
                                     {"mesh.sun_planet.stiffness": 4e8}])
def test_a_change_the_frame_reads_builds_a_new_one(changes: dict[str, Any]) -> None:
    base = resolve_config("paper")
    tables = DynamicModel.from_values(base).tables
    old = _fresh(base, tables)
    config = base.updated(changes)
    new = DynamicModel.from_values(config, tables)
    assert new.params is not old.params
    _assert_same_model(new, _fresh(config, tables))


def test_other_tables_build_a_new_frame() -> None:
    base = resolve_config("paper")
    tables = DynamicModel.from_values(base).tables
    loaded = base.updated({TORQUE_KEY: 30.0})
    other = DynamicModel.from_values(loaded).tables
    old = _fresh(base, tables)
    new = DynamicModel.from_values(loaded, other)
    assert new.params is not old.params and new.mesh_pieces is not old.mesh_pieces
    _assert_same_model(new, _fresh(loaded, other))


def test_same_value() -> None:
    nan = float("nan")
    assert same_value(1.5, 1.5) and same_value("pit", "pit") and same_value((1, 2), (1, 2)) and same_value(nan, nan)
    assert not same_value(1, 1.0) and not same_value(0.0, -0.0) and not same_value((0.0,), (-0.0,))
    assert not same_value(float("nan"), float("nan")) and not same_value(True, 1) and not same_value(2.0, 2.5)


def test_read_memo_keys_its_results_by_the_values_read_and_the_objects() -> None:
    calls: list[dict[str, Any]] = []

    def function(values: Any, table: object) -> float:
        calls.append(dict(values) if values["iterate"] else {})
        return values["a"] + (values["b"] if values["a"] > 0 else 0.0)

    memo: ReadMemo[float] = ReadMemo(function, size=2)
    table, other = object(), object()
    base = {"a": 1.0, "b": 2.0, "c": 3.0, "iterate": False}
    assert memo(base, table) == 3.0 and len(calls) == 1
    assert memo({**base, "c": 4.0}, table) == 3.0 and len(calls) == 1            # c is not read
    assert memo({**base, "b": 5.0}, table) == 6.0 and len(calls) == 2            # b is
    assert memo(base, other) == 3.0 and len(calls) == 3                          # another object
    assert memo({**base, "a": -1.0, "b": 9.0}, table) == -1.0 and len(calls) == 4
    assert memo({**base, "a": -1.0, "b": 7.0}, table) == -1.0 and len(calls) == 4  # b not read on this branch
    assert memo(base, table) == 3.0 and len(calls) == 5                          # dropped: only two are kept
    iterating = {**base, "iterate": True}
    memo(iterating, table)
    memo(iterating, table)
    assert len(calls) == 7                                                        # iterated: never kept
