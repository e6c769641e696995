"""The general integration path (RK4 wherever the transition maps do not reach: speed schedules, ramps,
``solver.table_memory_mb = 0``): its accuracy against an independent reference, and the set-up it rebuilds at
every refresh of a speed schedule."""

from __future__ import annotations

import numpy as np
import pytest

from pg_sim_ros.config import resolve_config
from pg_sim_ros.dynamics.model import DynamicModel
from pg_sim_ros.simulation import general, integrator
from pg_sim_ros.simulation.solver import Simulator
from pg_sim_ros.simulation.solver_setup import highest_natural_frequency

#: Stated tolerance of the general path: relative RMS error of every channel against RK4 at a quarter step
#: (measured 3.0e-4 to 4.9e-4 on the three channels of this run-up).
TOLERANCE = 1e-3


def _rel_rms(a: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean((a - ref) ** 2, axis=0) / np.mean(ref ** 2, axis=0))


def _runup(**overrides: float) -> np.ndarray:
    """Paper preset at 800 r/min, then a run-up to 1000 r/min in 0.1 s; the accelerations of its second half."""
    sim = Simulator(resolve_config("paper", overrides={"solver.table_memory_mb": 0, **overrides}))
    sim.advance(256)
    sim.follow_speed([0.0, 0.1], [800.0, 1000.0])
    return sim.advance(1280).acceleration[640:]


@pytest.mark.parametrize(("overrides", "contact"), [({}, True), ({}, False), ({"wear.member": "planet"}, True)])
def test_general_steps_are_the_integrators_rk4(overrides: dict, contact: bool) -> None:
    """The fused kernel against ``integrator.rk4_steps`` in NONLINEAR mode, from the same state over 2000 steps
    (about 24 contact events split): in contact, in the backlash (every mesh released, so the dead zone and
    contact loss are crossed) and with worn teeth."""
    sim = Simulator(resolve_config("paper", overrides={"solver.table_memory_mb": 0, **overrides}))
    sim.advance(640)
    s = sim._setup
    system = s.system
    x0 = sim._engine.x.copy()
    n = sim.model.dof
    if not contact:
        x0[:n] = 0.0
        x0[n:2 * n] *= 50.0
    h, step_angle, theta = s.dt / s.steps, s.dtheta / s.steps, 0.3
    reference = x0.copy()
    integrator.rk4_steps(reference, theta, step_angle, 2000, h, integrator.NONLINEAR, np.empty((6, x0.size)),
                         np.empty((system.breaks.size + 1, 4)), system)
    fused = x0.copy()
    general.general_steps(fused, theta, step_angle, 2000, h, general.general_work(system), system,
                          general.general_index(system))
    for part in (slice(0, n), slice(n, 2 * n), slice(2 * n, None)):
        scale = np.max(np.abs(reference[part]))
        assert np.max(np.abs(fused[part] - reference[part])) <= 1e-11 * scale
    assert not np.array_equal(reference, x0)


def test_runup_agrees_with_rk4_at_a_quarter_step() -> None:
    default = Simulator(resolve_config("paper", overrides={"solver.table_memory_mb": 0}))
    reference = _runup(**{"solver.substeps": 4 * round(default.substeps)})
    error = _rel_rms(_runup(), reference)
    assert np.all(error < TOLERANCE), error
    # the check can fail: two RK4 steps per point (1.32 rad per step on the top mode, the points 19.5 us apart
    # along the schedule) are outside it (1.5e-3 to 2.5e-3)
    coarse = _rel_rms(_runup(**{"solver.max_phase_per_step": 2.5}), reference)
    assert np.all(coarse > TOLERANCE), coarse


@pytest.mark.parametrize("overrides", [{}, {"operating.sun_speed_rpm": 1500.0}, {"mesh.sun_planet.stiffness": 2.0e8}])
def test_highest_natural_frequency_is_the_models_own_across_remembered_pieces(overrides: dict) -> None:
    # the paper model first, so that the remembered k_max of its pieces is in the cache when the others come
    paper = DynamicModel.from_values(resolve_config("paper"))
    assert highest_natural_frequency(paper) == pytest.approx(paper.highest_natural_frequency(), rel=1e-12)
    model = DynamicModel.from_values(resolve_config("paper", overrides=overrides), None)
    assert highest_natural_frequency(model) == pytest.approx(model.highest_natural_frequency(), rel=1e-12)
    assert highest_natural_frequency(model) == pytest.approx(model.highest_natural_frequency(), rel=1e-12)
