"""The refreshes of a speed schedule (:meth:`Simulator.follow_speed`): each one's configuration is the one
:meth:`Config.updated` gives, the cross-parameter rules are skipped only where they do not read the speed, and
what a refresh's set-up takes from a cache is what it would compute.

References: :meth:`pg_sim_ros.config.Config.updated` (the full validation), rules of our own that read the
speed, patched in where the configuration and the simulator call them, and
:func:`pg_sim_ros.simulation.integrator.piece_lookup`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest

from pg_sim_ros import config as config_module
from pg_sim_ros.config import resolve_config
from pg_sim_ros.errors import ConfigError
from pg_sim_ros.rules import check_rules
from pg_sim_ros.simulation import changes as config_changes
from pg_sim_ros.simulation import integrator, solver_setup
from pg_sim_ros.simulation.changes import rule_keys
from pg_sim_ros.simulation.solver import SPEED_KEY, Simulator

RK4_ONLY = {"solver.table_memory_mb": 0}


def test_the_rules_read_the_geometry_and_the_fault_but_not_the_speed() -> None:
    keys = rule_keys(resolve_config("paper"))
    assert keys is not None and SPEED_KEY not in keys
    assert {"gears.sun_teeth", "gears.planet_count", "sensors.planets", "fault.type"} <= keys


@pytest.mark.parametrize("changes", [{SPEED_KEY: 400.0}, {SPEED_KEY: 777.25}, {SPEED_KEY: "1234.5"},
                                     {SPEED_KEY: 1200}, {"operating.input_torque": 25},
                                     {SPEED_KEY: 900.0, "operating.input_torque": "21.5"},
                                     {"roughness.D": 1.6}, {"roughness.preset": "B"}, {"gears.planet_count": 3}])
def test_a_change_gives_the_configuration_config_updated_gives(changes: dict[str, Any]) -> None:
    sim = Simulator(resolve_config("paper", overrides=RK4_ONLY))
    expected = sim.config.updated(changes)
    for _ in range(2):                                  # the second from the first's remembered rule keys
        config, touched = sim._updated(changes)
        assert dict(config) == dict(expected) and list(config) == list(expected)
        assert all(type(config[k]) is type(expected[k]) for k in expected)
        assert touched == {k for k in expected if expected[k] != sim.config[k]}
    for bad in ({SPEED_KEY: -5.0}, {"operating.input_torque": "x"}, {"operating.no_such_key": 1.0}):
        with pytest.raises(ConfigError) as fast:
            sim._updated(bad)
        with pytest.raises(ConfigError) as full:
            sim.config.updated(bad)
        assert str(fast.value) == str(full.value)


def test_configurations_that_agree_on_the_rule_keys_share_them(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []

    def counted(values: Mapping[str, Any]) -> None:
        calls.append(1)
        check_rules(values)
    monkeypatch.setattr(config_changes, "check_rules", counted)
    monkeypatch.setattr(config_changes, "_RULES_READ", [])
    first = resolve_config("paper", overrides={SPEED_KEY: 611.0})
    config_changes.updated_config(first, {SPEED_KEY: 612.0})
    assert len(calls) == 1
    config_changes.updated_config(resolve_config("paper", overrides={SPEED_KEY: 613.0, "sensors.noise_seed": 5}),
                          {SPEED_KEY: 614.0})           # another object, the same values where the rules read
    assert len(calls) == 1
    config_changes.updated_config(resolve_config("paper", overrides={SPEED_KEY: 611.0, "fault.tooth": 3}),
                          {SPEED_KEY: 612.0})           # a value the rules read differs: found again
    assert len(calls) == 2


def _patch_rules(monkeypatch: pytest.MonkeyPatch, rule: Any) -> None:
    """Put ``rule`` after the configuration's own rules, where :meth:`Config.updated` and :func:`rule_keys`
    call them."""
    def rules(values: Mapping[str, Any]) -> None:
        check_rules(values)
        rule(values)
    monkeypatch.setattr(config_module, "check_rules", rules)
    monkeypatch.setattr(config_changes, "check_rules", rules)
    monkeypatch.setattr(config_changes, "_RULES_READ", [])       # the keys the real rules read do not hold for these


def _no_speed_band(values: Mapping[str, Any]) -> None:
    if 700.0 < float(values[SPEED_KEY]) < 800.0:
        raise ConfigError(SPEED_KEY, "test rule: no speed between 700 and 800 r/min")


def _iterating_rule(values: Mapping[str, Any]) -> None:
    if 700.0 < float(dict(values.items())[SPEED_KEY]) < 800.0:
        raise ConfigError(SPEED_KEY, "test rule: no speed between 700 and 800 r/min")


@pytest.mark.parametrize("rule", [_no_speed_band, _iterating_rule])
def test_a_rule_that_reads_the_speed_is_checked_at_every_refresh(monkeypatch: pytest.MonkeyPatch, rule: Any
                                                                 ) -> None:
    sim = Simulator(resolve_config("paper-healthy", overrides={**RK4_ONLY, SPEED_KEY: 600.0}))
    _patch_rules(monkeypatch, rule)
    keys = rule_keys(sim.config)
    assert keys is None if rule is _iterating_rule else SPEED_KEY in keys
    sim.follow_speed([0.0, 0.1], [600.0, 1000.0], interval=64)   # both ends allowed, the band in between not
    with pytest.raises(ConfigError, match="test rule"):
        sim.advance(1280)
    assert 60.0 * sim.model.kinematics.sun_hz == pytest.approx(690.0)   # the last refresh before the band (means
    # of 5-ms steps of 20 r/min) is in force


def test_the_rule_keys_are_found_again_for_a_new_configuration(monkeypatch: pytest.MonkeyPatch) -> None:
    def healthy_band(values: Mapping[str, Any]) -> None:     # reads the speed only without a fault
        if values["fault.type"] == "none":
            _no_speed_band(values)
    _patch_rules(monkeypatch, healthy_band)
    sim = Simulator(resolve_config("paper", overrides={**RK4_ONLY, SPEED_KEY: 600.0}))
    sim.follow_speed([0.0, 0.01], [600.0, 650.0], interval=64)
    sim.advance(256)                                    # refreshes with the pit's rule keys (no speed)
    sim.update({"fault.type": "none"})
    sim.follow_speed([0.0, 0.1], [650.0, 1000.0], interval=64)
    with pytest.raises(ConfigError, match="test rule"):
        sim.advance(1280)


def test_the_remembered_piece_lookup_is_the_lookup_of_the_breaks_given() -> None:
    breaks = Simulator(resolve_config("paper", overrides=RK4_ONLY)).model.mesh_pieces.breaks
    other = breaks.copy()
    other[1:-1] += 0.3 * np.diff(breaks)[:-1]             # the same size and period, other pieces
    for values in (breaks, other, breaks.copy(), other):
        lookup, scale = solver_setup._piece_lookup(values)
        expected, expected_scale = integrator.piece_lookup(values)
        np.testing.assert_array_equal(lookup, expected)
        assert scale == expected_scale
