"""The integration engine of the simulator: internal points, segment by segment, and the buffer of their outputs.

A *segment* is a stretch of internal points with one configuration (model and solver set-up) and one grid:
uniform in the planet rotation at constant speed (global grid points at ``i dtheta``), or uniform in time along
a speed schedule (global grid times ``j dt``). A segment starts where the one before it was cut (a parameter
change, a schedule refresh): its first point *bridges* to the next point of its grid if it does not lie on one,
so that every later point is a grid point and the transition maps of
:mod:`pg_sim_ros.simulation.integrator` apply whatever happened before.

:class:`PointEngine` integrates points (through the transition maps where the set-up has them, by RK4
elsewhere), keeps their outputs (time, spacing, the channels at the point, the shaft and mesh states at every
``stride``-th grid point, and optionally ``[q, q']``) until the simulator has delivered the output samples that
need them, and can *rewind* to any point still held: the state at the start of the block before it is restored
and RK4 integrates the rest, so a change takes effect at that point whatever path computed it first.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..dynamics.model import DynamicModel
from ..errors import ModelError
from . import general, integrator
from .blocks import block_primitives
from .map_cache import cache_folder, load_maps, map_key, store_maps
from .schedules import Motion
from .sensors import housing_signal
from .solver_setup import SolverSetup

__all__ = ["PointEngine", "Segment", "SimulationDiverged"]

#: Points closer than this to a grid point (as a fraction of the spacing) count as on it.
_ON_GRID = 1e-9


class SimulationDiverged(ModelError):
    """The integration produced a non-finite or runaway state; the message lists the parameters in force."""


@dataclass(frozen=True)
class Segment:
    """Internal points ``first ..`` of one configuration and grid.

    Attributes
    ----------
    first : int
        Global index of its first point.
    setup : SolverSetup
        The grid, maps and kernel arrays.
    model : DynamicModel
        The model (channel formation).
    motion : Motion
        The nominal motion from the first point's time on.
    grid0 : int
        Global grid index of the first point on the grid (the second point when there is a bridge).
    bridge : float
        Duration of the bridging first point (s); 0 when the first point lies on the grid.
    """

    first: int
    setup: SolverSetup
    model: DynamicModel
    motion: Motion
    grid0: int
    bridge: float

    @classmethod
    def start(cls, first: int, setup: SolverSetup, model: DynamicModel, motion: Motion) -> Segment:
        """The segment whose first point lies where ``motion`` starts (its ``t0``, ``theta0``)."""
        if setup.angle_grid:
            position = motion.theta0 / setup.dtheta
        else:
            position = motion.t0 / setup.dt
        grid0 = math.ceil(position - _ON_GRID)
        gap = grid0 - position
        if gap <= _ON_GRID:
            return cls(first=first, setup=setup, model=model, motion=motion, grid0=grid0, bridge=0.0)
        duration = gap * setup.dtheta / motion.planet_rate(motion.t0) if setup.angle_grid else gap * setup.dt
        return cls(first=first, setup=setup, model=model, motion=motion, grid0=grid0, bridge=duration)

    def times(self, n: NDArray[np.int64]) -> NDArray[np.float64]:
        """Times (s) of the segment's points ``n`` (relative indices)."""
        s, bridge = self.setup, self.bridge > 0.0
        grid = n - (1 if bridge else 0)
        out: NDArray[np.float64] = self.motion.t0 + self.bridge + grid * s.dt
        if bridge:
            out = np.where(n == 0, self.motion.t0, out)
        return out

    def count_to(self, time_s: float) -> int:
        """Points of the segment up to and including the first one at or after ``time_s``."""
        if time_s <= self.motion.t0:
            return 1
        bridge = 1 if self.bridge > 0.0 else 0
        tail = time_s - self.motion.t0 - self.bridge
        if tail <= 0.0:
            return bridge + 1
        return bridge + int(math.ceil(tail / self.setup.dt - _ON_GRID)) + 1

    def grid_index(self, n: int) -> int:
        """Global grid index of the segment's point ``n`` (it must lie on the grid)."""
        return self.grid0 + n - (1 if self.bridge > 0.0 else 0)

    def observed(self, n: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Which of the points ``n`` carry the state observation (grid points with an index a multiple of the
        stride)."""
        on_grid = n >= (1 if self.bridge > 0.0 else 0)
        index = self.grid0 + n - (1 if self.bridge > 0.0 else 0)
        out: NDArray[np.bool_] = on_grid & (index % self.setup.stride == 0)
        return out

    def kinematics_of(self, n: NDArray[np.int64]) -> tuple[NDArray[np.float64], ...]:
        """Rotation at the start of the points ``n``, its advance over each and their durations (rad, rad, s)."""
        s = self.setup
        times = self.times(n)
        if s.angle_grid:
            index = self.grid0 + n - (1 if self.bridge > 0.0 else 0)
            theta = np.mod(index * s.dtheta, s.system.period)
            dtheta = np.full(n.size, s.dtheta)
            dt = np.full(n.size, s.dt)
            if self.bridge > 0.0:
                first = n == 0
                theta = np.where(first, np.mod(self.motion.theta0, s.system.period), theta)
                dtheta = np.where(first, self.grid0 * s.dtheta - self.motion.theta0, dtheta)
                dt = np.where(first, self.bridge, dt)
            return times, theta, dtheta, dt
        dt = np.full(n.size, s.dt)            # exactly the grid's spacing (the resampler's uniform runs)
        if self.bridge > 0.0:
            dt = np.where(n == 0, self.bridge, dt)
        planet = self.motion.planet(np.append(times, times[-1:] + dt[-1:]))
        return times, np.mod(planet[:-1], s.system.period), np.diff(planet), dt


class PointBuffer:
    """The outputs of the internal points held, as growing columns that new points are written into in place.

    Columns (rows = points): ``t`` and ``spacing`` (s), ``values`` (the channels), ``fast`` and ``observed``
    (flags), ``state`` (shaft and mesh states, rows read only where observed) and ``record`` (``[q, q']``, rows
    read only in a recording segment). Appending, dropping the oldest points and truncating move no data
    except when the storage is full (then the rows held are moved to its start, and it doubles if need be).
    """

    _NAMES = ("t", "spacing", "values", "fast", "observed", "state", "record")

    def __init__(self, channels: int, states: int, record: int) -> None:
        self._lo = self._hi = 0
        self._store = self._allocate(1024, channels, states, record)

    @staticmethod
    def _allocate(rows: int, channels: int, states: int, record: int) -> dict[str, NDArray[np.generic]]:
        return {"t": np.empty(rows), "spacing": np.empty(rows), "values": np.zeros((rows, channels)),
                "fast": np.zeros(rows, dtype=np.bool_), "observed": np.zeros(rows, dtype=np.bool_),
                "state": np.empty((rows, states)), "record": np.empty((rows, record))}

    def __len__(self) -> int:
        return self._hi - self._lo

    def column(self, name: str) -> NDArray[np.generic]:
        """The rows held of column ``name`` (a view)."""
        return self._store[name][self._lo:self._hi]

    def append(self, count: int) -> dict[str, NDArray[np.generic]]:
        """Room for ``count`` new points: views of their rows in every column, to be filled by the caller."""
        capacity = self._store["t"].shape[0]
        if self._hi + count > capacity:
            held = self._hi - self._lo
            rows = max(capacity, 2 * (held + count))
            widths = (self._store["values"].shape[1], self._store["state"].shape[1], self._store["record"].shape[1])
            store = self._allocate(rows, *widths) if rows > capacity else self._store
            for name in self._NAMES:
                store[name][:held] = self._store[name][self._lo:self._hi]
            self._store, self._lo, self._hi = store, 0, held
        rows = {name: column[self._hi:self._hi + count] for name, column in self._store.items()}
        self._hi += count
        return rows

    def drop(self, count: int) -> None:
        """Forget the ``count`` oldest points."""
        self._lo = min(self._lo + count, self._hi)

    def truncate(self, count: int) -> None:
        """Keep only the ``count`` oldest points."""
        self._hi = self._lo + min(count, len(self))

    def reshape(self, channels: int, states: int, record: int) -> None:
        """New column widths (a new channel layout or model): the points held keep their times and flags, the
        new columns start at zero (channels) or unset."""
        if (self._store["values"].shape[1], self._store["state"].shape[1],
                self._store["record"].shape[1]) == (channels, states, record):
            return
        store = self._allocate(self._store["t"].shape[0], channels, states, record)
        for name in ("t", "spacing", "fast", "observed"):
            store[name] = self._store[name]
        for name, width in (("values", channels), ("state", states), ("record", record)):
            if self._store[name].shape[1] == width:
                store[name] = self._store[name]
        self._store = store


class BlockStarts:
    """The states at the block starts held (for rewinds), in point order, as runs: a run ``(first, step,
    states)`` holds ``states[i]``, the state at the start of point ``first + i step`` (one run per integration
    call instead of a Python object per block)."""

    def __init__(self) -> None:
        self._runs: list[tuple[int, int, NDArray[np.float64]]] = []

    def add(self, first: int, step: int, states: NDArray[np.float64]) -> None:
        """Starts at the points ``first + i step`` (after every start held) with the states ``states[i]``."""
        if len(states):
            self._runs.append((first, step, states))

    def last_at(self, point: int) -> tuple[int, NDArray[np.float64]] | None:
        """The last start at or before ``point`` and its state, None without one."""
        for first, step, states in reversed(self._runs):
            if first <= point:
                i = min((point - first) // step, len(states) - 1)
                return first + i * step, states[i]
        return None

    def keep_before(self, point: int) -> None:
        """Forget the starts at or after ``point``."""
        while self._runs and self._runs[-1][0] >= point:
            self._runs.pop()
        if self._runs:
            first, step, states = self._runs[-1]
            self._runs[-1] = (first, step, states[:-(-(point - first) // step)])

    def drop_before(self, point: int) -> None:
        """Forget the starts before ``point`` (a start held)."""
        while len(self._runs) > 1 and self._runs[1][0] <= point:
            self._runs.pop(0)
        if self._runs and self._runs[0][0] < point:
            first, step, states = self._runs[0]
            skip = (point - first) // step
            self._runs[0] = (first + skip * step, step, states[skip:])


class PointEngine:
    """Integrates internal points and holds their outputs (module notes).

    Parameters
    ----------
    segment : Segment
        The first segment (its ``first`` is 0).
    state : ndarray
        The state ``[q, q', z]`` at its first point.
    """

    def __init__(self, segment: Segment, state: NDArray[np.float64]) -> None:
        self.segment = segment
        self.x = state.copy()
        self.computed = 0                     # the next point to integrate; x is the state at its start
        self.buffer_first = 0                 # global index of the first point held
        self.points = PointBuffer(len(segment.setup.layout.channel_names), segment.setup.states,
                                  2 * segment.model.dof)
        self.starts = BlockStarts()
        self.segments: list[Segment] = [segment]
        self.table_build_seconds = 0.0
        self.on_divergence = lambda point: f"simulation diverged after point {point}"

    # ------------------------------------------------------------------------------------------------ extent
    @property
    def t(self) -> NDArray[np.float64]:
        """Times of the points held (s)."""
        return self.points.column("t")  # type: ignore[return-value]

    @property
    def spacing(self) -> NDArray[np.float64]:
        """Durations of the points held (s)."""
        return self.points.column("spacing")  # type: ignore[return-value]

    @property
    def values(self) -> NDArray[np.float64]:
        """The channels at the points held (rows)."""
        return self.points.column("values")  # type: ignore[return-value]

    @property
    def fast(self) -> NDArray[np.bool_]:
        """Whether each point held came from the transition tables."""
        return self.points.column("fast")  # type: ignore[return-value]

    @property
    def observed(self) -> NDArray[np.bool_]:
        """Whether each point held carries the state observation."""
        return self.points.column("observed")  # type: ignore[return-value]

    @property
    def state(self) -> NDArray[np.float64]:
        """Shaft and mesh states at the points held (rows valid where observed)."""
        return self.points.column("state")  # type: ignore[return-value]

    @property
    def record(self) -> NDArray[np.float64]:
        """``[q, q']`` at the points held (rows valid in a recording segment)."""
        return self.points.column("record")  # type: ignore[return-value]

    @property
    def last_time(self) -> float:
        """Time of the last point held (s), -inf without points."""
        return float(self.t[-1]) if len(self.points) else -math.inf

    def extend_to(self, time_s: float, *, record: bool = False) -> None:
        """Integrate until a point at or after ``time_s`` is held (with ``[q, q']`` when ``record``)."""
        segment = self.segment
        s = segment.setup
        target = segment.first + segment.count_to(time_s)
        while self.computed < target:
            n = self.computed - segment.first
            use_tables = s.use_tables and not record
            if use_tables and (n < (1 if segment.bridge > 0.0 else 0) or segment.grid_index(n) % s.block):
                # RK4 to the first block boundary of the grid
                count = 1 if n == 0 and segment.bridge > 0.0 else (-segment.grid_index(n)) % s.block
                self._integrate(count, 1, False, record)
                continue
            blocks = max(1, -(-(target - self.computed) // s.block))
            self._integrate(blocks * s.block, s.block, use_tables, record)

    def _integrate(self, count: int, block: int, use_tables: bool, record: bool) -> None:
        segment = self.segment
        s = segment.setup
        n = np.arange(self.computed - segment.first, self.computed - segment.first + count)
        times, theta, dtheta, dt = segment.kinematics_of(n)
        map_ids = np.zeros(max(count // block, 1), dtype=np.int64)
        if use_tables:
            grid = segment.grid_index(int(n[0])) + np.arange(count // block) * block
            map_ids = s.map_of_block[(grid // block) % s.map_of_block.size]
        tables = self._tables(s, np.unique(map_ids)) if use_tables else _NO_TABLES
        x = self.x.copy()
        primitives = np.empty((count, s.system.prim_acc.size))
        rows = self.points.append(count)
        records = rows["record"] if record else np.empty((0, 2 * segment.model.dof))
        rows["fast"][:] = False
        starts = np.empty((count // block, s.size))
        status, done = general.advance(x, theta, dtheta, dt, block, map_ids, use_tables, *tables, s.steps,
                                       s.stride, s.shaft_idx, s.threshold, s.limit, primitives, rows["state"],
                                       records, rows["fast"], starts, s.system, s.general_index,
                                       general.general_work(s.system))
        if status != general.OK:
            self.points.truncate(len(self.points) - count)
            raise SimulationDiverged(self.on_divergence(self.computed + done))
        if use_tables:
            block_primitives(rows["fast"][::block], map_ids, starts, tables[2], tables[3], block,
                             2 * segment.model.dof, 2 * s.system.f_w0.size, primitives)
        self.starts.add(self.computed, block, starts)
        self.x = x
        self.computed += count
        channels(segment.model, s, primitives, segment.motion.carrier(times), rows["values"])
        rows["t"][:] = times
        rows["spacing"][:] = dt
        rows["observed"][:] = segment.observed(n)

    def _tables(self, s: SolverSetup, maps: NDArray[np.int64]) -> tuple[NDArray[np.float64], ...]:
        """The transition tables of ``s``, with the listed maps built (all cores) if they were not yet."""
        n2 = 2 * self.segment.model.dof
        if s.tables is None:
            count = s.map_theta.size
            primitives = s.system.prim_acc.size
            columns = n2 + 2 * s.system.f_w0.size  # [q, q'] and one filter block (integrator.build_blocks)
            observed = max(s.block // s.stride - 1, 1)
            shapes = ((count, s.size, columns), (count, s.size), (count, s.block - 1, primitives, columns),
                      (count, s.block - 1, primitives), (count, observed, s.states, columns),
                      (count, observed, s.states))
            key = map_key(s.system, (s.map_theta, s.dtheta, s.dt, s.block, s.steps, s.stride, s.shaft_idx))
            stored = load_maps(key, shapes)
            s.tables = stored if stored is not None else tuple(np.empty(shape) for shape in shapes)
            s.built = np.full(count, stored is not None, dtype=np.bool_)
            if stored is None and cache_folder() is not None:   # all of them now, for the next run with this set-up
                self._build(s, np.arange(count, dtype=np.int64))
                store_maps(key, s.tables)
        missing = maps[~s.built[maps]]
        if missing.size:
            self._build(s, missing)
        return s.tables

    def _build(self, s: SolverSetup, maps: NDArray[np.int64]) -> None:
        """Build the listed maps of ``s`` (all cores) and account for the time."""
        started = time.perf_counter()
        integrator.build_blocks(maps, s.map_theta, s.dtheta, s.dt, s.block, s.steps, s.stride, s.shaft_idx,
                                *s.tables, s.system)
        s.built[maps] = True
        elapsed = time.perf_counter() - started
        s.table_build_seconds += elapsed
        self.table_build_seconds += elapsed

    # ------------------------------------------------------------------------------------------------ rewind
    def rewind_to(self, time_s: float) -> int:
        """Drop every point after the last one at or before ``time_s`` (it must be held) and make the state that
        point's; returns its global index."""
        held = np.flatnonzero(self.t <= time_s + 1e-12 * max(1.0, abs(time_s)))
        point = self.buffer_first + int(held[-1]) if held.size else self.buffer_first
        found = self.starts.last_at(point)
        if found is None:
            raise LookupError(f"no block start at or before point {point}")
        start, state = found
        keep = point - self.buffer_first
        self.x = state.copy()
        self.computed = start
        self.points.truncate(start - self.buffer_first)
        self.starts.keep_before(start)
        if point > start:
            self._integrate(point - start, 1, False, False)
        self.points.truncate(keep)
        self.starts.add(point, 1, self.x.copy()[None, :])
        return point

    def start_segment(self, segment: Segment, state: NDArray[np.float64]) -> None:
        """Continue from the current point with ``segment`` (its ``first`` must be the current point) and the
        state ``state`` (the current one, or its change to a new configuration)."""
        self.segment = segment
        self.x = state.copy()
        self.segments.append(segment)
        self.starts.keep_before(segment.first)
        self.starts.add(segment.first, 1, state.copy()[None, :])
        self.points.reshape(len(segment.setup.layout.channel_names), segment.setup.states, 2 * segment.model.dof)

    def restart_channels(self) -> None:
        """Forget the channels held (a new channel layout starts from rest, like its prefilter)."""
        self.values[:] = 0.0

    # ------------------------------------------------------------------------------------------------ trim
    def trim(self, before_s: float) -> None:
        """Forget the points before ``before_s`` (and the segments and block starts no longer needed); the
        buffer keeps starting at a block start, from which any point held can be integrated again."""
        limit = self.buffer_first + int(np.searchsorted(self.t, before_s))
        found = self.starts.last_at(limit)
        if found is not None:
            self.starts.drop_before(found[0])
            drop = found[0] - self.buffer_first
            if drop > 0:
                self.points.drop(drop)
                self.buffer_first += drop
        while len(self.segments) > 1 and self.segments[1].motion.t0 <= before_s:
            self.segments.pop(0)

    def segment_runs(self, times: NDArray[np.float64]) -> list[tuple[Segment, slice]]:
        """The segments holding the increasing ``times`` with the run of them each holds, in order: a segment
        holds the times from its start to the next one's (the first also those before it; of segments that
        start together, the last)."""
        last = self.segments[-1]
        if not times.size or times[0] >= last.motion.t0:        # all in the last segment: the usual case
            return [(last, slice(None))]
        bounds = [0, *np.searchsorted(times, [s.motion.t0 for s in self.segments[1:]]).tolist(), times.size]
        return [(segment, slice(lo, hi)) for segment, lo, hi in zip(self.segments, bounds[:-1], bounds[1:])
                if hi > lo]


_NO_TABLES = (np.zeros((1, 1, 1)), np.zeros((1, 1)), np.zeros((1, 1, 1, 1)), np.zeros((1, 1, 1)),
              np.zeros((1, 1, 1, 1)), np.zeros((1, 1, 1)))


def channels(model: DynamicModel, setup: SolverSetup, primitive: NDArray[np.float64], carrier: NDArray[np.float64],
             out: NDArray[np.float64]) -> None:
    """Acceleration channels (planet channels first, then housing) into ``out`` (M, channels) from the
    prefiltered primitives ``primitive`` (M, P) at M points; ``carrier`` (M,) the nominal carrier angle at the
    points (rad). The housing channels
    (:func:`~pg_sim_ros.simulation.sensors.housing_signal`) are formed at the points, before the resampler, as
    in a real measurement chain."""
    layout = setup.layout
    count = model.params.planet_count
    planet_columns = 2 * len(layout.planets)
    out[:, :planet_columns] = primitive[:, :planet_columns]
    if layout.housing_angles:
        ring = np.ascontiguousarray(primitive[:, planet_columns:planet_columns + 2])
        forces = np.ascontiguousarray(primitive[:, planet_columns + 2:] * model.contact_side[count:])
        signal = np.empty(primitive.shape[0])
        for c, angle in enumerate(layout.housing_angles):
            housing_signal(ring, forces, carrier, angle, model.params.psi, layout.window_width,
                           model.params.ring.mass, signal)
            out[:, planet_columns + c] = signal
