"""Tooth root crack for the potential energy method: the cracked section's area and second moment.

A straight crack starts at the root of the loaded flank (at the base circle, where the involute beam starts and
the half thickness is ``h_c = r_b sin(alpha2)``) and runs into the tooth at the angle ``nu`` to the tooth centre
line (the crack intersection angle of Tian, Wu et al. and Chen & Shao): its tip lies ``q sin(nu)`` inside the
loaded flank's root point, at the distance

    h_q = h_c - q sin(nu)

from the centre line (``q`` the crack depth). The material on the loaded side beyond ``h_q`` no longer carries
the bending load in every section thicker than ``h_q`` (the sections from the root up to the flank point whose
half thickness equals ``h_q``, section ``y_q``); there the effective section runs from the other flank to
``h_q`` [1]_ [2]_:

    A(y) = (h(y) + h_q) L,     I(y) = (h(y) + h_q)³ L / 12     for h(y) > h_q,
    A(y) = 2 h(y) L,           I(y) = (2/3) h(y)³ L            above (h(y) <= h_q),

continuous at ``y_q``. The bending moment keeps its lever arm about the centre line (the neutral axis shift of
the cracked section is neglected, as in [1]_ [2]_), and the fillet-foundation and contact terms are those of the
healthy tooth. A crack through the face width (Chen & Shao's uniform depth along the width) is modelled; a crack
tip beyond the centre line (``h_q < 0``, the second case of [2]_, [3]_) is rejected: use the missing tooth for a
tooth close to breaking off.

References
----------
.. [1] X. Tian, "Dynamic simulation for system response of gearbox including localized gear faults", MSc
   thesis, University of Alberta, 2004, Ch. 2 (cracked tooth by the potential energy method).
.. [2] S. Wu, M. J. Zuo, A. Parey, "Simulation of spur gear dynamics and estimation of fault growth",
   J. Sound Vib. 317:608-624, 2008. https://doi.org/10.1016/j.jsv.2008.03.038 (Eqs. for I_x, A_x, case 1).
.. [3] Z. Chen, Y. Shao, "Dynamic simulation of spur gear with tooth root crack propagating along tooth width
   and crack depth", Eng. Fail. Anal. 18:2149-2164, 2011; and "Mesh stiffness calculation of a spur gear pair
   with tooth profile modification and tooth root crack", Mech. Mach. Theory 62:63-74, 2013 (the same
   section model, with the crack along the width).
.. [4] X. Liang, M. J. Zuo, M. Pandey, "Analytically evaluating the influence of crack on the mesh stiffness
   of a planetary gear set", Mech. Mach. Theory 76:20-38, 2014 (the model applied to a planet tooth).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from .geometry import Gear

__all__ = ["RootCrack", "root_crack", "root_half_thickness"]


@dataclass(frozen=True)
class RootCrack:
    """A straight root crack through the face width of an external tooth (module notes).

    Parameters
    ----------
    depth : float
        Crack depth q along its path (m).
    angle : float
        Crack angle nu to the tooth centre line (rad).
    root_half_thickness : float
        Half tooth thickness h_c at the beam root, where the crack starts (m).
    limit_section : float
        y_q: the section (distance from the gear centre along the centre line, m) above which the tooth is no
        thicker than 2 h_q and the crack no longer reduces the section; the tip section when the whole tooth is
        thicker than that.
    """

    depth: float
    angle: float
    root_half_thickness: float
    limit_section: float

    @property
    def tip_offset(self) -> float:
        """h_q = h_c - q sin(nu): distance of the crack tip from the centre line, on the loaded side (m)."""
        return self.root_half_thickness - self.depth * math.sin(self.angle)

    @property
    def section_breaks(self) -> tuple[float, ...]:
        """The section ``y_q`` at which the effective section switches (its properties have a kink)."""
        return (self.limit_section,)

    @property
    def contact_edges(self) -> tuple[float, ...]:
        """Contact sections at which the stiffness is not smooth: a contact at ``y_q`` (the compliance's
        integrand has a kink there)."""
        return (self.limit_section,)

    def width_loss(self, y: ArrayLike) -> NDArray[np.float64]:
        """The crack removes no contact width (m)."""
        return np.zeros_like(np.asarray(y, dtype=float))

    def section(self, half_thickness: ArrayLike, y: ArrayLike, face_width: float
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Effective area (m²) and second moment (m⁴) of the section of half thickness ``h`` at ``y``."""
        h = np.asarray(half_thickness, dtype=float)
        h_q = self.tip_offset
        cracked = h > h_q
        area = np.where(cracked, (h + h_q) * face_width, 2.0 * h * face_width)
        moment = np.where(cracked, (h + h_q) ** 3 * face_width / 12.0, (2.0 / 3.0) * h ** 3 * face_width)
        return area, moment


def root_half_thickness(gear: Gear) -> float:
    """Half thickness h_c of an external tooth at the root of its beam (m): ``r_b sin(alpha2)``, that of the
    base circle, where the involute beam of the potential energy method starts (and which the straight root
    segment keeps down to the root circle when that lies inside the base circle)."""
    return gear.base_radius * math.sin(gear.base_half_angle)


def root_crack(gear: Gear, depth: float, angle_deg: float, slot: str = "fault") -> RootCrack:
    """The root crack of ``depth`` (m) at ``angle_deg`` (deg) on a tooth of the external ``gear`` (the fault slot
    ``slot``'s: ``fault``, ``fault2`` ...).

    Raises
    ------
    ConfigError
        When the crack tip would pass the tooth centre line (``q sin(nu) >= h_c``), naming ``<slot>.crack_depth``.
    """
    angle = math.radians(angle_deg)
    h_c = root_half_thickness(gear)
    limit = h_c / math.sin(angle)
    if depth >= limit:
        raise ConfigError(f"{slot}.crack_depth",
                          f"{slot}.crack_depth = {depth:g} m at {slot}.crack_angle_deg = {angle_deg:g} puts the crack "
                          f"tip past the tooth centre line: the depth must be below h_c / sin(nu) = "
                          f"{limit * 1e3:.4f} mm (h_c = {h_c * 1e3:.4f} mm); use {slot}.type = missing for a tooth "
                          "about to break off")
    h_q = h_c - depth * math.sin(angle)
    if h_q <= float(gear.half_thickness(gear.tip_radius)):
        y_q = float(gear.centre_line_distance(gear.tip_radius))
    else:
        from scipy.optimize import brentq   # here, not at import: the configuration schema imports this module

        radius = brentq(lambda r: float(gear.half_thickness(r)) - h_q, gear.base_radius, gear.tip_radius,
                        xtol=1e-15)
        y_q = float(gear.centre_line_distance(radius))
    return RootCrack(depth=depth, angle=angle, root_half_thickness=h_c, limit_section=y_q)
