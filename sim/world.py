"""MOCA in MuJoCo: scene composition and a small, fast stepping/sensing wrapper.

Frames (SI units throughout):

- world: Z up, gravity (0, 0, -9.81) m/s^2. The robot's base origin starts at the world origin
  facing +x.
- base: origin on the floor under the footprint centre, x forward, z up; its pose is
  q[0:3] = (base_x, base_y, base_yaw) in the world (the slide joints are world-aligned).
- ee: the ``ee`` site, the hand's grasp point 0.1034 m along the flange z axis.
- F/T: the ``ft_sensor`` site at the flange (hand frame: flange rotated -pi/4 about z).

Stepping uses ``mj_step2`` followed by ``mj_step1`` so that, between calls to :meth:`SimWorld.step`,
positions, velocities and kinematics (site poses) all describe the *current* state, and the
controls you set are applied at the next step. The F/T sensor is an acceleration-stage sensor: its
value is the one computed during the last step (for the state 1 ms earlier).
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np

from sim import MOCA_MJCF, SCENES_DIR

#: Scene names understood by :func:`build_model` (a path to an MJCF file also works).
SCENES: dict[str, Path] = {
    "empty": SCENES_DIR / "empty.xml",
    "table": SCENES_DIR / "table.xml",
}
#: Controlled robot joints in q/v order.
ROBOT_JOINTS: tuple[str, ...] = (
    "base_x",
    "base_y",
    "base_yaw",
    *(f"panda_joint{i}" for i in range(1, 8)),
)
BASE_ACTUATORS: tuple[str, ...] = ("base_vx", "base_vy", "base_wz")
ARM_ACTUATORS: tuple[str, ...] = tuple(f"panda_tau{i}" for i in range(1, 8))
HAND_ACTUATOR: str = "hand"
#: Equality constraints added by :func:`build_spec` to hold the base (inactive by default).
BASE_LOCKS: tuple[str, ...] = ("lock_base_x", "lock_base_y", "lock_base_yaw")


def build_spec(scene: str | Path = "table") -> mujoco.MjSpec:
    """Scene spec with MOCA attached at the world origin.

    ``scene`` is a name in :data:`SCENES` or a path to a scene MJCF (without robot). The
    robot's physics options (timestep 1 ms, implicitfast, autoreset disabled) are copied to
    the scene, and three inactive joint equalities ``lock_base_*`` are added for
    :meth:`SimWorld.lock_base`.
    """
    path = SCENES.get(str(scene), Path(scene))
    spec = mujoco.MjSpec.from_file(str(path))
    robot = mujoco.MjSpec.from_file(str(MOCA_MJCF))
    # set the parent's options first: on conflict, attach keeps the parent's values
    spec.option.timestep = robot.option.timestep
    spec.option.integrator = robot.option.integrator
    spec.option.disableflags |= robot.option.disableflags
    frame = spec.worldbody.add_frame(name="moca_mount")
    with _mujoco_log_off():  # see compile_spec
        spec.attach(robot, prefix="", frame=frame)  # keep the robot's names ("ee", "base_x", ...)
    for name, joint in zip(BASE_LOCKS, ROBOT_JOINTS[:3], strict=True):
        spec.add_equality(
            name=name,
            type=mujoco.mjtEq.mjEQ_JOINT,
            name1=joint,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            active=0,
            data=[0.0] * 12,
            solref=[0.005, 1.0],
        )
    return spec


def build_model(scene: str | Path = "table") -> mujoco.MjModel:
    """Compiled MuJoCo model of MOCA in ``scene`` ("table", "empty", or a scene MJCF path)."""
    return compile_spec(build_spec(scene))


_EMPTY_PREFIX_WARNING = "empty prefix may prevent the model from being saved"


@contextlib.contextmanager
def _mujoco_log_off() -> Iterator[None]:
    """Temporarily stop MuJoCo's C-level log (console and MUJOCO_LOG.TXT in the cwd)."""
    saved = mujoco.MjLogConfig.get()
    quiet = mujoco.MjLogConfig.get()
    quiet.logto_console = False
    quiet.logto_file = False
    quiet.set()
    try:
        yield
    finally:
        saved.set()


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile a spec from :func:`build_spec`, dropping MuJoCo's empty-attach-prefix warning.

    The robot is attached with prefix "" so that its names stay those of ``moca.xml``; MuJoCo
    then warns (console, MUJOCO_LOG.TXT and a Python UserWarning) that saving the composed
    model to XML may not round-trip. We never save composed models, so that one warning is
    dropped; every other compiler warning is re-issued as a Python warning.
    """
    with warnings.catch_warnings(record=True) as caught, _mujoco_log_off():
        warnings.simplefilter("always")
        model = spec.compile()
    for w in caught:
        if _EMPTY_PREFIX_WARNING not in str(w.message):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return model


def base_to_world_velocity(v_base: np.ndarray, yaw: float) -> np.ndarray:
    """Convert a base-frame twist (vx, vy [m/s], wz [rad/s]) to the world frame at ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * v_base[0] - s * v_base[1], s * v_base[0] + c * v_base[1], v_base[2]])


