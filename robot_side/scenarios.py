"""In-process manipulation scenarios of issue 4 §6 (thesis §4.2.1, Figs. 4.20a-b).

Each scenario builds a :class:`~robot_side.core.RobotCore` on a scene of ``sim/scenes``, puts
the hand on the object by inverse kinematics (Pinocchio, arm joints only), welds the object to
the hand at the current relative pose (:meth:`sim.world.SimWorld.grasp`), switches to
manipulation mode and runs a synthetic operator: pose and stiffness commands applied through
:meth:`RobotCore.apply` at 100 Hz, as the bus would deliver them, with ten 1 kHz ticks in
between. Every 10 ms it logs the EE, its target, the base pose, F_ext (from the F/T sensor,
:meth:`SimWorld.ft_wrench_world`), the weld's force on the hand, the scenario's joint or tool
and the contacts that matter; contacts are watched at every physics step.

(a) door (:func:`run_door`): the closet door of ``sim/scenes/door.xml`` (0.5 m, 8 kg,
    hinge friction 20 N m, damping 1 N m s/rad, spring 2 N m/rad, handle 0.45 m from the
    hinge). The operator pulls the hand back (-x, world) along a straight line (minimum-jerk
    profile, at most 0.5 m in 5 s) as far as the door follows, stops when it stops, and holds,
    under one of :data:`DOOR_STIFFNESS`.
(b) drill (:func:`run_drill`): the 2 kg drill of ``sim/scenes/drill.xml`` brought along +x in
    front of a pilot hole (K high on x), then pushed three times along +y into it, its centre
    2 cm below the commanded line (K high on y; ``soft``, the thesis' sequence), or with
    isotropic 1500 N/m throughout (``stiff``, the contrast).

Frames: world (z up) unless said. Forces F_ext: what the environment applies to the robot at
the EE (pull the door towards -x and F_ext,x > 0).

``python -m robot_side.scenarios door --k directional [--arm-only] [--save door.rrd]``,
``python -m robot_side.scenarios drill [--k soft|stiff] [--arm-only]`` and
``python -m robot_side.scenarios cart [--priority balanced|pallet_jack]`` (scenario (c),
:mod:`robot_side.scenario_cart`) print the summary as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from hitl.commands import HandCommand, Mode, PoseCommand, StiffnessCommand, TwistCommand
from hitl.profiles import StallWatch, lead_limited, min_jerk
from robot_side.controllers.whole_body_impedance import ImpedanceConfig
from robot_side.core import RobotConfig, RobotCore, rot_to_quat
from robot_side.model import MocaModel

F = NDArray[np.float64]

COMMAND_RATE_HZ = 100.0
"""Rate of the synthetic operator's commands (the bus rate of cmd/pose, cmd/stiffness)."""
DOOR_ROTATIONAL_STIFFNESS = 50.0
"""Rotational stiffness (N m/rad, all axes) sent with the door's translational K (the hand
rolls freely about the handle bar, so it only holds the hand's pitch and roll)."""
DRILL_ROTATIONAL_STIFFNESS = 100.0
"""Rotational stiffness (N m/rad) sent with the drill's translational K. The bit tip is
L = 0.224 m ahead of the grasp, so a rotational stiffness k_r gives the tip a z stiffness
k_r / L^2 in series with K_z: 100 N m/rad gives 2000 N/m, enough for K_z to dominate
(200 N/m -> 182 N/m at the tip; 1500 N/m -> 857 N/m); 50 N m/rad (1000 N/m) would mask
a stiff K_z."""
DOOR_STIFFNESS: dict[str, tuple[float, float, float]] = {
    "directional": (1500.0, 200.0, 200.0),
    "stiff": (1500.0, 1500.0, 1500.0),
    "soft": (200.0, 200.0, 200.0),
}
"""Translational stiffness diagonals (N/m, world x, y, z) of the door comparison."""
DOOR_PULL = 0.5
"""How far the operator pulls the hand back along -x (m)."""
DOOR_PULL_TIME = 5.0
"""Duration of the pull (s)."""
DOOR_HOLD_TIME = 2.0
"""Hold after the pull (s)."""
DOOR_MAX_PULL_FORCE = 150.0
"""N: the operator never leads the hand by more than this over the stiffness along the pull
(the lead is what the stiffness turns into force): a person who watches the door pulls as far
as it follows and does not yank it (:class:`DoorPuller`)."""
DOOR_STOP_RATE = 0.02
"""rad/s: below this (for :data:`DOOR_STOP_TIME`, once it opened by :data:`DOOR_OPEN_DEG`)
the door has stopped, and the operator stops pulling."""
DOOR_STOP_TIME = 0.3
"""s the door must stay below :data:`DOOR_STOP_RATE` to count as stopped."""
DOOR_RELAX_TIME = 0.5
"""s in which the stopped operator brings the target back onto the hand."""
DOOR_OPEN_DEG = 5.0
"""deg the door must have opened before the operator watches for it to stop."""
DOOR_HAND_PITCH = math.radians(45.0)
"""The hand points forward (+x) and this much down at the handle (rad)."""
DOOR_SETTLE = 0.3
"""Time between placing the hand and grasping (s)."""
DOOR_HAND_CLOSURE = 0.7
"""Finger closure around the 12 mm-radius handle bar (pads 12 mm from the centre)."""
DOOR_GEOMETRIC_CONTACT_DEG = math.degrees(math.asin((0.70 - 0.36) / 0.50))
"""Door angle at which the leaf's free edge reaches the front of a base that stays at the
origin: asin((x_hinge - x_base_front) / width) = 42.8 deg (sim/scenes/door.xml)."""

