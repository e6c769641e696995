"""The nonlinear, time-varying dynamic model of one configuration, assembled for the solver.

It joins the Lin & Parker matrices (:mod:`pg_sim_ros.dynamics.matrices`), the body properties
(:mod:`pg_sim_ros.dynamics.bodies`) and the mesh-stiffness tables (:mod:`pg_sim_ros.gears.stiffness`) into the
equation of motion of PHYSICS.md section 3, written in the frame rotating with the mean carrier speed ``Omega_c``::

    M q'' + (C_s + Omega_c G) q' + (K_s - Omega_c^2 K_Omega) q = f - sum_j F_j a_j

with ``j`` over the ``2N`` meshes (sun-planet 1..N, then ring-planet 1..N), ``a_j`` the mesh-deflection rows,
``delta_j = a_j . q + e_j(t)`` and the mesh force

    F_j = k_j(theta) g(delta_j, b_j) + c_j delta_j'   while in contact (|delta_j| > b_j), else 0,

``g`` the backlash dead zone (``delta - b``, ``0``, ``delta + b``), ``b_j`` half the backlash, ``k_j`` the TVMS of
that planet's mesh at the planet's rotation ``theta`` relative to the carrier, ``e_j = E_j sin(Zp theta -
2 pi phase_n + gamma_j)`` the static transmission error following the planet's mesh phase (``Zp theta`` advances
by 2 pi per mesh period, so ``e`` oscillates at ``f_m`` [1]_), and ``c_j = 2 zeta sqrt(k_mean m_eq)`` with
``m_eq`` the pair's equivalent torsional mass ``1 / (r_b1^2 / I_1 + r_b2^2 / I_2)``.

Centrifugal preload: alone, the linearised centripetal term ``-Omega_c^2 m_p eta_n^2 / 2`` of each planet makes
the free rigid-body rotation (``eta_n = u_c``) spuriously unstable (it grew about 4 /s in a test run). In the
exact potential ``-m_p Omega_c^2 |r_p|^2 / 2 + k_p |r_p - r_pin(theta_c)|^2 / 2`` the pin, pulled outwards by the
planet's centrifugal force ``k_p d_0 = m_p Omega_c^2 (a + d_0)``, moves inwards by ``a theta_c^2 / 2`` as the
carrier turns; expanding to second order gives a geometric stiffness ``k_p d_0 / a = k_p m_p Omega_c^2 / (k_p -
m_p Omega_c^2)`` on ``u_c`` per planet, with which the rigid rotation is an exact zero mode again (its planet
translation ``eta_n = (1 + d_0 / a) u_c`` differs from the rigid kinematics by ``d_0 / a`` ~ 1e-6).

Drive (the paper's rig has a speed-controlled motor on the sun and a powder brake on the carrier): the sun
receives the input torque ``T_in`` minus ``(J / tau) (omega_s - Omega_s)``, a proportional speed controller of
time constant ``tau`` (``operating.speed_control_time``) with ``J`` the train's inertia referred to the sun;
the carrier carries the constant load torque that balances ``T_in`` in the rigid-body rotation (``-T_in (1 +
Zr / Zs)``). The ring's torsional support holds the reaction. Support damping: every bearing and torsional
spring has ``c = 2 zeta_s sqrt(k m)``.

Prescribed speed changes: ``q`` is measured from the nominal rigid-body motion, ``rho theta_s(t)`` with ``rho``
the rigid mode per radian of the sun. When the nominal sun speed changes at ``alpha_s`` (rad/s^2) the motion
adds the inertia load ``-M rho alpha_s``; the speed-controlled motor that makes the train follow its profile
supplies the train's inertia torque ``J alpha_s`` on the sun (ideal feed-forward; the brake's load stays
constant). Together, :attr:`DynamicModel.acceleration_load` ``alpha_s``: no net load on the rigid-body rotation
(``rho . (J e_s / r_s - M rho) = J - J = 0``), and each mesh carries the inertia torque of the members it
drives, e.g. the sun meshes ``(J - I_s) alpha_s`` in all.

References
----------
.. [1] R. Li, X. Xiong, J. Ma, M. Zou, Actuators 13(1):1, 2024, Sec. 4. https://doi.org/10.3390/act13010001
.. [2] J. Lin, R. G. Parker, J. Vib. Acoust. 121:316-321, 1999. https://doi.org/10.1115/1.2893982
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from pg_analysis.kinematics import PlanetaryKinematics

from ..errors import ConfigError, ModelError
from ..gears.geometry import PlanetaryGeometry
from ..gears.pieces import PiecewiseStiffness
from ..gears.stiffness import MeshStiffnessTables, mesh_stiffness_tables
from .bodies import lumped_parameters
from .matrices import (
    CENTRAL_BODIES,
    LumpedParameters,
    bearing_deflection_vectors,
    body_slice,
    centripetal_matrix,
    gyroscopic_matrix,
    mass_matrix,
    mesh_deflection_vectors,
    planet_slice,
    support_stiffness_matrix,
)
from .reads import ReadMemo

__all__ = ["DynamicModel", "MESHES", "linear_parameters", "mean_mesh_stiffness"]

MESHES = ("sun_planet", "ring_planet")


@dataclass(frozen=True)
class DynamicModel:
    """Everything the solver needs of one configuration, as arrays in SI units.

    Attributes
    ----------
    values : mapping
        The validated configuration it was built from.
    geometry : PlanetaryGeometry
        Gear set.
    kinematics : PlanetaryKinematics
        Speeds and characteristic frequencies at ``operating.sun_speed_rpm``.
    params : LumpedParameters
        Linear model with the mean (or overridden) mesh stiffnesses.
    tables : MeshStiffnessTables
        TVMS tables (constant rows where ``mesh.*.stiffness`` is set).
    mass : ndarray, shape (n,)
        Diagonal of ``M`` (kg).
    stiffness : ndarray, shape (n, n)
        ``K_s - Omega_c^2 K_Omega`` (N/m): supports and the centripetal softening.
    damping : ndarray, shape (n, n)
        ``C_s + Omega_c G`` (N s/m): support damping, the speed controller and the gyroscopic terms.
    force : ndarray, shape (n,)
        Constant generalised forces ``f`` (N): input torque and carrier load.
    mesh_rows : ndarray, shape (2N, n)
        Deflection rows ``a_j`` (sun meshes, then ring meshes).
    mesh_pieces : PiecewiseStiffness
        ``k_j`` over one planet revolution relative to the carrier (N/m), 2N rows: smooth pieces between the
        contact events (constant rows where ``mesh.*.stiffness`` is set).
    wear_pieces : PiecewiseStiffness or None
        The wear excitation ``e_j`` of worn teeth (m) on the same pieces (``wear.*``), None without wear.
    half_backlash, mesh_damping, error_amplitude, error_phase : ndarray, shape (2N,)
        ``b_j`` (m), ``c_j`` (N s/m), ``E_j`` (m), ``gamma_j - 2 pi phase_n`` (rad).
    contact_side : ndarray, shape (2N,)
        +1 or -1: the sign of ``delta_j`` on the loaded flank under the drive torque. The mesh rows follow
        Lin & Parker's sign convention [2]_, in which a planet's sun and ring mesh forces balance its spin
        (``F_s + F_r = 0``), so the ring meshes carry load at ``delta < -b``; the dead zone is odd, so only
        this bookkeeping depends on it.
    static_state : ndarray, shape (n,)
        Static equilibrium ``q`` under the mean mesh stiffness (m), with no rigid-body component.
    static_deflection : ndarray, shape (2N,)
        ``|delta_j| - b_j - mean(e_j)`` at the static equilibrium (m), all > 0: the elastic deflection.
    rigid_mode : ndarray, shape (n,)
        The rigid-body rotation, scaled to one radian of the sun (m).
    train_inertia : float
        ``J`` of the rigid-body rotation referred to the sun (kg m^2).
    """

    values: Mapping[str, Any]
    geometry: PlanetaryGeometry
    kinematics: PlanetaryKinematics
    params: LumpedParameters
    tables: MeshStiffnessTables
    mass: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    damping: NDArray[np.float64]
    force: NDArray[np.float64]
    mesh_rows: NDArray[np.float64]
    mesh_pieces: PiecewiseStiffness
    wear_pieces: PiecewiseStiffness | None
    half_backlash: NDArray[np.float64]
    mesh_damping: NDArray[np.float64]
    error_amplitude: NDArray[np.float64]
    error_phase: NDArray[np.float64]
    contact_side: NDArray[np.float64]
    static_state: NDArray[np.float64]
    static_deflection: NDArray[np.float64]
    rigid_mode: NDArray[np.float64]
    train_inertia: float

    @classmethod
    def from_values(cls, values: Mapping[str, Any], tables: MeshStiffnessTables | None = None) -> DynamicModel:
        """Assemble the model of a validated configuration (``tables`` reuses already computed TVMS tables).

        What of it reads neither the speed nor the torque (the gear set, bodies, matrices and mesh terms:
        :func:`_frame`) is remembered for the last few configurations and tables by the values it read
        (:class:`~pg_sim_ros.dynamics.reads.ReadMemo`): a speed schedule's refresh, which changes only the
        speed, builds the rest. Models built from one frame share its arrays, which nothing modifies.

        Raises
        ------
        ModelError
            When the static equilibrium leaves a mesh out of contact (load too small for the transmission
            error, or a negative-definite support).
        """
        if tables is None:
            tables = mesh_stiffness_tables(values)
        frame = _FRAMES(values, tables)
        kinematics = PlanetaryKinematics.from_values(values)
        geometry, params, mesh_rows, mass = frame.geometry, frame.params, frame.mesh_rows, frame.mass
        count = geometry.planet_count
        omega_c = 2.0 * math.pi * kinematics.carrier_hz

        stiffness = frame.support - omega_c**2 * frame.centripetal
        # the planets' centrifugal preload on their pins turns with the carrier: a geometric stiffness on u_c
        # that keeps the rigid-body rotation a zero mode (see the module notes)
        k_p, m_p = params.planet.bearing_stiffness, params.planet.mass
        carrier_u = body_slice("carrier").start + 2
        stiffness[carrier_u, carrier_u] += count * k_p * m_p * omega_c**2 / (k_p - m_p * omega_c**2)
        rigid = _rigid_mode(stiffness + frame.mesh_stiffness, params)
        inertia = float(rigid @ (mass * rigid))
        sun_u = body_slice("sun").start + 2
        r_sun = params.sun.base_radius
        torque = float(values["operating.input_torque"])
        force = np.zeros(params.dof)
        force[sun_u] = torque / r_sun
        force[carrier_u] = -force[sun_u] * rigid[sun_u] / rigid[carrier_u]  # balances T_in in the rigid mode

        damping = frame.support_damping.copy()
        damping[sun_u, sun_u] += inertia / (float(values["operating.speed_control_time"]) * r_sun**2)
        damping += omega_c * frame.gyroscopic

        half_backlash, k_mean = frame.half_backlash, frame.k_mean
        linear = stiffness + frame.mesh_stiffness
        side = np.sign(mesh_rows @ _static_state(linear, force, rigid, mass))
        wear = tables.wear
        mean_wear = np.zeros(2 * count) if wear is None else wear.mean()   # the worn profiles' mean gap (m)
        static = _static_state(linear, force + mesh_rows.T @ (k_mean * side * (half_backlash + mean_wear)), rigid,
                               mass)
        approach = side * (mesh_rows @ static) - half_backlash           # of the profiles, beyond the backlash
        deflection = approach - mean_wear
        if np.any(deflection <= 0.0):
            raise ModelError(f"static equilibrium leaves mesh(es) {np.flatnonzero(deflection <= 0).tolist()} "
                             f"out of contact (|delta| - b = {deflection.tolist()} m): operating.input_torque = "
                             f"{torque:g} N*m must load every mesh")
        depth = float(values["wear.depth"])
        if wear is not None and depth >= approach[np.abs(mean_wear) > 0.0].min():
            raise ConfigError("wear.depth", f"wear.depth = {depth:g} m must stay below the worn meshes' static "
                                            f"approach {approach[np.abs(mean_wear) > 0.0].min():.3g} m at "
                                            f"operating.input_torque = {torque:g} N*m: deeper wear lifts tooth "
                                            "pairs off within a mesh, which one spring per mesh does not model")
        return cls(values=values, geometry=geometry, kinematics=kinematics, params=params, tables=tables,
                   mass=mass, stiffness=stiffness, damping=damping, force=force, mesh_rows=mesh_rows,
                   mesh_pieces=frame.pieces, wear_pieces=wear, half_backlash=half_backlash,
                   mesh_damping=frame.mesh_damping, error_amplitude=frame.error_amplitude,
                   error_phase=frame.error_phase, contact_side=side, static_state=static,
                   static_deflection=deflection, rigid_mode=rigid, train_inertia=inertia)

    @property
    def dof(self) -> int:
        """Number of degrees of freedom ``3 (N + 3)``."""
        return self.params.dof

    @property
    def planet_rate(self) -> float:
        """Planet rotation rate relative to the carrier (rad/s): ``2 pi f_m / Zp``."""
        return 2.0 * math.pi * self.kinematics.planet_relative_hz

    def mesh_stiffness(self, theta: float) -> NDArray[np.float64]:
        """``k_j`` (N/m) at planet rotation ``theta`` (rad); at a contact event, the value after it."""
        out: NDArray[np.float64] = self.mesh_pieces(np.array([theta]))[:, 0]
        return out

    def stiffest_matrix(self) -> NDArray[np.float64]:
        """Linear stiffness with every mesh at its largest value (N/m): bounds the natural frequencies."""
        k_max = self.mesh_pieces.extremes()[1]
        return self.stiffness + (self.mesh_rows.T * k_max) @ self.mesh_rows

    def highest_natural_frequency(self) -> float:
        """Highest undamped natural frequency (rad/s) with every mesh at its stiffest."""
        scale = 1.0 / np.sqrt(self.mass)
        return float(math.sqrt(max(np.linalg.eigvalsh(scale[:, None] * self.stiffest_matrix() * scale).max(),
                                   0.0)))

    def mean_mesh_forces(self) -> NDArray[np.float64]:
        """Static mesh forces ``k_mean g(delta, b)`` (N, signed as ``delta``) at the static equilibrium."""
        count = self.params.planet_count
        k_mean = np.repeat([self.params.sun_mesh_stiffness, self.params.ring_mesh_stiffness], count)
        out: NDArray[np.float64] = k_mean * self.contact_side * self.static_deflection
        return out

    @property
    def acceleration_load(self) -> NDArray[np.float64]:
        """Generalised forces per unit nominal sun acceleration, ``J e_s / r_s - M rho`` (N per rad/s^2): the
        motor's feed-forward of the train's inertia torque less the inertia of the accelerated rigid-body
        motion (module notes)."""
        load: NDArray[np.float64] = -self.mass * self.rigid_mode
        load[self.coordinate_index("sun", 2)] += self.train_inertia / self.params.sun.base_radius
        return load

    def coordinate_index(self, body: str, axis: int) -> int:
        """Index in ``q`` of a central body's (x, y, u)[axis] or, for ``"planetN"``, (zeta, eta, u)[axis]."""
        if body in CENTRAL_BODIES:
            return body_slice(body).start + axis  # type: ignore[arg-type]
        return planet_slice(int(body.removeprefix("planet")) - 1, self.params.planet_count).start + axis


