"""Compliance of one gear tooth by the potential energy method (PHYSICS.md §1.1–1.3, §2).

The tooth is a non-uniform cantilever on the tooth centre line. A unit normal force at the contact, at angle
``alpha1`` to the normal of the centre line, gives at the section at distance ``y`` from the gear centre the
bending moment ``M = r_b - y cos(alpha1)``, the shear force ``cos(alpha1)`` and the axial force
``sin(alpha1)``; for the external and the internal involute alike (the lever-arm identity
``y_c cos(alpha1) - h_c sin(alpha1) = r_b`` holds on both). The compliances are

    1/k_b = ∫ M² / (E I) dy,   1/k_s = ∫ 1.2 cos²(alpha1) / (G A) dy,   1/k_a = ∫ sin²(alpha1) / (E A) dy

over the beam from its root to the contact, with ``A = 2 h L`` and ``I = (2/3) h³ L`` reduced by a damage (pit,
spall, crack, chip: :mod:`pg_sim_ros.gears.faults`) where one is present. The involute part is integrated in its
roll-angle parameter (alpha for external, gamma for internal teeth, as in [1]_, [2]_) with Gauss–Legendre
quadrature split at the damage's section breaks, all contact points at
once; the straight root segment of external teeth whose root circle lies inside the base circle (``r_f < r_b``)
is integrated the same way (its healthy integrand is a polynomial, so the quadrature is exact; the closed
forms of PHYSICS.md §1.1 are the tests' reference). ``method="quad"`` evaluates the same integrals point by
point with ``scipy.integrate.quad`` (reference and benchmark baseline).

References
----------
.. [1] D. C. H. Yang, J. Y. Lin, "Hertzian damping, tooth friction and bending elasticity in gear impact
   dynamics", J. Mech. Transm. Autom. Des. 109:189-196, 1987.
.. [2] X. Tian, "Dynamic simulation for system response of gearbox including localized gear faults",
   MSc thesis, University of Alberta, 2004.
.. [3] P. Sainsot, P. Velex, O. Duverger, "Contribution of gear body to tooth deflections — a new bidimensional
   analytical formula", J. Mech. Des. 126(4):748-752, 2004. https://doi.org/10.1115/1.1758252
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import Gear
if TYPE_CHECKING:
    from .faults import ToothDamage

__all__ = ["ToothCompliance", "tooth_compliance", "fillet_foundation_compliance", "SAINSOT_COEFFICIENTS"]

#: Sainsot, Velex & Duverger (2004) polynomial coefficients (A, B, C, D, E, F) of L*, M*, P*, Q*.
SAINSOT_COEFFICIENTS: dict[str, tuple[float, float, float, float, float, float]] = {
    "L": (-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045),
    "M": (60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086),
    "P": (-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236),
    "Q": (-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904),
}

Method = Literal["gauss", "quad"]


@dataclass(frozen=True)
class ToothCompliance:
    """Compliance terms of one tooth for an array of contact points (m/N)."""

    bending: NDArray[np.float64]
    shear: NDArray[np.float64]
    axial: NDArray[np.float64]
    foundation: NDArray[np.float64]

    @property
    def total(self) -> NDArray[np.float64]:
        """Sum of the terms (m/N)."""
        return self.bending + self.shear + self.axial + self.foundation


@dataclass(frozen=True)
class _Beam:
    """Parametrisation of one part of the tooth beam: half thickness h(p), centre-line distance y(p) and
    dy/dp, for a parameter p (roll angle or y itself)."""

    gear: Gear
    part: Literal["external", "internal", "root"]

    def evaluate(self, p: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        rb = self.gear.base_radius
        a2 = self.gear.base_half_angle
        if self.part == "external":      # alpha from -alpha1 (contact) to alpha2 (base circle)
            lever = a2 - p
            h = rb * (np.sin(p) + lever * np.cos(p))
            y = rb * (np.cos(p) - lever * np.sin(p))
            dy = rb * lever * np.cos(p)
        elif self.part == "internal":    # gamma from alpha1 (contact) to gamma_f (root circle)
            lever = p - a2
            h = rb * (np.sin(p) - lever * np.cos(p))
            y = rb * (np.cos(p) + lever * np.sin(p))
            dy = rb * lever * np.cos(p)
        else:                            # straight root segment, parameter y itself
            h = np.full_like(p, rb * math.sin(a2))
            y = p
            dy = np.ones_like(p)
        return h, y, dy

    def parameter_of(self, y: float, lo: float, hi: float) -> float:
        """Parameter value of the section at ``y`` (clipped to [lo, hi]; y is monotonic in p)."""
        if self.part == "root":
            return min(max(y, lo), hi)
        f = lambda p: float(self.evaluate(np.array(p))[1]) - y  # noqa: E731
        f_lo, f_hi = f(lo), f(hi)
        if f_lo * f_hi > 0.0:
            return lo if abs(f_lo) < abs(f_hi) else hi
        from scipy.optimize import brentq   # here, not at import: scipy.optimize costs 0.6 s of every start-up

        return float(brentq(f, lo, hi, xtol=1e-15))


@lru_cache(maxsize=32)
def _gauss_legendre(nodes: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return np.polynomial.legendre.leggauss(nodes)


def _densities(beam: _Beam, p: NDArray[np.float64], cos_a1: NDArray[np.float64], sin_a1: NDArray[np.float64],
               youngs_modulus: float, shear_modulus: float, face_width: float, damage: ToothDamage | None
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Bending, shear and axial compliance per unit parameter at parameter values ``p`` (broadcast)."""
    h, y, dy = beam.evaluate(p)
    if damage is None:
        area, moment = 2.0 * h * face_width, (2.0 / 3.0) * h ** 3 * face_width
    else:
        area, moment = damage.section(h, y, face_width)
    rb = beam.gear.base_radius
    bending = (rb - y * cos_a1) ** 2 / (youngs_modulus * moment) * dy
    shear = 1.2 * cos_a1 ** 2 / (shear_modulus * area) * dy
    axial = sin_a1 ** 2 / (youngs_modulus * area) * dy
    return bending, shear, axial


