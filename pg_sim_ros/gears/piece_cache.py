"""A disk cache of the TVMS pieces (:meth:`~pg_sim_ros.gears.stiffness.MeshModel.pieces`), by a content hash of
everything they are computed from.

The pieces of a configuration take about 0.1 s to compute (the fractal fixed point and the tooth compliance
quadratures of every contact state), a fixed cost of every run;
:func:`~pg_sim_ros.gears.stiffness.mesh_stiffness_tables` (the tables a
:class:`~pg_sim_ros.simulation.solver.Simulator` integrates) keeps them in the disk cache of the
transition maps (:func:`~pg_sim_ros.simulation.map_cache.cache_folder`, subfolder ``tvms``: the same
``$PG_SIM_ROS_CACHE`` switch, least recently used files out beyond its own
:data:`~pg_sim_ros.simulation.map_cache.MAX_CACHE_BYTES`; about 0.5 MB per configuration of the paper preset).
The key is the SHA-256 of every field of the mesh model (exact: floats by their hex form, nested dataclasses
field by field, arrays by their bytes), the sources of this package and the numpy and scipy versions. A
read-back is the computed pieces bit for bit; a file that does not read is ignored (and replaced by the caller's
:func:`store_pieces`). Files are written atomically (a temporary name, then a rename).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from .pieces import PiecewiseStiffness

__all__ = ["load_pieces", "store_pieces"]


def fingerprint(value: Any) -> str:
    """Exact text of a model field: dataclasses field by field (every field, in or out of their repr), floats as
    hex, arrays by dtype, shape and the SHA-256 of their bytes. Raises TypeError for any other type."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return f"{type(value).__qualname__}(" + ",".join(
            f"{f.name}={fingerprint(getattr(value, f.name))}" for f in dataclasses.fields(value)) + ")"
    if isinstance(value, (tuple, list)):
        return "(" + ",".join(fingerprint(v) for v in value) + ")"
    if isinstance(value, np.ndarray):
        data = np.ascontiguousarray(value)
        return f"array({data.dtype.str},{data.shape},{hashlib.sha256(data.tobytes()).hexdigest()})"
    if isinstance(value, (float, np.floating)):
        return float(value).hex()
    if value is None or isinstance(value, (bool, int, str, np.integer)):
        return repr(value)
    raise TypeError(f"no exact fingerprint of a {type(value).__name__}")


@cache
def _source_digest() -> bytes:
    """SHA-256 of this package's sources and the numpy and scipy versions (what else the pieces depend on)."""
    scipy_version = importlib.metadata.version("scipy")   # without importing scipy (the sweep's parent needs none)
    digest = hashlib.sha256(f"numpy {np.__version__} scipy {scipy_version}".encode())
    for path in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.digest()


def pieces_file(model: Any) -> Path | None:
    """The cache file of the pieces of ``model`` (a mesh model dataclass), or None: the cache is off or a field has
    no exact fingerprint."""
    from ..simulation.map_cache import cache_folder

    folder = cache_folder()
    try:
        text = fingerprint(model)
    except TypeError:
        return None
    if folder is None:
        return None
    return folder / "tvms" / f"{hashlib.sha256(_source_digest() + text.encode()).hexdigest()}.npz"


def load_pieces(model: Any, names: list[str]) -> dict[str, PiecewiseStiffness] | None:
    """The pieces ``names`` stored for ``model``, or None when the cache is off, has no whole file for it or the
    file lacks one of them."""
    from ..simulation.map_cache import read_arrays

    path = pieces_file(model)
    parts = tuple(f"{name}.{part}" for name in names for part in _PARTS)
    stored = None if path is None else read_arrays(path, parts)
    if stored is None:
        return None
    return {name: PiecewiseStiffness(breaks=stored[f"{name}.breaks"], coefficients=stored[f"{name}.coefficients"])
            for name in names}


def store_pieces(model: Any, named: dict[str, PiecewiseStiffness]) -> None:
    """Store the pieces ``named`` of ``model`` (atomically; a cache that is off or cannot be written is skipped) and
    keep the folder within its size bound (:func:`~pg_sim_ros.simulation.map_cache.write_arrays`)."""
    from ..simulation.map_cache import write_arrays

    path = pieces_file(model)
    if path is not None:
        write_arrays(path.parent, path.stem,
                     {f"{name}.{part}": getattr(p, part) for name, p in named.items() for part in _PARTS})


_PARTS = ("breaks", "coefficients")
