"""Interaction expectancy (thesis Eq. 3.3) and its regions, against independent formulas."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from robot_side.controllers.expectancy import (
    BoxRegion,
    CylinderRegion,
    ExpectancyField,
    PrismRegion,
    interaction_expectancy,
    region_from_dict,
)

# Table 3.1's polygon vertices of material 1 (seeds), (x, y) in the thesis' robot frame, and
# the z range of its points
MATERIAL_1 = [(0.66, 0.30), (0.36, 0.30), (0.36, 0.09), (0.66, 0.08)]
# a non-convex polygon (an L), clockwise
L_SHAPE = [(0.0, 0.0), (0.0, 2.0), (1.0, 2.0), (1.0, 1.0), (2.0, 1.0), (2.0, 0.0)]


def winding_number(vertices: list[tuple[float, float]], x: float, y: float) -> float:
    """Sum of the angles the polygon's edges subtend at (x, y), over 2π (a different
    algorithm from the crossing-number rule of the implementation)."""
    v = np.array(vertices) - (x, y)
    a = np.arctan2(v[:, 1], v[:, 0])
    d = np.diff(np.r_[a, a[0]])
    d = (d + np.pi) % (2 * np.pi) - np.pi
    return float(np.sum(d) / (2 * np.pi))


@pytest.mark.parametrize("vertices", [MATERIAL_1, L_SHAPE, L_SHAPE[::-1]])
def test_prism_agrees_with_the_winding_number(vertices: list[tuple[float, float]]) -> None:
    rng = np.random.default_rng(1)
    v = np.array(vertices)
    lo, hi = v.min(axis=0) - 0.1, v.max(axis=0) + 0.1
    prism = PrismRegion("p", vertices, 0.09, 0.13)
    pts = np.column_stack([rng.uniform(lo, hi, (2000, 2)), rng.uniform(0.05, 0.17, 2000)])
    expected = np.array(
        [abs(winding_number(vertices, x, y)) > 0.5 and 0.09 <= z <= 0.13 for x, y, z in pts]
    )
    assert np.array_equal(prism.contains_many(pts), expected)
    assert [prism.contains(p) for p in pts] == expected.tolist()
    assert expected.any() and not expected.all()


def test_box_agrees_with_its_local_frame_definition() -> None:
    rng = np.random.default_rng(2)
    R = Rotation.from_euler("xyz", [0.3, -0.5, 1.1]).as_matrix()
    c, h = np.array([0.7, 0.1, 0.4]), np.array([0.15, 0.05, 0.1])
    box = BoxRegion("b", c, h, R)
    pts = c + rng.uniform(-0.25, 0.25, (3000, 3))
    expected = np.array([np.all(np.abs(R.T @ (p - c)) <= h) for p in pts])
    assert np.array_equal(box.contains_many(pts), expected)
    assert [box.contains(p) for p in pts] == expected.tolist()
    assert expected.any() and not expected.all()


def test_cylinder_is_the_set_within_radius_of_the_segment() -> None:
    rng = np.random.default_rng(3)
    p0, p1, r = np.array([0.6, -0.3, 0.4]), np.array([0.65, 0.3, 0.45]), 0.1
    cyl = CylinderRegion("debris", p0, p1, r)
    pts = rng.uniform([0.4, -0.5, 0.2], [0.9, 0.5, 0.7], (3000, 3))
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    s = (pts - p0) @ axis
    radial = np.linalg.norm(np.cross(pts - p0, axis), axis=1)
    expected = (s >= 0) & (s <= np.linalg.norm(p1 - p0)) & (radial <= r)
    assert np.array_equal(cyl.contains_many(pts), expected)
    assert [cyl.contains(p) for p in pts] == expected.tolist()


@given(i_task=st.booleans(), inside=st.booleans())
def test_interaction_expectancy_is_the_and_of_task_and_field(i_task: bool, inside: bool) -> None:
    field = ExpectancyField((BoxRegion("area", [0, 0, 0], [0.1, 0.1, 0.1]),))
    point = np.zeros(3) if inside else np.array([1.0, 0.0, 0.0])
    e = interaction_expectancy(field, point, i_task)
    assert e.i_field is inside and e.i_task is i_task
    assert e.i_e is (i_task and inside)  # Eq. 3.3
    assert e.region == ("area" if inside else None)


def test_which_names_the_region_and_the_field_round_trips_through_json() -> None:
    field = ExpectancyField(
        (
            PrismRegion("seeds", MATERIAL_1, 0.09, 0.13),
            BoxRegion("bin", [1.0, 0.0, 0.5], [0.1, 0.1, 0.1]),
            CylinderRegion("stick", [0, 0, 0], [0, 0.5, 0], 0.05),
        )
    )
    assert field.which([0.5, 0.2, 0.1]) == "seeds"
    assert field.which([1.05, 0.0, 0.55]) == "bin"
    assert field.which([0.0, 0.25, 0.01]) == "stick"
    assert field.which([5.0, 5.0, 5.0]) is None
    again = ExpectancyField.from_dict(json.loads(json.dumps(field.to_dict())))
    assert again == field and len(again) == 3


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (
            {"type": "box", "name": "b", "center": [0, 0, math.nan], "half_size": [1, 1, 1]},
            "finite",
        ),
        ({"type": "box", "name": "b", "center": [0, 0], "half_size": [1, 1, 1]}, "shape"),
        ({"type": "box", "name": "b", "center": [0, 0, 0], "half_size": [1, 0, 1]}, "> 0"),
        (
            {
                "type": "box",
                "name": "b",
                "center": [0, 0, 0],
                "half_size": [1, 1, 1],
                "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, -1]],
            },
            "rotation",
        ),
        ({"type": "box", "name": "", "center": [0, 0, 0], "half_size": [1, 1, 1]}, "name"),
        ({"type": "sphere", "name": "s"}, "type"),
        ({"type": "box", "name": "b", "center": [0, 0, 0]}, "missing"),
        (
            {"type": "box", "name": "b", "center": [0, 0, 0], "half_size": [1, 1, 1], "x": 1},
            "unknown",
        ),
        (
            {"type": "prism", "name": "p", "vertices": [[0, 0], [1, 0]], "z_min": 0, "z_max": 1},
            "n >= 3",
        ),
        (
            {
                "type": "prism",
                "name": "p",
                "vertices": [[0, 0], [1, 0], [1, 1]],
                "z_min": 1,
                "z_max": 1,
            },
            "z_min",
        ),
        (
            {
                "type": "prism",
                "name": "star",
                "vertices": [[math.cos(a), math.sin(a)] for a in np.arange(5) * 4 * np.pi / 5],
                "z_min": 0,
                "z_max": 1,
            },
            "intersect",
        ),
        ({"type": "cylinder", "name": "c", "p0": [0, 0, 0], "p1": [0, 0, 0], "radius": 1}, "axis"),
        (
            {"type": "cylinder", "name": "c", "p0": [0, 0, 0], "p1": [0, 0, 1], "radius": -1},
            "radius",
        ),
        ({"type": "box", "name": "b", "center": [0, 0, 1e6], "half_size": [1, 1, 1]}, "beyond"),
    ],
)
def test_bad_regions_are_refused_with_the_reason(data: dict, reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        region_from_dict(data)


def test_a_field_needs_unique_names_and_regions() -> None:
    b = BoxRegion("b", [0, 0, 0], [1, 1, 1])
    with pytest.raises(ValueError, match="unique"):
        ExpectancyField((b, b))
    with pytest.raises(ValueError, match="not a region"):
        ExpectancyField(("b",))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="regions"):
        ExpectancyField.from_dict({"regions": "b"})
    with pytest.raises(ValueError, match="one key"):
        ExpectancyField.from_dict({"regions": [], "extra": 1})


@settings(max_examples=50)
@given(st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3))
def test_regions_are_frozen_values(center: list[float]) -> None:
    b = BoxRegion("b", center, [1, 1, 1])
    with pytest.raises(ValueError):
        b.center[0] = 1.0  # read-only array
    with pytest.raises(AttributeError):
        b.name = "c"  # type: ignore[misc]