def _integrate(beam: _Beam, lower: NDArray[np.float64], upper: NDArray[np.float64], cos_a1: NDArray[np.float64],
               sin_a1: NDArray[np.float64], breakpoints: list[float], *, youngs_modulus: float,
               shear_modulus: float, face_width: float, damage: ToothDamage | None, nodes: int, method: Method
               ) -> NDArray[np.float64]:
    """Integrate the three densities from ``lower`` to ``upper`` (per point); returns shape (3, P)."""
    if method == "quad":
        from scipy.integrate import quad   # here, not at import: scipy.integrate costs 0.6 s of every start-up

        out = np.empty((3, lower.size))
        for i in range(lower.size):
            margin = 1e-12 * (upper[i] - lower[i])
            inner = [b for b in breakpoints if lower[i] + margin < b < upper[i] - margin]
            for term in range(3):
                def density(p: float, term: int = term) -> float:
                    return float(_densities(beam, np.array(p), cos_a1[i], sin_a1[i], youngs_modulus,
                                            shear_modulus, face_width, damage)[term])
                out[term, i] = quad(density, lower[i], upper[i], points=inner or None, epsabs=0.0,
                                    epsrel=1e-11, limit=200)[0]
        return out
    edges = [lower] + [np.clip(b, lower, upper) for b in sorted(breakpoints)] + [upper]
    x, w = _gauss_legendre(nodes)
    total = np.zeros((3, lower.size))
    for a, b in zip(edges[:-1], edges[1:]):
        half = 0.5 * (b - a)
        p = (0.5 * (a + b))[:, None] + half[:, None] * x[None, :]
        dens = _densities(beam, p, cos_a1[:, None], sin_a1[:, None], youngs_modulus, shear_modulus,
                          face_width, damage)
        for term in range(3):
            total[term] += half * (dens[term] @ w)
    return total


