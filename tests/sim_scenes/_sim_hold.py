"""The robot's stand-in for these tests: MuJoCo-only holds, no robot_side.

``JointHold``: the arm held at a joint posture by gravity and Coriolis compensation from MuJoCo's
own bias forces (``qfrc_bias``: the attached handle included) plus a joint PD; the base's
velocity command is zero (its velocity actuators hold it) unless locked. ``CartesianHold``: an
EE impedance with MuJoCo's site Jacobian, tau = bias + J^T (-K e - D J qdot) - D_n qdot, base
locked; with K_x = 0 it exerts no force along x at rest.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim import SimWorld

KP = np.array([600.0, 600.0, 600.0, 600.0, 150.0, 150.0, 50.0])
KD = np.array([40.0, 40.0, 40.0, 40.0, 6.0, 6.0, 2.0])


class JointHold:
    """tau = qfrc_bias + KP (q0 - q) - KD qdot on the arm; q0 = the posture at construction."""

    def __init__(self, w: SimWorld, q_arm: np.ndarray | None = None) -> None:
        self.w = w
        self.q0 = w.q[3:].copy() if q_arm is None else np.asarray(q_arm, dtype=float)
        m = w.model
        jid = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"panda_joint{i}") for i in range(1, 8)
        ]
        self.dofs = np.array([m.jnt_dofadr[j] for j in jid])
        w.set_base_velocity(np.zeros(3))
        w.set_hand(0.0)

    def torque(self) -> np.ndarray:
        w = self.w
        q, v = w.q[3:], w.v[3:]
        return w.data.qfrc_bias[self.dofs] + KP * (self.q0 - q) - KD * v

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.w.set_arm_torque(self.torque())
            self.w.step()


class CartesianHold:
    """EE impedance about the EE pose at construction; K6, D6 diagonal (x, y, z, rx, ry, rz)."""

    def __init__(self, w: SimWorld, k6: np.ndarray, d6: np.ndarray, d_null: float = 2.0) -> None:
        self.w = w
        self.p0, self.R0 = w.ee_pose()
        self.k = np.asarray(k6, dtype=float)
        self.dmp = np.asarray(d6, dtype=float)
        self.d_null = d_null
        m = w.model
        self.site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ee")
        jid = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"panda_joint{i}") for i in range(1, 8)
        ]
        self.dofs = np.array([m.jnt_dofadr[j] for j in jid])
        self.jp = np.zeros((3, m.nv))
        self.jr = np.zeros((3, m.nv))
        w.lock_base(True)
        w.set_hand(0.0)

    def torque(self) -> np.ndarray:
        w = self.w
        m, d = w.model, w.data
        mujoco.mj_jacSite(m, d, self.jp, self.jr, self.site)
        J = np.vstack([self.jp[:, self.dofs], self.jr[:, self.dofs]])
        p, R = w.ee_pose()
        rv = np.zeros(3)
        q_err = np.zeros(4)
        mujoco.mju_mat2Quat(q_err, (R @ self.R0.T).ravel())
        mujoco.mju_quat2Vel(rv, q_err, 1.0)
        e = np.concatenate([p - self.p0, rv])
        qd = w.v[3:]
        f = -self.k * e - self.dmp * (J @ qd)
        return d.qfrc_bias[self.dofs] + J.T @ f - self.d_null * qd

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.w.set_arm_torque(self.torque())
            self.w.step()
