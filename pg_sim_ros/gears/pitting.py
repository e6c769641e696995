"""Macro-pit on one tooth flank (a planet tooth in the paper; any member here): the section it removes
(PHYSICS.md §2).

A pit of circular footprint (radius R_p = r L / 2, centred at ``y_u`` on the tooth centre line and at mid face
width) and flat bottom removes, at the section at distance ``y`` from the gear centre, a strip of width
``ΔL(y) = 2 sqrt(R_p² - (y - y_u)²)`` and depth ``d(y)`` from the loaded flank. The paper's depth ratio δ is
taken against the tooth thickness at the pit centre, ``h_p = δ · 2 h(y_u)``; where the tooth is thinner than
at the centre (towards the tip) the pit keeps the same depth ratio, ``d(y) = δ · 2 min(h(y), h(y_u))``, so it
never cuts through the tooth (δ < 1). The reduced area and second moment follow from the parallel-axis
theorem with the shift of the neutral axis:

    A(y) = 2 h L - ΔL d,    I(y) = (2/3) h³ L - ΔL d³/12 - ΔA (h - d/2)² A_x / (A_x - ΔA)

References
----------
.. [1] X. Liang, M. J. Zuo, M. Hoseini, "Vibration signal modeling of a planetary gear set for tooth crack
   detection" / "Effect of tooth pitting on gear mesh stiffness", Eng. Fail. Anal. 2015 (pitted-section
   potential-energy model).
.. [2] R. Li, X. Xiong, J. Ma, M. Zou, Actuators 13(1):1, 2024, Sec. 3 (pit severity r, δ).
.. [3] F. Chaari, W. Baccar, M. S. Abbes, M. Haddar, "Effect of spalling or tooth breakage on gearmesh
   stiffness and dynamic response of a one-stage spur gear transmission", Eur. J. Mech. A/Solids
   27(4):691-705, 2008. https://doi.org/10.1016/j.euromechsol.2007.11.005 (rectangular spall of a length
   along the profile and a width across the face; tooth breakage as lost face width).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from .geometry import Gear, PlanetaryGeometry

__all__ = ["Pit", "Spall", "cavity_footprint", "cavity_section", "flank_radius_at"]


@dataclass(frozen=True)
class Pit:
    """A flat-bottomed pit of circular footprint on a tooth flank.

    Parameters
    ----------
    center : float
        Distance of the pit centre from the gear centre along the tooth centre line, y_u (m).
    radius : float
        Footprint radius R_p (m).
    depth : float
        Depth h_p at the pit centre (m).
    depth_ratio : float
        δ = h_p / (2 h(y_u)) (-).
    center_half_thickness : float
        Half tooth thickness h(y_u) at the pit centre (m).
    """

    center: float
    radius: float
    depth: float
    depth_ratio: float
    center_half_thickness: float

    @property
    def span(self) -> tuple[float, float]:
        """Range of y covered by the footprint (m)."""
        return self.center - self.radius, self.center + self.radius

    def width_loss(self, y: ArrayLike) -> NDArray[np.float64]:
        """Face width removed at the section ``y``, ΔL(y) (m); zero outside the footprint."""
        offset = np.asarray(y, dtype=float) - self.center
        return 2.0 * np.sqrt(np.maximum(self.radius ** 2 - offset ** 2, 0.0))

    @property
    def section_breaks(self) -> tuple[float, ...]:
        """Sections ``y`` (m) at which the section properties are not smooth: the footprint's edges and the
        depth rule's kink at the centre."""
        return self.span[0], self.center, self.span[1]

    @property
    def contact_edges(self) -> tuple[float, ...]:
        """Contact sections ``y`` (m) at which the contact width starts or stops changing."""
        return self.span

    def section(self, half_thickness: ArrayLike, y: ArrayLike, face_width: float
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Area (m²) and second moment of area (m⁴) of the pitted section of half thickness ``h`` at ``y``."""
        return cavity_section(half_thickness, self.width_loss(y), self.depth_ratio, self.center_half_thickness,
                              face_width)


@dataclass(frozen=True)
class Spall(Pit):
    """A spall: a flat-bottomed cavity of rectangular footprint on a tooth flank, an extended pit along the
    profile (Chaari et al. 2008 [3]_; PHYSICS.md §2 with a rectangular footprint).

    It spans ``center -+ radius`` along the tooth centre line (``radius`` is half its length along the
    profile) and ``lost_width`` of the face width, at the same depth rule as the pit.

    Parameters
    ----------
    lost_width : float
        Face width it covers, ΔL (m).
    """

    lost_width: float = 0.0

    def width_loss(self, y: ArrayLike) -> NDArray[np.float64]:
        """Face width removed at the section ``y``, ΔL (m) inside the footprint, zero outside."""
        offset = np.abs(np.asarray(y, dtype=float) - self.center)
        return np.where(offset < self.radius, self.lost_width, 0.0)


def cavity_section(half_thickness: ArrayLike, lost_width: ArrayLike, depth_ratio: float,
                   center_half_thickness: float, face_width: float
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Area (m²) and second moment (m⁴) of a section of half thickness ``h`` (m) from whose loaded flank a strip
    of width ``lost_width`` (m) and depth ``d = δ · 2 min(h, h(y_u))`` is removed (module notes)."""
    h = np.asarray(half_thickness, dtype=float)
    depth = 2.0 * depth_ratio * np.minimum(h, center_half_thickness)
    lost_width = np.asarray(lost_width, dtype=float)
    lost_area = lost_width * depth
    full_area = 2.0 * h * face_width
    full_moment = (2.0 / 3.0) * h ** 3 * face_width
    moment = (full_moment - lost_width * depth ** 3 / 12.0
              - lost_area * (h - depth / 2.0) ** 2 * full_area / (full_area - lost_area))
    return full_area - lost_area, moment


def flank_radius_at(gear: Gear, y: float) -> float:
    """Radius of the flank point of ``gear`` whose section lies at distance ``y`` on the centre line (m).

    Solves y = r cos(polar half angle(r)) on the involute (r between the base and tip circles of an external
    tooth, between the tip and root circles of an internal one) by bisection to the last bit of ``r``: the
    distance is monotonic in ``r`` there, and the configuration's checks run this at every start-up, where
    importing ``scipy.optimize`` would cost more than half a second.
    """
    lo, hi = (gear.tip_radius, gear.root_radius) if gear.internal else (gear.base_radius, gear.tip_radius)
    rising = float(gear.centre_line_distance(hi)) > float(gear.centre_line_distance(lo))
    while True:
        middle = 0.5 * (lo + hi)
        if not lo < middle < hi:
            return middle
        if (float(gear.centre_line_distance(middle)) < y) == rising:
            lo = middle
        else:
            hi = middle


def cavity_footprint(geometry: PlanetaryGeometry, values: Mapping[str, Any], slot: str = "fault") -> Pit | None:
    """The pit (``fault.type`` pit) or spall (spall) of the configuration's fault slot ``slot`` (keys ``fault.*``,
    or ``fault2.*`` ...) on a tooth of ``<slot>.member``, or None for any other fault type.

    The centre lies ``<slot>.center_offset`` from the pitch circle towards the tip (towards the gear centre on
    the ring's internal teeth); the cavity must lie on the involute flank.

    Raises
    ------
    ConfigError
        When the cavity does not fit on the tooth flank, naming the key.
    """
    kind = values[f"{slot}.type"]
    if kind not in ("pit", "spall"):
        return None
    gear = geometry.gear(str(values[f"{slot}.member"]))
    if kind == "pit":
        key = f"{slot}.r"
        size = float(values[key])
        radius = size * geometry.face_width / 2.0
    else:
        key = f"{slot}.spall_length"
        size = float(values[key])
        radius = size / 2.0
    y_tip = float(gear.centre_line_distance(gear.tip_radius))
    towards_tip = -1.0 if gear.internal else 1.0
    center = float(gear.centre_line_distance(gear.pitch_radius)) + towards_tip * float(values[f"{slot}.center_offset"])
    # the involute flank: from the base circle (external) or the root (internal) to the tip
    y_flank = gear.beam_root_distance if gear.internal else gear.base_radius * math.cos(gear.base_half_angle)
    if not min(y_flank, y_tip) < center < max(y_flank, y_tip):
        raise ConfigError(f"{slot}.center_offset",
                          f"{slot}.center_offset = {values[f'{slot}.center_offset']:g} m puts the {kind} centre "
                          f"outside the involute flank of the {gear.teeth}-tooth gear")
    lo, hi = sorted((gear.beam_root_distance, y_tip))
    if center + radius > hi or center - radius < lo:
        root, tip = abs(center - gear.beam_root_distance), abs(y_tip - center)
        raise ConfigError(key,
                          f"{key} = {size:g}: a {kind} of {'diameter' if kind == 'pit' else 'length'} "
                          f"{2e3 * radius:.3f} mm centred {root * 1e3:.3f} mm above the root and {tip * 1e3:.3f} mm "
                          "below the tip does not fit on the tooth flank")
    half = float(gear.half_thickness(flank_radius_at(gear, center)))
    ratio = float(values[f"{slot}.delta"])
    common = dict(center=center, radius=radius, depth=2.0 * ratio * half, depth_ratio=ratio,
                  center_half_thickness=half)
    if kind == "pit":
        return Pit(**common)
    return Spall(**common, lost_width=float(values[f"{slot}.spall_width"]) * geometry.face_width)
