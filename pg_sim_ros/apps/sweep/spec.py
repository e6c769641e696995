"""Sweep specifications of ``pgsim sweep``: read a YAML spec, check it, expand it into cases.

A spec names the base configuration, the simulated time of every case and, for any configuration keys, the
values to sweep::

    base:                          # optional; the configuration every case starts from
      preset: paper                # a preset of pg_sim_ros.config.PRESETS (default paper)
      config: [gearbox.yaml]       # YAML files applied after it, relative to the spec file
      set: {sensors.noise_density: 1.0e-3}   # fixed values (dotted keys)
    duration: 2.0                  # recorded time per case (s), > 0
    settle: 0.5                    # simulated first and not recorded (s), >= 0 (default 0)
    seed: 7                        # sweep seed (default 0): random draws and noise seeds
    combine: product               # product (every combination) or zip (the i-th value of every axis)
    profile: runup.yaml            # optional: a speed/load profile (file relative to the spec, or inline)
    start_time: 2025-06-01T00:00:00Z   # optional: epoch of t = 0 of every case (default 0, 1970-01-01)
    axes:
      fault.r: [0.05, 0.2]                                    # a list
      operating.sun_speed_rpm: {from: 800, to: 1200, num: 2}  # a grid: inclusive linspace
      roughness.D: {dist: uniform, low: 1.4, high: 1.7, count: 3}   # a random draw

Random draws: ``uniform`` and ``loguniform`` take ``low`` and ``high``, ``normal`` takes ``mean`` and ``std``,
``choice`` takes ``values``; each draws ``count`` values from a generator seeded with the sweep seed and the
key, so one axis's draws do not change when other axes do. Draws of an integer parameter are rounded.

Every value is checked against its parameter's rule when the spec is read (a :class:`SpecError` names the axis,
the value and the rule); rules across parameters (a pit that must fit its tooth, a planet index within the
planet count) are checked per case, and a case that breaks one fails in the manifest while the others run.

Sizes are bounded before anything is expanded (:mod:`pg_sim_ros.apps.limits`): at most ``MAX_CASES`` (10 000)
cases (the product of the axes' lengths, or their common length with ``zip``) and values per axis (a list, ``num``,
``count``), ``duration`` and ``settle`` at most ``MAX_DURATION_S`` (one day) each.

With a ``profile`` (:mod:`pg_sim_ros.simulation.profiles`) every case follows it from its first recorded sample
(the settle runs at the profile's start values), so the profile's signals cannot also be axes: the speed always,
the input torque when the profile sets one.

Unless the spec sets ``sensors.noise_seed`` (in ``base.set`` or as an axis), each case's noise seed is derived
from the sweep seed and the case's values (a SHA-256 of both), so a case's recording depends on nothing else:
not its position in the sweep, the worker count or the order of execution.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ...config import SCHEMA, Config, Parameter, read_yaml, resolve_config
from ...errors import ConfigError
from ..limits import MAX_CASES, MAX_DURATION_S, start_time_ns

if TYPE_CHECKING:   # the simulation (numba) is imported by a spec with a profile only: the sweep's parent needs none
    from ...simulation.profiles import OperatingProfile

__all__ = ["Case", "Combine", "NOISE_SEED_KEY", "SpecError", "SweepSpec", "json_ready", "load_spec", "parse_spec"]

Combine = Literal["product", "zip"]
NOISE_SEED_KEY = "sensors.noise_seed"
_TOP = ("base", "duration", "settle", "seed", "combine", "profile", "start_time", "axes")
_BASE = ("preset", "config", "set")
_GRID = ("from", "to", "num")
#: the parameters of each distribution, besides ``dist`` and ``count``
_DISTRIBUTIONS = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "normal": ("mean", "std"),
                  "choice": ("values",)}
_PARAMETERS = {p.key: p for p in SCHEMA}
_SEED_MODULUS = 2**31          # sensors.noise_seed is 0 ... 2**31 - 1


class SpecError(ConfigError):
    """A sweep specification breaks a rule; ``key`` is the spec entry at fault (e.g. ``axes.fault.r``)."""


@dataclass(frozen=True)
class Case:
    """One case of a sweep.

    Attributes
    ----------
    case_id : str
        ``case_0000``, ``case_0001``, ... in expansion order (names the recording and the manifest row).
    overrides : dict
        Configuration changes applied to the base: the case's axis values and ``sensors.noise_seed``.
    """

    case_id: str
    overrides: dict[str, Any]


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep specification (:func:`parse_spec`); :meth:`cases` expands it."""

    base: Config
    preset: str
    config_files: tuple[str, ...]
    fixed: dict[str, Any]
    duration: float
    settle: float
    seed: int
    combine: Combine
    axes: dict[str, tuple[Any, ...]]
    profile: OperatingProfile | None = None
    start_ns: int = 0

    def cases(self) -> list[Case]:
        """The cases: the product of the axes (first axis slowest) or their zip, each with its noise seed."""
        keys = list(self.axes)
        columns = [self.axes[k] for k in keys]
        rows = list(itertools.product(*columns) if self.combine == "product" else zip(*columns))
        width = max(4, len(str(len(rows) - 1)))
        cases = []
        for index, values in enumerate(rows):
            overrides = dict(zip(keys, values))
            if NOISE_SEED_KEY not in overrides and NOISE_SEED_KEY not in self.fixed:
                overrides[NOISE_SEED_KEY] = self._noise_seed(overrides)
            cases.append(Case(case_id=f"case_{index:0{width}d}", overrides=overrides))
        return cases

    def _noise_seed(self, overrides: Mapping[str, Any]) -> int:
        text = json.dumps({"seed": self.seed, "values": overrides}, sort_keys=True, default=list)
        return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") % _SEED_MODULUS

    def as_dict(self) -> dict[str, Any]:
        """The spec in JSON-ready form, with every axis expanded to its values (random draws included)."""
        return {"base": {"preset": self.preset, "config": list(self.config_files), "set": json_ready(self.fixed)},
                "duration": self.duration, "settle": self.settle, "seed": self.seed, "combine": self.combine,
                "profile": None if self.profile is None else self.profile.as_dict(), "start_ns": self.start_ns,
                "axes": {key: json_ready(list(values)) for key, values in self.axes.items()}}


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep specification file (YAML); ``base.config`` files are relative to it.

    Raises
    ------
    SpecError
        When the file cannot be read or breaks a rule of the spec.
    ConfigError
        When the base configuration is invalid.
    """
    path = Path(path)
    return parse_spec(read_yaml(path, SpecError("", f"sweep spec {path}")), base_dir=path.parent)


def parse_spec(document: Any, *, base_dir: str | Path = ".") -> SweepSpec:
    """Check a sweep specification (the mapping of a spec file) and resolve its base configuration.

    Parameters
    ----------
    document : mapping
        Entries ``base``, ``duration``, ``settle``, ``seed``, ``combine``, ``axes`` (see the module docstring).
    base_dir : path
        Folder that relative ``base.config`` paths start from.

    Raises
    ------
    SpecError
        Naming the entry, the value and the rule it breaks.
    ConfigError
        When the base configuration (preset, files, fixed values) is invalid.

    Examples
    --------
    >>> spec = parse_spec({"duration": 1, "axes": {"fault.r": [0.1, 0.2], "roughness.preset": ["A", "D"]}})
    >>> [case.overrides["fault.r"] for case in spec.cases()]
    [0.1, 0.1, 0.2, 0.2]
    >>> parse_spec({"duration": 1, "combine": "zip", "axes": {"fault.r": [0.1, 0.2], "roughness.preset": ["A"]}})
    Traceback (most recent call last):
    ...
    pg_sim_ros.apps.sweep.spec.SpecError: combine: zip needs axes of one length; got fault.r 2, roughness.preset 1
    """
    top = _mapping("spec", document, _TOP)
    if "duration" not in top:
        raise SpecError("duration", "duration: missing; give the recorded time per case (s), e.g. duration: 2.0")
    duration = _number("duration", top["duration"])
    settle = _number("settle", top.get("settle", 0.0))
    if not 0.0 < duration <= MAX_DURATION_S:
        raise SpecError("duration", f"duration = {duration:g} s must be > 0 and <= {MAX_DURATION_S:g} s")
    if not 0.0 <= settle <= MAX_DURATION_S:
        raise SpecError("settle", f"settle = {settle:g} s must be >= 0 and <= {MAX_DURATION_S:g} s")
    seed = top.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SpecError("seed", f"seed = {seed!r} must be an integer >= 0")
    combine = top.get("combine", "product")
    if combine not in ("product", "zip"):
        raise SpecError("combine", f"combine = {combine!r} must be product (every combination) or zip (the i-th "
                                   "value of every axis together)")
    base = _mapping("base", top.get("base") or {}, _BASE)
    preset = base.get("preset", "paper")
    files = base.get("config", [])
    files = [files] if isinstance(files, str) else files
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise SpecError("base.config", f"base.config = {files!r} must be a file name or a list of file names")
    files = [str(Path(base_dir) / f) for f in files]
    fixed = _mapping("base.set", base.get("set") or {}, None)
    for key, value in fixed.items():
        if isinstance(value, Mapping):
            raise SpecError(f"base.set.{key}", f"base.set.{key}: give dotted keys, e.g. {key}.<name>: value")
    axes_doc = _mapping("axes", top.get("axes") or {}, None)
    if not axes_doc:
        raise SpecError("axes", "axes: give at least one configuration key with its values, e.g. "
                                "fault.r: [0.05, 0.2]")
    _check_case_count(axes_doc, combine)
    axes = {}
    for key, entry in axes_doc.items():
        parameter = _parameter(str(key))
        if key in fixed:
            raise SpecError(f"axes.{key}", f"axes.{key}: also given in base.set; keep it in one of them")
        axes[key] = _axis_values(parameter, entry, seed)
    if combine == "zip" and len({len(v) for v in axes.values()}) > 1:
        lengths = ", ".join(f"{k} {len(v)}" for k, v in axes.items())
        raise SpecError("combine", f"combine: zip needs axes of one length; got {lengths}")
    base_config = resolve_config(preset, files, fixed)
    profile = _profile(top.get("profile"), base_dir, axes, base_config, duration)
    try:
        start_ns = start_time_ns(top.get("start_time", 0))
    except ValueError as exc:
        raise SpecError("start_time", f"start_time: {exc}") from None
    return SweepSpec(base=base_config, preset=preset, config_files=tuple(files), fixed=fixed, duration=duration,
                     settle=settle, seed=seed, combine=combine, axes=axes, profile=profile, start_ns=start_ns)


def _profile(entry: Any, base_dir: str | Path, axes: Mapping[str, Any], base: Config,
             duration: float) -> OperatingProfile | None:
    """The spec's ``profile`` (a file name or an inline profile spec; lasting the case ``duration`` unless it
    says otherwise), checked against the axes and the base."""
    if entry is None:
        return None
    from ...simulation.profiles import SPEED_KEY, TORQUE_KEY, OperatingProfile, load_profile

    if isinstance(entry, str):
        profile = load_profile(Path(base_dir) / entry, duration)
    elif isinstance(entry, Mapping):
        profile = OperatingProfile.from_spec(entry, source="profile", base=base_dir, duration=duration)
    else:
        raise SpecError("profile", f"profile = {entry!r}: expected a profile file name or an inline profile spec")
    driven = [SPEED_KEY] + ([TORQUE_KEY] if profile.torque is not None else [])
    for key in driven:
        if key in axes:
            raise SpecError(f"axes.{key}", f"axes.{key}: the profile drives {key}; sweep it in the profile or "
                                           "drop the profile")
    profile.validate(base)
    return profile


def _mapping(name: str, value: Any, allowed: tuple[str, ...] | None) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise SpecError(name, f"{name}: expected a mapping, got {value!r}")
    if allowed is not None:
        unknown = [str(k) for k in value if k not in allowed]
        if unknown:
            raise SpecError(f"{name}.{unknown[0]}", f"{name}: unknown entry {unknown[0]!r}; allowed: "
                                                     f"{', '.join(allowed)}")
    return {str(k): v for k, v in value.items()}


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(name, f"{name} = {value!r} must be a finite number")
    return float(value)


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_CASES:
        raise SpecError(name, f"{name} = {value!r} must be an integer 1 ... {MAX_CASES} (MAX_CASES)")
    return value


def _parameter(key: str) -> Parameter:
    if key in _PARAMETERS:
        return _PARAMETERS[key]
    close = difflib.get_close_matches(key, _PARAMETERS, n=3)
    hint = f"did you mean {', '.join(close)}?" if close else "see 'pgsim info --keys'"
    raise SpecError(f"axes.{key}", f"axes: unknown configuration key {key!r} ({hint})")


def _axis_values(parameter: Parameter, entry: Any, seed: int) -> tuple[Any, ...]:
    """The values of one axis (a list, a grid or a random draw), each checked against the parameter's rule."""
    name = f"axes.{parameter.key}"
    if isinstance(entry, list) and entry:
        if len(entry) > MAX_CASES:
            raise SpecError(name, f"{name}: {len(entry)} values, over the limit of {MAX_CASES} (MAX_CASES)")
        raw = entry
    elif isinstance(entry, Mapping) and "dist" in entry:
        raw = _draw(name, parameter, entry, seed)
    elif isinstance(entry, Mapping):
        grid = _mapping(name, entry, _GRID)
        if set(grid) != set(_GRID):
            raise SpecError(name, f"{name}: a grid needs from, to and num; got {', '.join(grid) or 'nothing'}")
        raw = np.linspace(_number(f"{name}.from", grid["from"]), _number(f"{name}.to", grid["to"]),
                          _count(f"{name}.num", grid["num"])).tolist()
    else:
        raise SpecError(name, f"{name} = {entry!r}: expected a non-empty list of values, a grid {{from, to, num}} "
                              "or a random draw {dist, ..., count}")
    try:
        return tuple(parameter.coerce(value) for value in raw)
    except ConfigError as exc:
        raise SpecError(name, f"{name}: {exc}") from None


