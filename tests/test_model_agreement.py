"""Pinocchio (robot_side.model) and MuJoCo (sim/models/moca.xml) describe the same robot.

Real MuJoCo, real Pinocchio, no mocks. Tolerances: 1e-6 for quantities both libraries compute
analytically (they agree to ~1e-12 in practice); ~1e-5 against central finite differences.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from robot_side.model import JOINT_NAMES, MocaModel
from sim import MOCA_MJCF

N_CONFIGS = 25
TOL = 1e-6


@pytest.fixture(scope="module")
def mj() -> tuple[mujoco.MjModel, mujoco.MjData]:
    m = mujoco.MjModel.from_xml_path(str(MOCA_MJCF))
    return m, mujoco.MjData(m)


@pytest.fixture(scope="module")
def moca() -> MocaModel:
    return MocaModel.from_mjcf()


def _random_states(moca: MocaModel, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    lo = np.r_[-3.0, -3.0, -np.pi, moca.lower[3:]]
    hi = np.r_[3.0, 3.0, np.pi, moca.upper[3:]]
    for _ in range(n):
        yield rng.uniform(lo, hi), rng.normal(scale=1.0, size=10)


def _mj_set(m, d, q, v) -> None:
    d.qpos[:] = 0.0  # fingers at their locked (open) position
    d.qvel[:] = 0.0  # and still
    d.qpos[:10] = q
    d.qvel[:10] = v
    mujoco.mj_forward(m, d)


def _dh_flange(q_arm: np.ndarray) -> np.ndarray:
    """Franka flange pose in panda_link0, Craig-convention DH table of the Franka docs."""
    a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088, 0.0]
    d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0, 0.107]
    alpha = [0.0, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, np.pi / 2, 0.0]
    theta = list(q_arm) + [0.0]
    T = np.eye(4)
    for ai, di, al, th in zip(a, d, alpha, theta, strict=True):
        ca, sa, ct, st = np.cos(al), np.sin(al), np.cos(th), np.sin(th)
        T = T @ np.array(
            [
                [ct, -st, 0.0, ai],
                [st * ca, ct * ca, -sa, -sa * di],
                [st * sa, ct * sa, ca, ca * di],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return T


def test_robot_file_has_one_top_body() -> None:
    """Pinocchio's MJCF parser builds only the first body under <worldbody>: there is one."""
    world = ET.parse(MOCA_MJCF).getroot().find("worldbody")
    assert world is not None
    bodies = world.findall("body")
    assert [b.get("name") for b in bodies] == ["base"]
    assert [j.get("name") for j in bodies[0].findall("joint")] == list(JOINT_NAMES[:3])


def test_pinocchio_sees_whole_robot(mj, moca: MocaModel) -> None:
    m, _ = mj
    full = pin.buildModelFromMJCF(str(MOCA_MJCF))
    assert full.nv == m.nv == 12  # 10 controlled + 2 fingers: every MuJoCo DoF is there
    assert moca.model.nq == moca.model.nv == moca.nv == 10
    mj_mass = float(m.body_subtreemass[m.body("base").id])
    assert mj_mass == pytest.approx(float(np.sum(m.body_mass)), rel=1e-12)
    for model in (full, moca.model):
        pin_mass = sum(model.inertias[i].mass for i in range(model.njoints))
        assert pin_mass == pytest.approx(mj_mass, rel=1e-9)
    assert moca.total_mass == pytest.approx(mj_mass, rel=1e-9)
    for frame in ("ee", "ft_sensor", "hand", "base"):
        assert moca.model.existFrame(frame)


