"""The viscous regions (sim/drag.py) in isolation: a body pushed through a region at constant
speed feels −c v, a free body entering it slows as exp(−c t / m), the boundary ramp, and the
bookkeeping of qfrc_applied. Real MuJoCo, simulation time."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.drag import DragField

C, MARGIN, MASS, KV = 200.0, 0.02, 1.5, 20000.0
REGION_X = (0.4, 0.6)  # the box's x extent

XML = f"""
<mujoco>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 0"/>
  <custom>
    <text name="drag_probes" data="tip"/>
    <numeric name="drag_goo" data="{C} {MARGIN}"/>
  </custom>
  <worldbody>
    <site name="drag_goo" type="box" size="0.1 0.2 0.2" pos="0.5 0 0"/>
    <body name="slider">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <geom type="sphere" size="0.02" mass="{MASS}" contype="0" conaffinity="0"/>
      <site name="tip" pos="0 0 0" size="0.005"/>
    </body>
  </worldbody>
  <actuator>
    <velocity name="push_x" joint="x" kv="{KV}"/>
    <velocity name="push_y" joint="y" kv="{KV}"/>
  </actuator>
</mujoco>
"""


def expected_scale(x: float, y: float) -> float:
    """s(depth) for the probe at (x, y, 0) in the box x 0.4 .. 0.6, y and z −0.2 .. 0.2."""
    depth = min(x - REGION_X[0], REGION_X[1] - x, 0.2 - abs(y), 0.2)
    return 0.0 if depth < 0 else min(1.0, depth / MARGIN)


def world() -> tuple[mujoco.MjModel, mujoco.MjData, DragField]:
    m = mujoco.MjModel.from_xml_string(XML)
    d = mujoco.MjData(m)
    field = DragField.from_model(m)
    assert field is not None
    return m, d, field


def step(m: mujoco.MjModel, d: mujoco.MjData, field: DragField) -> None:
    """SimWorld's order: the drag from the current state, then the physics step."""
    mujoco.mj_forward(m, d)
    field.apply(m, d)
    mujoco.mj_step(m, d)


def test_constant_speed_push_feels_minus_c_v() -> None:
    m, d, field = world()
    v = np.array([0.08, 0.03])
    d.ctrl[:] = v
    d.qvel[:] = v
    checked = 0
    d.qpos[1] = -0.19  # start within the ramp of the y faces, then move inward
    while d.qpos[0] < 0.75:
        x, y, v_now = float(d.qpos[0]), float(d.qpos[1]), d.qvel.copy()
        step(m, d, field)
        f = field.forces[0]
        s = expected_scale(x, y)
        # the drag the field applied this step: −c s v, v the probe's velocity then
        assert f[:2] == pytest.approx(-C * s * v_now, rel=1e-9, abs=1e-12)
        assert f[2] == 0.0
        # the push holds the speed: short of it by at most the drag over the gain, c v / kv
        assert np.all(np.abs(v_now - v) <= C * np.abs(v) / KV + 1e-12)
        # and the push that keeps the speed balances it (velocity actuators' force)
        if 0.45 < x < 0.55:
            assert -d.actuator_force == pytest.approx(f[:2], rel=2e-3)
            checked += 1
        if s == 0.0:
            assert np.all(f == 0.0) and field.inside[0] is None
        else:
            assert field.inside[0] == "goo"
    assert checked > 500
    assert d.qfrc_applied == pytest.approx([0.0, 0.0])  # out of the region again


def test_a_free_body_entering_slows_exponentially() -> None:
    m, d, field = world()
    m.actuator_gainprm[:, 0] = 0.0  # no push: the body coasts
    m.actuator_biasprm[:, 2] = 0.0
    d.qpos[0] = REGION_X[0] + MARGIN + 1e-3  # just past the ramp
    d.qvel[0] = 0.05
    mujoco.mj_forward(m, d)
    v0, t0 = float(d.qvel[0]), float(d.time)
    for _ in range(500):
        step(m, d, field)
    t = float(d.time) - t0
    # m v̇ = −c v: v = v0 exp(−c t / m) (implicit-in-time forcing: first order in the step)
    assert d.qvel[0] == pytest.approx(v0 * math.exp(-C * t / MASS), rel=0.02)
    assert d.qvel[0] < 0.01 * v0 * 10


def test_coefficient_changes_and_bad_input() -> None:
    m, d, field = world()
    assert field.coefficient("goo") == C
    field.set_coefficient("goo", 2 * C)
    d.qpos[0], d.qvel[0] = 0.5, 0.1
    step(m, d, field)
    assert field.forces[0][0] == pytest.approx(-2 * C * 0.1, rel=1e-6)
    with pytest.raises(ValueError):
        field.set_coefficient("goo", -1.0)
    with pytest.raises(KeyError, match="goo"):
        field.set_coefficient("honey", 1.0)


def test_other_writers_of_qfrc_applied_are_kept() -> None:
    m, d, field = world()
    d.qpos[0], d.qvel[0] = 0.5, 0.1
    d.qfrc_applied[1] = 3.0  # someone else's generalized force
    mujoco.mj_forward(m, d)
    field.apply(m, d)
    assert d.qfrc_applied[1] == 3.0 and d.qfrc_applied[0] == pytest.approx(-C * 0.1)
    d.qpos[0] = 0.0  # out of the region: the drag is removed, the other force stays
    mujoco.mj_forward(m, d)
    field.apply(m, d)
    assert d.qfrc_applied.tolist() == [0.0, 3.0]


@pytest.mark.parametrize(
    ("custom", "site", "match"),
    [
        (
            '<numeric name="drag_goo" data="-1"/>',
            '<site name="drag_goo" type="box" size="1 1 1"/>',
            ">= 0",
        ),
        (
            '<numeric name="drag_goo" data="1 2 3"/>',
            '<site name="drag_goo" type="box" size="1 1 1"/>',
            "c \\[margin\\]",
        ),
        (
            '<numeric name="drag_goo" data="1"/>',
            '<site name="drag_goo" type="sphere" size="1"/>',
            "box site",
        ),
        (
            '<numeric name="drag_goo" data="1"/>',
            '<site name="other" type="box" size="1 1 1"/>',
            "box site",
        ),
    ],
)
def test_bad_declarations_are_refused(custom: str, site: str, match: str) -> None:
    xml = f"""<mujoco><custom><text name="drag_probes" data="p"/>{custom}</custom>
      <worldbody>{site}<site name="p"/></worldbody></mujoco>"""
    with pytest.raises(ValueError, match=match):
        DragField.from_model(mujoco.MjModel.from_xml_string(xml))


def test_no_regions_no_field_and_regions_need_probes() -> None:
    assert DragField.from_model(mujoco.MjModel.from_xml_string("<mujoco/>")) is None
    xml = """<mujoco><custom><numeric name="drag_goo" data="1"/></custom>
      <worldbody><site name="drag_goo" type="box" size="1 1 1"/></worldbody></mujoco>"""
    with pytest.raises(ValueError, match="no probes"):
        DragField.from_model(mujoco.MjModel.from_xml_string(xml))
