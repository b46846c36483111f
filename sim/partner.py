"""The co-carrying partner (thesis §4.1.1, Figs. 4.3 and 4.6): the F/T handle on MOCA's hand, a
simulated human with a wrist, and the magnetic clamp between them. MuJoCo and NumPy only.

Build time (called by :func:`sim.world.build_spec`):

- :func:`mount_handle`: a scene that declares ``<text name="hand_mount" data="ft_handle"/>``
  gets ``sim/models/ft_handle.xml`` attached to the ``hand`` body, so that its body frame
  ``ft_handle`` is the sensor frame Σ_FT, 210 mm along -y of Σ_EE with Σ_EE's orientation. The
  robot file ``moca.xml`` is not touched.
- :func:`add_clamp`: with the handle mounted and a body ``human_wrist`` in the scene, an inactive
  weld ``magnetic_clamp`` (body 1 ``ft_handle``, body 2 ``human_wrist``) is added.

Run time (made by :class:`sim.world.SimWorld` when the model has them):

- :class:`FtHandle`: the handle's F/T sensor, read as a real sensor reads it (the handle's
  weight and the human's wrench, in Σ_FT).
- :class:`HumanPartner`: the wrist is a 1 kg rigid body on three world slides and a ball joint,
  held up by gravity compensation (the human carries their own arm). The human's arm is an
  impedance about an intended wrist pose that the caller drives each step (scripted, or a
  recorded trajectory, :class:`WristTrajectory`): F = K_t (p_d - p) + D_t (v_d - v),
  τ = K_r log(R^T R_d) + D_r (ω_d - ω), applied as generalized forces before every step. The
  wrist's motion is therefore the physics' answer to that arm and to whatever the clamp
  transmits; the arm's force is a reading, not a command.
- :class:`MagneticClamp`: three disk magnets of 12.18 N (thesis: 3 x 12.18 = 36.54 N). While
  clamped the weld's constraint force is read after every ``mj_step2`` (``efc_force`` of its
  three translational rows, world frame, the force on the handle); the first step whose force
  norm exceeds ``break_force`` deactivates the weld (the next step no longer has it) and opens
  the push switch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from sim import SIM_DIR

HANDLE_MJCF = SIM_DIR / "models" / "ft_handle.xml"
#: Scene custom text naming a model of ``sim/models`` to mount on the hand.
HAND_MOUNT_TEXT = "hand_mount"
HANDLE_BODY = "ft_handle"
HANDLE_SENSOR_SITE = "handle_ft"
HANDLE_CLAMP_SITE = "handle_clamp"
#: Σ_FT's origin in Σ_EE [m] (thesis: 210 mm along the negative y axis), same orientation.
HANDLE_OFFSET_EE: tuple[float, float, float] = (0.0, -0.21, 0.0)
WRIST_BODY = "human_wrist"
WRIST_SLIDES: tuple[str, str, str] = ("human_wrist_x", "human_wrist_y", "human_wrist_z")
WRIST_BALL = "human_wrist_rot"
TORSO_BODY = "human"
#: Scene custom numeric: the human arm's impedance (K_t N/m, D_t N s/m, K_r N m/rad,
#: D_r N m s/rad).
ARM_NUMERIC = "human_arm"
#: Scene custom numeric: the wrist's start pose (x, y, z m; qw, qx, qy, qz), world.
WRIST_START_NUMERIC = "human_wrist_start"
CLAMP_EQUALITY = "magnetic_clamp"
#: One disk magnet (12 mm x 10 mm) at 4 mm gap [N] (thesis §4.1.1).
MAGNET_FORCE = 12.18
N_MAGNETS = 3
#: The clamp lets go above this force [N].
BREAK_FORCE = N_MAGNETS * MAGNET_FORCE
#: The clamp weld: 5 ms, critically damped (like the grasp welds).
CLAMP_SOLREF: tuple[float, float] = (0.005, 1.0)
#: The magnets catch only when the wearable part is this close to the clamp face [m, rad].
CAPTURE_DISTANCE = 0.005
CAPTURE_ANGLE = 0.2

_BODY = mujoco.mjtObj.mjOBJ_BODY


# ----------------------------------------------------------------------------- build time
def _text(spec: mujoco.MjSpec, name: str) -> str | None:
    for text in spec.texts:
        if text.name == name:
            return str(text.data)
    return None


def mount_handle(spec: mujoco.MjSpec) -> bool:
    """Attach the F/T handle to the hand if the scene declares ``hand_mount = ft_handle``.

    The handle spec is attached (empty prefix: its names stay ``ft_handle``, ``handle_ft``,
    ``handle_force`` ...) at a frame of the ``hand`` body placed at the ``ee`` site plus
    :data:`HANDLE_OFFSET_EE` (Σ_EE and the hand frame have the same orientation). Returns
    whether it mounted something.
    """
    what = _text(spec, HAND_MOUNT_TEXT)
    if what is None:
        return False
    if what.strip() != HANDLE_BODY:
        raise ValueError(f"hand_mount: unknown model {what!r} (known: {HANDLE_BODY!r})")
    hand = spec.body("hand")
    ee = spec.site("ee")
    if hand is None or ee is None:
        raise ValueError("hand_mount needs the robot's hand body and ee site")
    pos = np.asarray(ee.pos, dtype=float) + np.asarray(HANDLE_OFFSET_EE)
    frame = hand.add_frame(name="ft_handle_mount", pos=pos.tolist())
    handle = mujoco.MjSpec.from_file(str(HANDLE_MJCF))
    spec.attach(handle, prefix="", frame=frame)
    return True


def add_clamp(spec: mujoco.MjSpec) -> bool:
    """Add the inactive weld ``magnetic_clamp`` (``ft_handle`` ↔ ``human_wrist``) when both
    bodies exist; its relative pose is set when the clamp engages. Returns whether it did."""
    if spec.body(HANDLE_BODY) is None or spec.body(WRIST_BODY) is None:
        return False
    spec.add_equality(
        name=CLAMP_EQUALITY,
        type=mujoco.mjtEq.mjEQ_WELD,
        name1=HANDLE_BODY,
        name2=WRIST_BODY,
        objtype=_BODY,
        active=0,
        data=[0.0] * 6 + [1.0, 0.0, 0.0, 0.0, 1.0] + [0.0],
        solref=list(CLAMP_SOLREF),
    )
    return True


# ------------------------------------------------------------------------------ helpers
def equality_rows(d: mujoco.MjData, eq: int) -> np.ndarray:
    """efc row indices of equality ``eq`` in the constraint just solved (empty if inactive).

    Equality rows come first in the efc arrays (``d.ne`` of them); valid right after
    ``mj_step2`` or ``mj_forward``, before the next ``mj_step1``."""
    ne = int(d.ne)
    return np.flatnonzero(d.efc_id[:ne] == eq)


def _name(m: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    return int(mujoco.mj_name2id(m, obj, name))


def _numeric(m: mujoco.MjModel, name: str, size: int) -> np.ndarray | None:
    i = _name(m, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        return None
    adr, n = int(m.numeric_adr[i]), int(m.numeric_size[i])
    if n != size:
        raise ValueError(f"custom numeric {name!r} needs {size} values, has {n}")
    vals = np.array(m.numeric_data[adr : adr + n], dtype=float)
    if not np.all(np.isfinite(vals)):
        raise ValueError(f"custom numeric {name!r} is not finite")
    return vals


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    r = np.empty(9)
    mujoco.mju_quat2Mat(r, q)
    return r.reshape(3, 3)


# ------------------------------------------------------------------------------ handle
class FtHandle:
    """The handle's F/T sensor (Σ_FT = body ``ft_handle``), as a real sensor reads it.

    :meth:`wrench` is (f [N], τ [N m]) in Σ_FT about its origin: the wrench the handle side
    (the 0.47 kg beyond the sensor, and through the clamp the human) applies to the sensor,
    i.e. minus MuJoCo's force/torque sensor (which gives the hand's wrench on the handle). At
    rest and unclamped it is the handle's weight: f = R_W,FTᵀ (0, 0, -m g), τ = c × f with
    c = :attr:`com` (60 mm along -y). A pull by the human along +x of Σ_FT reads +f_x. It is an
    acceleration-stage sensor: the value of the last step.
    """

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        self.model, self.data = m, d
        self.body = _name(m, _BODY, HANDLE_BODY)
        self.site = _name(m, mujoco.mjtObj.mjOBJ_SITE, HANDLE_SENSOR_SITE)
        self.clamp_site = _name(m, mujoco.mjtObj.mjOBJ_SITE, HANDLE_CLAMP_SITE)
        f = _name(m, mujoco.mjtObj.mjOBJ_SENSOR, "handle_force")
        t = _name(m, mujoco.mjtObj.mjOBJ_SENSOR, "handle_torque")
        if min(self.body, self.site, self.clamp_site, f, t) < 0:
            raise KeyError("the F/T handle's body, sites or sensors are missing")
        self._f = slice(int(m.sensor_adr[f]), int(m.sensor_adr[f]) + 3)
        self._t = slice(int(m.sensor_adr[t]), int(m.sensor_adr[t]) + 3)
        #: kg, the mass beyond the sensor (body subtree)
        self.mass = float(m.body_subtreemass[self.body])
        #: m, its centre of mass in Σ_FT
        self.com = np.array(m.body_ipos[self.body], dtype=float)

    @classmethod
    def from_model(cls, m: mujoco.MjModel, d: mujoco.MjData) -> FtHandle | None:
        return cls(m, d) if _name(m, _BODY, HANDLE_BODY) >= 0 else None

    def wrench(self) -> np.ndarray:
        """(6,) (f [N], τ [N m]) in Σ_FT about its origin, the reading (see the class)."""
        s = self.data.sensordata
        out = np.empty(6)
        out[:3] = -s[self._f]
        out[3:] = -s[self._t]
        return out

    def weight_wrench(self) -> np.ndarray:
        """(6,) what :meth:`wrench` reads at rest with nothing attached, at the current pose."""
        R = self.data.site_xmat[self.site].reshape(3, 3)
        f = R.T @ (self.mass * self.model.opt.gravity)
        return np.concatenate([f, np.cross(self.com, f)])

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) [m] and rotation (3, 3) of Σ_FT (copies)."""
        d = self.data
        return d.site_xpos[self.site].copy(), d.site_xmat[self.site].reshape(3, 3).copy()

    def clamp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World pose of the clamp face (site ``handle_clamp``): where the wearable part seats."""
        d = self.data
        s = self.clamp_site
        return d.site_xpos[s].copy(), d.site_xmat[s].reshape(3, 3).copy()


# --------------------------------------------------------------------------- trajectory
@dataclass(frozen=True)
class WristTrajectory:
    """An intended wrist pose over time (world): ``times`` (n,) s, increasing; ``positions``
    (n, 3) m; ``quats`` (n, 4) unit (w, x, y, z), or None to keep the current orientation.
    Sampled by linear interpolation (positions) and slerp (orientations), held at the ends;
    the velocity is the segment's slope (zero outside). A recorded mocap wrist track (e.g. the
    wearable part's marker) becomes one with ``from_arrays``."""

    times: np.ndarray
    positions: np.ndarray
    quats: np.ndarray | None = None

    @classmethod
    def from_arrays(
        cls, times: ArrayLike, positions: ArrayLike, quats: ArrayLike | None = None
    ) -> WristTrajectory:
        t = np.asarray(times, dtype=float)
        p = np.asarray(positions, dtype=float)
        if t.ndim != 1 or t.size < 2 or p.shape != (t.size, 3):
            raise ValueError("times (n >= 2,) and positions (n, 3) needed")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise ValueError("trajectory contains NaN or Inf")
        if np.any(np.diff(t) <= 0):
            raise ValueError("trajectory times must increase")
        q = None
        if quats is not None:
            q = np.asarray(quats, dtype=float)
            if q.shape != (t.size, 4) or not np.all(np.isfinite(q)):
                raise ValueError("quats must be (n, 4) and finite")
            n = np.linalg.norm(q, axis=1)
            if np.any(np.abs(n - 1.0) > 1e-6):
                raise ValueError("quats must be unit quaternions (w, x, y, z)")
        return cls(t, p, q)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]:
        """(position, quaternion or None, linear velocity, angular velocity (world)) at t."""
        ts = self.times
        if t <= ts[0] or t >= ts[-1]:
            i = 0 if t <= ts[0] else ts.size - 1
            q = None if self.quats is None else self.quats[i].copy()
            return self.positions[i].copy(), q, np.zeros(3), np.zeros(3)
        k = int(np.searchsorted(ts, t, side="right")) - 1
        h = ts[k + 1] - ts[k]
        s = (t - ts[k]) / h
        p = (1 - s) * self.positions[k] + s * self.positions[k + 1]
        v = (self.positions[k + 1] - self.positions[k]) / h
        if self.quats is None:
            return p, None, v, np.zeros(3)
        qa, qb = self.quats[k], self.quats[k + 1]
        dw = np.empty(3)
        mujoco.mju_subQuat(dw, qb, qa)  # local rotation vector from qa to qb
        q = qa.copy()
        mujoco.mju_quatIntegrate(q, dw, s)
        w_world = _quat_to_mat(qa) @ dw / h
        return p, q, v, w_world