def fillet_foundation_compliance(gear: Gear, load_angle: ArrayLike, *, youngs_modulus: float, face_width: float,
                                 bore_radius_ratio: float) -> NDArray[np.float64]:
    """Fillet-foundation compliance of an external tooth, Sainsot et al. (2004) [3]_ (m/N).

        1/k_f = cos²(alpha1) / (E L) [L* (u_f/S_f)² + M* (u_f/S_f) + P* (1 + Q* tan²(alpha1))]

    with u_f = r_b / cos(alpha1) - r_f, S_f = 2 r_f theta_f, theta_f = alpha3 (straight-root idealisation) and
    h_f = r_f / r_int = 1 / ``bore_radius_ratio``. Warns outside the fit's validity (1.4 <= h_f <= 7,
    0.01 <= theta_f <= 0.12 rad).
    """
    if gear.internal:
        raise ValueError("the Sainsot foundation formula is for external gear bodies; the ring rim is rigid")
    a1 = np.asarray(load_angle, dtype=float)
    rf = gear.root_radius
    theta_f = gear.root_half_angle
    h_f = 1.0 / bore_radius_ratio
    if not (1.4 <= h_f <= 7.0 and 0.01 <= theta_f <= 0.12):
        warnings.warn(f"Sainsot foundation formula used outside its fit (h_f = {h_f:.3f}, theta_f = "
                      f"{theta_f:.4f} rad; valid 1.4..7 and 0.01..0.12) for a {gear.teeth}-tooth gear",
                      RuntimeWarning, stacklevel=2)

    def coefficient(name: str) -> float:
        a, b, c, d, e, f = SAINSOT_COEFFICIENTS[name]
        return a / theta_f ** 2 + b * h_f ** 2 + c * h_f / theta_f + d / theta_f + e * h_f + f

    ratio = (gear.base_radius / np.cos(a1) - rf) / (2.0 * rf * theta_f)
    bracket = (coefficient("L") * ratio ** 2 + coefficient("M") * ratio
               + coefficient("P") * (1.0 + coefficient("Q") * np.tan(a1) ** 2))
    return np.cos(a1) ** 2 / (youngs_modulus * face_width) * bracket


def tooth_compliance(gear: Gear, load_angle: ArrayLike, *, youngs_modulus: float, poisson_ratio: float,
                     face_width: float, bore_radius_ratio: float, nodes: int = 24,
                     damage: ToothDamage | None = None,
                     method: Method = "gauss") -> ToothCompliance:
    """Bending, shear, axial and foundation compliance of one tooth loaded at angles ``load_angle`` (m/N).

    Parameters
    ----------
    gear : Gear
        The tooth's gear (external or internal).
    load_angle : array_like
        alpha1 of each contact point (rad), from :meth:`Mesh.load_angle`.
    youngs_modulus, poisson_ratio : float
        E (Pa) and nu (-).
    face_width : float
        L (m).
    bore_radius_ratio : float
        r_int / r_f of an external gear body (Sainsot foundation); the ring rim is taken as rigid.
    nodes : int
        Gauss–Legendre nodes per integration segment.
    damage : ToothDamage, optional
        A pit, spall, root crack or chip on this tooth's loaded flank (:mod:`pg_sim_ros.gears.faults`).
    method : {"gauss", "quad"}
        Vectorised Gauss–Legendre, or point-by-point adaptive quadrature (reference).
    """
    a1 = np.atleast_1d(np.asarray(load_angle, dtype=float))
    cos_a1, sin_a1 = np.cos(a1), np.sin(a1)
    shear_modulus = youngs_modulus / (2.0 * (1.0 + poisson_ratio))
    kw = dict(youngs_modulus=youngs_modulus, shear_modulus=shear_modulus, face_width=face_width, damage=damage,
              nodes=nodes, method=method)
    if gear.internal:
        beam = _Beam(gear, "internal")
        gamma_f = gear.base_half_angle + math.tan(math.acos(gear.base_radius / gear.root_radius))
        lower, upper = a1, np.full_like(a1, gamma_f)
    else:
        beam = _Beam(gear, "external")
        lower, upper = -a1, np.full_like(a1, gear.base_half_angle)
    breaks = _damage_breakpoints(beam, damage, float(lower.min()), float(upper.max()))
    terms = _integrate(beam, lower, upper, cos_a1, sin_a1, breaks, **kw)
    if gear.internal:
        foundation = np.zeros_like(a1)
    else:
        if gear.root_radius < gear.base_radius:
            root = _Beam(gear, "root")
            y_lo = np.full_like(a1, gear.beam_root_distance)
            y_hi = np.full_like(a1, gear.base_radius * math.cos(gear.base_half_angle))
            breaks = _damage_breakpoints(root, damage, float(y_lo[0]), float(y_hi[0]))
            terms = terms + _integrate(root, y_lo, y_hi, cos_a1, sin_a1, breaks, **kw)
        foundation = fillet_foundation_compliance(gear, a1, youngs_modulus=youngs_modulus, face_width=face_width,
                                                  bore_radius_ratio=bore_radius_ratio)
    return ToothCompliance(bending=terms[0], shear=terms[1], axial=terms[2], foundation=foundation)


def _damage_breakpoints(beam: _Beam, damage: ToothDamage | None, lo: float, hi: float) -> list[float]:
    """Parameter values of the damage's section breaks (pit edges and depth-rule kink, crack limit section,
    chip edge) within [lo, hi]."""
    if damage is None:
        return []
    return [beam.parameter_of(y, lo, hi) for y in damage.section_breaks]
