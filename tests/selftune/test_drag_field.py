"""The viscous regions (sim/drag.py) in isolation: a body pushed through a region at constant
speed feels −c v, a free body in it slows as the implicit (backward-Euler) step of m v̇ = −c v
prescribes, and stays stable where an explicit force would diverge; the boundary ramp. Real
MuJoCo, simulation time."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.drag import DragField, add_drag_actuators

C, MARGIN, MASS, KV = 200.0, 0.02, 1.5, 20000.0
REGION_X = (0.4, 0.6)  # the box's x extent

XML = f"""
<mujoco>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 0"/>
  <compiler autolimits="true"/>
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


def world(xml: str = XML) -> tuple[mujoco.MjModel, mujoco.MjData, DragField]:
    spec = mujoco.MjSpec.from_string(xml)
    add_drag_actuators(spec)
    m = spec.compile()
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
    drag_acts = [m.actuator(f"drag_tip_{a}").id for a in "xyz"]
    push = [m.actuator("push_x").id, m.actuator("push_y").id]
    d.ctrl[push] = v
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
        # MuJoCo rendered it: the drag actuators' force (site axes = world axes here)
        assert d.actuator_force[drag_acts] == pytest.approx(f, rel=1e-9, abs=1e-12)
        # and the push that keeps the speed balances it
        if 0.45 < x < 0.55:
            assert -d.actuator_force[push] == pytest.approx(f[:2], rel=2e-3)
            checked += 1
        if s == 0.0:
            assert np.all(f == 0.0) and field.inside[0] is None
        else:
            assert field.inside[0] == "goo"
    assert checked > 500
    assert field.kv[0] == 0.0 and not np.any(d.actuator_force[drag_acts])  # out again
    assert not np.any(d.qfrc_applied) and not np.any(d.xfrc_applied)


@pytest.mark.parametrize("c", [C, 30000.0])
def test_a_free_body_in_the_region_slows_as_the_implicit_step_says(c: float) -> None:
    """m v̇ = −c v, integrated by implicitfast with the actuator's velocity derivative:
    v_n = v_0 / (1 + c Δt / m)^n. With c Δt / m = 20 an explicit force (factor 1 − 20 per
    step) would diverge; the implicit one decays monotonically."""
    m, d, field = world()
    field.set_coefficient("goo", c)
    m.actuator_gainprm[m.actuator("push_x").id, 0] = 0.0  # no push: the body coasts
    m.actuator_biasprm[m.actuator("push_x").id, 2] = 0.0
    d.qpos[0] = 0.5
    d.qvel[0] = 0.05
    ratio = 1.0 / (1.0 + c * m.opt.timestep / MASS)
    v = 0.05
    for _ in range(40):
        step(m, d, field)
        v *= ratio
        assert d.qvel[0] == pytest.approx(v, rel=1e-9) and d.qvel[0] > 0.0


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
        world(xml)


def test_no_regions_no_field_and_regions_need_probes() -> None:
    assert DragField.from_model(mujoco.MjModel.from_xml_string("<mujoco/>")) is None
    xml = """<mujoco><custom><numeric name="drag_goo" data="1"/></custom>
      <worldbody><site name="drag_goo" type="box" size="1 1 1"/></worldbody></mujoco>"""
    with pytest.raises(ValueError, match="no probes"):
        world(xml)
    # probes without their actuators (a model not built through add_drag_actuators)
    with pytest.raises(ValueError, match="no drag actuators"):
        DragField.from_model(mujoco.MjModel.from_xml_string(XML))
    bad = XML.replace('data="tip"', 'data="nowhere"')
    with pytest.raises(ValueError, match="not a site"):
        world(bad)