class _Frame(NamedTuple):
    """What of a :class:`DynamicModel` depends neither on the speed nor on the input torque: a function of the
    configuration's gear set, bodies and meshes and of the TVMS tables (:func:`_frame`)."""

    geometry: PlanetaryGeometry
    pieces: PiecewiseStiffness
    params: LumpedParameters
    mesh_rows: NDArray[np.float64]
    mass: NDArray[np.float64]
    support: NDArray[np.float64]           #: K_s (N/m)
    centripetal: NDArray[np.float64]       #: K_Omega (kg)
    gyroscopic: NDArray[np.float64]        #: G (kg)
    support_damping: NDArray[np.float64]   #: C_s (N s/m)
    k_mean: NDArray[np.float64]            #: mean mesh stiffness per mesh (N/m)
    mesh_stiffness: NDArray[np.float64]    #: sum_j k_mean,j a_j a_j^T (N/m)
    half_backlash: NDArray[np.float64]
    mesh_damping: NDArray[np.float64]
    error_amplitude: NDArray[np.float64]
    error_phase: NDArray[np.float64]


def _frame(values: Mapping[str, Any], tables: MeshStiffnessTables) -> _Frame:
    """The :class:`_Frame` of a configuration with the TVMS ``tables``."""
    geometry = PlanetaryGeometry.from_values(values)
    count = geometry.planet_count
    coefficients = tables.pieces.coefficients.copy()
    means = mean_mesh_stiffness(values, tables)
    for i, mesh in enumerate(MESHES):
        if float(values[f"mesh.{mesh}.stiffness"]):
            rows = slice(i * count, (i + 1) * count)
            coefficients[rows] = 0.0
            coefficients[rows, :, 0] = means[i]
    params = lumped_parameters(geometry, values, means[0], means[1])
    sun_rows, ring_rows = mesh_deflection_vectors(params)
    mesh_rows = np.vstack([sun_rows, ring_rows])
    phases = np.array([geometry.sun_phase(n) for n in range(count)])
    k_mean = np.repeat(means, count)
    return _Frame(
        geometry=geometry, pieces=PiecewiseStiffness(breaks=tables.pieces.breaks, coefficients=coefficients),
        params=params, mesh_rows=mesh_rows, mass=np.diag(mass_matrix(params)).copy(),
        support=support_stiffness_matrix(params), centripetal=centripetal_matrix(params),
        gyroscopic=gyroscopic_matrix(params),
        support_damping=_support_damping(params, float(values["bodies.support_damping_ratio"])),
        k_mean=k_mean, mesh_stiffness=(mesh_rows.T * k_mean) @ mesh_rows,
        half_backlash=np.repeat([0.5 * float(values[f"mesh.{m}.backlash"]) for m in MESHES], count),
        mesh_damping=np.repeat([2.0 * float(values[f"mesh.{m}.damping_ratio"]) * math.sqrt(k * m_eq)
                                for m, k, m_eq in zip(MESHES, means, _equivalent_masses(params))], count),
        error_amplitude=np.repeat([float(values[f"mesh.{m}.error_amplitude"]) for m in MESHES], count),
        error_phase=np.concatenate([math.radians(float(values[f"mesh.{m}.error_phase_deg"]))
                                    - 2.0 * math.pi * phases for m in MESHES]))


