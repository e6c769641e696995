"""Time-varying mesh stiffness (TVMS) of every sun–planet and ring–planet mesh, tabulated over one period of
the planet rotation relative to the carrier (PHYSICS.md §1–2): one planet revolution, or the few after which a
damaged sun or ring tooth comes back to the same planet tooth
(:meth:`~pg_sim_ros.gears.geometry.PlanetaryGeometry.stiffness_period`).

Each tooth pair in contact is a series of springs (contact, and bending + shear + axial compression +
fillet foundation of both teeth); the mesh stiffness is the sum over the pairs in contact:

    1/k_pair = 1/k_contact + Σ_{both teeth} (1/k_b + 1/k_s + 1/k_a + 1/k_f),    k_mesh = Σ_pairs k_pair

With fractal contact the contact stiffness depends on the pair's load, and the load share of each pair in
multiple contact is proportional to its stiffness (equal deflection of the pairs); the two are solved together
by a fixed point. The nominal mesh load is ``W = T_s / (N r_b,s)`` for both meshes of a planet (its torque
balance). A faulty tooth (pit, spall, root crack, chip or missing tooth: :mod:`pg_sim_ros.gears.faults`) is
tooth ``fault.tooth`` of a planet, where it lowers only the mesh of its flank, or of the sun or the ring, where
it lowers the mesh of each planet in turn, in the engagements in which it meets that planet
(:meth:`~pg_sim_ros.gears.geometry.PlanetaryGeometry.mate_tooth`). Several faults (the slots ``fault.*``,
``fault2.*``, ``fault3.*``) each lower the pairs their own tooth is in; the period is then the least common
multiple of theirs, and the windows in which each lowers a mesh are found from the mesh with that fault alone
(:meth:`MeshStiffnessTables.fault_windows`).

The stiffness jumps where a tooth pair enters or leaves contact, and jumps or has a kink where the contact
crosses the edge of a damage (pit or spall edge, chip edge, the crack's limit section).
:class:`PiecewiseStiffness` therefore represents every mesh over the period as smooth pieces
between these *contact events* (the engagement and disengagement angles of every tooth pair, exact from the
geometry, and the damage's contact edges), each a Chebyshev series fitted at ``tvms.piece_nodes`` interior
Chebyshev points: the jumps sit at their exact angles, and between them the series converges spectrally
(1e-10 relative at 13 nodes for smooth pieces; about 1e-5 where the fractal contact's real-area cap switches
inside a piece, a kink of the contact law). The solver integrates across the events exactly
(:mod:`pg_sim_ros.integrator`). The uniform samples of :class:`MeshStiffnessTables` (``tvms.points_per_mesh``
per mesh period) are evaluations of the pieces, for reports, plots and files.

The pieces a :class:`~pg_sim_ros.simulation.solver.Simulator` integrates (:func:`mesh_stiffness_tables`) are
kept in a disk cache by a content hash of everything they are computed from (:mod:`.piece_cache`): a second run
of the same gear set, faults and load reads them instead of computing them again (0.1 s).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ModelError
from .contact import composite_modulus, equivalent_radius, hertz_contact_stiffness
from .fractal import FractalSurface, fractal_contact_stiffness
from .geometry import Mesh, PlanetaryGeometry
from .piece_cache import load_pieces, store_pieces
from .pieces import PiecewiseStiffness
from .tables import MeshName, MeshStiffnessTables
from .faults import FAULT_SLOTS, ToothDamage, ToothFault, tooth_faults
from .tooth import Method, tooth_compliance

__all__ = ["TVMS_PREFIXES", "MeshModel", "MeshStiffnessTables", "mesh_stiffness_tables"]

#: Prefixes of the configuration keys on which the TVMS tables depend (:func:`mesh_stiffness_tables` reads no
#: other; a change elsewhere keeps the tables).
TVMS_PREFIXES = ("gears.", "material.youngs_modulus", "material.poisson_ratio", "material.yield_strength",
                 "contact.", "roughness.", *(f"{slot}." for slot in FAULT_SLOTS), "wear.", "operating.input_torque",
                 "tvms.")

_FIXED_POINT_TOLERANCE = 1e-10
_FIXED_POINT_MAX_ITERATIONS = 50
_TWO_PI = 2.0 * np.pi
#: Contact events closer than this (rad) are one event.
_EVENT_TOLERANCE = 1e-11


@dataclass(frozen=True)
class MeshModel:
    """Everything the stiffness of the meshes depends on, resolved from a configuration.

    Build it with :meth:`from_values`; ``method="quad"`` swaps the vectorised quadrature for point-by-point
    ``scipy.integrate.quad`` (reference and benchmark baseline).
    """

    geometry: PlanetaryGeometry
    youngs_modulus: float
    poisson_ratio: float
    yield_strength: float
    bore_radius_ratio: float
    contact_model: Literal["hertz", "fractal"]
    spot_scaling: Literal["nominal_area", "none"]
    surface: FractalSurface
    mesh_load: float
    faults: tuple[ToothFault, ...]
    wear_member: Literal["none", "planet", "sun", "ring"]
    wear_depth: float
    points_per_mesh: int
    piece_nodes: int
    quadrature_nodes: int
    method: Method = "gauss"

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> MeshModel:
        """Build the model from validated configuration values (a :class:`~pg_sim_ros.config.Config`)."""
        geometry = PlanetaryGeometry.from_values(values)
        torque = float(values["operating.input_torque"])
        return cls(geometry=geometry,
                   youngs_modulus=float(values["material.youngs_modulus"]),
                   poisson_ratio=float(values["material.poisson_ratio"]),
                   yield_strength=float(values["material.yield_strength"]),
                   bore_radius_ratio=float(values["gears.bore_radius_ratio"]),
                   contact_model=values["contact.model"],
                   spot_scaling=values["contact.spot_scaling"],
                   surface=FractalSurface(float(values["roughness.D"]), float(values["roughness.G"]),
                                          float(values["contact.hardness_coefficient"])),
                   mesh_load=torque / (geometry.planet_count * geometry.sun.base_radius),
                   faults=tooth_faults(geometry, values),
                   wear_member=values["wear.member"], wear_depth=float(values["wear.depth"]),
                   points_per_mesh=int(values["tvms.points_per_mesh"]),
                   piece_nodes=int(values["tvms.piece_nodes"]),
                   quadrature_nodes=int(values["tvms.quadrature_nodes"]))

    def healthy(self) -> MeshModel:
        """The same model without the faults."""
        return replace(self, faults=())

    def alone(self, index: int) -> MeshModel:
        """The same model with only its fault ``index`` (of :attr:`faults`)."""
        return replace(self, faults=(self.faults[index],))

    @property
    def damage(self) -> ToothDamage | None:
        """The damage of the reference fault (the first configured), None without a fault."""
        return self.faults[0].damage if self.faults else None

    @property
    def pit_planet(self) -> int:
        """0-based planet of the reference fault (0 for a sun or ring fault or without a fault)."""
        return self.faults[0].planet if self.faults else 0

    @property
    def pit_flank(self) -> Literal["sun", "ring", "both"]:
        """The reference fault's flank (its mesh for a sun or ring fault; "sun" without a fault)."""
        return self.faults[0].flank if self.faults else "sun"

    @property
    def composite_modulus(self) -> float:
        """E* of two gears of the same material (Pa)."""
        return composite_modulus(self.youngs_modulus, self.poisson_ratio, self.youngs_modulus, self.poisson_ratio)

    def spot_scale(self, width: NDArray[np.float64]) -> NDArray[np.float64] | float:
        """The surface contact coefficient ``lambda_B`` of pairs in contact over ``width`` (m): the ratio of
        their nominal Hertz area to that of the full face width at the same load, ``(width / L)^(1/2)``
        (:func:`~pg_sim_ros.gears.fractal.fractal_contact_stiffness`), or 1 with ``contact.spot_scaling`` 'none'."""
        if self.spot_scaling == "none":
            return 1.0
        out: NDArray[np.float64] = np.sqrt(width / self.geometry.face_width)
        return out

    @property
    def revolutions(self) -> int:
        """Planet revolutions after which every mesh repeats: 1 without a fault or with planet faults, else the
        least common multiple of the faults' periods."""
        return math.lcm(1, *(self.geometry.stiffness_period(f.member) for f in self.faults))

    def pair_faults(self, code: int) -> tuple[ToothFault | None, ToothFault | None]:
        """The faults of the planet tooth and of the mate (sun or ring) tooth of a pair of damage code ``code``
        (:meth:`pair_stiffness`)."""
        count = len(self.faults)
        if code <= count:
            fault = self.faults[code - 1] if code else None
            return (fault, None) if fault is None or fault.member == "planet" else (None, fault)
        planet, mate = divmod(code - 1 - count, count)
        return self.faults[planet], self.faults[mate]

    def tooth_pair_compliance(self, mesh: MeshName, s_planet: ArrayLike, code: int = 0) -> NDArray[np.float64]:
        """Compliance of the two teeth of a pair (bending, shear, axial, foundation; no contact) (m/N).

        Parameters
        ----------
        mesh : {"sun", "ring"}
            Which mesh.
        s_planet : array_like
            Planet-side line-of-action coordinates of the contacts (m).
        code : int
            The pair's damage code (:meth:`pair_stiffness`; 0: healthy teeth).
        """
        m = self.geometry.mesh(mesh)
        s = np.atleast_1d(np.asarray(s_planet, dtype=float))
        kw = dict(youngs_modulus=self.youngs_modulus, poisson_ratio=self.poisson_ratio,
                  face_width=self.geometry.face_width, bore_radius_ratio=self.bore_radius_ratio,
                  nodes=self.quadrature_nodes, method=self.method)
        on_planet, on_mate = self.pair_faults(code)
        planet = tooth_compliance(m.planet, m.load_angle(s, "planet"),
                                  damage=on_planet.damage if on_planet else None, **kw)
        mate = tooth_compliance(m.mate, m.load_angle(s, "mate"), damage=on_mate.damage if on_mate else None, **kw)
        return planet.total + mate.total

    def contact_section(self, mesh: MeshName, s_planet: ArrayLike, member: str = "planet") -> NDArray[np.float64]:
        """Section (distance from the gear centre along the tooth centre line, m) of the contacts ``s_planet``
        on the tooth of ``member`` (the planet's, or the sun's or ring's in ``mesh``)."""
        m = self.geometry.mesh(mesh)
        s = np.asarray(s_planet, dtype=float)
        gear, coordinate = (m.planet, s) if member == "planet" else (m.mate, m.mate_coordinate(s))
        return gear.centre_line_distance(np.hypot(gear.base_radius, coordinate))

    def worn(self, mesh: MeshName) -> bool:
        """Whether the teeth of ``mesh`` are worn (``wear.member`` the planets or that mesh's mate)."""
        return self.wear_depth > 0.0 and self.wear_member in ("planet", mesh)

    def wear_profile(self, mesh: MeshName, s_planet: ArrayLike) -> NDArray[np.float64]:
        """Depth (m) of the uniform wear at the contacts ``s_planet`` of ``mesh``: ``wear.depth`` times the distance
        from the pitch point over the longer side of the path of contact.

        Archard's law makes the wear depth proportional to the sliding distance under the contact pressure;
        the sliding speed of involute teeth is proportional to the distance of the contact from the pitch point
        (zero there), so a uniform wear grows linearly towards the tip and the root (the usual first
        approximation, e.g. Flodin & Andersson, Wear 207:16, 1997, at constant pressure).
        """
        m = self.geometry.mesh(mesh)
        reach = max(m.pitch_point - m.contact_start, m.contact_end - m.pitch_point)
        out: NDArray[np.float64] = self.wear_depth * np.abs(np.asarray(s_planet, dtype=float) - m.pitch_point) / reach
        return out

    def contact_width(self, mesh: MeshName, s_planet: ArrayLike, code: int = 0) -> NDArray[np.float64]:
        """Face width in contact (m): the face width less the width the damages of the pair (damage ``code``,
        :meth:`pair_stiffness`) lose at the contact section, the larger of the two where both teeth are damaged
        (:mod:`pg_sim_ros.gears.faults`)."""
        s = np.atleast_1d(np.asarray(s_planet, dtype=float))
        lost = np.zeros_like(s)
        for fault in self.pair_faults(code):
            if fault is not None:
                lost = np.maximum(lost, fault.damage.width_loss(self.contact_section(mesh, s, fault.member)))
        return self.geometry.face_width - lost

    def pair_stiffness(self, mesh: MeshName, s_planet: NDArray[np.float64], group: NDArray[np.intp],
                       code: NDArray[np.intp] | None = None) -> NDArray[np.float64]:
        """Stiffness of each tooth pair in contact, load-shared within each contact state (N/m).

        Parameters
        ----------
        mesh : {"sun", "ring"}
            Which mesh.
        s_planet : ndarray, shape (P,)
            Contact coordinates of all pairs (m).
        group : ndarray of int, shape (P,)
            Index of the contact state (table sample) each pair belongs to; pairs of one group share the
            mesh load.
        code : ndarray of int (or bool), shape (P,), optional
            Each pair's damage (with a contact width > 0): 0 healthy teeth, ``1 + i`` fault ``i`` of
            :attr:`faults` alone (True: the first fault), ``1 + F (1 + i) + j`` the planet fault ``i`` meeting the
            sun or ring fault ``j`` (F faults); default all healthy.
        """
        compliance = self.tooth_pair_compliance(mesh, s_planet)
        width = np.full_like(s_planet, self.geometry.face_width)
        codes = np.zeros(s_planet.size, dtype=np.intp) if code is None else np.asarray(code, dtype=np.intp)
        for value in np.unique(codes[codes > 0]).tolist():
            damaged = codes == value
            compliance[damaged] = self.tooth_pair_compliance(mesh, s_planet[damaged], value)
            width[damaged] = self.contact_width(mesh, s_planet[damaged], value)
        if self.contact_model == "hertz":
            return 1.0 / (compliance + 1.0 / hertz_contact_stiffness(self.youngs_modulus, self.poisson_ratio, width))
        return self._fractal_fixed_point(mesh, s_planet, group, compliance, width)

    def _fractal_fixed_point(self, mesh: MeshName, s_planet: NDArray[np.float64], group: NDArray[np.intp],
                             compliance: NDArray[np.float64], width: NDArray[np.float64]) -> NDArray[np.float64]:
        """Solve load shares x_i = k_i(x_i W) / sum_group k_j(x_j W) with the fractal contact stiffness.

        The plain iteration contracts only by about D / (3 - D) per step for rough sets (the contact stiffness
        grows almost linearly with the load), so every third step is accelerated component-wise by Aitken's
        delta-squared extrapolation (each contact state is an independent small problem).
        """
        m: Mesh = self.geometry.mesh(mesh)
        rho_planet, rho_mate = m.curvature_radii(s_planet)
        radius = equivalent_radius(rho_planet, rho_mate, internal=m.internal)
        groups = int(group.max()) + 1

        def pair_stiffness(share: NDArray[np.float64]) -> NDArray[np.float64]:
            try:
                contact = fractal_contact_stiffness(self.mesh_load * share, radius, width, self.surface,
                                                    yield_strength=self.yield_strength,
                                                    composite_modulus=self.composite_modulus,
                                                    spot_scale=self.spot_scale(width))
            except ValueError as exc:
                raise ModelError(f"{mesh}-planet mesh: {exc}") from None
            return 1.0 / (compliance + 1.0 / contact)

        def shares_of(stiffness: NDArray[np.float64]) -> NDArray[np.float64]:
            return stiffness / np.bincount(group, weights=stiffness, minlength=groups)[group]

        share = shares_of(1.0 / compliance)               # start: rigid contact
        change = np.inf
        for _ in range(_FIXED_POINT_MAX_ITERATIONS):
            first = shares_of(pair_stiffness(share))
            second = shares_of(pair_stiffness(first))
            change = float(np.max(np.abs(second - first)))
            if change < _FIXED_POINT_TOLERANCE:
                return pair_stiffness(second)
            curvature = second - 2.0 * first + share
            safe = np.abs(curvature) > 1e-300
            step = np.where(safe, (second - first) ** 2 / np.where(safe, curvature, 1.0), 0.0)
            share = shares_of(np.clip(second - step, 1e-6, 1.0))
        raise ModelError(f"{mesh}-planet mesh: load sharing with fractal contact did not converge "
                         f"(last change of a load share {change:.2e}) for roughness.D = "
                         f"{self.surface.fractal_dimension}, roughness.G = {self.surface.roughness_amplitude} m")

    def _pairs(self, mesh: MeshName, theta: NDArray[np.float64], planet_index: int
               ) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64], NDArray[np.intp]]:
        """The tooth pairs in contact at rotations ``theta``: sample, planet tooth, contact coordinate and the
        pair's damage code (:meth:`pair_stiffness`)."""
        m = self.geometry.mesh(mesh)
        s = self.geometry.contact_coordinates(theta, mesh, planet_index)
        sample, tooth = np.nonzero((s >= m.contact_start) & (s <= m.contact_end))
        planet_fault = np.full(sample.size, -1)
        mate_fault = np.full(sample.size, -1)
        mates = None
        for i, fault in enumerate(self.faults):
            if not fault.on(mesh, planet_index):
                continue
            if fault.member == "planet":
                planet_fault[tooth == fault.tooth] = i
            else:
                mates = self.geometry.mate_tooth(theta, mesh, planet_index) if mates is None else mates
                mate_fault[mates[sample, tooth] == fault.tooth] = i
        count = len(self.faults)
        code = np.where(mate_fault < 0, planet_fault + 1,
                        np.where(planet_fault < 0, mate_fault + 1, 1 + count * (1 + planet_fault) + mate_fault))
        return sample, tooth, s[sample, tooth], code

    def _loaded_pairs(self, mesh: MeshName, theta: NDArray[np.float64], planet_index: int
                      ) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
        """The pairs that carry load at rotations ``theta``: sample, contact coordinate and stiffness (N/m)."""
        sample, _, s, code = self._pairs(mesh, theta, planet_index)
        if code.any():
            # a faulty pair without contact width (missing tooth, contact inside a spall across the face)
            # carries no load: it leaves the pairs in contact
            keep = np.ones(sample.size, dtype=bool)
            for value in np.unique(code[code > 0]).tolist():
                damaged = code == value
                keep[damaged] = self.contact_width(mesh, s[damaged], value) > 0.0
            sample, s, code = sample[keep], s[keep], code[keep]
        return sample, s, self.pair_stiffness(mesh, s, sample, code)

    def mesh_stiffness(self, mesh: MeshName, theta: ArrayLike, planet_index: int = 0) -> NDArray[np.float64]:
        """Mesh stiffness of one planet's ``mesh`` at planet rotations ``theta`` (rad, unwrapped: a damaged sun
        or ring tooth meets the planet once in several revolutions) (N/m)."""
        return self.mesh_state(mesh, theta, planet_index)[0]

    def mesh_state(self, mesh: MeshName, theta: ArrayLike, planet_index: int = 0
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mesh stiffness (N/m) and wear excitation (m) of one planet's ``mesh`` at rotations ``theta`` (rad).

        The wear excitation is the displacement the worn profiles take away from the mesh: with pair stiffnesses
        ``k_i`` and wear depths ``e_i`` the mesh force is ``sum k_i (delta - e_i) = k (delta - e)``,
        ``e = sum k_i e_i / sum k_i`` (exact while every pair stays in contact, i.e. the wear is shallower than
        the mesh deflection; 0 where no pair carries load).
        """
        theta = np.atleast_1d(np.asarray(theta, dtype=float))
        sample, s, pairs = self._loaded_pairs(mesh, theta, planet_index)
        stiffness = np.bincount(sample, weights=pairs, minlength=theta.size)
        wear = np.zeros(theta.size)
        if self.worn(mesh):
            weighted = np.bincount(sample, weights=pairs * self.wear_profile(mesh, s), minlength=theta.size)
            np.divide(weighted, stiffness, out=wear, where=stiffness > 0.0)
        return stiffness, wear

    def contact_events(self) -> NDArray[np.float64]:
        """Planet rotations (rad, sorted, in [0, P), P the period) at which any mesh's stiffness is not smooth.

        Every planet tooth's flank enters and leaves contact with the sun and with the ring
        (:meth:`~pg_sim_ros.geometry.PlanetaryGeometry.engagement`, for every planet's mesh phase) in every
        revolution of the period, and the contact on the faulty tooth crosses the damage's contact edges (e.g. the
        pit's at ``u -+ R_p``), where the width loss and the section properties of the bending path start or stop
        changing.
        """
        g = self.geometry
        period = _TWO_PI * self.revolutions
        events = [angle + _TWO_PI * turn for mesh in ("sun", "ring") for n in range(g.planet_count)
                  for k in range(g.planet.teeth) for angle in g.engagement(mesh, n, k)
                  for turn in range(self.revolutions)]
        for fault in self.faults:
            events += self._damage_edges(fault)
        events += self._pitch_passages()
        out = np.sort(np.mod(events, period))
        out = out[np.concatenate([[True], np.diff(out) > _EVENT_TOLERANCE])]
        if out.size > 1 and out[-1] - out[0] > period - _EVENT_TOLERANCE:
            out = out[:-1]
        return out

    def faulty(self, mesh: MeshName, planet_index: int) -> bool:
        """Whether planet ``planet_index``'s ``mesh`` can hold a faulty tooth."""
        return any(fault.on(mesh, planet_index) for fault in self.faults)

    def faulty_engagements(self, fault: ToothFault) -> list[tuple[MeshName, int, int, float, float]]:
        """Every engagement of the tooth of ``fault`` in one period of its own: ``(mesh, planet index, planet
        tooth, start, end)`` (:meth:`~pg_sim_ros.gears.geometry.PlanetaryGeometry.tooth_engagements`)."""
        return [(mesh, *engagement) for mesh in fault.meshes
                for engagement in self.geometry.tooth_engagements(fault.member, fault.tooth, mesh, fault.planet)]

    def _pitch_passages(self) -> list[float]:
        """Rotations at which the contacts of worn meshes cross the pitch point (the wear profile's kink)."""
        g = self.geometry
        out = []
        for mesh in ("sun", "ring"):
            if not self.worn(mesh):
                continue
            pitch = g.mesh(mesh).pitch_point
            for n in range(g.planet_count):
                for k in range(g.planet.teeth):
                    start, end = g.engagement(mesh, n, k)
                    s0, s1 = g.contact_coordinates(np.array([start, end]), mesh, n)[:, k]   # linear in theta
                    out += [start + (pitch - s0) / (s1 - s0) * (end - start) + _TWO_PI * turn
                            for turn in range(self.revolutions)]
        return out

    def _damage_edges(self, fault: ToothFault) -> list[float]:
        """Rotations at which the contact section on the tooth of ``fault`` crosses its damage's contact edges
        (rad), in every one of its periods within the model's."""
        from scipy.optimize import brentq   # here, not at import: scipy.optimize costs 0.6 s of every start-up

        g = self.geometry
        edges = []
        for mesh, n, k, start, end in self.faulty_engagements(fault):
            def section(theta: float, mesh: MeshName = mesh, n: int = n, k: int = k) -> float:
                s = g.contact_coordinates(np.array([theta]), mesh, n)[0, k]
                return float(self.contact_section(mesh, s, fault.member))

            grid = np.linspace(start, end, 65)
            sections = np.array([section(t) for t in grid])
            for edge in fault.damage.contact_edges:
                values = sections - edge
                for i in np.flatnonzero(values[:-1] * values[1:] < 0.0):
                    edges.append(float(brentq(lambda t: section(t) - edge, grid[i], grid[i + 1], xtol=1e-15)))
        own = _TWO_PI * g.stiffness_period(fault.member)
        return [edge + own * turn for edge in edges for turn in range(round(_TWO_PI * self.revolutions / own))]

    def pieces(self) -> tuple[PiecewiseStiffness, PiecewiseStiffness, PiecewiseStiffness | None,
                              PiecewiseStiffness, tuple[PiecewiseStiffness, ...]]:
        """Both meshes of every planet, the reference planet's healthy meshes, the wear excitation, every mesh
        healthy and every mesh with each fault alone, as smooth pieces between the contact events over one period
        (module notes).

        Returns
        -------
        meshes : PiecewiseStiffness
            Rows: sun–planet meshes of planets 1..N, then ring–planet meshes of planets 1..N (N/m).
        healthy : PiecewiseStiffness
            Rows: the sun and ring mesh of the reference planet (the first fault's, or planet 1) without the faults
            (N/m).
        wear : PiecewiseStiffness or None
            The wear excitation of every mesh (:meth:`mesh_state`), rows as ``meshes`` (m); None without wear.
        healthy_rows : PiecewiseStiffness
            Rows as ``meshes``, without the faults (N/m).
        alone : tuple of PiecewiseStiffness
            Per fault of :attr:`faults`, rows as ``meshes`` with that fault alone (N/m); ``(meshes,)`` with one.
        """
        geometry = self.geometry
        breaks = self.contact_events()
        nodes = np.cos(np.pi * (np.arange(self.piece_nodes) + 0.5) / self.piece_nodes)
        period = _TWO_PI * self.revolutions
        bounds = np.append(breaks, breaks[0] + period)
        lo, hi = bounds[:-1, None], bounds[1:, None]
        theta = np.mod(0.5 * (lo + hi) + 0.5 * (hi - lo) * nodes[None, :], period).ravel()
        # the healthy meshes repeat every revolution: evaluate them once per distinct angle of the revolution
        angles, where = np.unique(np.mod(theta, _TWO_PI), return_inverse=True)
        healthy = self.healthy()
        by_phase: dict[tuple[str, float], tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

        def healthy_values(mesh: MeshName, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
            key = (mesh, geometry.sun_phase(n))
            if key not in by_phase:
                stiffness, wear = healthy.mesh_state(mesh, angles, n)
                by_phase[key] = (stiffness[where], wear[where])
            return by_phase[key]

        def values(model: MeshModel, mesh: MeshName, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
            stiffness, wear = healthy_values(mesh, n)
            if model.faulty(mesh, n):
                sample, _, _, code = model._pairs(mesh, theta, n)
                touched = np.unique(sample[code > 0])
                stiffness, wear = stiffness.copy(), wear.copy()
                stiffness[touched], wear[touched] = model.mesh_state(mesh, theta[touched], n)
            return stiffness, wear

        shape = (bounds.size - 1, nodes.size)
        meshes = [(mesh, n) for mesh in ("sun", "ring") for n in range(geometry.planet_count)]

        def fit(rows: list[NDArray[np.float64]]) -> PiecewiseStiffness:
            return PiecewiseStiffness.fit(bounds, nodes, np.stack([row.reshape(shape) for row in rows]))

        rows = [values(self, mesh, n) for mesh, n in meshes]
        combined = fit([k for k, _ in rows])
        alone = (combined,) if len(self.faults) == 1 else tuple(
            fit([values(self.alone(i), mesh, n)[0] for mesh, n in meshes]) for i in range(len(self.faults)))
        reference = self.pit_planet
        worn = self.worn("sun") or self.worn("ring")
        return (combined, fit([healthy_values(mesh, reference)[0] for mesh in ("sun", "ring")]),
                fit([e for _, e in rows]) if worn else None, fit([healthy_values(mesh, n)[0] for mesh, n in meshes]),
                alone)

    def tables(self, samples: int | None = None, *, cached: bool = False) -> MeshStiffnessTables:
        """Both meshes of every planet over one period: the pieces, and their values at ``samples`` uniform
        points (default ``revolutions * Zp * points_per_mesh``); ``cached``: the pieces from the disk cache
        (module notes) when there, else computed and stored."""
        geometry = self.geometry
        mesh_periods = self.revolutions * geometry.planet.teeth
        samples = samples or mesh_periods * self.points_per_mesh
        pieces, healthy, wear, healthy_rows, alone = _cached_pieces(self) if cached else self.pieces()
        theta = pieces.period * np.arange(samples) / samples
        values = pieces(theta)
        reference = healthy(theta)
        count = geometry.planet_count
        first = self.faults[0] if self.faults else None
        return MeshStiffnessTables(
            theta=theta, sun=values[:count], ring=values[count:], sun_healthy=reference[0],
            ring_healthy=reference[1], points_per_mesh=samples / mesh_periods,
            contact_ratios=(geometry.sun_mesh.contact_ratio, geometry.ring_mesh.contact_ratio),
            pit_planet=first.planet if first else None, pit_flank=first.flank if first else None,
            pieces=pieces, healthy_pieces=healthy, fault_member=first.member if first else None, wear=wear,
            faults=self.faults, healthy_rows=healthy_rows, alone=alone)


def mesh_stiffness_tables(values: Mapping[str, Any], samples: int | None = None) -> MeshStiffnessTables:
    """TVMS of the configuration ``values`` (a validated :class:`~pg_sim_ros.config.Config`), sampled at
    ``samples`` points per period (default ``tvms.points_per_mesh`` per mesh period); the pieces come from the
    disk cache when computed before (module notes)."""
    return MeshModel.from_values(values).tables(samples, cached=True)


_Pieces = tuple[PiecewiseStiffness, PiecewiseStiffness, PiecewiseStiffness | None, PiecewiseStiffness,
                tuple[PiecewiseStiffness, ...]]


def _cached_pieces(model: MeshModel) -> _Pieces:
    """:meth:`MeshModel.pieces` of ``model``, read from the disk cache when computed before, else computed and
    stored (:mod:`.piece_cache`)."""
    count = len(model.faults)
    each = [f"alone{i}" for i in range(count)] if count > 1 else []   # one fault: its pieces are the combined
    worn = model.worn("sun") or model.worn("ring")
    stored = load_pieces(model, ["combined", "healthy", "healthy_rows", *(["wear"] if worn else []), *each])
    if stored is not None:
        combined = stored["combined"]
        alone = (combined,) if count == 1 else tuple(stored[name] for name in each)
        return combined, stored["healthy"], stored.get("wear"), stored["healthy_rows"], alone
    pieces = model.pieces()
    combined, healthy, wear, healthy_rows, alone = pieces
    store_pieces(model, {"combined": combined, "healthy": healthy, "healthy_rows": healthy_rows,
                         **({"wear": wear} if wear is not None else {}), **dict(zip(each, alone))})
    return pieces
