"""SimWorld: scenes, F/T sign and frame, hand weight removal, base velocity loop, locking.

Real MuJoCo and Pinocchio, no mocks, no sleeps: time is simulation time.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robot_side.model import MocaModel
from sim import SimWorld, build_model, build_spec, compile_spec

# joint PD that holds the arm around its start pose on top of Pinocchio gravity compensation
KP = np.array([400.0, 400.0, 400.0, 400.0, 100.0, 100.0, 100.0])
KD = np.array([40.0, 40.0, 40.0, 40.0, 5.0, 5.0, 5.0])


@pytest.fixture(scope="module")
def moca() -> MocaModel:
    return MocaModel.from_mjcf()


@pytest.fixture(scope="module")
def table_model() -> mujoco.MjModel:
    return build_model("table")


@pytest.fixture(scope="module")
def empty_model() -> mujoco.MjModel:
    return build_model("empty")


def hold_arm(w: SimWorld, moca: MocaModel, n: int, q_arm: np.ndarray | None = None) -> None:
    """Step n times with tau = g(q) + KP (q0 - q) - KD v on the arm."""
    q0 = w.q[3:] if q_arm is None else q_arm
    for _ in range(n):
        q, v = w.q, w.v
        moca.update(q, v)
        w.set_arm_torque(moca.g[3:] + KP * (q0 - q[3:]) - KD * v[3:])
        w.step()


def test_scene_table_builds(table_model: mujoco.MjModel) -> None:
    m = table_model
    for body in ("table", "box_red", "box_blue", "can", "base", "hand"):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body) >= 0, body
    assert m.geom("table_top").size[2] > 0 and m.geom("floor").type == mujoco.mjtGeom.mjGEOM_PLANE
    free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    assert len(free) == 3
    assert m.opt.timestep == 0.001
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET
    # table top is in front of the robot, 0.7 .. 1.3 m from the base origin, at 0.7 m height
    top = m.geom("table_top")
    x0 = m.body("table").pos[0] + top.pos[0]
    assert (x0 - top.size[0], x0 + top.size[0]) == pytest.approx((0.7, 1.3))
    assert m.body("table").pos[2] + top.pos[2] + top.size[2] == pytest.approx(0.70)
    empty = build_model("empty")
    assert empty.nq == 12 and empty.ngeom == m.ngeom - 8  # floor only (no table/objects)


def _collide(m: mujoco.MjModel, g1: int, g2: int) -> bool:
    return bool(
        (m.geom_contype[g1] & m.geom_conaffinity[g2])
        or (m.geom_contype[g2] & m.geom_conaffinity[g1])
    )


def test_collision_filters(table_model: mujoco.MjModel) -> None:
    """Base glides over the floor; base, arm and hand collide with scene objects."""
    m = table_model
    base, floor = m.body("base").id, m.geom("floor").id
    base_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == base]
    env = [m.geom(n).id for n in ("table_top", "table_leg1", "box_red", "can")]
    arm = [m.geom(n).id for n in ("link4_c", "hand_palm", "finger_left_pad")]
    assert base_geoms
    for g in base_geoms:
        assert not _collide(m, g, floor)
        assert all(_collide(m, g, e) for e in env)
        assert not any(_collide(m, g, a) for a in arm)
    for a in arm:
        assert _collide(m, a, floor) and all(_collide(m, a, e) for e in env)
    assert not _collide(m, arm[0], arm[1])  # no arm self-collision


def test_robot_in_scene_is_the_standalone_robot(table_model, moca: MocaModel) -> None:
    """Composition does not change the robot: scene M, bias at home == Pinocchio of moca.xml."""
    w = SimWorld(table_model)
    m, d = w.model, w.data
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    moca.update(w.q, w.v)
    np.testing.assert_allclose(M[w._vidx, w._vidx], moca.M, atol=1e-9)
    np.testing.assert_allclose(d.qfrc_bias[w._vidx], moca.g, atol=1e-9)
    robot_mass = m.body_subtreemass[m.body("base").id]
    assert robot_mass == pytest.approx(moca.total_mass, rel=1e-12)
    assert w.hand_mass == pytest.approx(0.70)


def test_reset_home(table_model) -> None:
    w = SimWorld(table_model)
    w.step(10)
    w.reset()
    np.testing.assert_allclose(w.q, [0, 0, 0, 0, -0.785, 0, -2.356, 0, 1.571, 0.785])
    np.testing.assert_array_equal(w.v, np.zeros(10))
    assert w.time == 0.0
    p, R = w.ee_pose()
    assert p.shape == (3,) and R.shape == (3, 3)
    assert p[0] > 0.45 and 0.8 < p[2] < 1.0  # in front of the arm, above the table
    np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-3)  # hand points down


def test_hand_weight_removed(empty_model, moca: MocaModel) -> None:
    """No external force: F_ext ~ 0 although the raw sensor carries the hand's 6.9 N weight.

    Tolerance 1e-6 N / 1e-6 N m: the held arm starts in equilibrium and stays still, so the
    quasi-static model is exact (what remains is round-off; measured ~1e-14 N).
    """
    w = SimWorld(empty_model)
    w.lock_base(True)
    hold_arm(w, moca, 500)
    f_raw, _ = w.ft_raw()
    assert np.linalg.norm(f_raw) == pytest.approx(w.hand_mass * 9.81, rel=1e-3)
    np.testing.assert_allclose(w.ft_wrench_world()[:3], 0.0, atol=1e-6)
    np.testing.assert_allclose(w.ft_wrench_world()[3:], 0.0, atol=1e-6)


@pytest.mark.parametrize(
    ("yaw", "force", "moment"),
    [
        (0.0, [10.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        (0.0, [0.0, -8.0, 5.0], [0.0, 0.0, 0.0]),
        (0.7, [6.0, 4.0, -3.0], [0.3, -0.2, 0.1]),
    ],
)
def test_applied_ee_force_is_measured(empty_model, moca, yaw, force, moment) -> None:
    """A known EE wrench (world frame, at the EE point) is read back by ft_wrench_world().

    The arm is held by g(q) + joint PD, the base locked; after 1.5 s the arm is at its static
    deflection. Tolerance 1e-4 N / 1e-5 N m: the remaining error is the hand's inertial force
    (0.7 kg x the residual acceleration of the settling arm; measured <= 5e-7 N), far below the
    errors this test guards against (sign, frame, lever arm: of the order of the applied N, N m).
    """
    w = SimWorld(empty_model)
    q = w.q
    q[2] = yaw
    w.set_state(q)
    w.lock_base(True)
    hold_arm(w, moca, 200)
    w.apply_ee_wrench(np.array(force), np.array(moment))
    hold_arm(w, moca, 1500, q_arm=q[3:])
    wrench = w.ft_wrench_world()
    np.testing.assert_allclose(wrench[:3], force, atol=1e-4)
    np.testing.assert_allclose(wrench[3:], moment, atol=1e-5)
    np.testing.assert_allclose(w.q[:3], q[:3], atol=1e-5)  # base held
    w.apply_ee_wrench(np.zeros(3))
    assert not np.any(w.data.xfrc_applied)


def test_push_plus_x_gives_positive_fx(empty_model, moca) -> None:
    w = SimWorld(empty_model)
    w.lock_base(True)
    w.apply_ee_wrench(np.array([20.0, 0.0, 0.0]))
    hold_arm(w, moca, 300)
    assert w.ft_wrench_world()[0] > 15.0


def _step_response(w: SimWorld, moca: MocaModel, axis: int, cmd: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros(n)
    for i in range(n):
        hold_arm(w, moca, 1)
        out[i] = w.v[axis]
    return out


@pytest.mark.parametrize(("axis", "cmd"), [(0, [0.1, 0, 0]), (1, [0, -0.1, 0]), (2, [0, 0, 0.5])])
def test_base_velocity_time_constant(empty_model, moca, axis, cmd) -> None:
    """Velocity step from rest: 63 % reached within 20 ms, within 1 % of the command at 100 ms."""
    w = SimWorld(empty_model)
    hold_arm(w, moca, 50)
    cmd = np.array(cmd, dtype=float)
    w.set_base_velocity(cmd)
    v = _step_response(w, moca, axis, cmd, 100)
    target = cmd[axis]
    t63 = (np.argmax(v / target >= 1 - np.exp(-1)) + 1) * w.dt
    assert t63 <= 0.020, t63
    assert v[-1] == pytest.approx(target, rel=1e-2)


def test_base_frame_command(empty_model, moca) -> None:
    """set_base_velocity_local: base-frame forward at yaw = 90 deg is world +y."""
    w = SimWorld(empty_model)
    q = w.q
    q[2] = np.pi / 2
    w.set_state(q)
    w.set_base_velocity_local(np.array([0.1, 0.0, 0.0]))
    hold_arm(w, moca, 100)
    np.testing.assert_allclose(w.v[:3], [0.0, 0.1, 0.0], atol=1e-3)


def test_lock_base(empty_model, moca) -> None:
    w = SimWorld(empty_model)
    w.set_base_velocity(np.array([0.2, 0.0, 0.0]))
    hold_arm(w, moca, 100)
    w.lock_base(True)
    q_lock = w.q[:3]
    w.apply_ee_wrench(np.array([40.0, 30.0, 0.0]), np.array([0.0, 0.0, 5.0]))
    hold_arm(w, moca, 1000)
    # soft equality constraints (solref 5 ms): ~1e-6 m / 6e-6 rad under 50 N, 5 N m
    np.testing.assert_allclose(w.q[:3], q_lock, atol=1e-4)
    assert np.all(np.abs(w.v[:3]) < 1e-4)
    w.lock_base(False)
    w.set_base_velocity(np.array([0.0, 0.1, 0.0]))
    hold_arm(w, moca, 100)
    assert w.v[1] == pytest.approx(0.1, rel=2e-2)


def test_base_contact_with_scene_object(moca) -> None:
    """The base does not touch the floor but does hit a low wall placed in its way."""
    spec = build_spec("empty")
    spec.worldbody.add_geom(
        name="wall",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.05, 1.0, 0.15],
        pos=[0.8, 0.0, 0.15],
        contype=7,
        conaffinity=7,
    )
    w = SimWorld(compile_spec(spec))
    m, d = w.model, w.data
    base, wall, floor = m.body("base").id, m.geom("wall").id, m.geom("floor").id
    w.set_base_velocity(np.array([0.3, 0.0, 0.0]))
    hit = False
    for _ in range(2000):
        hold_arm(w, moca, 1)
        for c in d.contact[: d.ncon]:
            bodies = {m.geom_bodyid[c.geom[0]], m.geom_bodyid[c.geom[1]]}
            pair = {int(c.geom[0]), int(c.geom[1])}
            assert not (base in bodies and floor in pair)
            hit |= base in bodies and wall in pair
        if hit:
            break
    assert hit
    assert 0.36 < w.q[0] < 0.45  # front face 0.36 m ahead of the origin meets the wall at 0.75


def test_hand_closes_and_warnings_stay_zero(table_model, moca) -> None:
    """2 s in the table scene with the base moving and the hand closing: no MuJoCo warnings."""
    w = SimWorld(table_model)
    fl = w.model.joint("finger_left").qposadr[0]
    fr = w.model.joint("finger_right").qposadr[0]
    w.set_hand(1.0)
    w.set_base_velocity(np.array([0.05, 0.0, 0.1]))
    hold_arm(w, moca, 1000)
    assert w.data.qpos[fl] == pytest.approx(0.04, abs=1e-3)
    assert w.data.qpos[fr] == pytest.approx(w.data.qpos[fl], abs=1e-4)
    w.set_hand(0.0)
    w.set_base_velocity(np.zeros(3))
    hold_arm(w, moca, 1000)
    assert w.data.qpos[fl] == pytest.approx(0.0, abs=1e-3)
    assert w.warnings() == {"BADQPOS": 0, "BADQVEL": 0, "BADQACC": 0, "BADCTRL": 0}
    assert w.time == pytest.approx(2.0)