#: The frames of the last few configurations and tables, by the values :func:`_frame` read: a speed schedule
#: rebuilds the model every refresh with only the speed changed (1.2 ms, of which the frame 0.8 ms, on the
#: paper set). Models built from one frame share its arrays (none of them is modified in place).
_FRAMES = ReadMemo(_frame, size=4)


def mean_mesh_stiffness(values: Mapping[str, Any], tables: MeshStiffnessTables | None = None
                        ) -> tuple[float, float]:
    """Mean sun-planet and ring-planet mesh stiffness (N/m): ``mesh.*.stiffness`` where set, else the mean of the
    healthy TVMS over a revolution (``tables``, computed when not given)."""
    overrides = [float(values[f"mesh.{mesh}.stiffness"]) for mesh in MESHES]
    if all(overrides):
        return overrides[0], overrides[1]
    healthy = (tables or mesh_stiffness_tables(values)).healthy_pieces.mean()
    return overrides[0] or float(healthy[0]), overrides[1] or float(healthy[1])


def linear_parameters(values: Mapping[str, Any]) -> LumpedParameters:
    """The linear lumped-parameter model of a configuration with its mean mesh stiffnesses: what a modal
    analysis needs, for any support configuration (no drive, so zero to several rigid-body modes)."""
    return lumped_parameters(PlanetaryGeometry.from_values(values), values, *mean_mesh_stiffness(values))


