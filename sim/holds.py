"""Idle robots for scene checks: MuJoCo-only stand-ins for the robot side (tests, benchmarks).

Not the robot's controller (that is ``robot_side``): what "the robot idle" means when a scene's
own physics is checked without it.

``JointHold``: the arm held at a joint posture by gravity and Coriolis compensation from MuJoCo's
own bias forces (``qfrc_bias``: the attached handle included) plus a joint PD; the base's
velocity command is zero (its velocity actuators hold it) unless locked. ``CartesianHold``: an
EE impedance with MuJoCo's site Jacobian, tau = bias + J^T (-K e - D J qdot) - D_n qdot, base
locked; with K_x = 0 it exerts no force along x at rest. :func:`mocap_held` and
:class:`LipPourer`: a kinematic hand (a mocap body welded to a scene body) and a scripted pour
with it.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from sim import SimWorld, build_spec, compile_spec

#: Joint PD of :class:`JointHold`: N m/rad and N m s/rad, Panda joints 1..7.
KP = np.array([600.0, 600.0, 600.0, 600.0, 150.0, 150.0, 50.0])
KD = np.array([40.0, 40.0, 40.0, 40.0, 6.0, 6.0, 2.0])


class JointHold:
    """tau = qfrc_bias + KP (q0 - q) - KD qdot on the arm [N m]; q0 = ``q_arm`` [rad] or the
    posture at construction. Sets the base velocity command to zero and opens the hand."""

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
    """EE impedance about the EE pose at construction, world axes: ``k6`` (N/m x3, N m/rad x3)
    and ``d6`` (N s/m x3, N m s/rad x3) diagonal over (x, y, z, rx, ry, rz), ``d_null`` joint
    damping [N m s/rad]. Locks the base and opens the hand."""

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


def mocap_held(scene: str, body: str) -> tuple[SimWorld, int]:
    """``scene`` with a mocap body ``holder`` welded to ``body`` at ``body``'s start pose (a
    weld like the grasp welds: 5 ms, critically damped): a kinematic hand that carries the body
    along a scripted pose path while the body keeps its dynamics. Returns the world and the
    holder's mocap index (place it before the first step: keyframes do not know it)."""
    spec = build_spec(scene)
    b = spec.body(body)
    if b is None:
        raise KeyError(f"{body!r} is not in scene {scene!r}")
    spec.worldbody.add_body(name="holder", mocap=True, pos=list(b.pos), quat=list(b.quat))
    spec.add_equality(
        name="holder_weld",
        type=mujoco.mjtEq.mjEQ_WELD,
        name1="holder",
        name2=body,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        active=1,
        solref=[0.005, 1.0],
        data=[0.0] * 6 + [1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    )
    w = SimWorld(compile_spec(spec))
    return w, int(w.model.body_mocapid[w.model.body("holder").id])


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about world x by ``a`` rad."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


class LipPourer:
    """Pours from a mocap-held beaker (:func:`mocap_held`) by tilting it about world +x (its
    mouth towards -y) with its lip on a path: from above ``up`` (the beaker upright) the lip
    moves to ``lip_target`` as the tilt grows to 60 deg, then stays there, so the stream keeps
    falling from one point. ``lip_local``: the lip in the beaker's frame (the rim point on its
    -y side). Every step runs ``hold.step()`` and then ``on_step()`` if given."""

    def __init__(
        self,
        w: SimWorld,
        mocap: int,
        hold: JointHold,
        lip_local: np.ndarray,
        up: np.ndarray,
        lip_target: np.ndarray,
        on_step: Callable[[], None] | None = None,
    ) -> None:
        self.w, self.k, self.hold = w, mocap, hold
        self.lip_local = np.asarray(lip_local, dtype=float)
        self.up = np.asarray(up, dtype=float)
        self.lip0 = self.up + self.lip_local
        self.lip1 = np.asarray(lip_target, dtype=float)
        self.on_step = on_step
        #: the commanded tilt now [rad]
        self.a = 0.0

    def lip(self, a: float) -> np.ndarray:
        s = min(a / np.deg2rad(60.0), 1.0)
        return self.lip0 + (self.lip1 - self.lip0) * s

    def place(self, p: np.ndarray, a: float) -> None:
        d = self.w.data
        d.mocap_pos[self.k] = p
        d.mocap_quat[self.k] = (np.cos(a / 2), np.sin(a / 2), 0.0, 0.0)

    def _step(self) -> None:
        self.hold.step()
        if self.on_step is not None:
            self.on_step()

    def go(self, p_from: np.ndarray, p_to: np.ndarray, seconds: float) -> None:
        """Carry the beaker upright from ``p_from`` to ``p_to`` (smooth step) in ``seconds``."""
        n = int(seconds / self.w.dt)
        for i in range(n):
            s = (i + 1) / n
            self.place(p_from + (p_to - p_from) * (s * s * (3 - 2 * s)), 0.0)
            self._step()

    def tilt(self, a_to: float, seconds: float) -> None:
        """Tilt linearly to ``a_to`` [rad] in ``seconds`` along the lip path."""
        n = int(seconds / self.w.dt)
        a0 = self.a
        for i in range(n):
            self.a = a0 + (a_to - a0) * (i + 1) / n
            self.place(self.lip(self.a) - rot_x(self.a) @ self.lip_local, self.a)
            self._step()

    def wait(self, seconds: float) -> None:
        for _ in range(int(seconds / self.w.dt)):
            self._step()