DRILL_STIFFNESS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "soft": ((1500.0, 200.0, 200.0), (200.0, 1500.0, 200.0)),
    "stiff": ((1500.0, 1500.0, 1500.0), (1500.0, 1500.0, 1500.0)),
}
"""Translational stiffness diagonals (N/m, world x, y, z) of the drill scenario, (reach,
pierce): ``soft`` is the thesis' sequence (Fig. 4.20b), high along the motion each time: x
while the drill is brought in front of the hole, y while it pierces; ``stiff`` is isotropic
1500 N/m throughout (the contrast)."""
DRILL_MASS = 2.0
"""Drill mass (kg), as in sim/scenes/drill.xml."""
DRILL_PENETRATION = 0.03
"""How far the commanded bit tip goes beyond the bottom of the pilot hole (m): the push the
stiffness commands is K_y times this."""
DRILL_LINE_OFFSET = 0.02
"""The commanded line of contact lies this far above the pilot hole's centre (m)."""
DRILL_REACH_WAIT = 0.5
"""Time (s) from the grasp to the start of the reach."""
DRILL_REACH_TIME = 2.5
"""Duration (s) of the reach along +x from where the drill is grasped to in front of the
pilot hole (minimum jerk)."""
DRILL_SETTLE = 2.0
"""Free-space phase (s) in front of the hole in which the operator aims the drill (two height
corrections)."""
DRILL_PUSHES = 3
"""Pushes into the hole (thesis Fig. 4.20b: three)."""
DRILL_PUSH_TIME = 3.0
"""Duration of each push (s), minimum-jerk."""
DRILL_HOLD_TIME = 1.5
"""Hold against the hole bottom after each push (s); the reported hold values are means over
the last second of every hold."""
DRILL_RETRACT_TIME = 1.0
"""Retraction between pushes (s), minimum jerk back to the aiming line."""
DRILL_HAND_CLOSURE = 0.125
"""Finger closure around the 35 mm-radius motor body."""


# ------------------------------------------------------------------------------- helpers
def stiffness_matrix(k3: tuple[float, float, float], rotational: float) -> F:
    """6x6 diagonal stiffness (N/m, N m/rad) from translational diagonals and one rotational."""
    return np.diag([*k3, rotational, rotational, rotational]).astype(np.float64)


def solve_arm_ik(
    model: MocaModel,
    q_seed: F,
    p: F,
    R: F,
    *,
    iters: int = 300,
    tol: float = 1e-10,
) -> tuple[F, float]:
    """Arm joints that put the EE at (p, R) in the world with the base at q_seed[0:3].

    Damped least squares on the 6-D SE(3) error (Pinocchio ``log6``, EE frame), arm columns of
    the local Jacobian only, clamped to the joint limits. Returns q (10,) and the final error
    norm (m, rad).
    """
    pm, pd, fid = model.model, model.model.createData(), model.ee_frame_id
    q = np.array(q_seed, dtype=np.float64)
    target = pin.SE3(np.asarray(R, dtype=np.float64), np.asarray(p, dtype=np.float64))
    err = np.inf
    for _ in range(iters):
        pin.forwardKinematics(pm, pd, q)
        pin.updateFramePlacements(pm, pd)
        e = pin.log6(pd.oMf[fid].actInv(target)).vector
        err = float(np.linalg.norm(e))
        if err < tol:
            break
        J = pin.computeFrameJacobian(pm, pd, q, fid, pin.ReferenceFrame.LOCAL)[:, 3:]
        q[3:] += J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(6), e)
        q[3:] = np.clip(q[3:], model.lower[3:], model.upper[3:])
    return q, err


def door_hand_rotation(pitch: float = DOOR_HAND_PITCH) -> F:
    """EE rotation (world) for the handle: approach axis z forward (+x) and ``pitch`` down,
    finger axis y along world -y."""
    a = np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
    y = np.array([0.0, -1.0, 0.0])
    return np.column_stack([np.cross(y, a), y, a])


