"""A changed configuration, checked as :meth:`Config.updated <pg_sim_ros.config.Config.updated>` checks it, without
running again the cross-parameter rules that cannot change their verdict.

:meth:`Config.updated` checks each changed parameter against its own rule, reconciles the roughness preset and
then runs every cross-parameter rule (:func:`pg_sim_ros.rules.check_rules`: tooth counts, assembly, mesh
geometry, the faults on their teeth), 2 ms on the paper set with a pit. A speed schedule changes the sun speed at
every refresh (every 40 ms, :meth:`Simulator.follow_speed
<pg_sim_ros.simulation.solver.Simulator.follow_speed>`) and a profile the input torque at its steps; the rules
read neither. :func:`updated_config` finds the keys the rules read (:func:`rule_keys`, once for the
configurations that agree on them) and, when a change touches none of them, checks the changed parameters'
own rules only: the same configuration, or the same :class:`~pg_sim_ros.errors.ConfigError`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..config import SCHEMA, Config
from ..dynamics.reads import ReadKeys
from ..rules import check_rules

__all__ = ["rule_keys", "updated_config"]

_PARAMETERS = {p.key: p for p in SCHEMA}


def rule_keys(config: Config) -> frozenset[str] | None:
    """The keys the cross-parameter rules (:func:`pg_sim_ros.rules.check_rules`) read to accept ``config``, or
    None if they read all of them (they iterated over the mapping).

    The rules are a function of the values they read: a configuration that differs from ``config`` only in
    keys outside this set passes them too, and they read the same keys of it (the same branches are taken), so
    its set is the same (module notes)."""
    reads = ReadKeys(config)
    check_rules(reads)
    return None if reads.iterated else frozenset(reads.read)


def updated_config(base: Config, changes: Mapping[str, Any]) -> tuple[Config, frozenset[str]]:
    """``base`` with ``changes`` (:meth:`Config.updated <pg_sim_ros.config.Config.updated>`) and the keys whose
    values differ.

    Changes of keys the cross-parameter rules of ``base`` do not read (:func:`rule_keys`; e.g. the sun speed
    and the input torque), other than the roughness keys (whose preset ``Config.updated`` reconciles), are
    checked against their own parameters' rules only: the same configuration, or the same
    :class:`~pg_sim_ros.errors.ConfigError`. The rule keys are found once for the configurations that agree on
    them (:func:`_known_rule_keys`)."""
    if changes and all(k in _PARAMETERS and not k.startswith("roughness.") for k in changes):
        read = _known_rule_keys(base)
        if read is not None and read.isdisjoint(changes):
            values = dict(base)
            for key, raw in changes.items():
                values[key] = _PARAMETERS[key].coerce(raw)
            config = Config(values)
            _remember_rules(config, read)          # the same keys decide the rules for it (rule_keys)
            return config, frozenset(k for k in changes if values[k] != base[k])
    config = base.updated(changes)
    return config, frozenset(k for k in config if config[k] != base[k])


def _known_rule_keys(config: Config) -> frozenset[str] | None:
    """:func:`rule_keys` of ``config``: those of a recent configuration that has the same values at them (the
    rules then take the same branches, :func:`rule_keys`), else found and remembered."""
    for known, read in reversed(_RULES_READ):
        if known is config or (read is not None and all(config[k] == known[k] for k in read)):
            return read
    read = rule_keys(config)
    _remember_rules(config, read)
    return read


def _remember_rules(config: Config, read: frozenset[str] | None) -> None:
    """Keep ``config`` and its :func:`rule_keys` among the last few."""
    _RULES_READ.append((config, read))
    del _RULES_READ[:-8]


_RULES_READ: list[tuple[Config, frozenset[str] | None]] = []   # recent configurations and their rule_keys