def _contiguous(idx: np.ndarray) -> slice | np.ndarray:
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


class SimWorld:
    """MuJoCo model + data of MOCA in a scene, with the robot's command and sensing interface.

    q = (base_x [m], base_y [m], base_yaw [rad], panda_joint1..7 [rad]) (world frame for the
    base), v its time derivative. Commands: arm joint torques [N m], base velocity (world
    frame), hand closure (0 = open .. 1 = closed).
    """

    def __init__(self, model: mujoco.MjModel | None = None, scene: str | Path = "table") -> None:
        """Use ``model`` (from :func:`build_model`) or build the ``scene``; then :meth:`reset`."""
        m = model if model is not None else build_model(scene)
        self.model: mujoco.MjModel = m
        self.data: mujoco.MjData = mujoco.MjData(m)

        def jid(n: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)

        def aid(n: str) -> int:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
            if i < 0:
                raise KeyError(f"actuator {n!r} not in model")
            return i

        jids = [jid(n) for n in ROBOT_JOINTS]
        if min(jids) < 0:
            raise KeyError("robot joints missing from model")
        self._qidx = _contiguous(np.array([m.jnt_qposadr[j] for j in jids]))
        self._vidx = _contiguous(np.array([m.jnt_dofadr[j] for j in jids]))
        self._base_act = _contiguous(np.array([aid(n) for n in BASE_ACTUATORS]))
        self._arm_act = _contiguous(np.array([aid(n) for n in ARM_ACTUATORS]))
        self._hand_act = aid(HAND_ACTUATOR)
        self._hand_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand")
        self._ee_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ee")
        self._ft_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ft_sensor")
        f_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_force")
        t_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_torque")
        fa, ta = int(m.sensor_adr[f_id]), int(m.sensor_adr[t_id])
        self._ft_f = slice(fa, fa + 3)
        self._ft_t = slice(ta, ta + 3)
        self._locks = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, n) for n in BASE_LOCKS]
        )
        self._base_qadr = np.array([m.jnt_qposadr[j] for j in jids[:3]])
        self.hand_mass: float = float(m.body_subtreemass[self._hand_body])
        self._ee_wrench = np.zeros(6)
        self._ee_wrench_on = False
        self._xfrc = self.data.xfrc_applied[self._hand_body]
        self.reset()

    # ------------------------------------------------------------------ setup
    def reset(self, keyframe: str | None = "home") -> None:
        """Reset time, state, controls and applied wrenches; unlock the base.

        The robot's joints go to the named keyframe of ``moca.xml`` (``None``: all zeros, i.e. the
        arm straight up); scene objects go to their initial poses; controls to the keyframe's
        (zero: no torque, base velocity 0, hand open).
        """
        m, d = self.model, self.data
        if keyframe is None:
            mujoco.mj_resetData(m, d)
        else:
            key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, keyframe)
            if key < 0:
                raise KeyError(f"keyframe {keyframe!r} not in the model")
            # attached from moca.xml: robot joints as there, scene objects at their qpos0
            mujoco.mj_resetDataKeyframe(m, d, key)
        self._ee_wrench[:] = 0.0
        self._ee_wrench_on = False
        d.eq_active[self._locks] = 0
        mujoco.mj_forward(m, d)

    def set_state(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Teleport the robot to q (10,) with velocity v (10,, default 0); fingers untouched.

        Recomputes kinematics (``mj_forward``); meant for tests and scenario setup.
        """
        d = self.data
        d.qpos[self._qidx] = q
        d.qvel[self._vidx] = 0.0 if v is None else v
        mujoco.mj_forward(self.model, d)

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    @property
    def q(self) -> np.ndarray:
        """(10,) copy of q = (base_x [m], base_y [m], base_yaw [rad], panda_joint1..7 [rad])."""
        return self.data.qpos[self._qidx].copy()

    @property
    def v(self) -> np.ndarray:
        """(10,) copy of v: base (vx, vy [m/s], wz [rad/s]) in WORLD frame, arm rates [rad/s]."""
        return self.data.qvel[self._vidx].copy()

    @property
    def dt(self) -> float:
        """Physics time step [s]."""
        return float(self.model.opt.timestep)

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """EE (``ee`` site) position (3,) [m] and rotation matrix (3, 3), world frame (copies)."""
        d = self.data
        return d.site_xpos[self._ee_site].copy(), d.site_xmat[self._ee_site].reshape(3, 3).copy()

    def ft_raw(self) -> tuple[np.ndarray, np.ndarray]:
        """Raw F/T reading: force [N] and torque [N m] that the arm (link7) exerts on the hand
        subtree, expressed in the ``ft_sensor`` site frame, torque about the site point."""
        s = self.data.sensordata
        return s[self._ft_f].copy(), s[self._ft_t].copy()

    def ft_wrench_world(self) -> np.ndarray:
        """External wrench on the hand (6,) = (F [N], M [N m]), WORLD frame, moment about the EE.

        Sign: the wrench the environment applies to the robot (push the hand towards +x and
        F_x > 0). Computed from the F/T sensor by removing the hand subtree's own weight
        (palm + fingers, mass ``hand_mass``, at its current CoM), i.e. quasi-static: the hand's
        inertial forces (m a, angular momentum rate) are neglected, so the value is exact at
        rest and off by about hand_mass * a_hand while moving.
        """
        d = self.data
        R = d.site_xmat[self._ft_site].reshape(3, 3)
        f_par = R @ d.sensordata[self._ft_f]
        t_par = R @ d.sensordata[self._ft_t]
        p_s = d.site_xpos[self._ft_site]
        w = self.hand_mass * self.model.opt.gravity
        # static balance of the hand: f_par + w + F = 0; moments about p_s likewise
        F = -f_par - w
        M_s = -t_par - np.cross(d.subtree_com[self._hand_body] - p_s, w)
        M_ee = M_s - np.cross(d.site_xpos[self._ee_site] - p_s, F)
        return np.concatenate([F, M_ee])

    def warnings(self) -> dict[str, int]:
        """MuJoCo warning counters since the last reset: BADQPOS, BADQVEL, BADQACC, BADCTRL."""
        w = self.data.warning
        W = mujoco.mjtWarning
        return {
            "BADQPOS": int(w[W.mjWARN_BADQPOS].number),
            "BADQVEL": int(w[W.mjWARN_BADQVEL].number),
            "BADQACC": int(w[W.mjWARN_BADQACC].number),
            "BADCTRL": int(w[W.mjWARN_BADCTRL].number),
        }

    # --------------------------------------------------------------- commands
    def set_arm_torque(self, tau: np.ndarray) -> None:
        """Panda joint torques (7,) [N m]; MuJoCo clamps to +-87 (j1-4) / +-12 (j5-7)."""
        self.data.ctrl[self._arm_act] = tau

    def set_base_velocity(self, v_world: np.ndarray) -> None:
        """Base velocity command (vx, vy [m/s], wz [rad/s]) in the WORLD frame.

        The base slide joints are world-aligned, so these are the velocity actuators' setpoints
        directly (|vx|, |vy| <= 2 m/s, |wz| <= 3 rad/s). For a base-frame command use
        :meth:`set_base_velocity_local` or :func:`base_to_world_velocity`.
        """
        self.data.ctrl[self._base_act] = v_world

    def set_base_velocity_local(self, v_base: np.ndarray) -> None:
        """Base velocity command (vx, vy [m/s], wz [rad/s]) in the BASE frame."""
        yaw = float(self.data.qpos[self._base_qadr[2]])
        self.set_base_velocity(base_to_world_velocity(v_base, yaw))

    def set_hand(self, u: float) -> None:
        """Hand closure command: 0 = open (8 cm between the pads) .. 1 = closed."""
        self.data.ctrl[self._hand_act] = u

    def lock_base(self, locked: bool = True) -> None:
        """Hold the base at its current pose (True) or release it (False).

        Locking activates three joint equality constraints pinning base_x, base_y, base_yaw to
        their values now (stiff soft constraints, solref 5 ms) and zeroes the base velocity
        command; the velocity actuators stay active and add damping. Unlocking only deactivates
        the constraints.
        """
        d = self.data
        if locked:
            self.model.eq_data[self._locks, 0] = d.qpos[self._base_qadr]
            d.ctrl[self._base_act] = 0.0
        d.eq_active[self._locks] = 1 if locked else 0

    def apply_ee_wrench(self, f_world: np.ndarray, m_world: np.ndarray | None = None) -> None:
        """Apply an external wrench (force [N], moment [N m], world frame) to the hand at the EE.

        Kept until changed (pass zeros to remove) and re-applied each step through
        ``xfrc_applied`` of the hand body, with the lever arm from the hand's CoM to the EE point
        updated every step. The F/T sensor sees it like any contact.
        """
        self._ee_wrench[:3] = f_world
        self._ee_wrench[3:] = 0.0 if m_world is None else m_world
        self._ee_wrench_on = bool(np.any(self._ee_wrench))
        if not self._ee_wrench_on:
            self._xfrc[:] = 0.0

    def _update_xfrc(self) -> None:
        d = self.data
        f = self._ee_wrench[:3]
        r = d.site_xpos[self._ee_site] - d.xipos[self._hand_body]
        self._xfrc[:3] = f
        self._xfrc[3:] = self._ee_wrench[3:] + np.cross(r, f)

    # ---------------------------------------------------------------- stepping
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps (1 ms each) with the current controls."""
        m, d = self.model, self.data
        for _ in range(n):
            if self._ee_wrench_on:
                self._update_xfrc()
            mujoco.mj_step2(m, d)
            mujoco.mj_step1(m, d)
