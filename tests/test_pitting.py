"""Pitted section properties (PHYSICS.md §2) against a direct composite-area computation."""

from __future__ import annotations

import numpy as np
import pytest

from pg_sim_ros.config import resolve_config
from pg_sim_ros.gears.geometry import PlanetaryGeometry
from pg_sim_ros.gears.pitting import Pit, cavity_footprint, flank_radius_at

L = 0.02


def composite_section(h, d, lost_width):
    """Area and centroidal second moment of a 2h x L rectangle less a d x lost_width notch at one face."""
    full_area, notch_area = 2 * h * L, d * lost_width
    area = full_area - notch_area
    notch_centre = h - d / 2
    centroid = -notch_area * notch_centre / area
    moment = (L * (2 * h) ** 3 / 12 + full_area * centroid ** 2) - (
        lost_width * d ** 3 / 12 + notch_area * (notch_centre - centroid) ** 2)
    return area, moment


@pytest.mark.parametrize("h, depth_ratio", [(1.5e-3, 0.16), (1.5e-3, 0.64), (0.8e-3, 0.64), (2.0e-3, 0.4)])
def test_section_matches_composite_area_formulas(h, depth_ratio):
    pit = Pit(center=0.027, radius=1.5e-3, depth=2 * depth_ratio * 1.5e-3, depth_ratio=depth_ratio,
              center_half_thickness=1.5e-3)
    for y in (0.027, 0.0275, 0.02849):
        area, moment = pit.section(h, y, L)
        lost = 2 * np.sqrt(max(pit.radius ** 2 - (y - pit.center) ** 2, 0.0))
        d = 2 * depth_ratio * min(h, 1.5e-3)
        ref_area, ref_moment = composite_section(h, d, lost)
        assert float(area) == pytest.approx(ref_area, rel=1e-12)
        assert float(moment) == pytest.approx(ref_moment, rel=1e-10)


def test_width_loss_is_the_chord_of_the_footprint_and_zero_outside():
    pit = Pit(center=0.027, radius=1.5e-3, depth=1e-3, depth_ratio=0.3, center_half_thickness=1.6e-3)
    assert float(pit.width_loss(0.027)) == pytest.approx(3e-3)
    assert float(pit.width_loss(0.027 + 0.9e-3)) == pytest.approx(2 * np.sqrt(1.5e-3 ** 2 - 0.9e-3 ** 2))
    assert float(pit.width_loss(0.027 + 1.6e-3)) == 0.0 and float(pit.width_loss(0.027 - 1.6e-3)) == 0.0
    area, moment = pit.section(1.6e-3, 0.03, L)
    assert float(area) == pytest.approx(2 * 1.6e-3 * L) and float(moment) == pytest.approx(2 / 3 * 1.6e-3 ** 3 * L)


def test_paper_pit_geometry():
    cfg = resolve_config("paper")
    geometry = PlanetaryGeometry.from_values(cfg)
    pit = cavity_footprint(geometry, cfg)
    assert pit.radius == pytest.approx(0.15 * L / 2)                  # r = diameter / face width
    planet = geometry.planet
    radius = flank_radius_at(planet, pit.center)
    assert radius == pytest.approx(planet.pitch_radius, rel=1e-12)   # centred on the pitch circle
    thickness = 2 * float(planet.half_thickness(radius))
    assert pit.depth == pytest.approx(0.64 * thickness, rel=1e-12)   # delta = depth / tooth thickness
    assert pit.depth < thickness
    assert cavity_footprint(geometry, resolve_config("paper-healthy")) is None


@pytest.mark.parametrize("member", ["sun", "planet", "ring"])
def test_flank_radius_inverts_the_centre_line_distance_as_brent_does(member):
    """The bisection of :func:`flank_radius_at` against scipy's Brent root (an independent method) across the
    whole flank, external and internal teeth, and the round trip y(r(y)) = y."""
    from scipy.optimize import brentq

    gear = PlanetaryGeometry.from_values(resolve_config("paper")).gear(member)
    lo, hi = (gear.tip_radius, gear.root_radius) if gear.internal else (gear.base_radius, gear.tip_radius)
    ends = sorted(float(gear.centre_line_distance(r)) for r in (lo, hi))
    for y in np.linspace(*ends, 23)[1:-1]:
        radius = flank_radius_at(gear, y)
        brent = brentq(lambda r: float(gear.centre_line_distance(r)) - y, lo, hi, xtol=1e-15)
        assert radius == pytest.approx(brent, abs=4e-16)
        assert float(gear.centre_line_distance(radius)) == pytest.approx(y, abs=1e-15)