def _rigid_mode(stiffness: NDArray[np.float64], params: LumpedParameters) -> NDArray[np.float64]:
    """Null vector of the linear stiffness, scaled to one radian of the sun (u_s = r_s)."""
    scale = 1.0 / np.sqrt(np.diag(mass_matrix(params)))
    values, vectors = np.linalg.eigh(scale[:, None] * stiffness * scale)
    zero = np.abs(values) <= 1e-9 * np.abs(values).max()
    if np.count_nonzero(zero) != 1:
        raise ModelError(f"the drive needs exactly one free rigid-body rotation (sun and carrier without "
                         f"torsional support, ring held); this configuration has {np.count_nonzero(zero)}: "
                         "check bodies.*.torsional_stiffness")
    mode = scale * vectors[:, np.flatnonzero(zero)[0]]
    sun_u = body_slice("sun").start + 2
    out: NDArray[np.float64] = mode * (params.sun.base_radius / mode[sun_u])
    return out


def _static_state(stiffness: NDArray[np.float64], force: NDArray[np.float64], rigid: NDArray[np.float64],
                  mass: NDArray[np.float64]) -> NDArray[np.float64]:
    """Solve ``K q = f`` on the complement of the rigid mode (``rigid^T M q = 0``)."""
    n = force.size
    weight = mass * rigid
    bordered = np.zeros((n + 1, n + 1))
    bordered[:n, :n] = stiffness
    bordered[:n, n] = weight
    bordered[n, :n] = weight
    out: NDArray[np.float64] = np.linalg.solve(bordered, np.append(force, 0.0))[:n]
    return out