# ------------------------------------------------------------------------------- human
class HumanPartner:
    """The simulated human's wrist, driven through the arm's impedance (see the module).

    ``set_wrist_target`` sets the intended pose (and its velocity) used from the next step;
    :meth:`play` follows a :class:`WristTrajectory` on simulation time instead. Readings:
    :meth:`wrist_pose`, :meth:`wrist_velocity` (the tracked wearable part), :meth:`arm_force`
    (what the human's arm exerts on the wrist, the human's effort). The torso (mocap body
    ``human``) is for show only and is placed with :meth:`set_body`.
    """

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        self.model, self.data = m, d
        self.body = _name(m, _BODY, WRIST_BODY)
        if int(m.body_parentid[self.body]) != 0:
            raise ValueError("human_wrist must be a child of the world body")
        if not np.allclose(m.body_quat[self.body], [1, 0, 0, 0]):
            raise ValueError("human_wrist's body frame must be world-aligned (quat 1 0 0 0)")
        jids = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in (*WRIST_SLIDES, WRIST_BALL)]
        if min(jids) < 0:
            raise KeyError(f"human_wrist needs joints {WRIST_SLIDES} and {WRIST_BALL!r}")
        types = [int(m.jnt_type[j]) for j in jids]
        if types != [mujoco.mjtJoint.mjJNT_SLIDE] * 3 + [mujoco.mjtJoint.mjJNT_BALL]:
            raise ValueError("human_wrist: three slides then a ball joint expected")
        axes = np.array([m.jnt_axis[j] for j in jids[:3]])
        if not np.allclose(axes, np.eye(3)):
            raise ValueError("human_wrist slides must be along world x, y, z")
        self._qp = int(m.jnt_qposadr[jids[0]])  # 3 slide qpos, then 4 of the ball
        self._dof = int(m.jnt_dofadr[jids[0]])  # 3 slide dofs, then 3 of the ball (local)
        self._origin = np.array(m.body_pos[self.body], dtype=float)
        imp = _numeric(m, ARM_NUMERIC, 4)
        if imp is None or np.any(imp <= 0):
            raise ValueError(f"custom numeric {ARM_NUMERIC!r} (K_t D_t K_r D_r > 0) needed")
        #: N/m, N s/m, N m/rad, N m s/rad: the arm's impedance about the intended pose
        self.k_t, self.d_t, self.k_r, self.d_r = (float(x) for x in imp)
        start = _numeric(m, WRIST_START_NUMERIC, 7)
        if start is None:
            start = np.concatenate([self._origin, [1.0, 0.0, 0.0, 0.0]])
        self.start_position = start[:3].copy()
        self.start_quat = start[3:] / np.linalg.norm(start[3:])
        self.torso = _name(m, _BODY, TORSO_BODY)
        self._torso_mocap = int(m.body_mocapid[self.torso]) if self.torso >= 0 else -1
        self._torso0 = (
            (m.body_pos[self.torso].copy(), m.body_quat[self.torso].copy())
            if self._torso_mocap >= 0
            else None
        )
        self.mass = float(m.body_mass[self.body])
        self._p_d = np.zeros(3)
        self._q_d = np.array([1.0, 0.0, 0.0, 0.0])
        self._v_d = np.zeros(3)
        self._w_d = np.zeros(3)
        self._last_set: tuple[float, np.ndarray] | None = None
        self._v_lapse = np.inf  # when an estimated target velocity lapses [s, sim time]
        self._traj: WristTrajectory | None = None
        self._f = np.zeros(3)
        self._tau = np.zeros(3)
        self._dq = np.zeros(3)

    @classmethod
    def from_model(cls, m: mujoco.MjModel, d: mujoco.MjData) -> HumanPartner | None:
        return cls(m, d) if _name(m, _BODY, WRIST_BODY) >= 0 else None

    # --------------------------------------------------------------- hooks
    def reset(self) -> None:
        """Wrist at its start pose, at rest, and the intent there; torso at its scene pose."""
        d = self.data
        d.qpos[self._qp : self._qp + 3] = self.start_position - self._origin
        d.qpos[self._qp + 3 : self._qp + 7] = self.start_quat
        d.qvel[self._dof : self._dof + 6] = 0.0
        d.qfrc_applied[self._dof : self._dof + 6] = 0.0
        self._p_d[:] = self.start_position
        self._q_d[:] = self.start_quat
        self._v_d[:] = 0.0
        self._w_d[:] = 0.0
        self._last_set = None
        self._v_lapse = np.inf
        self._traj = None
        if self._torso0 is not None:
            d.mocap_pos[self._torso_mocap] = self._torso0[0]
            d.mocap_quat[self._torso_mocap] = self._torso0[1]

    def before_step(self) -> None:
        """Sample the trajectory (for the step's end time) and apply the arm's wrench."""
        d = self.data
        if self._traj is not None:
            p, q, v, w = self._traj.sample(float(d.time) + float(self.model.opt.timestep))
            self._p_d[:] = p
            if q is not None:
                self._q_d[:] = q
            self._v_d[:] = v
            self._w_d[:] = w
        elif float(d.time) >= self._v_lapse:
            self._v_d[:] = 0.0
            self._v_lapse = np.inf
        self._compute()
        d.qfrc_applied[self._dof : self._dof + 3] = self._f
        d.qfrc_applied[self._dof + 3 : self._dof + 6] = self._tau

    def after_step2(self) -> None:
        return None

    def _compute(self) -> None:
        d = self.data
        qp, dof = self._qp, self._dof
        p = self._origin + d.qpos[qp : qp + 3]
        self._f[:] = self.k_t * (self._p_d - p) + self.d_t * (self._v_d - d.qvel[dof : dof + 3])
        q = d.qpos[qp + 3 : qp + 7]
        mujoco.mju_subQuat(self._dq, self._q_d, q)  # local: q * quat(dq) = q_d
        w_local = d.qvel[dof + 3 : dof + 6]
        R = _quat_to_mat(np.asarray(q))
        self._tau[:] = self.k_r * self._dq + self.d_r * (R.T @ self._w_d - w_local)

    # ------------------------------------------------------------ commands
    def set_wrist_target(
        self,
        position: np.ndarray,
        quat: np.ndarray | None = None,
        velocity: np.ndarray | None = None,
        angular_velocity: np.ndarray | None = None,
    ) -> None:
        """Intended wrist pose (world; quat unit (w, x, y, z), None keeps the last) and its
        velocity [m/s, rad/s world], used from the next step. A given ``velocity`` holds until
        the next call. Without it, the velocity is the difference from the previous target over
        the simulation time since that was set, and it lapses to zero once as much time has
        passed again without a new target (a caller that stops streaming targets stands still;
        the first target has zero velocity). Stops a :meth:`play`. NaN/Inf or a non-unit
        quaternion raise ValueError and change nothing."""
        p = np.asarray(position, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError("wrist target position must be 3 finite values")
        q = None
        if quat is not None:
            q = np.asarray(quat, dtype=float)
            if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1) > 1e-6:
                raise ValueError("wrist target quat must be a finite unit (w, x, y, z)")
        for vec in (velocity, angular_velocity):
            if vec is not None:
                a = np.asarray(vec, dtype=float)
                if a.shape != (3,) or not np.all(np.isfinite(a)):
                    raise ValueError("wrist target velocities must be 3 finite values")
        t = float(self.data.time)
        self._v_lapse = np.inf
        if velocity is not None:
            self._v_d[:] = velocity
        elif self._last_set is not None and t > self._last_set[0]:
            self._v_d[:] = (p - self._last_set[1]) / (t - self._last_set[0])
            self._v_lapse = t + (t - self._last_set[0])
        elif self._last_set is None:
            self._v_d[:] = 0.0
        self._w_d[:] = 0.0 if angular_velocity is None else angular_velocity
        self._p_d[:] = p
        if q is not None:
            self._q_d[:] = q
        self._last_set = (t, p.copy())
        self._traj = None

    def play(self, trajectory: WristTrajectory | None) -> None:
        """Follow ``trajectory`` (its time axis is simulation time) until :meth:`set_wrist_target`
        or ``play(None)``; held at its last sample after its end."""
        self._traj = trajectory
        self._last_set = None

    def set_body(self, x: float, y: float, yaw: float) -> None:
        """Place the (visual) torso: floor position (m, world) and heading (rad)."""
        if self._torso_mocap < 0:
            return
        if not np.all(np.isfinite([x, y, yaw])):
            raise ValueError("torso pose must be finite")
        d = self.data
        d.mocap_pos[self._torso_mocap, :2] = (x, y)
        d.mocap_quat[self._torso_mocap] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))

    # ------------------------------------------------------------ readings
    def wrist_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) [m] and rotation (3, 3) of the wrist (the wearable part)."""
        d = self.data
        return d.xpos[self.body].copy(), d.xmat[self.body].reshape(3, 3).copy()

    def wrist_quat(self) -> np.ndarray:
        return self.data.xquat[self.body].copy()

    def wrist_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear [m/s] and angular [rad/s] velocity of the wrist, world frame."""
        d = self.data
        dof = self._dof
        R = d.xmat[self.body].reshape(3, 3)
        return d.qvel[dof : dof + 3].copy(), R @ d.qvel[dof + 3 : dof + 6]

    def wrist_target(self) -> tuple[np.ndarray, np.ndarray]:
        """The intended wrist position (3,) and quaternion (4,) now in use."""
        return self._p_d.copy(), self._q_d.copy()

    def arm_force(self) -> np.ndarray:
        """(6,) the human arm's force [N] (world) and torque [N m] (world) on the wrist now:
        K_t (p_d - p) + D_t (v_d - v), and the rotational counterpart."""
        self._compute()
        R = self.data.xmat[self.body].reshape(3, 3)
        return np.concatenate([self._f, R @ self._tau])


