"""Ground truth of a run: what the simulation did at each sample, to score a detector without our analyzer.

Everything is computed from the nominal motion the solver integrated (:attr:`SimulationChunk.nominal_shaft
<pg_sim_ros.simulation.chunk.SimulationChunk.nominal_shaft>` and ``planet_rotation``, the mesh phase of the stiffness
tables) and from the tables in force, so it is exact to rounding, at constant and at varying speed.

Per sample (:data:`TRUTH_CHANNELS`, the columns after ``time`` of the ``/pg_sim/truth`` stream):

- ``sun_hz``, ``mesh_hz``: the sun speed and the mesh frequency (Hz), ``f_m = f_s (f_m / f_s)`` with the
  ratio of :class:`~pg_analysis.kinematics.PlanetaryKinematics`;
- ``sun_angle``, ``carrier_angle``, ``planet_rotation`` (rad): the nominal sun and carrier angles and the planet
  rotation relative to the carrier, unwrapped: continuous from the first sample recorded, equal modulo 2 pi to
  the simulator's phases (the planet rotation equal to the simulator's, from the run's start) (the ``/pg_sim/shafts`` angles add the elastic wind-up under load and the torsional
  vibration: about 2.4 mrad and 20 microradians on the sun of the paper set at 20 N m);
- ``pit_sun_mesh``, ``pit_ring_mesh`` (0 or 1): whether the reference tooth, tooth ``fault.tooth`` of
  ``fault.member`` (the faulty tooth whatever ``fault.type``: pit, spall, crack, chip or missing; the names date
  from the pit), is in a sun–planet and in a ring–planet tooth pair on the path of contact: a planet tooth with
  its sun-side and its ring-side flank, a sun tooth with any planet (never with the ring), a ring tooth with any
  planet (never with the sun) (:meth:`~pg_sim_ros.gears.geometry.PlanetaryGeometry.tooth_engagements`, whatever
  the fault);
- ``pit_fault_window`` (0 or 1): whether the fault lowers a mesh's stiffness
  (:meth:`~pg_sim_ros.gears.stiffness.MeshStiffnessTables.fault_windows`), always 0 without a fault. It lies
  inside an engagement of the faulty tooth, give or take one table point (a crack or a missing tooth lowers the
  stiffness over the whole engagement, a chip while the contact is on the chipped tip);
- per extra fault slot (``fault2``, ``fault3``: :data:`~pg_sim_ros.gears.faults.FAULT_SLOTS`) the same three
  columns for its tooth, ``fault2_sun_mesh``, ``fault2_ring_mesh``, ``fault2_window`` (all 0 while
  ``fault2.type`` is none). Each slot's window is where its fault alone lowers a mesh, so windows of two faults
  that overlap (two teeth in contact at once, a planet tooth fault meeting a sun tooth fault) are both 1.

Events (:data:`EVENTS`): every engagement of the reference tooth with the sun and with the ring and every fault
window (two per planet revolution with ``fault.flank`` both; N per meeting of a sun or ring tooth with all the
planets) as ``[start, centre, end]`` times (s) of the run, the centre at the middle rotation; NaN where the
recording starts or ends inside one; the same per extra slot (``fault2_sun_engagement``,
``fault2_ring_engagement``, ``fault2_window``). The times interpolate the planet rotation linearly between
samples (at varying speed the error is below ``alpha T^2 / (8 omega)``, about 1e-10 s).

Severity (:meth:`GroundTruth.metadata`): the label and parameters (:func:`~pg_sim_ros.gears.faults.fault_label`)
in force from each time on (``fault_history``), so a run whose fault grows by live parameter changes or a
severity profile carries every step; ``faults`` describes every configured fault on its own (slot, type,
member, planet, flank, tooth, severity, windows and events).
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from ..dynamics.model import DynamicModel
from ..gears.faults import FAULT_SLOTS, fault_label, fault_labels
from ..gears.stiffness import MeshStiffnessTables
from .chunk import SimulationChunk
from .schedules import floor_mod

__all__ = ["EVENTS", "EVENT_COLUMNS", "TRUTH_CHANNELS", "TRUTH_UNITS", "GroundTruth"]



def _slot_names(slot: str) -> tuple[tuple[str, str, str], tuple[str, str, str]]:
    """The truth columns and event kinds of a fault slot: sun engagement, ring engagement, fault window."""
    if slot == "fault":
        return ("pit_sun_mesh", "pit_ring_mesh", "pit_fault_window"), ("sun_engagement", "ring_engagement",
                                                                        "fault_window")
    return ((f"{slot}_sun_mesh", f"{slot}_ring_mesh", f"{slot}_window"),
            (f"{slot}_sun_engagement", f"{slot}_ring_engagement", f"{slot}_window"))


def _slot_descriptions(slot: str) -> tuple[str, str, str]:
    tooth = "reference tooth" if slot == "fault" else f"{slot} tooth"
    return (f"{tooth}'s sun-side flank in contact with the sun (0/1)",
            f"{tooth}'s ring-side flank in contact with the ring (0/1)",
            f"the {slot}.* fault lowers its mesh's stiffness (0/1)")


_SLOT_NAMES = {slot: _slot_names(slot) for slot in FAULT_SLOTS}
TRUTH_CHANNELS = ("sun_hz", "mesh_hz", "sun_angle", "carrier_angle", "planet_rotation",
                  *(name for slot in FAULT_SLOTS for name in _SLOT_NAMES[slot][0]))
TRUTH_UNITS = ("Hz", "Hz", "rad", "rad", "rad", *("-",) * (3 * len(FAULT_SLOTS)))
_DESCRIPTIONS = ("nominal sun speed", "mesh frequency", "nominal sun angle, unwrapped",
                 "nominal carrier angle, unwrapped", "planet rotation relative to the carrier, unwrapped",
                 *(text for slot in FAULT_SLOTS for text in _slot_descriptions(slot)))
EVENTS = tuple(name for slot in FAULT_SLOTS for name in _SLOT_NAMES[slot][1])
EVENT_COLUMNS = ("start_s", "centre_s", "end_s")
_TWO_PI = 2.0 * math.pi
_WINDOWS = frozenset(_SLOT_NAMES[slot][1][2] for slot in FAULT_SLOTS)   # the event kinds that are fault windows


class GroundTruth:
    """The ground truth of one run, chunk by chunk (:meth:`add`), and its events (:meth:`events`).

    Parameters
    ----------
    model : DynamicModel
        The run's model: its gear set, kinematics and fault (speed and load may change later).

    Examples
    --------
    >>> from pg_sim_ros.config import resolve_config
    >>> from pg_sim_ros.simulation.solver import Simulator
    >>> sim = Simulator(resolve_config("paper", overrides={"solver.table_memory_mb": 0}))
    >>> truth = GroundTruth(sim.model)
    >>> block = truth.add(sim.advance(3600), sim.model.tables)     # two planet revolutions at 800 r/min
    >>> block.shape, float(block[0, 2])                               # time + 14 channels; mesh_hz
    ((3600, 15), 192.0)
    >>> truth.events()["fault_window"].round(4).tolist()   # [start, centre, end] (s), every 27 / 192 s
    [[nan, nan, 0.004], [0.1364, 0.1405, 0.1446], [0.277, 0.2811, nan]]
    """

    def __init__(self, model: DynamicModel) -> None:
        self._history: list[dict[str, Any]] = []
        self.follow(model)
        self._windows: dict[str, list[tuple[float, float]]] = {slot: [] for slot in FAULT_SLOTS}
        self._fault_period = _TWO_PI
        self._last: tuple[float, NDArray[np.float64], NDArray[np.float64]] | None = None  # t, wrapped, unwrapped
        # per event kind: occurrence (unwrapped rotation of its start, rad) -> [start, centre, end]
        self._events: dict[str, dict[float, list[float]]] = {name: {} for name in EVENTS}

    def follow(self, model: DynamicModel) -> None:
        """Take the gear set and faults of ``model`` from the next :meth:`add` on (a live run whose parameters
        changed); the angles stay continuous and the events found so far are kept."""
        values = model.values
        geometry = model.geometry
        self._label = fault_label(values)
        self._faults = fault_labels(values)
        self._pitted = values["fault.type"] == "pit"
        kin = model.kinematics
        self._mesh_ratio = kin.mesh_hz / kin.sun_hz
        # the reference tooth (fault.*) is followed whatever its fault; an extra slot only with a fault
        self._teeth: dict[str, dict[str, Any]] = {}
        self._intervals_of: MeshStiffnessTables | None = None     # the tables of _intervals_kept (_intervals)
        self._intervals_kept: dict[str, tuple[list[tuple[float, float]], float]] = {}
        self._interval_arrays: tuple[NDArray[np.generic], ...] = ()   # the same for _mark_inside
        for slot in FAULT_SLOTS:
            if slot != "fault" and slot not in self._faults:
                continue
            member, tooth, planet = (str(values[f"{slot}.member"]), int(values[f"{slot}.tooth"]),
                                     int(values[f"{slot}.planet"]) - 1)
            self._teeth[slot] = {
                "member": member, "tooth": tooth, "planet": planet, "flank": str(values[f"{slot}.flank"]),
                "period": _TWO_PI * geometry.stiffness_period(member),
                "engagements": {mesh: [(start, end) for _, _, start, end in
                                       geometry.tooth_engagements(member, tooth, mesh, planet)]
                                if member in ("planet", mesh) else [] for mesh in ("sun", "ring")}}

    def add(self, chunk: SimulationChunk, tables: MeshStiffnessTables) -> NDArray[np.float64]:
        """The truth of the samples of ``chunk``, the run's next ones, simulated with the TVMS ``tables``.

        Returns
        -------
        ndarray, shape (n, 1 + len(TRUTH_CHANNELS))
            ``[time, *TRUTH_CHANNELS]`` per sample (the ``/pg_sim/truth`` layout).
        """
        intervals = self._intervals(tables)
        if chunk.time.size and (not self._history or self._history[-1]["label"] != self._label[0]
                                or self._history[-1]["parameters"] != self._label[1]):
            self._history.append({"from_s": float(chunk.time[0]), "label": self._label[0],
                                  "parameters": self._label[1]})
        nominal = np.ascontiguousarray(chunk.nominal_shaft)
        rotation = np.ascontiguousarray(chunk.planet_rotation)
        out = np.empty((chunk.time.size, 6 + len(EVENTS)))
        if chunk.time.size:
            first = np.array([nominal[0, 0], nominal[0, 1], rotation[0]])
            wrapped, unwrapped = (first, first) if self._last is None else self._last[1:]
            _unwrap(nominal, rotation, wrapped, unwrapped, out[:, 3:6])
        theta = out[:, 5]
        self._find_events(chunk.time, theta, intervals)
        if chunk.time.size:
            self._last = (float(chunk.time[-1]), np.array([nominal[-1, 0], nominal[-1, 1], rotation[-1]]),
                          out[-1, 3:6].copy())
        sun_hz = nominal[:, 2] / _TWO_PI
        out[:, 0], out[:, 1], out[:, 2] = chunk.time, sun_hz, sun_hz * self._mesh_ratio
        out[:, 6:] = 0.0
        _mark_inside(theta, *self._interval_arrays, out)
        return out

    def _intervals(self, tables: MeshStiffnessTables) -> dict[str, tuple[list[tuple[float, float]], float]]:
        """Per event kind, the rotation intervals of its occurrences in a period (rad) and that period, for the
        fault in force (:meth:`follow`) with the TVMS ``tables``; the fault windows and their period become
        those of ``tables``. Kept while both stay the same (a run's chunks)."""
        if self._intervals_of is tables:
            return self._intervals_kept
        slots = [fault.slot for fault in tables.faults]
        self._windows = {slot: sorted((start, end) for mesh in ("sun", "ring")
                                      for _, start, end in tables.fault_windows(mesh, slot))
                         if slot in slots and slot in self._faults else [] for slot in FAULT_SLOTS}
        self._fault_period = tables.period
        intervals: dict[str, tuple[list[tuple[float, float]], float]] = {}
        for slot in FAULT_SLOTS:
            sun, ring, window = _SLOT_NAMES[slot][1]
            tooth = self._teeth.get(slot)
            intervals[sun] = (tooth["engagements"]["sun"], tooth["period"]) if tooth else ([], _TWO_PI)
            intervals[ring] = (tooth["engagements"]["ring"], tooth["period"]) if tooth else ([], _TWO_PI)
            intervals[window] = (self._windows[slot], self._fault_period)
        rows = [(start, end - start, intervals[name][1], name not in _WINDOWS, column)
                for column, name in enumerate(EVENTS, start=6) for start, end in intervals[name][0]]
        starts, widths, periods, closed, columns = zip(*rows) if rows else ((),) * 5
        self._interval_arrays = (np.array(starts, dtype=float), np.array(widths, dtype=float),
                                 np.array(periods, dtype=float), np.array(closed, dtype=np.bool_),
                                 np.array(columns, dtype=np.int64))
        self._intervals_of, self._intervals_kept = tables, intervals
        return intervals

    def events(self) -> dict[str, NDArray[np.float64]]:
        """Per event kind (:data:`EVENTS`), the ``[start, centre, end]`` times (s) of each occurrence seen so far,
        in order, shape (E, 3); NaN where the recording does not reach."""
        return {name: np.array([found[k] for k in sorted(found)], dtype=float).reshape(-1, 3)
                for name, found in self._events.items()}

    def metadata(self) -> dict[str, Any]:
        """JSON-ready description and events (NaN as null): the ``pg_sim_ros.ground_truth`` custom data.

        The reference tooth (``fault.*``) keeps its keys of one fault (``reference_tooth``, ``engagements_rad``,
        ``fault_windows_rad``, ``events``); ``faults`` lists every configured fault with its own."""
        windows = self._windows["fault"]
        reference = self._teeth["fault"]
        events = {name: [[None if math.isnan(v) else v for v in row] for row in rows.tolist()]
                  for name, rows in self.events().items()}
        faults = []
        for slot, entry in self._faults.items():
            tooth = self._teeth[slot]
            names = _SLOT_NAMES[slot][1]
            faults.append({
                "slot": slot, "label": entry["type"],
                "parameters": {k: v for k, v in entry.items() if k != "type"},
                "period_rad": tooth["period"],
                "engagements_rad": {mesh: [list(interval) for interval in intervals]
                                    for mesh, intervals in tooth["engagements"].items()},
                "windows_rad": [list(window) for window in self._windows[slot]],
                "events": dict(zip(("sun_engagement", "ring_engagement", "window"), (events[n] for n in names)))})
        return {
            "reference_tooth": {"member": reference["member"],
                                "planet": reference["planet"] + 1 if reference["member"] == "planet" else None,
                                "tooth": reference["tooth"], "pitted": self._pitted,
                                "pitted_flank": reference["flank"] if self._pitted and reference["member"] == "planet"
                                else None},
            "fault": {"label": self._label[0], "parameters": self._label[1]},
            "faults": faults,
            "fault_history": self._history,
            "period_rad": reference["period"],
            "fault_period_rad": self._fault_period,
            "engagements_rad": {mesh: [list(interval) for interval in intervals]
                                for mesh, intervals in reference["engagements"].items()},
            "fault_window_rad": list(windows[0]) if windows else None,
            "fault_windows_rad": [list(window) for window in windows],
            "channels": {name: {"unit": unit, "description": text}
                         for name, unit, text in zip(TRUTH_CHANNELS, TRUTH_UNITS, _DESCRIPTIONS)},
            "event_columns": list(EVENT_COLUMNS),
            "events": events,
        }

    def _find_events(self, t: NDArray[np.float64], theta: NDArray[np.float64],
                     intervals: dict[str, tuple[list[tuple[float, float]], float]]) -> None:
        """Record the times at which ``theta`` passes the start, centre and end of each interval (per event kind,
        sorted by start, each once per period), from just after the previous chunk's last sample to the last of
        this one."""
        if not t.size:
            return
        if self._last is not None:
            t = np.concatenate([[self._last[0]], t])
            theta = np.concatenate([[self._last[2][2]], theta])
        lo, hi = float(theta[0]), float(theta[-1])
        crossings: list[tuple[str, float, float, int, int]] = []   # event kind, start, period, column, turn
        levels: list[float] = []
        for name, (windows, period) in intervals.items():
            for start, end in windows:
                for column, level in enumerate((start, 0.5 * (start + end), end)):
                    first = math.floor((lo - level) / period) + 1 if self._last is not None else \
                        math.ceil((lo - level) / period)
                    for k in range(first, math.floor((hi - level) / period) + 1):
                        crossings.append((name, start, period, column, k))
                        levels.append(level + period * k)
        if not levels:
            return
        for (name, start, period, column, k), when in zip(crossings, np.interp(levels, theta, t).tolist()):
            # the occurrence: the unwrapped rotation of its start (unique across period changes)
            self._events[name].setdefault(round(start + period * k, 9), [math.nan] * 3)[column] = when


@nb.njit(cache=True, nogil=True)
def _turn_step(step):  # type: ignore[no-untyped-def]
    """``np.mod(step, 2 pi)`` bit for bit: for a step shorter than a turn the C ``fmod`` numpy's floor remainder
    starts from is the step itself, to which a negative step adds the period (and a zero is +0), so one
    addition replaces the division."""
    if abs(step) < _TWO_PI:
        step = step + 0.0                         # -0 -> +0, as the remainder gives
        return step + _TWO_PI if step < 0.0 else step
    return floor_mod(step, _TWO_PI)


@nb.njit(cache=True, nogil=True)
def _unwrap(nominal, rotation, wrapped, unwrapped, out):  # type: ignore[no-untyped-def]
    """Angles continuous with the previous chunk (forward rotation, less than a turn per sample) into ``out``
    (n, 3): the sun and carrier angles (``nominal[:, 0]``, ``nominal[:, 1]``) and the planet rotation
    ``rotation``, each its previous unwrapped value ``unwrapped`` plus the running sum of the steps from the
    previous wrapped value ``wrapped`` modulo 2 pi (:func:`_turn_step`), summed as ``np.cumsum`` sums."""
    for angle in range(3):
        previous = wrapped[angle]
        running = 0.0
        for k in range(out.shape[0]):
            value = rotation[k] if angle == 2 else nominal[k, angle]
            step = _turn_step(value - previous)
            running = step if k == 0 else running + step
            out[k, angle] = running + unwrapped[angle]
            previous = value


@nb.njit(cache=True, nogil=True)
def _mark_inside(theta, starts, widths, periods, closed, columns, out):  # type: ignore[no-untyped-def]
    """``out[k, columns[i]] = 1`` where ``theta[k]`` (rad) lies in interval ``i`` (``starts[i]`` to
    ``starts[i] + widths[i]`` modulo ``periods[i]``, closed or open); the other entries are left as they are."""
    for i in range(starts.size):
        for k in range(theta.size):
            into = floor_mod(theta[k] - starts[i], periods[i])
            if (into <= widths[i]) if closed[i] else (into > 0.0 and into < widths[i]):
                out[k, columns[i]] = 1.0