def _check_case_count(axes: Mapping[str, Any], combine: str) -> None:
    """Refuse, before any axis is expanded, a sweep of more than :data:`~pg_sim_ros.apps.limits.MAX_CASES` cases
    (the length of each axis is read from its entry: a list's length, ``num`` or ``count``)."""
    lengths = {}
    for key, entry in axes.items():
        name = f"axes.{key}"
        if isinstance(entry, list):
            lengths[key] = len(entry)
        elif isinstance(entry, Mapping) and ("num" in entry or "count" in entry):
            field = "count" if "dist" in entry else "num"
            lengths[key] = _count(f"{name}.{field}", entry.get(field))
    total = math.prod(lengths.values()) if combine == "product" else max(lengths.values(), default=0)
    if total > MAX_CASES:
        sizes = " x ".join(f"{k} {n}" for k, n in lengths.items())
        raise SpecError("axes", f"axes: {sizes} give {total} cases, over the limit of {MAX_CASES} (MAX_CASES); "
                                "split the sweep")


def _draw(name: str, parameter: Parameter, entry: Mapping[str, Any], seed: int) -> list[Any]:
    """``count`` random values of one axis, from a generator seeded with the sweep seed and the key."""
    dist = entry["dist"]
    if dist not in _DISTRIBUTIONS:
        raise SpecError(f"{name}.dist", f"{name}.dist = {dist!r} must be one of {', '.join(_DISTRIBUTIONS)}")
    fields = _DISTRIBUTIONS[dist]
    spec = _mapping(name, entry, ("dist", *fields, "count"))
    missing = [f for f in (*fields, "count") if f not in spec]
    if missing:
        raise SpecError(name, f"{name}: dist {dist} needs {', '.join((*fields, 'count'))}; missing "
                              f"{', '.join(missing)}")
    count = _count(f"{name}.count", spec["count"])
    key_hash = int.from_bytes(hashlib.sha256(parameter.key.encode()).digest()[:8], "big")
    rng = np.random.default_rng([seed, key_hash])
    if dist == "choice":
        values = spec["values"]
        if not isinstance(values, list) or not values:
            raise SpecError(f"{name}.values", f"{name}.values = {values!r} must be a non-empty list")
        return [values[i] for i in rng.integers(0, len(values), count)]
    a, b = (_number(f"{name}.{f}", spec[f]) for f in fields)
    if dist == "normal" and b < 0.0:
        raise SpecError(f"{name}.std", f"{name}.std = {b:g} must be >= 0")
    if dist != "normal" and not a < b:
        raise SpecError(name, f"{name}: low = {a:g} must be < high = {b:g}")
    if dist == "loguniform" and not a > 0.0:
        raise SpecError(f"{name}.low", f"{name}.low = {a:g} must be > 0 for dist loguniform")
    if dist == "uniform":
        drawn = rng.uniform(a, b, count)
    elif dist == "loguniform":
        drawn = np.exp(rng.uniform(math.log(a), math.log(b), count))
    else:
        drawn = rng.normal(a, b, count)
    return [round(v) for v in drawn.tolist()] if parameter.kind is int else drawn.tolist()


def json_ready(value: Any) -> Any:
    """``value`` with tuples (list parameters) as lists, recursively: the JSON form."""
    if isinstance(value, Mapping):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    return value
