"""SimWorld additions for the scenarios: scene registration, grasp welds, joint/geometry/contact
queries. Real MuJoCo and Pinocchio; time is simulation time."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from robot_side.model import MocaModel
from robot_side.scenarios import DRILL_HAND_ROTATION, solve_arm_ik
from sim import SCENES, SimWorld, build_model

# joint PD on top of Pinocchio's gravity compensation, to hold the arm still
KP = np.array([600.0, 600.0, 600.0, 600.0, 150.0, 150.0, 150.0])
KD = np.array([50.0, 50.0, 50.0, 50.0, 8.0, 8.0, 8.0])


@pytest.fixture(scope="module")
def moca() -> MocaModel:
    return MocaModel.from_mjcf()


@pytest.fixture(scope="module")
def drill_model() -> mujoco.MjModel:
    return build_model("drill")


@pytest.fixture(scope="module")
def door_model() -> mujoco.MjModel:
    return build_model("door")


def hold(w: SimWorld, moca: MocaModel, n: int, q_arm: np.ndarray) -> None:
    """n steps of tau = g(q) + KP (q_arm - q) - KD v on the arm (base locked by the caller)."""
    for _ in range(n):
        q, v = w.q, w.v
        moca.update(q, v)
        w.set_arm_torque(moca.g[3:] + KP * (q_arm - q[3:]) - KD * v[3:])
        w.step()


def test_scenes_registered_and_graspables_get_inactive_welds(
    door_model: mujoco.MjModel, drill_model: mujoco.MjModel
) -> None:
    assert {"door", "drill"} <= set(SCENES)
    for m, body in ((door_model, "door_handle"), (drill_model, "drill")):
        e = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"grasp_{body}")
        assert e >= 0
        assert m.eq_type[e] == mujoco.mjtEq.mjEQ_WELD
        assert m.body(m.eq_obj1id[e]).name == "hand" and m.body(m.eq_obj2id[e]).name == body
        assert m.eq_active0[e] == 0
    table = build_model("table")
    welds = [e for e in range(table.neq) if table.eq_type[e] == mujoco.mjtEq.mjEQ_WELD]
    assert welds == []  # the table scene declares nothing graspable
    with pytest.raises(KeyError):
        SimWorld(table).grasp("box_red")


def test_door_scene_has_the_issue_parameters(door_model: mujoco.MjModel) -> None:
    m = door_model
    j = m.joint("door_hinge").id
    dof = m.jnt_dofadr[j]
    assert m.dof_frictionloss[dof] == pytest.approx(20.0)  # N m
    assert m.dof_damping[dof] == pytest.approx(1.0)  # N m s/rad
    assert m.jnt_stiffness[j] == pytest.approx(2.0)  # N m/rad
    assert m.qpos_spring[m.jnt_qposadr[j]] == pytest.approx(0.0)  # spring at closed
    assert m.jnt_range[j] == pytest.approx([0.0, math.radians(110.0)])
    assert m.body_subtreemass[m.body("door").id] == pytest.approx(8.0)  # kg
    leaf = m.geom("door_leaf")
    assert 2 * leaf.size[1] == pytest.approx(0.5)  # width
    w = SimWorld(m)
    anchor, axis = w.joint_anchor_axis("door_hinge")
    handle = w.site_position("door_handle")
    r = handle - anchor
    r_in_leaf = r - (r @ axis) * axis
    # 0.45 m from the hinge along the leaf (y), 0.08 m in front of it (x)
    assert abs(r_in_leaf[1]) == pytest.approx(0.45)
    assert np.allclose(axis, [0.0, 0.0, -1.0])
    assert w.door_angle() == 0.0


def test_grasp_holds_the_drill_at_the_grasp_pose_and_the_weld_carries_its_weight(
    drill_model: mujoco.MjModel, moca: MocaModel
) -> None:
    """Weld at the current relative pose: nothing jumps, the 2 kg drill hangs from the hand,
    and the weld's force on the hand is the drill's weight, as the F/T sensor measures it."""
    w = SimWorld(drill_model)
    q, err = solve_arm_ik(moca, w.q, w.site_position("drill_grasp"), DRILL_HAND_ROTATION)
    assert err < 1e-8
    w.set_state(q)
    w.lock_base(True)
    p_ee0, _ = w.ee_pose()
    assert np.linalg.norm(p_ee0 - w.site_position("drill_grasp")) < 1e-8
    w.grasp("drill")
    m, d = w.model, w.data
    e = w.grasp_welds["drill"]
    rows = np.flatnonzero((d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == e))
    assert rows.size == 6 and np.abs(d.efc_pos[rows]).max() < 1e-9  # at the current pose
    hold(w, moca, 1500, q[3:])
    p_ee, _ = w.ee_pose()
    assert np.linalg.norm(w.site_position("drill_grasp") - p_ee) < 1e-3  # drill stayed put
    weight = w.model.body_subtreemass[m.body("drill").id] * w.model.opt.gravity
    assert weight[2] == pytest.approx(-2.0 * 9.81)
    assert np.allclose(w.grasp_force(), weight, atol=0.05)  # static: weld force = weight
    assert np.allclose(w.ft_wrench_world()[:3], weight, atol=0.1)  # the F/T sees the tool
    # release: the drill falls freely, 1/2 g t^2 = 4.9 cm in 0.1 s
    z0 = w.site_position("drill_grasp")[2]
    w.release()
    assert w.grasped is None and np.allclose(w.grasp_force(), 0.0)
    hold(w, moca, 100, q[3:])
    assert z0 - w.site_position("drill_grasp")[2] == pytest.approx(0.5 * 9.81 * 0.1**2, rel=0.03)


def test_min_distance_and_contact_watch(door_model: mujoco.MjModel) -> None:
    w = SimWorld(door_model)
    door = w.body_geoms("door", subtree=True)
    base = w.body_geoms("base")
    assert [w.model.geom(g).name for g in door] == ["door_leaf"]  # bar and posts are visual
    assert "base_chassis" in [w.model.geom(g).name for g in base]
    # leaf's outer face at x = 0.70, base front face at x = 0.36
    assert w.min_distance(door, base) == pytest.approx(0.34, abs=1e-6)
    # a box resting on the table: the table pushes it up with its weight (table scene)
    t = SimWorld(build_model("table"))
    box, table = t.body_geoms("box_red"), t.body_geoms("table")
    on_box = t.watch_contacts(box, table)
    on_table = t.watch_contacts(table, box)
    t.lock_base(True)
    t.step(300)
    mg = 0.2 * 9.81
    assert on_box.count > 0 and on_box.ever
    assert np.allclose(on_box.force, [0.0, 0.0, mg], atol=1e-3)
    assert np.allclose(on_table.force, -on_box.force)
    peak, steps = on_box.take()
    assert peak == pytest.approx(mg, rel=0.5) and steps > 0
    assert on_box.take() == (0.0, 0)
    t.reset()
    assert not on_box.ever


def test_joint_queries(door_model: mujoco.MjModel) -> None:
    w = SimWorld(door_model)
    d, m = w.data, w.model
    d.qpos[m.jnt_qposadr[m.joint("door_hinge").id]] = 0.3
    d.qvel[m.jnt_dofadr[m.joint("door_hinge").id]] = -0.1
    mujoco.mj_forward(m, d)
    assert w.door_angle() == pytest.approx(0.3)
    assert w.joint_position("door_hinge") == pytest.approx(0.3)
    assert w.joint_velocity("door_hinge") == pytest.approx(-0.1)
    # opening moves the handle towards the robot (-x) on the arc about the hinge
    anchor, _ = w.joint_anchor_axis("door_hinge")
    h = w.site_position("door_handle")
    assert h[0] < 0.62
    assert np.linalg.norm((h - anchor)[:2]) == pytest.approx(math.hypot(0.45, 0.08))
    with pytest.raises(KeyError):
        w.joint_position("nope")
