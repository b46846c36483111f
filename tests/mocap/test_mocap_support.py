"""Support polygon, dead-zone and ΔC_P geometry (thesis §4.2.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from devices.mocap.cop import CopConfig
from devices.mocap.support import (
    closest_point_on_boundary,
    convex_hull,
    cop_displacement,
    foot_footprint,
    inside_convex,
    polygon_area_centroid,
    scale_polygon,
)

coords = st.integers(-500, 500).map(lambda v: v / 1000.0)  # 1 mm grid


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(coords, coords), min_size=4, max_size=16))
def test_hull_matches_scipy(points):
    pts = np.array(points, dtype=float)
    try:
        ref = ConvexHull(pts)
    except Exception:  # degenerate (collinear) sets: qhull refuses them
        return
    ours = convex_hull(pts)
    area, _ = polygon_area_centroid(ours)
    assert abs(area - ref.volume) < 1e-9
    assert all(inside_convex(ours, p) for p in pts)  # every point inside (or on) our hull
    assert {tuple(p) for p in ours} <= {tuple(p) for p in pts}


def _two_feet():
    left = foot_footprint(np.array([0.0, 0.1, 0.0]), np.array([0.25, 0.1, 0.0]), 0.045, 0.0)
    right = foot_footprint(np.array([0.0, -0.1, 0.0]), np.array([0.25, -0.1, 0.0]), 0.045, 0.0)
    return convex_hull(np.vstack([left, right]))


def test_linear_scale_scales_the_area_by_its_square_about_the_centroid():
    poly = _two_feet()
    area, c = polygon_area_centroid(poly)
    np.testing.assert_allclose(area, 0.25 * 0.29)
    dead = scale_polygon(poly, 0.5)
    area_dead, c_dead = polygon_area_centroid(dead)
    np.testing.assert_allclose(area_dead, 0.25 * area)  # linear scale 0.5 -> area x 0.25
    np.testing.assert_allclose(c_dead, c)


@pytest.mark.parametrize("fraction", [0.5, 0.3, 1.0])
def test_dead_zone_is_the_thesis_percentage_of_the_support_polygon_area(fraction):
    """Thesis §4.2.1: the dead-zone "corresponds to a specific percentage of the support
    polygon (by default the 50%)": its area over the polygon's is that fraction, about the
    same centroid; the default config is 50 % (a linear scale of √0.5)."""
    assert CopConfig().dead_zone_area == 0.5
    assert CopConfig().dead_zone_factor == pytest.approx(math.sqrt(0.5))
    poly = _two_feet()
    area, c = polygon_area_centroid(poly)
    dead = scale_polygon(poly, CopConfig(dead_zone_area=fraction).dead_zone_factor)
    area_dead, c_dead = polygon_area_centroid(dead)
    assert area_dead / area == pytest.approx(fraction, rel=1e-12)
    np.testing.assert_allclose(c_dead, c, atol=1e-15)


def test_the_linear_scale_keeps_its_own_name_and_conflicts_are_refused():
    cfg = CopConfig(dead_zone_linear_scale=0.5)
    assert cfg.dead_zone_factor == 0.5  # 25 % of the area, the pre-thesis-fix default
    assert CopConfig(dead_zone_area=0.25, dead_zone_linear_scale=0.5).dead_zone_factor == 0.5
    with pytest.raises(ValueError, match="not both"):
        CopConfig(dead_zone_area=0.3, dead_zone_linear_scale=0.5)
    for bad in (0.0, -0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="dead_zone_area"):
            CopConfig(dead_zone_area=bad)
        with pytest.raises(ValueError, match="dead_zone_linear_scale"):
            CopConfig(dead_zone_linear_scale=bad)


def test_delta_zero_inside_and_vector_to_closest_edge_outside():
    dead = scale_polygon(_two_feet(), 0.5)  # x in [0.0625, 0.1875], y in [-0.0725, 0.0725]
    assert np.all(cop_displacement(dead, np.array([0.125, 0.0])) == 0)
    np.testing.assert_allclose(
        cop_displacement(dead, np.array([0.2275, 0.01])), [0.04, 0.0], atol=1e-12
    )
    np.testing.assert_allclose(
        cop_displacement(dead, np.array([0.1, -0.1])), [0.0, -0.0275], atol=1e-12
    )
    corner = np.array([0.1875, 0.0725])
    np.testing.assert_allclose(
        cop_displacement(dead, corner + [0.03, 0.04]), [0.03, 0.04], atol=1e-12
    )


@settings(max_examples=200, deadline=None)
@given(coords, coords, st.floats(-0.01, 0.01), st.floats(-0.01, 0.01))
def test_delta_is_1_lipschitz_hence_continuous_at_the_edge(x, y, dx, dy):
    """ΔC_P(p) = p − Π(p) is 1-Lipschitz (Π: projection onto the convex dead-zone)."""
    dead = scale_polygon(_two_feet(), 0.5)
    p, q = np.array([x, y]), np.array([x + dx, y + dy])
    jump = np.linalg.norm(cop_displacement(dead, p) - cop_displacement(dead, q))
    assert jump <= np.hypot(dx, dy) + 1e-12


def test_closest_point_lies_on_boundary():
    poly = _two_feet()
    q = closest_point_on_boundary(poly, np.array([1.0, 1.0]))
    assert inside_convex(poly, q)
    np.testing.assert_allclose(q, [0.25, 0.145])
