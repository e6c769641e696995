"""A disk cache of the transition maps, by a content hash of everything they are computed from.

The maps of a set-up (:func:`pg_sim_ros.simulation.integrator.build_blocks`) are a function of the compiled
system (:class:`~pg_sim_ros.simulation.integrator.KernelSystem`: matrices, stiffness pieces, filters), the grid
(block angles, point spacing, RK4 steps, block length, observation stride) and the integrator's code. The key
is the SHA-256 of all of them (the integrator's source file included, so a changed integrator never reads an
old map); a run, a test or a sweep case with the same model and speed reads the maps instead of building them
(the paper preset at 800 r/min: 25 maps, 9.4 MB, built in about a second on two cores, read in a few ms).
The resampling kernels of the set-ups (:class:`~pg_sim_ros.simulation.resampler.ResamplingKernel`, designed
and checked against their stop band in about 25 ms each, and their Farrow polynomials) are kept too, in the
subfolder ``kernels``, by the SHA-256 of the resampler's source and the design: a run along a speed profile
needs three of them (the grids of its start and end speeds and the time grid), read in well under 1 ms each.

Where: ``$PG_SIM_ROS_CACHE`` if set (``off`` disables the cache), else ``$XDG_CACHE_HOME/pg_sim_ros/maps``
(``~/.cache/pg_sim_ros/maps``). Files are written atomically (a temporary name, then a rename), so concurrent
writers (sweep workers) and a crash leave either a whole file or none; a file that does not read is ignored
and rebuilt. The cache keeps the most recently used files up to :data:`MAX_CACHE_BYTES` (the subfolders of
small derived values up to :data:`MAX_SMALL_BYTES` each).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from . import integrator, resampler
from .resampler import ResamplingKernel

__all__ = ["MAX_CACHE_BYTES", "MAX_SMALL_BYTES", "cache_folder", "load_kernel", "load_maps", "map_key",
           "read_arrays", "store_kernel", "store_maps", "write_arrays"]

#: Bytes the cache may hold; the least recently used files go beyond it.
MAX_CACHE_BYTES = 2 << 30
#: Bytes each subfolder of small derived values (``kernels``, ``kmax``) may hold.
MAX_SMALL_BYTES = 256 << 20
_NAMES = ("phi", "g", "obs_p", "obs_p_g", "obs_s", "obs_s_g")
#: Name prefix of a file being written (renamed to its key when whole).
_TEMPORARY = ".cache-"


def cache_folder() -> Path | None:
    """The cache's folder (module notes), or None when disabled."""
    chosen = os.environ.get("PG_SIM_ROS_CACHE")
    if chosen is not None:
        return None if chosen.strip().lower() in ("", "off", "0", "none") else Path(chosen)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pg_sim_ros" / "maps"


