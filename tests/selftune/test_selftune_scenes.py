"""The scenes of the self-tuning experiments (sim/scenes: debris, materials, materials_obstacle)
and the SimWorld hooks they use. Real MuJoCo, simulation time."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robot_side.model import MocaModel
from robot_side.scenarios import DRILL_HAND_ROTATION, solve_arm_ik
from sim import SCENES, SimWorld

# the documented drag coefficients (sim/scenes/materials.xml, sim/SCENARIOS.md), N s/m
DOCUMENTED = {"seeds": 250.0, "clay": 325.0, "soil": 455.0}
WATERED_SOIL = 502.0
PANDA_BASE = np.array([0.20, 0.0, 0.40])  # Table 3.1's frame in the world


@pytest.fixture(scope="module")
def materials() -> SimWorld:
    return SimWorld(scene="materials")


def numeric(m: mujoco.MjModel, name: str) -> np.ndarray:
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    assert i >= 0, name
    return m.numeric_data[m.numeric_adr[i] : m.numeric_adr[i] + m.numeric_size[i]]


def test_scenes_are_registered() -> None:
    assert {"debris", "materials", "materials_obstacle"} <= set(SCENES)


def test_materials_have_the_documented_drag_in_table_3_1_layout(materials: SimWorld) -> None:
    w = materials
    assert w.drag is not None
    assert {n: r.c for n, r in w.drag.regions.items()} == DOCUMENTED
    assert all(r.margin == 0.01 for r in w.drag.regions.values())
    assert numeric(w.model, "water_soil")[0] == WATERED_SOIL > DOCUMENTED["soil"]
    assert [w.model.site(p).name for p in w.drag.probes] == ["tool_tip"]
    boxes = {n: w.site_box(f"drag_{n}") for n in DOCUMENTED}
    for _, (c, R, h) in boxes.items():
        assert np.allclose(R, np.eye(3))
        assert c[2] + h[2] == pytest.approx(0.50) and c[2] - h[2] == pytest.approx(0.38)
        lo, hi = c - h - PANDA_BASE, c + h - PANDA_BASE  # in the thesis' robot frame
        assert lo[0] == pytest.approx(0.36) and hi[0] == pytest.approx(0.66)  # Table 3.1's x
    # Table 3.1: material 1 (seeds) on the left (+y), 2 (soil) in the middle, 3 (clay) right
    ys = {n: boxes[n][0][1] for n in DOCUMENTED}
    assert ys["seeds"] > ys["soil"] > ys["clay"]
    # compartments do not overlap
    order = ["clay", "soil", "seeds"]
    for a, b in zip(order, order[1:], strict=False):
        assert boxes[a][0][1] + boxes[a][2][1] < boxes[b][0][1] - boxes[b][2][1]


def test_the_tool_is_rigid_massless_and_touches_the_container(materials: SimWorld) -> None:
    w = materials
    m = w.model
    empty = SimWorld(scene="empty")
    hand = m.body("hand").id
    assert m.body_subtreemass[hand] == empty.model.body_subtreemass[empty.model.body("hand").id]
    assert m.geom("tool").bodyid[0] == hand and m.geom("tool").size[0] == pytest.approx(0.005)
    ee, R = w.ee_pose()
    assert np.allclose(w.site_position("tool_tip"), ee + 0.27 * R[:, 2])  # 27 cm along EE z

    def touch(g1: str, g2: str) -> bool:
        a, b = m.geom(g1), m.geom(g2)
        return bool((a.contype & b.conaffinity) or (b.contype & a.conaffinity))

    for g in ("wall_xpos", "wall_xneg", "wall_ypos", "wall_yneg", "divider_12", "stand"):
        assert touch("tool", g)
    assert not touch("tool", "floor")
    assert not touch("tool", "soil")  # the materials themselves are only drag


def test_the_tip_in_the_soil_feels_the_drag_and_watering_raises_it() -> None:
    w = SimWorld(scene="materials")
    m, d = w.model, w.data
    assert w.drag is not None
    c_soil, _, _ = w.site_box("drag_soil")
    moca = MocaModel.from_mjcf()
    ee = np.array([c_soil[0], c_soil[1], 0.45 + 0.27])  # the tip 5 cm deep in the soil
    q, err = solve_arm_ik(moca, w.q, ee, DRILL_HAND_ROTATION)
    assert err < 1e-8
    v = np.zeros(10)
    v[3:] = [0.05, -0.1, 0.08, 0.1, -0.05, 0.2, 0.1]  # rad/s: the tip moves through the soil
    w.lock_base(True)
    w.set_state(q, v)
    tip = w.site_position("tool_tip")
    jac = np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jac, None, tip, m.body("hand").id)
    v_tip = jac @ d.qvel
    assert np.linalg.norm(v_tip) > 0.02
    acts = [m.actuator(f"drag_tool_tip_{a}").id for a in "xyz"]
    R_tip = d.site_xmat[m.site("tool_tip").id].reshape(3, 3).copy()
    for c in (DOCUMENTED["soil"], WATERED_SOIL):
        w.drag.set_coefficient("soil", c)
        w.set_state(q, v)
        w.step()
        assert w.drag.inside == ["soil"] and w.drag.kv[0] == pytest.approx(c)
        # MuJoCo's actuator forces (along the tip site's axes), in the world: −c v_tip
        assert R_tip @ d.actuator_force[acts] == pytest.approx(-c * v_tip, rel=1e-6)
    w.reset()
    assert not np.any(w.drag.forces) and w.drag.kv[0] == 0.0


def test_moving_the_container_moves_its_walls_and_materials() -> None:
    w = SimWorld(scene="materials")
    c0 = w.site_box("drag_seeds")[0]
    wall0 = w.data.geom_xpos[w.model.geom("wall_xpos").id].copy()
    shift = np.array([-0.08, 0.0, 0.0])
    body0 = w.body_pose("container")[0]
    w.set_mocap_pose("container", body0 + shift)
    assert np.allclose(w.site_box("drag_seeds")[0], c0 + shift)
    assert np.allclose(w.data.geom_xpos[w.model.geom("wall_xpos").id], wall0 + shift)
    with pytest.raises(KeyError, match="mocap"):
        w.set_mocap_pose("stand", body0)


def test_the_obstacle_sits_in_the_seeds_path_under_the_surface() -> None:
    w = SimWorld(scene="materials_obstacle")
    m = w.model
    g = m.geom("wood")
    radius, half_length = g.size[0], g.size[1]
    c_wood = w.data.geom_xpos[g.id]
    axis = w.data.geom_xmat[g.id].reshape(3, 3)[:, 2]
    assert np.allclose(np.abs(axis), [0, 1, 0])  # a log lying across the stroke (along y)
    assert c_wood[2] + radius == pytest.approx(0.47)  # top 3 cm under the surface
    assert c_wood[2] - radius > 0.38  # above the container's bottom
    c, _, h = w.site_box("drag_seeds")
    assert abs(c_wood[1] - c[1]) + half_length <= h[1]  # across material 1's band
    assert abs(c_wood[0] - c[0]) + radius <= h[0]
    tool = m.geom("tool")
    assert (tool.contype & g.conaffinity) and (g.contype & tool.conaffinity)
    assert w.drag is not None and set(w.drag.regions) == set(DOCUMENTED)


def test_debris_have_the_thesis_masses_and_rest_on_the_platform() -> None:
    w = SimWorld(scene="debris")
    m = w.model
    assert m.body("debris_heavy").mass[0] == pytest.approx(2.0)
    assert m.body("debris_light").mass[0] == pytest.approx(0.7)
    assert set(w.grasp_welds) == {"debris_heavy", "debris_light"}
    start = {b: w.body_pose(b)[0] for b in w.grasp_welds}
    w.lock_base(True)
    w.step(300)
    for b, p in start.items():
        assert np.linalg.norm(w.body_pose(b)[0] - p) < 1e-3  # resting, not sliding off
        c, R, size = w.site_box(f"field_{b}")
        body_R = w.body_pose(b)[1]
        assert np.allclose(R[:, 2], body_R[:, 1], atol=1e-6)  # the field's axis is the plank's
        half_length = m.geom(b).size[1]
        assert size[0] == pytest.approx(0.10) and size[1] == pytest.approx(half_length)
        assert np.allclose(c, w.body_pose(b)[0])
