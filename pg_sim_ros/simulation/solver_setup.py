"""The solver set-up of a configuration: the internal points and RK4 step, the model and sensors as the arrays of
the compiled kernels (:mod:`pg_sim_ros.simulation.integrator`), the resampling kernel and the plan of the
transition tables, all that :class:`~pg_sim_ros.simulation.solver.Simulator` derives from a configuration and a
model.

Internal points. At constant speed they are uniform in the planet rotation: ``m`` per mesh period, ``m`` a
multiple of the table block ``B`` with ``m f_m >= R f_s`` (``R = solver.oversampling``), so every block sees a
whole number of blocks per mesh period and, where the stiffness repeats from one mesh period to the next (every
healthy stretch), the same block map serves again: the transition tables cover the distinct blocks of one planet
revolution, whatever the speed. Along a speed schedule the points are uniform in time, ``R`` per output
sample. RK4 takes ``ceil(omega_max dt / phi_max)`` steps per point of duration ``dt``, ``omega_max`` the highest
undamped natural frequency with every mesh at its stiffest (or the prefilter's corner, if higher) and
``phi_max = solver.max_phase_per_step``; RK4 is stable up to 2.83 rad per step, and at the default 1 rad its error
on the top mode is below 1 % per step and far smaller in the output band. Steps are split at the contact events
(:mod:`pg_sim_ros.simulation.integrator`), so RK4 keeps its fourth order across the stiffness jumps. An explicit
``solver.substeps`` (per output sample) sets ``ceil(substeps / points per sample)`` steps per point.
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..config import Config
from ..dynamics.matrices import planet_slice
from ..dynamics.model import DynamicModel
from ..errors import ModelError
from ..gears import pieces as piecewise
from ..gears.pieces import PiecewiseStiffness
from . import general, integrator
from .map_cache import MAX_SMALL_BYTES, cache_folder, load_kernel, read_arrays, store_kernel, write_arrays
from .resampler import ResamplingKernel
from .sensors import SensorLayout, group_delay

__all__ = ["BLOCK", "DIVERGENCE_FACTOR", "SolverSetup", "highest_natural_frequency", "kernel_system"]

#: A mesh deflection this many times its static value (plus the backlash) means the run has diverged.
DIVERGENCE_FACTOR = 1.0e3
#: Internal points per transition-table block (a multiple of the state-observation stride).
BLOCK = 32


def highest_natural_frequency(model: DynamicModel) -> float:
    """:meth:`DynamicModel.highest_natural_frequency <pg_sim_ros.dynamics.model.DynamicModel.highest_natural_frequency>`
    (rad/s), with the largest mesh stiffnesses remembered per stiffness table.

    A speed schedule rebuilds the model every refresh with the same stiffness pieces, and sampling their
    extremes took most of a refresh (25 ms of 42 on the paper set); only the speed-dependent linear stiffness
    changes, so the eigenvalues are computed anew from the remembered ``k_max``."""
    pieces = model.mesh_pieces
    key = hashlib.sha1(pieces.breaks.tobytes() + pieces.coefficients.tobytes()).hexdigest()
    k_max = _K_MAX.get(key)
    if k_max is None:
        if len(_K_MAX) >= 32:
            _K_MAX.pop(next(iter(_K_MAX)))
        k_max = _K_MAX[key] = _stiffest(pieces)
    stiffest = model.stiffness + (model.mesh_rows.T * k_max) @ model.mesh_rows
    scale = 1.0 / np.sqrt(model.mass)
    return float(math.sqrt(max(np.linalg.eigvalsh(scale[:, None] * stiffest * scale).max(), 0.0)))


_K_MAX: dict[str, NDArray[np.float64]] = {}   # largest mesh stiffnesses (N/m) by stiffness pieces' digest


def _stiffest(pieces: PiecewiseStiffness) -> NDArray[np.float64]:
    """The largest stiffness of every mesh (N/m, ``pieces.extremes()``), kept in the disk cache (subfolder
    ``kmax``, by the SHA-256 of the pieces and of :mod:`pg_sim_ros.gears.pieces`' source): every new load of a
    profile or speed trace has new pieces, whose extremes take about 9 ms to sample."""
    folder = cache_folder()
    if folder is None:
        return pieces.extremes()[1]
    digest = hashlib.sha256(Path(piecewise.__file__).read_bytes())
    for array in (pieces.breaks, pieces.coefficients):
        digest.update(f"{array.dtype.str}{array.shape}".encode() + np.ascontiguousarray(array).tobytes())
    key = digest.hexdigest()
    stored = read_arrays(folder / "kmax" / f"{key}.npz", ("k_max",))
    if stored is not None and stored["k_max"].shape == (pieces.coefficients.shape[0],):
        return stored["k_max"]
    k_max = pieces.extremes()[1]
    write_arrays(folder / "kmax", key, {"k_max": k_max}, MAX_SMALL_BYTES)
    return k_max


def kernel_system(model: DynamicModel, layout: SensorLayout, order: int, cutoff_hz: float, *,
                  sun_acceleration: float = 0.0) -> integrator.KernelSystem:
    """The model and sensors as the arrays :func:`pg_sim_ros.simulation.integrator.rhs` reads.

    Sparse forms: ``A0 = -M^-1 [K | C]`` in CSR, each mesh row as its nonzero indices and values. The
    generalised forces are those of ``model`` plus the load of a nominal sun acceleration ``sun_acceleration``
    (rad/s^2, :attr:`~pg_sim_ros.dynamics.model.DynamicModel.acceleration_load`).
    """
    n = model.dof
    a0 = -np.hstack([model.stiffness, model.damping]) / model.mass[:, None]
    a0[np.abs(a0) < 1e-300] = 0.0
    rows, cols = np.nonzero(a0)
    a_ptr = np.searchsorted(rows, np.arange(n + 1)).astype(np.int64)
    nonzero = max(int(np.count_nonzero(r)) for r in model.mesh_rows)
    mesh_idx = np.zeros((model.mesh_rows.shape[0], nonzero), dtype=np.int64)
    mesh_val = np.zeros((model.mesh_rows.shape[0], nonzero))
    for j, row in enumerate(model.mesh_rows):
        idx = np.flatnonzero(row)
        mesh_idx[j, :idx.size], mesh_val[j, :idx.size] = idx, row[idx]
    prim_acc, prim_force, prim_off = _primitives(model, layout)
    pieces = model.mesh_pieces
    none = np.zeros((0, *pieces.coefficients.shape[1:]))
    wear = (none, none) if model.wear_pieces is None else \
        (model.wear_pieces.coefficients, model.wear_pieces.derivative().coefficients)
    lookup, lookup_scale = _piece_lookup(pieces.breaks)
    sections = order // 2
    q = np.array([1.0 / (2.0 * math.cos((2 * k + 1) * math.pi / (2 * order))) for k in range(sections)])
    return integrator.KernelSystem(
        a_ptr=a_ptr, a_idx=cols.astype(np.int64), a_val=a0[rows, cols].copy(),
        mesh_idx=mesh_idx, mesh_val=mesh_val, mesh_val_m=mesh_val / model.mass[mesh_idx],
        force=(model.force + sun_acceleration * model.acceleration_load) / model.mass,
        breaks=pieces.breaks, inv_width=2.0 / np.diff(pieces.breaks), coef=pieces.coefficients,
        lookup=lookup, lookup_scale=lookup_scale, period=pieces.period, wear=wear[0],
        wear_rate=wear[1], half_backlash=model.half_backlash, side=model.contact_side,
        damping=model.mesh_damping, amp=model.error_amplitude, phase_sin=np.sin(model.error_phase),
        phase_cos=np.cos(model.error_phase), zp=float(model.geometry.planet.teeth), rate=model.planet_rate,
        prim_acc=prim_acc, prim_force=prim_force, prim_off=prim_off,
        f_w0=np.full(sections, 2.0 * math.pi * cutoff_hz), f_iq=1.0 / q)


def _piece_lookup(breaks: NDArray[np.float64]) -> tuple[NDArray[np.int64], float]:
    """:func:`pg_sim_ros.simulation.integrator.piece_lookup` of ``breaks``, remembered by their values: a speed
    schedule builds a set-up at every refresh with the same stiffness pieces (0.36 ms each on the paper set).
    The array returned is shared (the kernels only read it; a read-only flag would change their signature)."""
    key = breaks.tobytes()
    found = _LOOKUPS.get(key)
    if found is None:
        if len(_LOOKUPS) >= 32:
            _LOOKUPS.pop(next(iter(_LOOKUPS)))
        found = _LOOKUPS[key] = integrator.piece_lookup(breaks)
    return found


_LOOKUPS: dict[bytes, tuple[NDArray[np.int64], float]] = {}   # piece_lookup by the breaks' bytes


def _primitives(model: DynamicModel, layout: SensorLayout) -> tuple[NDArray[np.int64], NDArray[np.int64],
                                                                  NDArray[np.float64]]:
    """Primitive signals as (acceleration index or -1, mesh index or -1, offset): planet (zeta'', eta'') per
    chosen planet; with housing sensors, the ring's (x'', y'') and each planet's dynamic ring-mesh force (N)."""
    count = model.params.planet_count
    prims: list[tuple[int, int, float]] = []
    for planet in layout.planets:
        start = planet_slice(planet, count).start
        prims += [(start, -1, 0.0), (start + 1, -1, 0.0)]
    if layout.housing_angles:
        ring_x = model.coordinate_index("ring", 0)
        prims += [(ring_x, -1, 0.0), (ring_x + 1, -1, 0.0)]
        mean = model.mean_mesh_forces()
        prims += [(-1, count + planet, -mean[count + planet]) for planet in range(count)]
    if not prims:
        raise ModelError("no output channel: set sensors.planets or sensors.housing_angles_deg")
    acc, force, offset = zip(*prims)
    return np.array(acc, dtype=np.int64), np.array(force, dtype=np.int64), np.array(offset, dtype=float)


@dataclass
class SolverSetup:
    """What :class:`~pg_sim_ros.simulation.solver.Simulator` derives from a configuration and model; built
    whole before it is used.

    ``angle_grid`` (constant speed): points every ``dtheta`` of planet rotation, ``points_per_mesh`` per mesh
    period, the point ``i`` of the global grid at rotation ``i dtheta``; otherwise ``per_sample`` points per
    output sample. ``map_of_block[b]`` is the transition map of grid block ``b`` of the stiffness period
    (``revolution`` grid points: one planet revolution, or more with a damaged sun or ring tooth) and
    ``map_theta[u]`` where map ``u`` starts."""

    layout: SensorLayout
    sample_rate: float
    angle_grid: bool
    points_per_mesh: int
    per_sample: int
    dtheta: float
    dt: float
    steps: int
    omega_max: float
    system: integrator.KernelSystem
    size: int
    kernel: ResamplingKernel
    farrow: NDArray[np.float64]
    threshold: NDArray[np.float64]
    limit: NDArray[np.float64]
    block: int
    stride: int
    revolution: int
    map_of_block: NDArray[np.int64]
    map_theta: NDArray[np.float64]
    use_tables: bool
    shaft_idx: NDArray[np.int64]
    sun_acceleration: float = 0.0
    tables: tuple[NDArray[np.float64], ...] | None = None
    built: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=np.bool_))
    table_build_seconds: float = 0.0

    @functools.cached_property
    def general_index(self) -> general.GeneralIndex:
        """The sparse rows and stiffness series of :attr:`system` as the general path reads them."""
        return general.general_index(self.system)

    @classmethod
    def build(cls, cfg: Config, model: DynamicModel, sun_acceleration: float = 0.0, *,
              angle_grid: bool = True) -> SolverSetup:
        """The set-up of ``cfg`` and ``model``: on the rotation grid at constant speed (``angle_grid``), else
        uniform in time with the nominal sun acceleration ``sun_acceleration`` (rad/s^2)."""
        layout = SensorLayout.from_values(cfg)
        sample_rate = float(cfg["solver.sample_rate"])
        order = int(cfg["solver.antialias_order"])
        cutoff = float(cfg["solver.antialias_cutoff"]) * sample_rate
        oversampling = int(cfg["solver.oversampling"])
        kin = model.kinematics
        omega_max = max(highest_natural_frequency(model), 2.0 * math.pi * cutoff)
        zp = model.geometry.planet.teeth
        block = BLOCK
        if angle_grid:
            per_mesh = block * math.ceil(oversampling * sample_rate / (kin.mesh_hz * block) - 1e-9)
            dtheta = 2.0 * math.pi / (zp * per_mesh)
            dt = 1.0 / (per_mesh * kin.mesh_hz)
        else:
            per_mesh = 0
            dtheta = 0.0
            dt = 1.0 / (oversampling * sample_rate)
        ratio = 1.0 / (dt * sample_rate)                          # points per output sample
        steps = int(cfg["solver.substeps"])
        steps = math.ceil(steps / ratio) if steps else math.ceil(omega_max * dt / float(cfg["solver.max_phase_per_step"]))
        system = kernel_system(model, layout, order, cutoff, sun_acceleration=sun_acceleration)
        n = model.dof
        size = 2 * n + system.prim_acc.size * order
        stride = max(1, min(oversampling, block))
        while block % stride:
            stride -= 1
        revolution = model.tables.pieces.revolutions * zp * per_mesh if angle_grid else 0
        map_of_block, map_theta = _block_maps(model, revolution, per_mesh, block, dtheta) if angle_grid else \
            (np.zeros(0, dtype=np.int64), np.zeros(0))
        states = 4 + model.mesh_rows.shape[0]
        columns = 2 * n + order + 1  # integrator.build_blocks: [q, q'], one filter block, the constant
        table_bytes = 8.0 * map_theta.size * columns * (size + (block - 1) * system.prim_acc.size
                                                        + (block // stride - 1) * states)
        shaft_idx = np.array([model.coordinate_index("sun", 2), model.coordinate_index("carrier", 2),
                              n + model.coordinate_index("sun", 2), n + model.coordinate_index("carrier", 2)],
                             dtype=np.int64)
        design = (sample_rate, float(cfg["solver.alias_rejection_db"]), group_delay(order, cutoff), round(ratio, 6))
        kernel, farrow = _resampling(*design, dt * sample_rate)
        return cls(layout=layout, sample_rate=sample_rate, angle_grid=angle_grid, points_per_mesh=per_mesh,
                   per_sample=oversampling, dtheta=dtheta, dt=dt, steps=steps, omega_max=omega_max,
                   system=system, size=size, kernel=kernel, farrow=farrow,
                   threshold=float(cfg["solver.contact_margin"]) * model.static_deflection,
                   limit=DIVERGENCE_FACTOR * np.abs(model.mesh_rows @ model.static_state) + model.half_backlash,
                   block=block, stride=stride, revolution=revolution, map_of_block=map_of_block,
                   map_theta=map_theta,
                   use_tables=angle_grid and table_bytes <= float(cfg["solver.table_memory_mb"]) * 1e6,
                   shaft_idx=shaft_idx, sun_acceleration=sun_acceleration)

    @property
    def points_per_sample(self) -> float:
        """Internal points per output sample."""
        return 1.0 / (self.dt * self.sample_rate)

    @property
    def substeps(self) -> float:
        """RK4 steps per output sample (on average)."""
        return self.steps * self.points_per_sample

    @property
    def step(self) -> float:
        """Internal RK4 step (s)."""
        return self.dt / self.steps

    def filters_like(self, other: SolverSetup) -> bool:
        """Whether the anti-alias filter states of ``other`` mean the same here (same primitives and filter).

        The states are those of the continuous-time filter, so a new internal step (another number of RK4 steps
        per point, e.g. at a new speed) keeps them."""
        mine, theirs = self.system, other.system
        return (self.size == other.size and np.array_equal(mine.prim_acc, theirs.prim_acc)
                and np.array_equal(mine.prim_force, theirs.prim_force) and np.array_equal(mine.f_w0, theirs.f_w0)
                and np.array_equal(mine.f_iq, theirs.f_iq))

    def resamples_like(self, other: SolverSetup) -> bool:
        """Whether the resampler's input of ``other`` (the channels at the internal points) goes on here: the
        same channels and output rate."""
        channels = (self.layout.planets, self.layout.housing_angles, self.layout.window_width)
        return (channels == (other.layout.planets, other.layout.housing_angles, other.layout.window_width)
                and self.sample_rate == other.sample_rate)

    @property
    def states(self) -> int:
        """Shaft coordinates and mesh deflections observed at every ``stride``-th point."""
        return int(4 + self.system.mesh_idx.shape[0])


def _block_maps(model: DynamicModel, revolution: int, per_mesh: int, block: int, dtheta: float
                ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Which transition map each grid block of the period (``revolution`` points) uses, and where each map starts
    (rad).

    Blocks at the same place in their mesh period share a map unless they touch a rotation where the stiffness
    does not repeat from one mesh period to the next (a fault window on any planet, widened by a block)."""
    per = per_mesh // block
    blocks = revolution // block
    starts = np.arange(blocks) * block * dtheta
    special = np.zeros(blocks, dtype=bool)
    tables = model.tables
    for mesh in ("sun", "ring"):
        for _, start, end in tables.fault_windows(mesh):
            lo, hi = start - block * dtheta, end + block * dtheta
            special |= np.mod(starts - lo, tables.period) < hi - lo
    map_of_block = np.empty(blocks, dtype=np.int64)
    theta: list[float] = []
    shared: dict[int, int] = {}          # place in the mesh period -> map (its first clean occurrence)
    for b in range(blocks):
        if special[b]:
            map_of_block[b] = len(theta)
            theta.append(float(starts[b]))
            continue
        if b % per not in shared:
            shared[b % per] = len(theta)
            theta.append(float(starts[b]))
        map_of_block[b] = shared[b % per]
    return map_of_block, np.array(theta)


@functools.lru_cache(maxsize=32)
def _kernel(sample_rate: float, attenuation_db: float, delay: float, ratio: float) -> ResamplingKernel:
    """One kernel per design (its stop-band check takes about 0.02 s)."""
    return ResamplingKernel.design(sample_rate, attenuation_db=attenuation_db, delay=delay, ratio=ratio)


@functools.lru_cache(maxsize=32)
def _resampling(sample_rate: float, attenuation_db: float, delay: float, ratio: float, spacing: float
                ) -> tuple[ResamplingKernel, NDArray[np.float64]]:
    """The kernel of a design and the resampler's polynomials for points ``spacing`` output samples apart (one fit
    per design and spacing): read from the disk cache (:func:`~pg_sim_ros.simulation.map_cache.load_kernel`), or
    designed and fitted, and stored."""
    design = (sample_rate, attenuation_db, delay, ratio, spacing)
    stored = load_kernel(design)
    if stored is not None:
        return stored
    kernel = _kernel(sample_rate, attenuation_db, delay, ratio)
    farrow = kernel.polynomial(spacing)
    store_kernel(design, kernel, farrow)
    return kernel, farrow