def map_key(system: integrator.KernelSystem, grid: tuple[NDArray[np.float64], float, float, int, int, int,
                                                         NDArray[np.int64]]) -> str:
    """SHA-256 (hex) of the system, the grid ``(map_theta, dtheta, dt, block, steps, stride, shaft_idx)`` and the
    integrator's source."""
    digest = hashlib.sha256(Path(integrator.__file__).read_bytes())
    for value in (*system, *grid):
        array = np.ascontiguousarray(value)
        digest.update(f"{array.dtype.str}{array.shape}".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def load_maps(key: str, shapes: tuple[tuple[int, ...], ...]) -> tuple[NDArray[np.float64], ...] | None:
    """The maps stored under ``key`` if a whole file with arrays of ``shapes`` is there, else None."""
    folder = cache_folder()
    stored = None if folder is None else read_arrays(folder / f"{key}.npz", _NAMES)
    if stored is None:
        return None
    arrays = tuple(stored[name] for name in _NAMES)
    if tuple(a.shape for a in arrays) != shapes:
        return None
    return arrays


def store_maps(key: str, tables: tuple[NDArray[np.float64], ...]) -> None:
    """Store a whole set of maps under ``key`` (atomically; a cache that cannot be written is skipped)."""
    folder = cache_folder()
    if folder is not None:
        write_arrays(folder, key, dict(zip(_NAMES, tables)))


def read_arrays(path: Path, names: tuple[str, ...]) -> dict[str, NDArray[np.generic]] | None:
    """The arrays ``names`` of the ``.npz`` file ``path`` (contiguous), None if it does not read whole or lacks
    one; a file read is marked recently used."""
    try:
        with np.load(path) as stored:
            arrays = {name: np.ascontiguousarray(stored[name]) for name in names}
        os.utime(path)                       # recently used
    except (OSError, ValueError, KeyError, EOFError):
        return None
    return arrays


def write_arrays(folder: Path, key: str, arrays: dict[str, NDArray[np.generic]], limit: int = MAX_CACHE_BYTES
                 ) -> None:
    """Write ``arrays`` to ``folder/key.npz`` atomically (a temporary name, then a rename) and keep the folder
    within ``limit`` bytes; a folder that cannot be written is skipped, and a write that fails leaves nothing."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(prefix=_TEMPORARY, suffix=".npz", dir=folder)
    except OSError:
        return
    try:
        with os.fdopen(handle, "wb") as stream:
            np.savez(stream, **arrays)
        os.replace(temporary, folder / f"{key}.npz")
        _prune(folder, limit)
    except OSError:
        Path(temporary).unlink(missing_ok=True)   # a failed write leaves nothing behind


def load_kernel(design: tuple[float, ...]) -> tuple[ResamplingKernel, NDArray[np.float64]] | None:
    """The resampling kernel of ``design`` = (sample rate, attenuation, delay, points per sample, Farrow spacing)
    and its Farrow polynomials, as stored by :func:`store_kernel`, or None."""
    path = _kernel_path(design)
    stored = None if path is None else read_arrays(path, _KERNEL_NAMES)
    if stored is None:
        return None
    scalars = {name: stored[name].item() for name in _KERNEL_NAMES if stored[name].size == 1}  # Python numbers
    if set(scalars) != set(_KERNEL_NAMES) - {"table", "farrow"}:
        return None
    kernel = ResamplingKernel(**scalars, table=stored["table"])
    return kernel, stored["farrow"]


def store_kernel(design: tuple[float, ...], kernel: ResamplingKernel, farrow: NDArray[np.float64]) -> None:
    """Store the kernel of ``design`` (:func:`load_kernel`) and its Farrow polynomials."""
    path = _kernel_path(design)
    if path is not None:
        arrays = {name: np.asarray(getattr(kernel, name)) for name in _KERNEL_NAMES if name != "farrow"}
        write_arrays(path.parent, path.stem, {**arrays, "farrow": farrow}, MAX_SMALL_BYTES)


def _kernel_path(design: tuple[float, ...]) -> Path | None:
    """``kernels/<SHA-256 of the resampler's source and the design>.npz`` in the cache, None when it is off."""
    folder = cache_folder()
    if folder is None:
        return None
    digest = hashlib.sha256(Path(resampler.__file__).read_bytes())
    digest.update(" ".join(float(value).hex() for value in design).encode())
    return folder / "kernels" / f"{digest.hexdigest()}.npz"


_KERNEL_NAMES = ("half", "beta", "delay", "attenuation_db", "sample_rate", "table", "density", "farrow")


def _prune(folder: Path, limit: int = MAX_CACHE_BYTES) -> None:
    """Delete the least recently used files beyond ``limit`` bytes.

    Only whole files count: another writer's temporary file (:data:`_TEMPORARY` prefix, still being written)
    is neither counted nor deleted, and a file that another process removes meanwhile is passed over."""
    files = []
    for path in folder.glob("*.npz"):
        if path.name.startswith(_TEMPORARY):
            continue
        try:
            status = path.stat()
        except FileNotFoundError:
            continue
        files.append((status.st_mtime, status.st_size, path))
    total = 0
    for _, size, path in sorted(files, key=lambda entry: entry[0], reverse=True):
        total += size
        if total > limit:
            path.unlink(missing_ok=True)