def _support_damping(params: LumpedParameters, ratio: float) -> NDArray[np.float64]:
    """``C_s``: ``2 zeta sqrt(k m)`` on every central bearing and torsional spring and on the planet bearings."""
    diagonal = np.zeros(params.dof)
    for name in CENTRAL_BODIES:
        b = params.body(name)
        translational = 2.0 * ratio * math.sqrt(b.bearing_stiffness * b.mass)
        torsional = 2.0 * ratio * math.sqrt(b.torsional_stiffness * b.inertia_over_r2)
        diagonal[body_slice(name)] = (translational, translational, torsional)
    radial, tangential = bearing_deflection_vectors(params)
    c_p = 2.0 * ratio * math.sqrt(params.planet.bearing_stiffness * params.planet.mass)
    out: NDArray[np.float64] = np.diag(diagonal) + c_p * (radial.T @ radial + tangential.T @ tangential)
    return out


def _equivalent_masses(params: LumpedParameters) -> tuple[float, float]:
    """Equivalent torsional masses ``1 / (1/m_1 + 1/m_2)`` (kg) of the sun-planet and ring-planet pairs."""
    planet = params.planet.inertia_over_r2
    return tuple(1.0 / (1.0 / body.inertia_over_r2 + 1.0 / planet)  # type: ignore[return-value]
                 for body in (params.sun, params.ring))
