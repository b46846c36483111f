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

Scenario support (issue 4 §6, ``sim/SCENARIOS.md``): scenes ``door`` and ``drill``; a scene may
declare graspable bodies, for which :func:`build_spec` adds inactive hand welds that
:meth:`SimWorld.grasp` activates at the current relative pose; joint, geometry and contact
queries (:meth:`SimWorld.door_angle`, :meth:`SimWorld.min_distance`,
:meth:`SimWorld.watch_contacts`). Self-tuning experiments (issue 15): scenes ``debris``,
``materials``, ``materials_obstacle``; viscous regions (:mod:`sim.drag`, ``SimWorld.drag``)
and a tool mounted on the hand (:func:`mount_hand_tool`). Constraint and contact forces are
only valid right after ``mj_step2``, so the grasp force and the contact watches are captured
there.

Scenes with their own physics (``sim/SCENARIOS.md``): ``co_carry`` (the F/T handle mounted on
the hand, a human partner's wrist and the magnetic clamp: ``sim/partner.py``), ``polishing``
(the worker's push and the pad's contact force: ``sim/polishing.py``) and ``pouring`` (the flow
model and the scale: ``sim/pouring.py``). Their models are SimWorld attributes (``handle``,
``partner``, ``clamp``, ``worker``, ``pour``, ``scale``; None elsewhere) stepped as hooks around
``mj_step2``.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Protocol

import mujoco
import numpy as np

from sim import MOCA_MJCF, SCENES_DIR
from sim.drag import DragField, add_drag_actuators
from sim.partner import FtHandle, HumanPartner, MagneticClamp, add_clamp, mount_handle
from sim.polishing import PolishingWorker
from sim.pouring import PourModel, Scale

#: Scene names understood by :func:`build_model` (a path to an MJCF file also works).
SCENES: dict[str, Path] = {
    "empty": SCENES_DIR / "empty.xml",
    "table": SCENES_DIR / "table.xml",
    "door": SCENES_DIR / "door.xml",
    "drill": SCENES_DIR / "drill.xml",
    "debris": SCENES_DIR / "debris.xml",
    "materials": SCENES_DIR / "materials.xml",
    "materials_obstacle": SCENES_DIR / "materials_obstacle.xml",
    "cart": SCENES_DIR / "cart.xml",
    "co_carry": SCENES_DIR / "co_carry.xml",
    "polishing": SCENES_DIR / "polishing.xml",
    "pouring": SCENES_DIR / "pouring.xml",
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
#: Name of the scene's ``<custom><text>`` that lists its graspable bodies (space-separated).
GRASPABLE_TEXT: str = "graspable"
#: Prefix of the inactive hand weld that :func:`build_spec` adds for each graspable body.
GRASP_PREFIX: str = "grasp_"
#: The robot body that grasps (welds are between it and the object).
HAND_BODY: str = "hand"
#: Name of the scene's ``<custom><numeric>`` declaring a tool mounted on the hand.
HAND_TOOL_NUMERIC: str = "hand_tool"
#: solref of the grasp welds: 5 ms time constant, critically damped (like the base locks).
GRASP_SOLREF: tuple[float, float] = (0.005, 1.0)


def build_spec(scene: str | Path = "table") -> mujoco.MjSpec:
    """Scene spec with MOCA attached at the world origin.

    ``scene`` is a name in :data:`SCENES` or a path to a scene MJCF (without robot). The
    robot's physics options (timestep 1 ms, implicitfast, autoreset disabled) are copied to
    the scene, and three inactive joint equalities ``lock_base_*`` are added for
    :meth:`SimWorld.lock_base`. For every body the scene lists in its custom text
    ``graspable`` (``<custom><text name="graspable" data="door_handle drill"/></custom>``), an
    inactive weld ``grasp_<body>`` between ``hand`` and that body is added for
    :meth:`SimWorld.grasp` (equalities must exist at compile time; their relative pose is set
    when the grasp happens).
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
        mount_handle(spec)  # the F/T handle on the hand, if the scene asks for it (sim/partner.py)
    mount_hand_tool(spec)
    add_drag_actuators(spec)  # the scene's viscous regions, if it declares any (sim/drag.py)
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
    for body in graspable_bodies(spec):
        spec.add_equality(
            name=GRASP_PREFIX + body,
            type=mujoco.mjtEq.mjEQ_WELD,
            name1=HAND_BODY,
            name2=body,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            active=0,
            # anchor 0, relpose set by SimWorld.grasp (a non-zero quaternion keeps MuJoCo from
            # computing it at qpos0), torquescale 1
            data=[0.0] * 6 + [1.0, 0.0, 0.0, 0.0, 1.0] + [0.0],
            solref=list(GRASP_SOLREF),
        )
    add_clamp(spec)  # the magnetic clamp handle <-> human wrist, if both exist (sim/partner.py)
    return spec


def mount_hand_tool(spec: mujoco.MjSpec) -> None:
    """Mount the tool a scene declares in ``<numeric name="hand_tool" data="length radius"/>``
    rigidly on the hand: a massless capsule ``tool`` (m) from the ``ee`` site along the hand's
    z axis (the pointing direction), collision classes 2/2 like a held tool (it touches the
    scene, 7/7, and the base, not the arm nor the floor), and a site ``tool_tip`` at its end,
    ``length`` m from the EE along the EE's z axis. Massless, so the robot's dynamics (and
    Pinocchio's model of it) are unchanged; being part of the hand, it is as rigid as the hand
    (a welded free body would bend at the weld, a soft constraint scaled by the tool's small
    inertia, under a drag torque at its tip)."""
    for num in spec.numerics:
        if num.name != HAND_TOOL_NUMERIC:
            continue
        data = list(num.data)
        if len(data) != 2 or not all(np.isfinite(data)) or not (0 < data[1] < data[0] < 1.0):
            raise ValueError(
                "hand_tool: data must be 'length radius' in m, 0 < radius < length < 1"
            )
        length, radius = data
        hand = spec.body(HAND_BODY)
        ee = spec.site("ee")
        z0 = float(ee.pos[2])
        hand.add_geom(
            name="tool",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0.0, 0.0, z0, 0.0, 0.0, z0 + length],
            size=[radius, 0.0, 0.0],
            mass=0.0,
            contype=2,
            conaffinity=2,
            rgba=[0.75, 0.75, 0.8, 1.0],
        )
        hand.add_site(name="tool_tip", pos=[0.0, 0.0, z0 + length], size=[0.004, 0, 0])
        return


def graspable_bodies(spec: mujoco.MjSpec) -> tuple[str, ...]:
    """Bodies the scene declares graspable in its ``graspable`` custom text (may be empty)."""
    for text in spec.texts:
        if text.name == GRASPABLE_TEXT:
            names = tuple(text.data.split())
            for n in names:
                if spec.body(n) is None:
                    raise ValueError(f"graspable body {n!r} is not in the scene")
            return names
    return ()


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


class _StepHook(Protocol):
    """A scene model stepped with the world (see :meth:`SimWorld._init_scene_physics`)."""

    def reset(self) -> None: ...
    def before_step(self) -> None: ...
    def after_step2(self) -> None: ...


def base_to_world_velocity(v_base: np.ndarray, yaw: float) -> np.ndarray:
    """Convert a base-frame twist (vx, vy [m/s], wz [rad/s]) to the world frame at ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * v_base[0] - s * v_base[1], s * v_base[0] + c * v_base[1], v_base[2]])


def _contiguous(idx: np.ndarray) -> slice | np.ndarray:
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


class ContactWatch:
    """Contacts between two geom sets, updated by :meth:`SimWorld.step` after every step.

    ``force``: net contact force [N] (world frame) that set B applied to set A in the last
    step; ``count``: number of contacts then. ``peak`` [N] and ``steps_in_contact``
    accumulate until :meth:`take` returns and resets them; ``ever`` stays True once any
    contact happened (until :meth:`clear`).
    """

    def __init__(self, geoms_a: np.ndarray, geoms_b: np.ndarray) -> None:
        self.a = frozenset(int(g) for g in geoms_a)
        self.b = frozenset(int(g) for g in geoms_b)
        self.force = np.zeros(3)
        self.count = 0
        self.peak = 0.0
        self.steps_in_contact = 0
        self.ever = False
        self._f6 = np.zeros(6)

    def clear(self) -> None:
        self.force[:] = 0.0
        self.count = 0
        self.peak = 0.0
        self.steps_in_contact = 0
        self.ever = False

    def take(self) -> tuple[float, int]:
        """(peak force magnitude [N], steps with contact) since the last call; then reset."""
        out = (self.peak, self.steps_in_contact)
        self.peak = 0.0
        self.steps_in_contact = 0
        return out

    def update(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Recompute from the contact list and ``efc_force`` of the step just solved."""
        total = self.force
        total[:] = 0.0
        n = 0
        a, b = self.a, self.b
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if g1 in a and g2 in b:
                sign = -1.0  # mj_contactForce is the force on geom2 from geom1: A is geom1
            elif g2 in a and g1 in b:
                sign = 1.0
            else:
                continue
            if c.efc_address < 0:  # excluded or beyond margin: no force
                continue
            mujoco.mj_contactForce(m, d, i, self._f6)
            frame = c.frame.reshape(3, 3)  # rows: normal (geom1 -> geom2), two tangents
            total += sign * (frame.T @ self._f6[:3])
            n += 1
        self.count = n
        if n:
            self.steps_in_contact += 1
            self.ever = True
            self.peak = max(self.peak, float(np.linalg.norm(total)))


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
        self._cross_buf = np.empty(3)  # r × f of the applied EE force, every tick it is on
        #: graspable body name -> id of its (inactive until grasped) hand weld
        self.grasp_welds: dict[str, int] = {}
        for e in range(m.neq):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_EQUALITY, e) or ""
            if name.startswith(GRASP_PREFIX) and m.eq_type[e] == mujoco.mjtEq.mjEQ_WELD:
                self.grasp_welds[name[len(GRASP_PREFIX) :]] = e
        self.grasped: str | None = None
        self._grasp_eq = -1
        rows_of = {
            mujoco.mjtEq.mjEQ_CONNECT: 3,
            mujoco.mjtEq.mjEQ_WELD: 6,
            mujoco.mjtEq.mjEQ_JOINT: 1,
            mujoco.mjtEq.mjEQ_TENDON: 1,
        }
        #: efc rows of each equality when active (-1: variable, e.g. flex; no grasp force then)
        self._eq_rows = [rows_of.get(mujoco.mjtEq(int(t)), -1) for t in m.eq_type]
        self._grasp_force = np.zeros(3)
        self._watches: list[ContactWatch] = []
        #: the scene's viscous regions (``sim.drag``), applied before every step; None if the
        #: scene declares none
        self.drag: DragField | None = DragField.from_model(m)
        #: indices of the drag probes on the hand's subtree (their drag passes the F/T sensor)
        self._drag_on_hand: list[int] = []
        if self.drag is not None:
            for k, site in enumerate(self.drag.probes):
                b = int(m.site_bodyid[site])
                while b > 0 and b != self._hand_body:
                    b = int(m.body_parentid[b])
                if b == self._hand_body:
                    self._drag_on_hand.append(k)
        self._init_scene_physics()
        self.reset()

    def _init_scene_physics(self) -> None:
        """The scene's own physical models, None when the scene has none (``sim/SCENARIOS.md``).

        ``handle`` (:class:`sim.partner.FtHandle`), ``partner`` (:class:`sim.partner.HumanPartner`)
        and ``clamp`` (:class:`sim.partner.MagneticClamp`) in ``co_carry``; ``worker``
        (:class:`sim.polishing.PolishingWorker`) in ``polishing``; ``pour``
        (:class:`sim.pouring.PourModel`) and ``scale`` (:class:`sim.pouring.Scale`) in
        ``pouring``. Those with per-step work are hooks: ``before_step()`` right before each
        ``mj_step2``, ``after_step2()`` right after it (constraint forces valid), ``reset()``.
        """
        m, d = self.model, self.data
        self.handle: FtHandle | None = FtHandle.from_model(m, d)
        self.partner: HumanPartner | None = HumanPartner.from_model(m, d)
        self.clamp: MagneticClamp | None = MagneticClamp.from_model(m, d, self.handle)
        self.worker: PolishingWorker | None = PolishingWorker.from_model(m, d, self.watch_contacts)
        self.pour: PourModel | None = PourModel.from_model(m, d)
        self.scale: Scale | None = Scale.from_model(m, d)
        hooks = (self.partner, self.clamp, self.worker, self.pour)
        self._hooks: tuple[_StepHook, ...] = tuple(h for h in hooks if h is not None)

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
        for e in self.grasp_welds.values():
            d.eq_active[e] = 0
        self.grasped = None
        self._grasp_eq = -1
        self._grasp_force[:] = 0.0
        for watch in self._watches:
            watch.clear()
        if self.drag is not None:
            self.drag.forget()
        for hook in self._hooks:
            hook.reset()
        mujoco.mj_forward(m, d)
        if self.scale is not None:
            self.scale.reset()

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
        F_x > 0). The drag of a viscous region on a probe of the hand (a tool's tip, see
        ``sim.drag``) is included, as a real sensor would measure it. Computed from the F/T
        sensor by removing the hand subtree's own weight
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
        # mju_cross: np.cross costs ~20 µs on 3-vectors, this runs in every state snapshot
        c1, c2 = np.empty(3), np.empty(3)
        mujoco.mju_cross(c1, d.subtree_com[self._hand_body] - p_s, w)
        mujoco.mju_cross(c2, d.site_xpos[self._ee_site] - p_s, F)
        out = np.empty(6)
        out[:3] = F
        out[3:] = -t_par - c1 - c2
        if self._drag_on_hand and self.drag is not None:
            # the drag is rendered by actuators (joint space), which MuJoCo's F/T sensor does
            # not see; a real sensor between arm and hand would: add it at its probe point
            p_ee = d.site_xpos[self._ee_site]
            for k in self._drag_on_hand:
                f = self.drag.forces[k]
                out[:3] += f
                mujoco.mju_cross(c1, d.site_xpos[self.drag.probes[k]] - p_ee, f)
                out[3:] += c1
        return out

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
        c = self._cross_buf
        mujoco.mju_cross(c, r, f)
        self._xfrc[3:] = self._ee_wrench[3:] + c

    # ----------------------------------------------------------- grasp, scene
    def grasp(self, body: str) -> None:
        """Weld the hand to ``body`` at their current relative pose (nothing jumps).

        ``body`` must be declared graspable by the scene (see :func:`build_spec`). The weld's
        relative pose (``eq_data``: anchor 0, body's position and orientation in the hand
        frame, torquescale 1) is set from the current kinematics, then the weld is activated;
        from then on it is a stiff soft constraint (solref :data:`GRASP_SOLREF`) between two
        bodies with their full dynamics. One grasp at a time: grasping another body releases
        the first.
        """
        if body not in self.grasp_welds:
            raise KeyError(f"{body!r} is not graspable in this scene ({sorted(self.grasp_welds)})")
        if self.grasped is not None:
            self.release()
        m, d = self.model, self.data
        e = self.grasp_welds[body]
        b1, b2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        R1 = d.xmat[b1].reshape(3, 3)
        q1_inv = np.zeros(4)
        rel = np.zeros(4)
        mujoco.mju_negQuat(q1_inv, d.xquat[b1])
        mujoco.mju_mulQuat(rel, q1_inv, d.xquat[b2])
        data = m.eq_data[e]
        data[:] = 0.0
        data[3:6] = R1.T @ (d.xpos[b2] - d.xpos[b1])
        data[6:10] = rel
        data[10] = 1.0
        d.eq_active[e] = 1
        self.grasped = body
        self._grasp_eq = e if min(self._eq_rows[:e], default=0) > 0 else -1
        self._grasp_force[:] = 0.0
        mujoco.mj_forward(m, d)

    def graspable_near(self, point: np.ndarray, radius: float) -> str | None:
        """The graspable body whose frame origin (its grip point: ``door_handle``'s grip axis,
        ``drill``'s grasp point) is nearest to ``point`` (world, m), if within ``radius`` m."""
        best, best_d = None, radius
        for body in self.grasp_welds:
            b = int(self.model.eq_obj2id[self.grasp_welds[body]])
            dist = float(np.linalg.norm(self.data.xpos[b] - point))
            if dist <= best_d:
                best, best_d = body, dist
        return best

    def release(self) -> None:
        """Deactivate the grasp weld (no-op if nothing is grasped)."""
        if self.grasped is None:
            return
        self.data.eq_active[self.grasp_welds[self.grasped]] = 0
        self.grasped = None
        self._grasp_eq = -1
        self._grasp_force[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def grasp_force(self) -> np.ndarray:
        """(3,) force [N] the grasped object applied to the hand through the weld in the last
        step, world frame (zero when nothing is grasped).

        It is the weld's constraint force: the weld's three position rows are world-frame
        (residual = hand point - object point), so their ``efc_force`` is the force on the
        hand (body 1). Same sign convention as :meth:`ft_wrench_world` (the environment acting
        on the robot). Captured right after ``mj_step2``, because ``mj_step1`` rebuilds the
        constraint arrays.
        """
        return self._grasp_force.copy()

    def _capture_grasp_force(self) -> None:
        # equality rows come first in the efc arrays, in equality-id order, only for active
        # equalities; the weld's first three rows are its position rows
        d = self.data
        active = d.eq_active
        off = 0
        for i in range(self._grasp_eq):
            if active[i]:
                off += self._eq_rows[i]
        self._grasp_force[:] = d.efc_force[off : off + 3]

    def joint_position(self, name: str) -> float:
        """Position of the 1-DoF joint ``name`` [rad or m] (e.g. ``door_hinge``)."""
        m = self.model
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise KeyError(f"joint {name!r} not in the model")
        return float(self.data.qpos[m.jnt_qposadr[j]])

    def joint_velocity(self, name: str) -> float:
        """Velocity of the 1-DoF joint ``name`` [rad/s or m/s]."""
        m = self.model
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise KeyError(f"joint {name!r} not in the model")
        return float(self.data.qvel[m.jnt_dofadr[j]])

    def joint_anchor_axis(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) [m] of joint ``name``'s anchor and its unit axis (3,) (copies)."""
        j = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise KeyError(f"joint {name!r} not in the model")
        return self.data.xanchor[j].copy(), self.data.xaxis[j].copy()

    def door_angle(self, joint: str = "door_hinge") -> float:
        """Opening angle of the door hinge [rad] (0 closed, > 0 open)."""
        return self.joint_position(joint)

    def body_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) [m] and rotation matrix (3, 3) of body ``name`` (copies)."""
        b = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            raise KeyError(f"body {name!r} not in the model")
        d = self.data
        return d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy()

    def site_position(self, name: str) -> np.ndarray:
        """World position (3,) [m] of site ``name`` (copy)."""
        s = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
        if s < 0:
            raise KeyError(f"site {name!r} not in the model")
        return self.data.site_xpos[s].copy()

    def site_box(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World centre (3,) [m], rotation (3, 3) and size (3,) of site ``name`` (copies).
        For a box site the size is its half extents; for a cylinder (radius, half length, 0)
        along the site's z. Scenarios build expectancy regions from such sites."""
        s = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
        if s < 0:
            raise KeyError(f"site {name!r} not in the model")
        d = self.data
        return (
            d.site_xpos[s].copy(),
            d.site_xmat[s].reshape(3, 3).copy(),
            self.model.site_size[s].copy(),
        )

    def set_mocap_pose(
        self, body: str, position: np.ndarray, quaternion: np.ndarray | None = None
    ) -> None:
        """Move the mocap body ``body`` to ``position`` (world, m) and optionally the unit
        quaternion (w, x, y, z); kinematics are recomputed (``mj_forward``). For scene setup
        (e.g. a container shifted from where the perception saw it)."""
        m = self.model
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
        if b < 0 or m.body_mocapid[b] < 0:
            raise KeyError(f"{body!r} is not a mocap body of the model")
        k = int(m.body_mocapid[b])
        self.data.mocap_pos[k] = position
        if quaternion is not None:
            self.data.mocap_quat[k] = quaternion
        mujoco.mj_forward(m, self.data)

    def body_geoms(self, name: str, subtree: bool = False) -> np.ndarray:
        """Ids of the collision geoms (contype or conaffinity non-zero) of body ``name``.

        ``subtree=True`` includes all descendant bodies (e.g. the door with its handle);
        ``False`` only the body itself (e.g. ``base``: the chassis and wheels, not the arm).
        """
        m = self.model
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            raise KeyError(f"body {name!r} not in the model")
        bodies = {b}
        if subtree:
            for i in range(b + 1, m.nbody):
                if int(m.body_parentid[i]) in bodies:
                    bodies.add(i)
        ids = [
            g
            for g in range(m.ngeom)
            if int(m.geom_bodyid[g]) in bodies and (m.geom_contype[g] or m.geom_conaffinity[g])
        ]
        return np.array(ids, dtype=np.int64)

    def min_distance(self, geoms_a: np.ndarray, geoms_b: np.ndarray, distmax: float = 1.0) -> float:
        """Smallest signed distance [m] between two geom sets (< 0: penetration).

        Uses ``mj_geomDistance`` on every pair; pairs farther than ``distmax`` count as
        ``distmax`` (so the result is at most ``distmax``).
        """
        m, d = self.model, self.data
        best = float(distmax)
        for a in geoms_a:
            for b in geoms_b:
                best = min(best, float(mujoco.mj_geomDistance(m, d, int(a), int(b), distmax, None)))
        return best

    def watch_contacts(self, geoms_a: np.ndarray, geoms_b: np.ndarray) -> ContactWatch:
        """Monitor the contacts between geom sets A and B at every physics step.

        Returns a :class:`ContactWatch` updated right after each ``mj_step2`` (contact forces
        are only valid then: ``mj_step1`` rebuilds the contact list): the net contact force B
        applies to A in the last step (world frame, N), the number of contacts, and the peak
        force magnitude and contact-step count since the watch's last :meth:`ContactWatch.take`.
        Costs a loop over the contact list per step while any watch exists.
        """
        watch = ContactWatch(geoms_a, geoms_b)
        self._watches.append(watch)
        return watch

    # ---------------------------------------------------------------- stepping
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps (1 ms each) with the current controls."""
        m, d = self.model, self.data
        for _ in range(n):
            if self._ee_wrench_on:
                self._update_xfrc()
            if self.drag is not None:
                self.drag.apply(m, d)
            for hook in self._hooks:
                hook.before_step()
            mujoco.mj_step2(m, d)
            if self._grasp_eq >= 0:
                self._capture_grasp_force()
            for hook in self._hooks:
                hook.after_step2()
            for watch in self._watches:
                watch.update(m, d)
            mujoco.mj_step1(m, d)