def test_joint_order_and_limits(mj, moca: MocaModel) -> None:
    m, _ = mj
    names = [m.joint(j).name for j in range(m.njnt)]
    assert names[:10] == list(JOINT_NAMES)
    assert [m.jnt_qposadr[j] for j in range(10)] == list(range(10))
    for k in range(1, 8):
        jid = moca.model.getJointId(f"panda_joint{k}")
        assert moca.model.joints[jid].idx_q == 2 + k
    rng = m.jnt_range[3:10]
    np.testing.assert_array_equal(moca.lower[3:], rng[:, 0])
    np.testing.assert_array_equal(moca.upper[3:], rng[:, 1])
    assert np.all(np.isinf(moca.lower[:3])) and np.all(np.isinf(moca.upper[:3]))
    np.testing.assert_array_equal(moca.effort_limit[3:], [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_array_equal(moca.effort_limit[:3], [4000, 4000, 1000])
    for i in range(3, 10):
        act = m.actuator(f"panda_tau{i - 2}")
        assert act.ctrlrange[1] == moca.effort_limit[i]


def test_random_configurations_agree(mj, moca: MocaModel) -> None:
    """EE pose, J, M, bias, gravity, C v at random states: MuJoCo == Pinocchio within 1e-6."""
    m, d = mj
    sid = m.site("ee").id
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    Mfull = np.zeros((m.nv, m.nv))
    for q, v in _random_states(moca, N_CONFIGS):
        moca.update(q, v)
        _mj_set(m, d, q, v)
        np.testing.assert_allclose(moca.ee_pos, d.site_xpos[sid], atol=TOL)
        np.testing.assert_allclose(moca.ee_rot, d.site_xmat[sid].reshape(3, 3), atol=TOL)
        np.testing.assert_allclose(moca.oMee.translation, moca.ee_pos, atol=0)
        mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        np.testing.assert_allclose(moca.J[:3], jacp[:, :10], atol=TOL)
        np.testing.assert_allclose(moca.J[3:], jacr[:, :10], atol=TOL)
        mujoco.mj_fullM(m, d, Mfull)
        np.testing.assert_allclose(moca.M, Mfull[:10, :10], atol=TOL)
        np.testing.assert_array_equal(moca.M, moca.M.T)
        bias_v = d.qfrc_bias[:10].copy()
        np.testing.assert_allclose(moca.nle, bias_v, atol=TOL)
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(moca.g, d.qfrc_bias[:10], atol=TOL)
        np.testing.assert_allclose(moca.C @ v, bias_v - d.qfrc_bias[:10], atol=TOL)


def test_jacobian_matches_finite_differences(mj, moca: MocaModel) -> None:
    """J vs central differences of MuJoCo's FK (position; SO(3) log for rotation)."""
    m, d = mj
    sid = m.site("ee").id
    h = 1e-6

    def fk(q):
        _mj_set(m, d, q, np.zeros(10))
        return d.site_xpos[sid].copy(), d.site_xmat[sid].reshape(3, 3).copy()

    for q, _ in _random_states(moca, 5, seed=1):
        moca.update(q, np.zeros(10))
        J_fd = np.zeros((6, 10))
        for i in range(10):
            e = np.zeros(10)
            e[i] = h
            p1, R1 = fk(q + e)
            p0, R0 = fk(q - e)
            J_fd[:3, i] = (p1 - p0) / (2 * h)
            J_fd[3:, i] = pin.log3(R1 @ R0.T) / (2 * h)  # world-frame angular velocity
        np.testing.assert_allclose(moca.J, J_fd, atol=1e-5)


def test_jacobian_derivative(mj, moca: MocaModel) -> None:
    """dJ vs d/dt J(q + t v) by central differences and vs MuJoCo's mj_jacDot."""
    m, d = mj
    sid, bid = m.site("ee").id, m.body("hand").id
    h = 1e-6
    jdp, jdr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for q, v in _random_states(moca, 5, seed=2):
        moca.update(q + h * v, v)
        Jp = moca.J.copy()
        moca.update(q - h * v, v)
        Jm = moca.J.copy()
        moca.update(q, v)
        np.testing.assert_allclose(moca.dJ, (Jp - Jm) / (2 * h), atol=1e-5)
        _mj_set(m, d, q, v)
        mujoco.mj_jacDot(m, d, jdp, jdr, d.site_xpos[sid], bid)
        np.testing.assert_allclose(moca.dJ[:3], jdp[:, :10], atol=TOL)
        np.testing.assert_allclose(moca.dJ[3:], jdr[:, :10], atol=TOL)


def test_coriolis_matrix_passivity(moca: MocaModel) -> None:
    """Mdot - 2C is skew-symmetric (Mdot from central differences of M along v)."""
    h = 1e-6
    for q, v in _random_states(moca, 5, seed=3):
        moca.update(q + h * v, v)
        Mp = moca.M.copy()
        moca.update(q - h * v, v)
        Mm = moca.M.copy()
        moca.update(q, v)
        N = (Mp - Mm) / (2 * h) - 2 * moca.C
        np.testing.assert_allclose(N, -N.T, atol=1e-5)


def test_franka_zero_convention(mj, moca: MocaModel) -> None:
    """At q_arm = 0 the arm is straight up; the flange (Franka's link8) sits at
    x = a7 = 0.088 from the joint-1 axis and z = d1 + d3 + d5 - d_F = 0.333 + 0.316 + 0.384
    - 0.107 = 0.926 above panda_link0, pointing down (Franka's Craig DH table)."""
    m, d = mj
    _mj_set(m, d, np.zeros(10), np.zeros(10))
    link0 = m.body("panda_link0").id
    p0, R0 = d.xpos[link0], d.xmat[link0].reshape(3, 3)
    np.testing.assert_allclose(p0, [0.2, 0.0, 0.4], atol=1e-12)  # documented mount
    flange = m.site("ft_sensor").id
    p_f = R0.T @ (d.site_xpos[flange] - p0)
    np.testing.assert_allclose(p_f, [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107], atol=1e-12)
    np.testing.assert_allclose(_dh_flange(np.zeros(7))[:3, 3], [0.088, 0.0, 0.926], atol=1e-12)
    # flange frame = Rx(pi); the hand/F-T frame is turned -pi/4 about the flange z
    link7 = m.body("panda_link7").id
    np.testing.assert_allclose(
        R0.T @ d.xmat[link7].reshape(3, 3), np.diag([1.0, -1.0, -1.0]), atol=1e-12
    )
    # and the whole arm follows the DH table at random joint angles
    for q, _ in _random_states(moca, 10, seed=4):
        _mj_set(m, d, q, np.zeros(10))
        T = _dh_flange(q[3:])
        p0, R0 = d.xpos[link0], d.xmat[link0].reshape(3, 3)
        np.testing.assert_allclose(
            R0.T @ (d.xpos[link7] - p0), T[:3, 3] - 0.107 * T[:3, 2], atol=1e-9
        )
        np.testing.assert_allclose(R0.T @ d.xmat[link7].reshape(3, 3), T[:3, :3], atol=1e-9)
        np.testing.assert_allclose(R0.T @ (d.site_xpos[flange] - p0), T[:3, 3], atol=1e-9)


def test_closed_fingers_keep_gravity_exact(mj, moca: MocaModel) -> None:
    """The model locks the fingers open. They close symmetrically, so the hand's CoM does not
    move: gravity still agrees to 1e-6 with the fingers closed; M is off by at most the
    fingers' parallel-axis change 2 m (y_open^2 - y_closed^2) = 2.24e-4 kg m^2."""
    m, d = mj
    Mfull = np.zeros((m.nv, m.nv))
    for q, _ in _random_states(moca, 5, seed=5):
        moca.update(q, np.zeros(10))
        _mj_set(m, d, q, np.zeros(10))
        d.qpos[10:12] = 0.04  # closed
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(moca.g, d.qfrc_bias[:10], atol=TOL)
        mujoco.mj_fullM(m, d, Mfull)
        err = np.abs(moca.M - Mfull[:10, :10]).max()
        assert 1e-6 < err <= 2.3e-4
