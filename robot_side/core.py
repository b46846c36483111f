"""The robot side without middleware: simulator + dynamics model + controller + modes.

:class:`RobotCore` is what ``hitl robot`` runs every 1 kHz tick, and what tests, the stiffness
probe and the benchmarks drive directly (the same code path). It takes validated commands
(:mod:`hitl.commands`) and knows nothing of Zenoh.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from hitl.commands import (
    BaseWrenchCommand,
    Command,
    HandCommand,
    Mode,
    ModeCommand,
    PoseCommand,
    PriorityCommand,
    StiffnessCommand,
    TwistCommand,
)
from robot_side import modes
from robot_side.controllers._kernels import all_finite
from robot_side.controllers.base_admittance import AdmittanceParams, BaseAdmittance
from robot_side.controllers.stiffness import StiffnessBounds, clip_stiffness
from robot_side.controllers.whole_body_impedance import (
    ControlOutput,
    ImpedanceConfig,
    WholeBodyImpedance,
    default_stiffness,
)
from robot_side.limits import LimitsConfig, OutputLimits
from robot_side.model import MocaModel
from sim.world import SimWorld

F = NDArray[np.float64]


def rot_z(yaw: float) -> F:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_to_rot(q_xyzw: F) -> F:
    x, y, z, w = q_xyzw
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def rot_to_quat(R: F) -> F:
    q = pin.Quaternion(R)
    return np.array([q.x, q.y, q.z, q.w])


@dataclass(kw_only=True)
class RobotConfig:
    """Robot-side settings.

    rate_hz: control rate (the simulation steps at the same rate). admittance_every: run the
    base admittance every N ticks (3 at 1 kHz: about 300 Hz, the thesis' rate).
    command_timeout: s of the robot's clock after which a setpoint stream counts as absent
    (a base command then falls to zero). locomotion_stiffness: the decoupled arm's soft
    impedance in locomotion mode (N/m, Nm/rad).
    """

    rate_hz: float = 1000.0
    admittance_every: int = 3
    command_timeout: float = 0.1
    scene: str = "table"
    impedance: ImpedanceConfig = field(default_factory=ImpedanceConfig)
    admittance: AdmittanceParams = field(default_factory=AdmittanceParams)
    locomotion_stiffness: F = field(default_factory=lambda: default_stiffness(300.0, 20.0))
    initial_mode: Mode = Mode.IDLE
    base_locked: bool = False
    initial_base: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Start pose of the base in the world (x m, y m, yaw rad)."""
    grasp_closure: float | None = 0.5
    """Hand closure (0 open .. 1 closed) from which a hand command grasps: at or above it the
    hand is welded to the graspable body nearest the EE (within ``grasp_radius``), below it
    the grasp is released. None: hand commands only move the fingers (the scenarios grasp
    explicitly, after settling)."""
    grasp_radius: float = 0.05
    """m between the EE site and a graspable body's grip point within which a closing hand
    grasps it."""
    base_feels_external: bool = True
    """Feed the external wrench's base torque τ_v^ext = J_mᵀ F_ext into the base admittance
    (Eq. 2.17) in the whole-body modes. Only the comparison test turns it off: without it a
    sustained contact force drives the base at F / D_adm for as long as it lasts."""
    # --- safety (robot_side/limits.py, robot_side/safety.py; see robot_side/SAFETY.md) ---
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    """Output limits: joint-limit margin, EE speed per mode, singularity, base speed/accel."""
    hold_stiffness_range: tuple[tuple[float, float], tuple[float, float]] = (
        (200.0, 400.0),
        (10.0, 20.0),
    )
    """Hold: the stiffness target's eigenvalues are clipped into these ranges, translational
    (N/m) and rotational (Nm/rad): compliant, yet stiff enough to settle quickly."""
    hold_zeta: float = 1.0
    """Hold: the damping factor of Eq. 3.8 (critical: the arm settles without overshoot)."""
    hold_brake_speed: float = 0.01
    hold_brake_time: float = 1.5
    """Hold: the equilibrium follows the measured EE until the arm moves relative to the base
    slower than hold_brake_speed (m/s) and the base has stopped, for at most hold_brake_time
    (s, more than the base's longest ramp, 1 m/s at 1 m/s²); then it is fixed."""


@dataclass(slots=True)
class RobotSnapshot:
    """The robot's state at one instant (world frame unless said)."""

    t: float
    mode: Mode
    q: F
    v: F
    tau: F
    base_pose: F  # (x, y, yaw)
    base_velocity_cmd: F  # (vx, vy, wz) base frame: the admittance's, after the base limits
    ee_pos: F
    ee_rot: F
    ee_twist: F  # (6,) world
    ee_target_pos: F
    ee_target_rot: F
    wrench: F  # F_ext (6,) world, at the EE
    k_commanded: F
    k_rendered: F
    eta: F = field(default_factory=lambda: np.ones(4))
    """(η_Bx, η_By, η_Byaw, η_A) of the weighted controller now (A.10, 3.53)."""
    priority: str = "balanced"
    """The priority last set: a preset's name or ``custom``."""
    tau_ext: F = field(default_factory=lambda: np.zeros(3))
    """τ_v^ext of the last admittance step (base frame: N, N, N m)."""


class RobotCore:
    """One MOCA under whole-body impedance control in MuJoCo."""

    def __init__(
        self,
        config: RobotConfig | None = None,
        world: SimWorld | None = None,
        model: MocaModel | None = None,
    ) -> None:
        self.cfg = config or RobotConfig()
        self.world = world or SimWorld(scene=self.cfg.scene)
        self.model = model or MocaModel.from_mjcf()
        self.ctrl = WholeBodyImpedance(self.cfg.impedance)
        # safety hook: output limits inside the controller and on the base command
        self.limits = OutputLimits(
            self.model, self.ctrl.cfg, self.cfg.limits, dt=1.0 / self.cfg.rate_hz
        )
        self.limits.set_mode(self.cfg.initial_mode.value)
        self.ctrl.limits = self.limits
        self.v_base_out = np.zeros(3)  # base command after the limits (base frame)
        self._vb_prev = np.zeros(3)  # measured base velocity at the last tick (world)
        self._ab = np.zeros(3)  # its finite-difference acceleration (world)
        self._ff_on = False
        self._braking = False
        self._hold_t0 = 0.0
        self.admittance = BaseAdmittance(self.cfg.admittance)
        self.dt = 1.0 / self.cfg.rate_hz
        self.mode = self.cfg.initial_mode
        self.mode_events: list[tuple[float, Mode, str]] = []
        self.grasp_events: list[tuple[float, str | None]] = []
        self.k_commanded = self.ctrl.stiffness.target.copy()
        self.base_cmd = np.zeros(3)  # base frame (Fx, Fy, Mz)
        self._base_cmd_time = -np.inf
        self.v_base_cmd = np.zeros(3)
        self.tau_v = np.zeros(3)  # base torque fed to the admittance, τ_v^vir + τ_v^ext (base)
        self.tau_ext = np.zeros(3)  # its external part τ_v^ext (base frame: N, N, N m)
        self._v_world = np.zeros(3)
        self.tick_count = 0
        self.last_output: ControlOutput | None = None
        self._loco_offset: tuple[F, F] | None = None
        if any(self.cfg.initial_base):
            self._place_base(self.cfg.initial_base)
        self.world.lock_base(self.cfg.base_locked)
        self.reset_equilibrium()

    # ------------------------------------------------------------- helpers
    @property
    def time(self) -> float:
        return self.world.time

    def base_pose(self) -> F:
        q = self.world.q
        return np.array([q[0], q[1], q[2]])

    def _place_base(self, pose: tuple[float, float, float]) -> None:
        import mujoco

        m, d = self.world.model, self.world.data
        for name, val in zip(("base_x", "base_y", "base_yaw"), pose, strict=True):
            d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = val
        mujoco.mj_forward(m, d)

    def reset_equilibrium(self) -> None:
        """Re-seat targets on the measured state (start, mode switches, re-engagement)."""
        self.model.update(self.world.q, self.world.v)
        tau = self.last_output.tau_arm if self.last_output is not None else None
        self.ctrl.reset(self.model, self.world.q, tau)
        self._update_mobility()

    def _update_mobility(self) -> None:
        self.ctrl.mobile = modes.uses_whole_body(self.mode) and not self.cfg.base_locked
        if self.mode in (Mode.LOCOMOTION, Mode.HOLD):
            # arm equilibrium fixed in the base frame
            yaw = self.world.q[2]
            Rb = rot_z(yaw)
            pb = np.array([self.world.q[0], self.world.q[1], 0.0])
            self._loco_offset = (Rb.T @ (self.ctrl.p_d - pb), Rb.T @ self.ctrl.R_d)
        else:
            self._loco_offset = None

    # ------------------------------------------------------------ commands
    def apply(self, command: Command) -> None:
        """Apply one validated command (at command rate)."""
        if isinstance(command, ModeCommand):
            self.request_mode(command.mode, command.reason or "operator")
        elif isinstance(command, PoseCommand):
            if modes.follows_operator_pose(self.mode) or self.mode is Mode.IDLE:
                self.ctrl.set_pose_target(command.position, quat_to_rot(command.quaternion))
        elif isinstance(command, TwistCommand):
            if modes.follows_operator_pose(self.mode):
                self.ctrl.set_velocity_feedforward(
                    np.concatenate([command.linear, command.angular])
                )
        elif isinstance(command, StiffnessCommand):
            self.k_commanded = command.stiffness
            if self.mode not in (Mode.LOCOMOTION, Mode.HOLD):
                self.ctrl.set_stiffness(command.stiffness)
        elif isinstance(command, BaseWrenchCommand):
            self.base_cmd = np.array([command.force[0], command.force[1], command.torque_z])
            self._base_cmd_time = self.time
        elif isinstance(command, HandCommand):
            self.world.set_hand(command.closure)
            self._grasp_from_hand(command.closure)
        elif isinstance(command, PriorityCommand):
            self.ctrl.set_priority(command.weights, command.preset)

    def _grasp_from_hand(self, closure: float) -> None:
        """Grasp on closing, release on opening (see ``RobotConfig.grasp_closure``); every
        grasp and release is appended to ``grasp_events`` as (t, body or None)."""
        c, w = self.cfg.grasp_closure, self.world
        if c is None:
            return
        if closure >= c and w.grasped is None:
            body = w.graspable_near(self.model.ee_pos, self.cfg.grasp_radius)
            if body is not None:
                w.grasp(body)
                self.grasp_events.append((self.time, body))
        elif closure < c and w.grasped is not None:
            w.release()
            self.grasp_events.append((self.time, None))

    def request_mode(self, mode: Mode, reason: str = "") -> bool:
        if mode is self.mode:
            return False
        if not modes.can_switch(self.mode, mode):
            return False
        self.mode = mode
        self.mode_events.append((self.time, mode, reason))
        self.ctrl.set_velocity_feedforward(np.zeros(6))
        if mode is Mode.LOCOMOTION:
            self.ctrl.set_stiffness(self.cfg.locomotion_stiffness)
        elif mode is Mode.MANIPULATION:
            self.ctrl.set_stiffness(self.k_commanded)
        elif mode is Mode.HOLD:  # safety hook
            self._enter_hold()
        self._mode_hook(mode)  # safety hook
        self.reset_equilibrium()
        return True

    # ---------------------------------------------------------------- tick
    def tick(self) -> ControlOutput:
        """One control period: dynamics, controller, admittance (every N ticks), physics."""
        w = self.world
        q, v = w.q, w.v
        self.model.update(q, v)
        if self._loco_offset is not None:
            Rb = rot_z(q[2])
            pb = np.array([q[0], q[1], 0.0])
            self.ctrl.set_pose_target(pb + Rb @ self._loco_offset[0], Rb @ self._loco_offset[1])
        self._hold_hook(v)  # safety hook
        out = self.ctrl.compute(self.model, q, v, self.dt)
        w.set_arm_torque(out.tau_arm)
        if self.tick_count % self.cfg.admittance_every == 0:
            self._step_admittance(q[2], out)
        w.step()
        self.tick_count += 1
        self.last_output = out
        return out

    def _step_admittance(self, yaw: float, out: ControlOutput) -> None:
        """One step of the base admittance (2.17), M_adm q̈ + D_adm q̇ = τ_v^vir + τ_v^ext.

        Frames and signs: the controller's base block ``out.tau_base`` (world x, y, yaw) and
        the external part are summed in the world frame, then rotated into the base frame
        (x forward, y left, yaw about z), where the admittance runs; the operator's direct
        base command (already base frame) is added there. τ_v^ext = J_mᵀ F_ext: F_ext is the
        wrench the environment applies to the robot at the EE (world frame, moment about the
        EE point; the F/T sensor with the hand's weight removed, ``SimWorld.ft_wrench_world``)
        and J_m the base columns of the world-frame whole-body Jacobian, so a force pulling the
        hand towards +x pushes the base towards +x, and a lateral force at a lever r ahead of
        the base turns it by (e_z × r)·F + M_z. Vertical forces (a tool's weight) give no base
        torque. With the weighted controller the same weighted map that distributes the
        impedance force scales F_ext (``WholeBodyImpedance.base_wrench_map``; J_mᵀ when
        H = I), so the base rests when the arm's force balances the environment's.
        """
        h = self.dt * self.cfg.admittance_every
        c, s = math.cos(yaw), math.sin(yaw)
        tx = ty = tz = 0.0
        te = self.tau_ext
        te[:] = 0.0
        if self.ctrl.mobile:
            # the base block of the whole-body torque (world x, y, yaw) ...
            fx, fy, tz = out.tau_base[0], out.tau_base[1], out.tau_base[2]
            if self.cfg.base_feels_external:
                # ... plus the external wrench's, τ_v^ext (world x, y, yaw)
                ew = self.ctrl.base_wrench_map @ self.world.ft_wrench_world()
                fx, fy, tz = fx + ew[0], fy + ew[1], tz + ew[2]
                te[0], te[1], te[2] = c * ew[0] + s * ew[1], -s * ew[0] + c * ew[1], ew[2]
            # in the base frame
            tx, ty = c * fx + s * fy, -s * fx + c * fy
        if self.time - self._base_cmd_time <= self.cfg.command_timeout:
            tx += self.base_cmd[0]
            ty += self.base_cmd[1]
            tz += self.base_cmd[2]
        if self.cfg.base_locked:
            tx = ty = tz = 0.0
            te[:] = 0.0
        self.tau_v[0], self.tau_v[1], self.tau_v[2] = tx, ty, tz
        self.v_base_cmd = self.admittance.step(self.tau_v, h).copy()
        # safety hook: base speed/acceleration limits; in hold a ramp to 0 at a_max
        hold = self.mode is Mode.HOLD
        vb = self.limits.limit_base(self.v_base_cmd, h, hold)
        self.v_base_out[:] = vb
        if hold or not all_finite(self.v_base_cmd):
            # re-engaging starts the admittance from the base's (ramped) command; a state
            # poisoned by a non-finite input restarts from it too
            self.admittance.v[:] = vb
        self._v_world[0] = c * vb[0] - s * vb[1]
        self._v_world[1] = s * vb[0] + c * vb[1]
        self._v_world[2] = vb[2]
        self.world.set_base_velocity(self._v_world)

    def _enter_hold(self) -> None:
        """Safety hook of request_mode(HOLD): compliant stiffness, base-motion memory."""
        self.ctrl.set_stiffness(self.hold_stiffness())
        self._vb_prev[:] = self.world.v[:3]
        self._hold_t0 = self.time
        self._braking = True

    def _mode_hook(self, mode: Mode) -> None:
        """Safety hook of every mode switch: the mode's limits, and the hold's damping."""
        self.limits.set_mode(mode.value)
        self.ctrl.zeta = self.cfg.hold_zeta if mode is Mode.HOLD else self.ctrl.cfg.zeta

    def _hold_hook(self, v: F) -> None:
        """Hold: the arm brakes, then holds where it stopped, riding with the decelerating base.

        While the EE still moves relative to the base faster than ``hold_brake_speed``, or the
        base still moves (> 1 mm/s), for at most ``hold_brake_time``, the equilibrium follows
        the measured pose: only the damping acts, so the arm stops without springing back.
        Then the equilibrium stays fixed in the base frame on its base-fixed point (no filter
        lag). Throughout, the arm's inertial
        coupling to the base's acceleration a_b (world, from the measured base velocity) is fed
        forward, τ_ff = M_rb a_b (M_rb: the arm-base block of the full inertia matrix)."""
        if self.mode is Mode.HOLD:
            vp, a = self._vb_prev, self._ab
            if self._braking:
                md = self.model
                speed = float(np.linalg.norm(md.J[:3, 3:] @ v[3:]))
                cfg = self.cfg
                moving = speed > cfg.hold_brake_speed or abs(v[0]) + abs(v[1]) > 1e-3
                if moving and self.time - self._hold_t0 < cfg.hold_brake_time:
                    Rb = rot_z(self.world.q[2])
                    pb = np.array([self.world.q[0], self.world.q[1], 0.0])
                    self._loco_offset = (Rb.T @ (md.ee_pos - pb), Rb.T @ md.ee_rot)
                    self.ctrl.set_pose_target(md.ee_pos, md.ee_rot)
                else:
                    self._braking = False
            self.ctrl.snap_equilibrium()
            np.subtract(v[:3], vp, out=a)
            a *= 1.0 / self.dt
            np.dot(self.model.M[3:, :3], a, out=self.ctrl.tau_feedforward)
            vp[:] = v[:3]
            self._ff_on = True
        elif self._ff_on:
            self.ctrl.tau_feedforward[:] = 0.0
            self._ff_on = False

    def hold_stiffness(self) -> F:
        """The hold's stiffness: the current target with its eigenvalues clipped into
        ``hold_stiffness_range`` (its principal directions are kept)."""
        t, r = self.cfg.hold_stiffness_range
        bounds = StiffnessBounds(translational=t, rotational=r)
        return clip_stiffness(self.ctrl.stiffness.target, bounds)[0]

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds * self.cfg.rate_hz))):
            self.tick()

    # ------------------------------------------------------------ snapshot
    def snapshot(self) -> RobotSnapshot:
        w = self.world
        q, v = w.q.copy(), w.v.copy()
        self.model.update(q, v)
        out = self.last_output
        tau = np.zeros(10)
        if out is not None:
            tau[:3] = out.tau_base
            tau[3:] = out.tau_arm
        return RobotSnapshot(
            t=self.time,
            mode=self.mode,
            q=q,
            v=v,
            tau=tau,
            base_pose=q[:3].copy(),
            base_velocity_cmd=self.v_base_out.copy(),
            ee_pos=self.model.ee_pos.copy(),
            ee_rot=self.model.ee_rot.copy(),
            ee_twist=self.model.J @ v,
            ee_target_pos=self.ctrl.p_d.copy(),
            ee_target_rot=self.ctrl.R_d.copy(),
            wrench=w.ft_wrench_world(),
            k_commanded=np.array(self.k_commanded),
            k_rendered=self.ctrl.stiffness.current.copy(),
            eta=self.ctrl.eta.copy(),
            priority=self.ctrl.priority,
            tau_ext=self.tau_ext.copy(),
        )


def w_from_base(v_base: F, yaw: float) -> F:
    """Base-frame velocity (vx, vy, wz) -> world-frame (ẋ, ẏ, ψ̇)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * v_base[0] - s * v_base[1], s * v_base[0] + c * v_base[1], v_base[2]])