# ------------------------------------------------------------------------------- clamp
class ClampEvent(NamedTuple):
    """A push-switch change: simulation time [s], the new state, why (``engage``, ``release``
    or ``break``) and the clamp force norm [N] at that step (0 for engage)."""

    time: float
    clamped: bool
    cause: str
    force: float


class MagneticClamp:
    """The magnetic clamp between the handle and the human's wrist, and its push switch.

    :meth:`engage` (the human's clamping motion) welds the wearable part to the handle at their
    current relative pose, if the wrist frame is within :data:`CAPTURE_DISTANCE` and
    :data:`CAPTURE_ANGLE` of the clamp face (``handle_clamp``): the magnets catch, nothing
    jumps. Every step while clamped, the weld's force is read after ``mj_step2``; above
    :attr:`break_force` (36.54 N) the clamp breaks. :attr:`clamped` is the push switch.
    """

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData, handle: FtHandle) -> None:
        self.model, self.data, self.handle = m, d, handle
        self.eq = _name(m, mujoco.mjtObj.mjOBJ_EQUALITY, CLAMP_EQUALITY)
        if self.eq < 0 or int(m.eq_type[self.eq]) != mujoco.mjtEq.mjEQ_WELD:
            raise KeyError(f"weld {CLAMP_EQUALITY!r} missing")
        self.wrist = int(m.eq_obj2id[self.eq])
        self.handle_body = int(m.eq_obj1id[self.eq])
        #: N, the force norm above which the magnets let go
        self.break_force = BREAK_FORCE
        self.clamped = False
        #: switch changes since the last reset, in order
        self.events: list[ClampEvent] = []
        self._force = np.zeros(3)
        self._torque = np.zeros(3)
        #: largest force norm [N] since the clamp engaged
        self.peak_force = 0.0

    @classmethod
    def from_model(
        cls, m: mujoco.MjModel, d: mujoco.MjData, handle: FtHandle | None
    ) -> MagneticClamp | None:
        if handle is None or _name(m, mujoco.mjtObj.mjOBJ_EQUALITY, CLAMP_EQUALITY) < 0:
            return None
        return cls(m, d, handle)

    def reset(self) -> None:
        self.data.eq_active[self.eq] = 0
        self.clamped = False
        self.events.clear()
        self._force[:] = 0.0
        self._torque[:] = 0.0
        self.peak_force = 0.0

    def before_step(self) -> None:
        return None

    def offset(self) -> tuple[float, float]:
        """Distance [m] and angle [rad] between the wearable part and the clamp face now."""
        d = self.data
        p_c, R_c = self.handle.clamp_pose()
        R_w = d.xmat[self.wrist].reshape(3, 3)
        dist = float(np.linalg.norm(d.xpos[self.wrist] - p_c))
        c = (np.trace(R_c.T @ R_w) - 1.0) / 2.0
        return dist, float(np.arccos(np.clip(c, -1.0, 1.0)))

    def engage(self) -> bool:
        """Clamp if the wearable part is at the clamp face (within the capture tolerance);
        returns whether the clamp is closed afterwards (True if it already was)."""
        if self.clamped:
            return True
        dist, ang = self.offset()
        if dist > CAPTURE_DISTANCE or ang > CAPTURE_ANGLE:
            return False
        m, d = self.model, self.data
        b1, b2 = self.handle_body, self.wrist
        q1_inv = np.empty(4)
        rel = np.empty(4)
        mujoco.mju_negQuat(q1_inv, d.xquat[b1])
        mujoco.mju_mulQuat(rel, q1_inv, d.xquat[b2])
        data = m.eq_data[self.eq]
        data[:] = 0.0
        data[3:6] = d.xmat[b1].reshape(3, 3).T @ (d.xpos[b2] - d.xpos[b1])
        data[6:10] = rel
        data[10] = 1.0
        d.eq_active[self.eq] = 1
        self.clamped = True
        self.peak_force = 0.0
        self._force[:] = 0.0
        self.events.append(ClampEvent(float(d.time), True, "engage", 0.0))
        mujoco.mj_forward(m, d)
        return True

    def release(self) -> None:
        """Open the clamp on purpose (no-op if open)."""
        if self.clamped:
            self._open("release")

    def _open(self, cause: str) -> None:
        self.data.eq_active[self.eq] = 0
        self.clamped = False
        self.events.append(
            ClampEvent(float(self.data.time), False, cause, float(np.linalg.norm(self._force)))
        )

    def after_step2(self) -> None:
        """Read the weld's force of the step just solved; break above ``break_force``."""
        if not self.clamped:
            return
        d = self.data
        rows = equality_rows(d, self.eq)
        self._force[:] = d.efc_force[rows[:3]]
        self._torque[:] = d.efc_force[rows[3:6]]
        f = float(np.linalg.norm(self._force))
        self.peak_force = max(self.peak_force, f)
        if f > self.break_force:
            self._open("break")

    def force(self) -> np.ndarray:
        """(3,) the force [N] (world) the human applied to the handle through the clamp in the
        last step (the weld's translational constraint force on body 1, the handle); the last
        value before it opened once open."""
        return self._force.copy()

    def torque(self) -> np.ndarray:
        """(3,) the torque [N m] the human applied to the handle through the clamp in the last
        clamped step, in the handle's frame Σ_FT, about the weld's anchor (the wearable part's
        frame origin). It is half the weld's rotational ``efc_force``: MuJoCo's weld rows
        carry the quaternion error, whose Jacobian is half the angular one (torquescale 1).
        Not limited: the clamp breaks on the force only."""
        return 0.5 * self._torque