DRILL_HAND_ROTATION = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""EE rotation for the drill: pointing down, fingers closing along world x."""


def _place_arm(core: RobotCore, p: F, R: F, seeds: list[F]) -> F:
    """Teleport the arm to an IK solution for (p, R); seat the controller on it."""
    best: tuple[float, F] | None = None
    for seed in seeds:
        q, err = solve_arm_ik(core.model, seed, p, R)
        if err > 1e-8:
            continue
        margin = float(
            np.min(np.minimum(q[3:] - core.model.lower[3:], core.model.upper[3:] - q[3:]))
        )
        if best is None or margin > best[0]:
            best = (margin, q)
    if best is None:
        raise RuntimeError(f"no IK solution for the EE at {p}")
    q = best[1]
    core.world.set_state(q)
    core.ctrl.set_null_posture(q[3:])
    core.reset_equilibrium()
    return q


def _core(
    scene: str, whole_body: bool, k_null: float | None = None, external: bool = True
) -> RobotCore:
    """The robot for a scenario: the controller's defaults (``k_null`` None: its default
    null-space stiffness), the base locked unless ``whole_body``; ``external``: the base
    admittance feels F_ext (τ_v^ext of Eq. 2.17; off only for the comparison test)."""
    # the scenario grasps explicitly once the hand has settled (grasp_closure=None)
    cfg = RobotConfig(
        scene=scene,
        base_locked=not whole_body,
        impedance=ImpedanceConfig() if k_null is None else ImpedanceConfig(k_null=k_null),
        grasp_closure=None,
        base_feels_external=external,
    )
    return RobotCore(cfg)


def _viz(save: str | None, world: Any) -> Any:
    """A :class:`~robot_side.scenario_viz.ScenarioViz` writing ``save`` (None: no logging)."""
    if not save:
        return None
    from hitl.feedback import RerunOptions, RerunSink
    from robot_side.scenario_viz import ScenarioViz

    return ScenarioViz(RerunSink(RerunOptions(save=save), app_id="hitl_scenario"), world)


@dataclass
class Samples:
    """Per-sample (100 Hz) series of a scenario run; arrays after :meth:`freeze`."""

    t: list[float] = field(default_factory=list)
    ee: list[F] = field(default_factory=list)
    target: list[F] = field(default_factory=list)
    base: list[F] = field(default_factory=list)
    base_velocity_cmd: list[F] = field(default_factory=list)
    wrench: list[F] = field(default_factory=list)
    grasp_force: list[F] = field(default_factory=list)
    extra: dict[str, list[float]] = field(default_factory=dict)

    def add(self, core: RobotCore, extra: dict[str, float]) -> None:
        s = core.snapshot()
        self.t.append(s.t)
        self.ee.append(s.ee_pos)
        self.target.append(s.ee_target_pos)
        self.base.append(s.base_pose)
        self.base_velocity_cmd.append(s.base_velocity_cmd)
        self.wrench.append(s.wrench)
        self.grasp_force.append(core.world.grasp_force())
        for k, v in extra.items():
            self.extra.setdefault(k, []).append(float(v))

    def array(self, name: str) -> F:
        if name in self.extra:
            return np.asarray(self.extra[name])
        return np.asarray(getattr(self, name))


@dataclass
class ScenarioRun:
    """A finished run: the summary (JSON-able) and the sampled series."""

    summary: dict[str, Any]
    samples: Samples


# ---------------------------------------------------------------------------------- door
@dataclass
class DoorPuller:
    """The door scenario's operator: pulls the hand target back along world −x by ``pull`` m
    in ``pull_time`` s (minimum jerk), as a person who watches the door:

    * it never leads the hand by more than ``lead`` m along the pull
      (:func:`hitl.profiles.lead_limited`: the plan's lead a over the measured EE is compressed
      smoothly to lead · tanh(a / lead)), so the stiffness along the pull never turns it into
      more than K_x x lead of force;
    * it stops when the door stops: once the door has opened by :data:`DOOR_OPEN_DEG` and its
      rate has stayed below :data:`DOOR_STOP_RATE` for :data:`DOOR_STOP_TIME`, the target goes
      to the hand in :data:`DOOR_RELAX_TIME` (minimum jerk: no jump a validation layer would
      reject as an implied speed) and stays there (``stopped_at``: s from the start of the
      pull).

    :meth:`command` returns the target (world, m) and its velocity (m/s), the command's rate.
    """

    p0: F
    pull: float
    pull_time: float
    lead: float
    _watch: StallWatch = field(
        default_factory=lambda: StallWatch(DOOR_STOP_RATE, DOOR_STOP_TIME), repr=False
    )
    _last: F | None = None
    _hold: F | None = None
    _relax_from: F | None = None

    @property
    def stopped_at(self) -> float | None:
        return self._watch.stopped_at

    def command(self, t: float, ee: F, angle: float, rate: float) -> tuple[F, F]:
        if math.degrees(angle) > DOOR_OPEN_DEG:
            self._watch.arm()
        if self._hold is None and self._watch.update(t, rate):
            self._hold = np.array(ee, dtype=np.float64)
            self._relax_from = self._last.copy() if self._last is not None else self._hold
        if self._hold is not None:
            # the operator relaxes: the target goes to the hand in DOOR_RELAX_TIME (min jerk)
            assert self.stopped_at is not None and self._relax_from is not None
            a, _ = min_jerk((t - self.stopped_at) / DOOR_RELAX_TIME)
            target = self._relax_from + a * (self._hold - self._relax_from)
        else:
            planned = -self.pull * min_jerk(t / self.pull_time)[0]
            dx = lead_limited(planned, float(ee[0] - self.p0[0]), self.lead)
            target = self.p0 + np.array([dx, 0.0, 0.0])
        velocity = np.zeros(3)
        if self._last is not None:
            velocity = (target - self._last) * COMMAND_RATE_HZ
        self._last = target
        return target, velocity


def simulate_door(
    stiffness: str = "directional",
    whole_body: bool = True,
    save: str | None = None,
    *,
    k_null: float | None = None,
    external: bool = True,
    pull: float = DOOR_PULL,
    pull_time: float = DOOR_PULL_TIME,
    hold_time: float = DOOR_HOLD_TIME,
    max_pull_force: float = DOOR_MAX_PULL_FORCE,
) -> ScenarioRun:
    """Run scenario (a) and return its summary and series (see :func:`run_door`).

    ``max_pull_force``: N, sets the operator's largest lead over the hand (over K_x); inf: the
    open-loop pull of issue 4 (which keeps pulling after the door has stopped)."""
    if stiffness not in DOOR_STIFFNESS:
        raise ValueError(f"stiffness must be one of {sorted(DOOR_STIFFNESS)}")
    wall0 = time.perf_counter()
    core = _core("door", whole_body, k_null, external)
    w = core.world
    handle = w.site_position("door_handle")
    R = door_hand_rotation()
    seed = w.q.copy()
    seed[3:] = (0.0, -0.7, 0.0, -2.4, 0.0, -0.7 + 2.4 - (math.pi / 2 - DOOR_HAND_PITCH), 0.785)
    _place_arm(core, handle, R, [seed])
    core.request_mode(Mode.MANIPULATION, "scenario")
    K = stiffness_matrix(DOOR_STIFFNESS[stiffness], DOOR_ROTATIONAL_STIFFNESS)
    core.apply(StiffnessCommand(K))
    p0 = core.snapshot().ee_pos.copy()
    quat = rot_to_quat(R)
    core.apply(PoseCommand(p0, quat))
    core.apply(HandCommand(DOOR_HAND_CLOSURE))
    core.run(DOOR_SETTLE)
    settle_drift = float(np.linalg.norm(core.snapshot().ee_pos - p0))
    w.grasp("door_handle")

    door = w.body_geoms("door", subtree=True)
    base = w.body_geoms("base")
    arm = np.setdiff1d(w.body_geoms("panda_link0", subtree=True), base)
    door_base = w.watch_contacts(door, base)
    door_arm = w.watch_contacts(door, arm)
    view = _viz(save, w)

    samples = Samples()
    ticks = int(round(core.cfg.rate_hz / COMMAND_RATE_HZ))
    n = int(round((pull_time + hold_time) * COMMAND_RATE_HZ))
    t_grasp = core.time
    base0 = core.base_pose()
    saturated = saturated_opening = ticks_opening = 0
    first_contact: tuple[float, float] | None = None
    lead = max_pull_force / DOOR_STIFFNESS[stiffness][0]
    operator = DoorPuller(p0, pull, pull_time, lead)
    for k in range(n + 1):
        t = k / COMMAND_RATE_HZ
        ee = core.model.ee_pos
        target, velocity = operator.command(t, ee, w.door_angle(), w.joint_velocity("door_hinge"))
        core.apply(PoseCommand(target, quat))
        core.apply(TwistCommand(velocity, np.zeros(3)))
        for _ in range(ticks):
            sat = core.tick().saturated
            saturated += sat
            if operator.stopped_at is None:
                saturated_opening += sat
                ticks_opening += 1
        angle = w.door_angle()
        peak, steps = door_base.take()
        if steps and first_contact is None:
            first_contact = (core.time - t_grasp, math.degrees(angle))
        dist = w.min_distance(door, base)
        anchor, axis = w.joint_anchor_axis("door_hinge")
        handle_now = w.site_position("door_handle")
        f_on_door = -w.grasp_force()
        samples.add(
            core,
            {
                "angle": angle,
                "angle_rate": w.joint_velocity("door_hinge"),
                "hinge_torque": float(np.cross(handle_now - anchor, f_on_door) @ axis),
                "door_base_distance": dist,
                "door_base_force": peak,
                "door_arm_steps": door_arm.take()[1],
            },
        )
        if view is not None:
            b = samples.base[-1]
            view.log(
                core.snapshot(),
                {
                    "door/angle/deg": math.degrees(angle),
                    "door/base/distance_m": dist,
                    "door/base/contact_force_N": peak,
                    "contact/grasp/x": samples.grasp_force[-1][0],
                    "contact/grasp/y": samples.grasp_force[-1][1],
                    "contact/grasp/z": samples.grasp_force[-1][2],
                    "base/dx": b[0] - base0[0],
                    "base/dy": b[1] - base0[1],
                    "base/yaw": b[2] - base0[2],
                },
            )
    if view is not None:
        view.close()

    ang = np.degrees(samples.array("angle"))
    wr = np.asarray(samples.wrench)
    bs = np.asarray(samples.base)
    t_pull = np.asarray(samples.t) - t_grasp
    stop = operator.stopped_at
    opening = t_pull <= (stop if stop is not None else np.inf)  # until the operator stops
    after = ~opening
    drift = (
        float(np.linalg.norm(bs[-1, :2] - bs[after][0, :2])) if np.any(after) else 0.0
    )  # the base's motion after the stop (m)
    summary: dict[str, Any] = {
        "scenario": "door",
        "door_inertia_kg_m2": door_inertia(w),
        "stiffness": stiffness,
        "k_diag_N_per_m": list(DOOR_STIFFNESS[stiffness]),
        "whole_body": whole_body,
        "k_null": core.ctrl.cfg.k_null,
        "base_feels_external": external,
        "angle_max_deg": float(ang.max()),
        "angle_final_deg": float(ang[-1]),
        "fx_peak_N": float(np.abs(wr[:, 0]).max()),
        "fy_peak_N": float(np.abs(wr[:, 1]).max()),
        "fz_peak_N": float(np.abs(wr[:, 2]).max()),
        "max_pull_force_N": max_pull_force,
        "opening_end_s": stop,
        "opening_end_deg": float(ang[opening][-1]),
        "fx_peak_opening_N": float(np.abs(wr[opening, 0]).max()),
        "fy_peak_opening_N": float(np.abs(wr[opening, 1]).max()),
        "f_final_N": float(np.linalg.norm(wr[t_pull >= t_pull[-1] - 1.0, :3].mean(axis=0))),
        "torque_saturated_fraction_opening": saturated_opening / float(max(ticks_opening, 1)),
        "base_drift_after_stop_m": drift,
        "base_dx_final_m": float(bs[-1, 0] - base0[0]),
        "base_dx_min_m": float(bs[:, 0].min() - base0[0]),
        "base_dy_final_m": float(bs[-1, 1] - base0[1]),
        "base_yaw_max_abs_rad": float(np.abs(bs[:, 2] - base0[2]).max()),
        "door_base_min_distance_m": float(samples.array("door_base_distance").min()),
        "door_base_contact": bool(door_base.ever),
        "door_base_contact_peak_N": float(samples.array("door_base_force").max()),
        "door_base_first_contact_s": None if first_contact is None else first_contact[0],
        "door_base_first_contact_deg": None if first_contact is None else first_contact[1],
        "door_arm_contact": bool(door_arm.ever),
        "torque_saturated_fraction": saturated / float(ticks * (n + 1)),
        "settle_drift_m": settle_drift,
        "sim_time_s": core.time,
        "wall_time_s": time.perf_counter() - wall0,
        "mujoco_warnings": w.warnings(),
    }
    return ScenarioRun(summary, samples)


def door_inertia(world: Any) -> float:
    """Moment of inertia (kg m^2) of the door leaf + handle about the hinge axis, from the
    compiled model (each body's inertia about its CoM plus m d^2)."""
    import mujoco

    m, d = world.model, world.data
    anchor, axis = world.joint_anchor_axis("door_hinge")
    total = 0.0
    for name in ("door", "door_handle"):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        R = d.ximat[b].reshape(3, 3)
        inertia_world = R @ np.diag(m.body_inertia[b]) @ R.T
        r = d.xipos[b] - anchor
        r_perp = r - (r @ axis) * axis
        total += float(axis @ inertia_world @ axis) + float(m.body_mass[b]) * float(r_perp @ r_perp)
    return total


def run_door(
    stiffness: str = "directional", whole_body: bool = True, save: str | None = None
) -> dict:
    """Scenario (a): open the closet door by pulling the hand back (-x, world), as far as 0.5 m
    in 5 s, then hold, 7 s in all (:class:`DoorPuller`: the operator never leads the hand by
    more than 150 N over K_x, and stops, holding the hand where it is, once the door stops).

    ``stiffness``: ``directional`` (diag(1500, 200, 200) N/m, Fig. 4.20a), ``stiff`` (1500
    N/m isotropic) or ``soft`` (200 N/m isotropic); rotational 50 N m/rad. ``whole_body``:
    manipulation mode with the base moving by its admittance (True) or the base locked (arm
    only). ``save``: write a Rerun recording there. Returns the summary: door angle (max,
    final, deg), F_ext peaks (N) over the run and over the opening (until the operator
    stopped), the force left at the end (mean over the last second), base motion (m, rad)
    and its drift after the stop, door-base closest distance (m) and contact (per physics
    step), arm-door contact, torque saturation (whole run and opening), timings.
    """
    return simulate_door(stiffness, whole_body, save).summary


# --------------------------------------------------------------------------------- drill
def simulate_drill(
    stiffness: str = "soft",
    whole_body: bool = True,
    save: str | None = None,
    *,
    k_null: float | None = None,
    external: bool = True,
    penetration: float = DRILL_PENETRATION,
    pushes: int = DRILL_PUSHES,
    scene: str = "drill",
) -> ScenarioRun:
    """Run scenario (b) and return its summary and series (see :func:`run_drill`).

    ``scene``: the drill scene (name or MJCF path) with bodies ``drill``, ``wall`` and sites
    ``drill_grasp``, ``drill_tip``, ``pilot_hole`` as in ``sim/scenes/drill.xml``.
    """
    if stiffness not in DRILL_STIFFNESS:
        raise ValueError(f"stiffness must be one of {sorted(DRILL_STIFFNESS)}")
    if pushes < 1:
        raise ValueError("pushes must be >= 1")
    wall0 = time.perf_counter()
    core = _core(scene, whole_body, k_null, external)
    w = core.world
    grasp_point = w.site_position("drill_grasp")
    seeds = []
    for j7 in (0.785 - math.pi / 2, 0.785 + math.pi / 2):
        s = w.q.copy()
        s[9] = j7
        seeds.append(s)
    _place_arm(core, grasp_point, DRILL_HAND_ROTATION, seeds)
    w.grasp("drill")  # before any step: the free drill would fall
    core.request_mode(Mode.MANIPULATION, "scenario")
    k_reach, k_pierce = DRILL_STIFFNESS[stiffness]
    core.apply(StiffnessCommand(stiffness_matrix(k_reach, DRILL_ROTATIONAL_STIFFNESS)))
    core.apply(HandCommand(DRILL_HAND_CLOSURE))
    p_grasp = core.snapshot().ee_pos.copy()
    quat = rot_to_quat(DRILL_HAND_ROTATION)
    g = float(-w.model.opt.gravity[2])
    hole = w.site_position("pilot_hole")
    hole_bottom_y = hole[1] + 0.025  # sim/scenes/drill.xml: back plate 25 mm behind the mouth
    # the operator brings the bit in front of the hole along +x, the target carrying the
    # tool's weight over K_z (both phases have the same K_z)
    lift = np.array([0.0, 0.0, DRILL_MASS * g / k_reach[2]])
    reach = np.array([hole[0] - w.site_position("drill_tip")[0], 0.0, 0.0])

    drill = w.body_geoms("drill")
    wall = w.body_geoms("wall")
    base = w.body_geoms("base")
    drill_wall = w.watch_contacts(drill, wall)
    drill_base = w.watch_contacts(drill, base)
    view = _viz(save, w)

    samples = Samples()
    ticks = int(round(core.cfg.rate_hz / COMMAND_RATE_HZ))
    base0 = core.base_pose()
    saturated = 0

    def sample(phase: int, push: int) -> None:
        tip = w.site_position("drill_tip")
        fc = drill_wall.force.copy()
        samples.add(
            core,
            {
                "phase": phase,
                "push": push,
                "tip_x": tip[0],
                "tip_y": tip[1],
                "tip_z": tip[2],
                "contact_x": fc[0],
                "contact_y": fc[1],
                "contact_z": fc[2],
                "contact_peak": drill_wall.take()[0],
            },
        )
        if view is not None:
            f_tool = samples.wrench[-1][:3] + np.array([0.0, 0.0, DRILL_MASS * g])
            b = samples.base[-1]
            view.log(
                core.snapshot(),
                {
                    "contact/wall/x": fc[0],
                    "contact/wall/y": fc[1],
                    "contact/wall/z": fc[2],
                    "contact/ft_tool_compensated/x": f_tool[0],
                    "contact/ft_tool_compensated/y": f_tool[1],
                    "contact/ft_tool_compensated/z": f_tool[2],
                    "base/dx": b[0] - base0[0],
                    "base/dy": b[1] - base0[1],
                    "base/yaw": b[2] - base0[2],
                },
            )

    def step_commands(target: F, velocity: F) -> None:
        nonlocal saturated
        core.apply(PoseCommand(target, quat))
        core.apply(TwistCommand(velocity, np.zeros(3)))
        for _ in range(ticks):
            saturated += core.tick().saturated

    def move(start: F, delta: F, duration: float, phase: int, push: int = 0) -> F:
        n = int(round(duration * COMMAND_RATE_HZ))
        for k in range(1, n + 1):
            a, da = min_jerk(k / n)
            step_commands(start + a * delta, delta * (da / duration))
            sample(phase, push)
        return start + delta

    # phase 0: wait, then reach along +x with K high on x
    target = p_grasp + lift
    for _ in range(int(round(DRILL_REACH_WAIT * COMMAND_RATE_HZ))):
        step_commands(target, np.zeros(3))
        sample(0, 0)
    target = move(target, reach, DRILL_REACH_TIME, 0)
    # phase 1: aim in front of the hole; twice, the target is corrected by the bit's height
    # error with respect to the design line (the bit axis through the grasp point)
    n_settle = int(round(DRILL_SETTLE * COMMAND_RATE_HZ))
    for k in range(n_settle):
        if k in (n_settle // 2, n_settle * 8 // 10):
            target = target + np.array([0.0, 0.0, p_grasp[2] - w.site_position("drill_tip")[2]])
        if k == n_settle * 9 // 10:  # pierce: K high on y
            core.apply(StiffnessCommand(stiffness_matrix(k_pierce, DRILL_ROTATIONAL_STIFFNESS)))
        step_commands(target, np.zeros(3))
        sample(1, 0)
    tip_free = w.site_position("drill_tip")
    ee_free = core.snapshot().ee_pos
    tip_offset_y = float(tip_free[1] - ee_free[1])  # bit tip ahead of the EE, along +y
    aim = target.copy()
    # each push: the commanded tip goes `penetration` beyond the hole bottom
    push = np.array([0.0, float(hole_bottom_y + penetration - tip_free[1]), 0.0])
    target_end = aim + push
    for i in range(1, pushes + 1):
        move(aim, push, DRILL_PUSH_TIME, 2, i)
        for _ in range(int(round(DRILL_HOLD_TIME * COMMAND_RATE_HZ))):
            step_commands(target_end, np.zeros(3))
            sample(3, i)
        if i < pushes:
            move(target_end, -push, DRILL_RETRACT_TIME, 4, i)
    if view is not None:
        view.close()

    t = np.asarray(samples.t)
    phase = samples.array("phase")
    push_no = samples.array("push")
    contact_phase = phase >= 2
    hold = np.zeros(len(t), dtype=bool)
    for i in range(1, pushes + 1):
        in_hold = (phase == 3) & (push_no == i)
        hold |= in_hold & (t >= t[in_hold].max() - 1.0 + 1e-9)
    wr = np.asarray(samples.wrench)
    f_tool = wr[:, :3] + np.array([0.0, 0.0, DRILL_MASS * g])
    cz = samples.array("contact_z")
    cy = samples.array("contact_y")
    bs = np.asarray(samples.base)
    ee = np.asarray(samples.ee)
    # the pushing force the stiffness commands: K_y times how far the commanded EE lies
    # beyond the EE position at which the tip touches the hole bottom (from the geometry)
    ee_y_contact = hole_bottom_y - tip_offset_y
    commanded_push = k_pierce[1] * float(target_end[1] - ee_y_contact)
    # z stiffness at the tip: K_z in series with the rotational stiffness seen at lever L
    lever = float(np.linalg.norm(tip_free - ee_free))
    k_tip_z = 1.0 / (1.0 / k_pierce[2] + lever**2 / DRILL_ROTATIONAL_STIFFNESS)
    tip_z_hold = float(np.mean(samples.array("tip_z")[hold]))
    per_push = [hold & (push_no == i) for i in range(1, pushes + 1)]
    summary: dict[str, Any] = {
        "scenario": "drill",
        "stiffness": stiffness,
        "k_reach_diag_N_per_m": list(k_reach),
        "k_diag_N_per_m": list(k_pierce),
        "whole_body": whole_body,
        "k_null": core.ctrl.cfg.k_null,
        "base_feels_external": external,
        "pushes": pushes,
        "reach_m": float(reach[0]),
        "reach_tip_x_error_m": float(tip_free[0] - hole[0]),
        "line_offset_z_m": float(tip_free[2] - hole[2]),
        "push_m": float(push[1]),
        "penetration_m": float(target_end[1] - ee_y_contact),
        "commanded_push_N": commanded_push,
        "contact_y_hold_mean_N": float(np.mean(cy[hold])),
        "contact_y_hold_mean_per_push_N": [float(np.mean(cy[m])) for m in per_push],
        "contact_z_peak_abs_N": float(np.abs(cz[contact_phase]).max()),
        "contact_z_hold_mean_N": float(np.mean(cz[hold])),
        "ft_y_hold_mean_N": float(np.mean(wr[hold, 1])),
        "ft_tool_z_peak_abs_N": float(np.abs(f_tool[contact_phase, 2]).max()),
        "ft_z_free_N": float(np.mean(wr[phase == 1, 2][-20:])),
        "tip_z_error_hold_m": tip_z_hold - hole[2],
        "tip_lever_m": lever,
        "k_tip_z_N_per_m": k_tip_z,
        "contact_z_hold_spring_model_N": -k_tip_z * float(tip_free[2] - tip_z_hold),
        "tip_y_hold_m": float(np.mean(samples.array("tip_y")[hold])),
        "tip_y_hold_per_push_m": [float(np.mean(samples.array("tip_y")[m])) for m in per_push],
        "hole_bottom_y_m": hole_bottom_y,
        "ee_y_hold_m": float(np.mean(ee[hold, 1])),
        "base_dy_final_m": float(bs[-1, 1] - base0[1]),
        "base_dx_final_m": float(bs[-1, 0] - base0[0]),
        "base_yaw_max_abs_rad": float(np.abs(bs[:, 2] - base0[2]).max()),
        "drill_base_contact": bool(drill_base.ever),
        "torque_saturated_fraction": saturated / float(ticks * len(samples.t)),
        "sim_time_s": core.time,
        "wall_time_s": time.perf_counter() - wall0,
        "mujoco_warnings": w.warnings(),
    }
    return ScenarioRun(summary, samples)


def run_drill(stiffness: str = "soft", whole_body: bool = True, save: str | None = None) -> dict:
    """Scenario (b), the thesis' sequence (Fig. 4.20b): the grasped 2 kg drill is brought
    along +x in front of a pilot hole (K high on x), aimed, then pushed three times along +y
    into the hole, whose centre lies 2 cm below the line (K high on y).

    ``stiffness``: ``soft`` (reach diag(1500, 200, 200), pierce diag(200, 1500, 200) N/m) or
    ``stiff`` (1500 N/m isotropic throughout); rotational 100 N m/rad. ``whole_body``:
    manipulation with the base moving by its admittance (the default) or the base locked
    (arm only, the contrast). The operator waits 0.5 s, reaches in 2.5 s (minimum jerk), aims
    for 2 s (the target carries the tool's weight over K_z and is corrected twice by the bit's
    height error; the stiffness switches to the pierce one at the end), then three times:
    pushes the target 3 cm beyond the hole bottom in 1.5 s, holds 1.5 s, retracts in 1 s (not
    after the last). Twists go with the poses (feed-forward). Returns the summary: the reach's
    x error and the line's offset from the hole (m), the commanded push K_y x penetration (N),
    the wall's contact force on the drill (y mean over the last second of each hold and per
    push, |z| peak from the first push on, N), F/T readings (tool weight removed for z), where
    the tip ended (m), base motion, torque saturation, timings.
    """
    return simulate_drill(stiffness, whole_body, save).summary


# ------------------------------------------------------------------------------------ CLI
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m robot_side.scenarios", description="manipulation scenarios"
    )
    sub = p.add_subparsers(dest="scenario", required=True)
    d = sub.add_parser("door", help="(a) open the closet door")
    d.add_argument("--k", choices=sorted(DOOR_STIFFNESS), default="directional")
    d.add_argument("--arm-only", action="store_true", help="lock the base")
    d.add_argument("--save", metavar="FILE.rrd", default=None)
    r = sub.add_parser("drill", help="(b) push the drill into the wall")
    r.add_argument("--k", choices=sorted(DRILL_STIFFNESS), default="soft")
    r.add_argument("--arm-only", action="store_true", help="lock the base")
    r.add_argument("--save", metavar="FILE.rrd", default=None)
    c = sub.add_parser("cart", help="(c) pull a pallet jack along a path with a turn")
    c.add_argument("--priority", choices=("balanced", "pallet_jack"), default="pallet_jack")
    c.add_argument("--save", metavar="FILE.rrd", default=None)
    return p


def run(args: argparse.Namespace) -> dict:
    """The scenario the parsed ``args`` name (``build_parser``; ``hitl scenario`` too)."""
    if args.scenario == "door":
        return run_door(args.k, not args.arm_only, args.save)
    if args.scenario == "drill":
        return run_drill(args.k, not args.arm_only, args.save)
    from robot_side.scenario_cart import run_cart

    return run_cart(args.priority, args.save)


def main(argv: list[str] | None = None) -> int:
    out = run(build_parser().parse_args(argv))
    json.dump(out, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
