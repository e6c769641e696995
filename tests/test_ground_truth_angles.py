"""The ground truth's unwrapped angles (:class:`pg_sim_ros.simulation.ground_truth.GroundTruth`): the steps taken
modulo a turn without a division where a step is shorter than a turn, and the compiled floor remainder, are
``np.mod`` bit for bit, and the truth of a run cut into chunks is the previous formula's (``np.mod`` of the stacked
differences, cumulative sum down the columns) bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from pg_sim_ros.config import resolve_config
from pg_sim_ros.simulation.ground_truth import EVENTS, GroundTruth, _turn_step
from pg_sim_ros.simulation.schedules import floor_mod
from pg_sim_ros.simulation.solver import Simulator

TWO_PI = 2.0 * np.pi


def _bits(values: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(values).view(np.uint64)


def _turn_steps(steps: np.ndarray) -> np.ndarray:
    """The compiled :func:`_turn_step` of every step."""
    return np.vectorize(_turn_step, otypes=[float])(steps)


@pytest.mark.parametrize("scale", [1e-12, 0.3, 6.0])
def test_turn_steps_are_numpy_mod_bit_for_bit(scale: float) -> None:
    rng = np.random.default_rng(7)
    steps = np.concatenate([rng.uniform(-scale, scale, (3, 4000)),
                            np.array([[0.0, -0.0, 5e-324, -5e-324, np.nextafter(TWO_PI, 0.0),
                                       -np.nextafter(TWO_PI, 0.0), 1e-300, -1e-300]] * 3)], axis=1)
    steps = steps[:, rng.permutation(steps.shape[1])]
    np.testing.assert_array_equal(_bits(_turn_steps(steps.copy())), _bits(np.mod(steps, TWO_PI)))


@pytest.mark.parametrize("step", [TWO_PI, -TWO_PI, 7.0, -7.0, 1e300, -1e-300, np.nan])
def test_a_step_of_a_turn_or_more_takes_numpy_mod(step: float) -> None:
    steps = np.array([[0.1, -0.2, step]])
    np.testing.assert_array_equal(_bits(_turn_steps(steps.copy())), _bits(np.mod(steps, TWO_PI)))


@pytest.mark.parametrize("period", [TWO_PI, 0.37, -1.5])
def test_the_compiled_floor_remainder_is_numpy_mod_bit_for_bit(period: float) -> None:
    rng = np.random.default_rng(3)
    values = np.concatenate([rng.uniform(-50.0, 50.0, 3000), [0.0, -0.0, period, -period, 2 * period, 1e-310,
                                                              -1e-310, np.nextafter(period, 0.0), 1e17, np.inf]])
    with np.errstate(invalid="ignore"):                 # the remainder of inf is NaN
        compiled = np.vectorize(floor_mod, otypes=[float])(values, period)
        np.testing.assert_array_equal(_bits(compiled), _bits(np.mod(values, period)))


def test_truth_in_chunks_is_the_previous_formula_bit_for_bit() -> None:
    sim = Simulator(resolve_config("paper", overrides={"operating.sun_speed_rpm": 1234.0,
                                                       "solver.table_memory_mb": 0}))
    truth = GroundTruth(sim.model)
    last = None
    for count in (1, 700, 2560, 3):
        chunk = sim.advance(count)
        block = truth.add(chunk, sim.model.tables)
        wrapped = np.column_stack([chunk.nominal_shaft[:, 0], chunk.nominal_shaft[:, 1], chunk.planet_rotation])
        previous_wrapped, previous = (wrapped[0], wrapped[0]) if last is None else last
        expected = previous + np.cumsum(np.mod(np.diff(np.vstack([previous_wrapped, wrapped]), axis=0), TWO_PI),
                                        axis=0)
        last = (wrapped[-1], expected[-1])
        np.testing.assert_array_equal(_bits(block[:, 3:6]), _bits(expected))
        np.testing.assert_array_equal(block[:, 0], chunk.time)
        np.testing.assert_array_equal(block[:, 1], chunk.nominal_shaft[:, 2] / TWO_PI)
        assert set(np.unique(block[:, 6:])) <= {0.0, 1.0} and block.shape[1] == 15


@pytest.mark.parametrize("overrides", [{}, {"fault.flank": "both"},
                                       {"fault2.type": "crack", "fault2.member": "sun", "fault2.tooth": 4}])
def test_the_event_columns_are_the_numpy_formula(overrides: dict) -> None:
    """1 where the planet rotation lies in an interval of the event kind modulo its period (closed for the
    engagements, open for the fault windows), by ``np.mod`` on every interval; chunks of several sizes."""
    sim = Simulator(resolve_config("paper", overrides={"solver.table_memory_mb": 0, **overrides}))
    truth = GroundTruth(sim.model)
    marked = 0.0
    for count in (1, 999, 2560):
        block = truth.add(sim.advance(count), sim.model.tables)
        theta = block[:, 5]
        for column, name in enumerate(EVENTS, start=6):
            intervals, period = truth._intervals(sim.model.tables)[name]
            expected = np.zeros(theta.size, dtype=bool)
            for start, end in intervals:
                into = np.mod(theta - start, period)
                expected |= (into > 0.0) & (into < end - start) if "window" in name else into <= end - start
            np.testing.assert_array_equal(block[:, column], expected.astype(float))
            marked += float(expected.sum())
    assert marked > 0.0
