"""Pouring scene (thesis §4.1.2): the flow model's geometry and weir, the scale,
and a pour from a held beaker into the scale's beaker. Real MuJoCo, simulation time only.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim import SimWorld, build_model
from sim.holds import JointHold, LipPourer, mocap_held
from sim.pouring import (
    fill_angle,
    head_above_lip,
    retained_volume,
    surface_area,
    weir_flow,
)

G = 9.81
R_A, H_A = 0.0275, 0.095  # beaker_a, inner


def _grid_retained(R: float, H: float, theta: float, n: int = 801) -> float:
    """The volume below the plane through the lip, integrated on a grid over the disc."""
    y = np.linspace(-R, R, n)
    x = np.linspace(-R, R, n)
    X, Y = np.meshgrid(x, y)
    inside = X**2 + Y**2 <= R * R
    height = np.clip(H - (Y + R) * np.tan(theta), 0.0, H)
    return float(np.sum(height * inside) * (x[1] - x[0]) * (y[1] - y[0]))


@pytest.mark.parametrize("deg", [0.0, 20.0, 45.0, 60.0, 75.0, 85.0])
def test_retained_volume_is_the_tilted_cylinder_below_the_lip(deg: float) -> None:
    th = np.deg2rad(deg)
    exact = retained_volume(R_A, H_A, th)
    assert exact == pytest.approx(_grid_retained(R_A, H_A, th), rel=5e-3, abs=2e-8)
    if np.tan(th) <= H_A / (2 * R_A):  # the surface does not reach the bottom
        assert exact == pytest.approx(np.pi * R_A**2 * (H_A - R_A * np.tan(th)))
    assert retained_volume(R_A, H_A, np.pi / 2) == 0.0


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-7, np.pi * R_A**2 * H_A * 0.999))
def test_fill_angle_inverts_the_retained_volume(volume: float) -> None:
    th = fill_angle(R_A, H_A, volume)
    assert retained_volume(R_A, H_A, th) == pytest.approx(volume, rel=1e-6)


def test_weir_matches_its_closed_forms() -> None:
    cd = 0.6
    h = 2e-3
    level = weir_flow(R_A, 0.0, h, cd, G)
    assert level == pytest.approx(
        (2 / 3) * cd * np.sqrt(2 * G) * 2 * np.pi * R_A * h**1.5, rel=1e-6
    )
    th = np.deg2rad(70)
    small = 1e-4  # head << R sin(theta): the rim near the lip is a parabola
    parabolic = np.pi / 4 * cd * np.sqrt(2 * G) * np.sqrt(2 * R_A / np.sin(th)) * small**2
    assert weir_flow(R_A, th, small, cd, G) == pytest.approx(parabolic, rel=0.02)
    assert weir_flow(R_A, th, 0.0, cd, G) == 0.0
    # more head, more flow; more tilt (steeper rim) at the same head, less flow
    assert weir_flow(R_A, th, 2e-3, cd, G) > weir_flow(R_A, th, 1e-3, cd, G)
    assert weir_flow(R_A, np.deg2rad(80), 1e-3, cd, G) < weir_flow(R_A, np.deg2rad(40), 1e-3, cd, G)


@pytest.mark.parametrize("deg", [30.0, 65.0, 85.0])
def test_head_above_lip_holds_the_excess(deg: float) -> None:
    th = np.deg2rad(deg)
    v0 = retained_volume(R_A, H_A, th)
    for excess in (1e-8, 1e-6, 2e-5):
        h = head_above_lip(R_A, H_A, th, v0 + excess)
        assert retained_volume(R_A, H_A + h / np.cos(th), th) == pytest.approx(
            v0 + excess, rel=1e-7
        )
    small = 1e-9
    assert head_above_lip(R_A, H_A, th, v0 + small) == pytest.approx(
        small / surface_area(R_A, H_A, th), rel=1e-3
    )
    assert head_above_lip(R_A, H_A, th, v0 * 0.9) == 0.0


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model("pouring")


def test_scene_beakers_and_contents(model: mujoco.MjModel) -> None:
    w = SimWorld(model)
    assert w.pour is not None and w.scale is not None
    assert w.pour.names == ("beaker_a", "beaker_b", "beaker_scale")
    assert {"beaker_a", "beaker_b"} <= set(w.grasp_welds)
    assert w.pour.content("beaker_a") == pytest.approx(0.10)
    assert w.pour.content("beaker_b") == pytest.approx(0.08)
    assert w.pour.content("beaker_scale") == 0.0
    assert np.rad2deg(w.pour.fill_angle("beaker_a")) == pytest.approx(62.65, abs=0.01)
    # the contents are masses the physics carries
    m = w.model
    assert m.body_subtreemass[m.body("beaker_a").id] == pytest.approx(0.08 + 0.10)


@pytest.mark.parametrize("mass", [0.010, 0.050, 0.200])
def test_scale_reads_a_placed_mass_within_2_percent(model: mujoco.MjModel, mass: float) -> None:
    w = SimWorld(model)
    assert w.scale is not None and w.pour is not None
    hold = JointHold(w)
    hold.step(500)
    # gross: the main beaker's glass stands on the pan
    assert w.scale.gross() == pytest.approx(0.12, rel=0.02)
    w.scale.tare()  # the thesis' user tares with the empty beaker on it
    w.pour.set_content("beaker_scale", mass)
    hold.step(1000)
    readings = []
    for _ in range(200):
        hold.step()
        readings.append(w.scale.reading())
    # every 1 kHz sample, unfiltered (contact chatter included), is within 2 %
    assert np.abs(np.array(readings) - mass).max() < 0.02 * mass


# --------------------------------------------------------------------- a real pour
LIP_LOCAL = np.array([0.0, -R_A, 0.05])  # beaker_a's lip when tilted about +x (mouth to -y)
UP = np.array([0.68, -0.12, 0.95])  # beaker_a upright over the scale, clear of its beaker
LIP_OVER_MOUTH = np.array([0.68, -0.185, 0.905])  # 37 mm above the main beaker's mouth


def _balance(w: SimWorld) -> float:
    p = w.pour
    assert p is not None
    return sum(p.content(n) for n in p.names) + p.in_flight() + p.spilled() - p.total()


def test_pouring_into_the_scale_beaker_conserves_mass_and_the_reading_follows() -> None:
    w, k = mocap_held("pouring", "beaker_a")
    assert w.pour is not None and w.scale is not None
    pour, scale = w.pour, w.scale
    hold = JointHold(w)
    balance: list[float] = []
    onset: list[float] = []  # the beaker's tilt at the first step that poured

    def on_step() -> None:
        balance.append(_balance(w))
        if not onset and pour.flow_rate("beaker_a") > 0.0:
            onset.append(pour.tilt("beaker_a"))

    pr = LipPourer(w, k, hold, LIP_LOCAL, UP, LIP_OVER_MOUTH, on_step)
    fill0 = pour.fill_angle("beaker_a")
    start = w.body_pose("beaker_a")[0]
    pr.place(start, 0.0)
    hold.step(300)
    scale.tare()
    assert abs(scale.reading()) < 2e-4
    pr.go(start, start + [0, 0, 0.15], 1.0)
    pr.go(start + [0, 0, 0.15], pr.up, 2.0)
    # tilt to just below the fill angle: nothing flows
    pr.tilt(fill0 - np.deg2rad(3.0), 4.0)
    assert pour.content("beaker_a") == pytest.approx(0.10)
    assert pour.flow_rate("beaker_a") == 0.0 and not onset
    # past it, it pours from where the content reaches the lip (within the weld's lag)
    pr.tilt(fill0 + np.deg2rad(1.0), 1.0)
    assert onset and abs(onset[0] - fill0) < np.deg2rad(0.5)
    checkpoints = []
    for a_pour, stop_at in ((np.deg2rad(70.0), 0.03), (np.deg2rad(82.0), 0.07)):
        pr.tilt(a_pour, 2.0)
        while pour.content("beaker_scale") + pour.in_flight() < stop_at:
            pr.wait(0.01)
            assert w.time < 60.0
        pr.tilt(np.deg2rad(50.0), 0.5)  # back below the fill angle: the flow stops
        pr.wait(1.5)
        assert pour.flow_rate("beaker_a") == 0.0 and pour.in_flight() == 0.0
        readings = []
        for _ in range(200):
            hold.step()
            readings.append(scale.reading())
        checkpoints.append((pour.content("beaker_scale"), float(np.mean(readings))))
    # every step: Σ contents + in flight + spilled = the total, to rounding
    assert np.max(np.abs(balance)) < 1e-12
    assert pour.spilled() == 0.0  # the lip stayed over the mouth
    poured = 0.10 - pour.content("beaker_a")
    assert pour.content("beaker_scale") == pytest.approx(poured, abs=1e-12)
    (m1, r1), (m2, r2) = checkpoints
    assert 0.03 <= m1 < m2 and m2 >= 0.07
    assert r1 == pytest.approx(m1, rel=0.02)  # the tared scale weighs what was poured
    assert r2 == pytest.approx(m2, rel=0.02)
    # the poured content is in the physics: the source beaker got lighter for the holder
    assert w.model.body_mass[w.model.body("beaker_a_content").id] == pytest.approx(0.10 - poured)
    assert w.warnings() == {"BADQPOS": 0, "BADQVEL": 0, "BADQACC": 0, "BADCTRL": 0}


def test_a_stream_that_misses_the_beaker_is_spilled_and_counted() -> None:
    w, k = mocap_held("pouring", "beaker_a")
    assert w.pour is not None and w.scale is not None
    hold = JointHold(w)
    balance: list[float] = []
    lip = np.array([0.68, 0.02, 0.905])  # over the glove box floor, far from any beaker
    up = lip - LIP_LOCAL + [0, 0, 0.05]
    pr = LipPourer(w, k, hold, LIP_LOCAL, up, lip, lambda: balance.append(_balance(w)))
    start = w.body_pose("beaker_a")[0]
    pr.place(start, 0.0)
    hold.step(100)
    pr.go(start, start + [0, 0, 0.15], 1.0)
    pr.go(start + [0, 0, 0.15], pr.up, 1.0)
    scale0 = w.scale.gross()
    pr.tilt(np.deg2rad(80.0), 3.0)
    pr.wait(1.0)
    p = w.pour
    assert p.spilled() > 0.02
    assert p.content("beaker_scale") == 0.0
    assert p.spilled() == pytest.approx(0.10 - p.content("beaker_a"), abs=1e-12)
    assert np.max(np.abs(balance)) < 1e-12
    assert w.scale.gross() == pytest.approx(scale0, abs=2e-4)


def test_bad_contents_are_refused(model: mujoco.MjModel) -> None:
    w = SimWorld(model)
    assert w.pour is not None
    with pytest.raises(ValueError, match="finite"):
        w.pour.set_content("beaker_a", float("nan"))
    with pytest.raises(ValueError, match="does not fit"):
        w.pour.set_content("beaker_a", 1.0)
    with pytest.raises(KeyError, match="not a beaker"):
        w.pour.content("beaker_z")
    assert w.pour.content("beaker_a") == pytest.approx(0.10)
