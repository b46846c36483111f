"""Scenario (c): pulling a pallet jack along a path with a turn (issue 10 §7; thesis §3.3.4,
Fig. 3.35): the plain whole-body controller against the weighted one (``pallet_jack``
priority, η_A = η_Bx = η_By = 1, η_Byaw = √20, Eq. 3.53).

The robot grips the tiller of the jack of ``sim/scenes/cart.xml`` (a bicycle-model vehicle on
real wheel contacts: a fixed rear axle that cannot slip sideways and a front wheel steered by
the tiller) and walks backwards, pulling it along :class:`CartPath`: 1.0 m straight (world
−x), a 90° turn of radius 1.0 m, 0.6 m straight (world +y), 3.17 m in all, at up to
0.2 m/s (:data:`CART_SPEED`). The EE target is the grip's path; its orientation turns with the
path's heading, since the tiller must point along the pull to steer the jack round the turn.
So the EE must turn 90° about z: the plain controller does much of that with the base's yaw,
the cheapest joint in its metric (M_adm,yaw = 6.5 kg m², a time constant M/D of 0.31 s and a
300 Hz loop), whose slow, lagging response swings the arm's 0.6 m lever around; the weighted
one discourages base yaw 20-fold in W and turns the hand with the arm, the base following
through the null space. Pose, twist (the path's velocity, feed-forward) and stiffness commands
go through :meth:`RobotCore.apply` at 100 Hz, as the bus would deliver them.

The reported error is ‖p_EE − p_d(t)‖, the EE against the path's point at the same time (not
the controller's filtered equilibrium), as in Fig. 3.35b.

``python -m robot_side.scenarios cart [--priority balanced|pallet_jack] [--save cart.rrd]``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hitl.commands import (
    PRIORITY_PRESETS,
    HandCommand,
    Mode,
    PoseCommand,
    PriorityCommand,
    StiffnessCommand,
    TwistCommand,
)
from hitl.profiles import min_jerk
from robot_side.core import rot_to_quat, rot_z
from robot_side.scenarios import (
    COMMAND_RATE_HZ,
    Samples,
    ScenarioRun,
    _core,
    _place_arm,
    _viz,
    door_hand_rotation,
    stiffness_matrix,
)

F = NDArray[np.float64]

CART_STRAIGHT_1 = 1.0
"""m of straight pull along world −x before the turn."""
CART_TURN_RADIUS = 1.0
"""m: radius of the 90° turn (to the right of the direction of travel: towards world +y)."""
CART_STRAIGHT_2 = 0.6
"""m of straight pull along world +y after the turn."""
CART_SPEED = 0.2
"""m/s: the path's cruise speed (the thesis saturates the jack's speed at 0.3 m/s)."""
CART_RAMP = 2.0
"""s of minimum-jerk speed ramp at the start and at the end."""
CART_TILLER = 0.488
"""m: horizontal distance from the front wheel's steering axis to the grip (sim/scenes/cart.xml)."""
CART_SETTLE = 1.0
"""s between the grasp and the start of the pull (the priority is reached in 0.5 s)."""
CART_HOLD = 5.0
"""s of hold at the path's end."""
CART_STIFFNESS = (1500.0, 1500.0, 600.0)
"""N/m (world x, y, z): stiff in the plane to pull the jack (about 20 N of rolling
resistance: 1.3 cm of error), softer in z, where the tiller's pivot carries it."""
CART_ROTATIONAL_STIFFNESS = 50.0
"""N m/rad (all axes): holds the hand's heading, which steers the jack."""
CART_HAND_PITCH = math.radians(45.0)
"""The hand points at the jack (world +x at the start) and this much down at the grip."""
CART_HAND_CLOSURE = 0.7
"""Finger closure around the grip (visual: the weld holds it)."""
CART_SETTLED_AFTER = 15.0
"""s from the start of the pull after which the error must stay below 3 cm (Fig. 3.35b)."""
CART_PRIORITIES = ("balanced", "pallet_jack")
"""The two controllers of Fig. 3.35: plain (H = I) and weighted (η_Byaw = √20)."""


@dataclass
class CartPath:
    """The grip's path in the world's xy plane, by arc length s (m): a straight segment from
    ``start`` along world −x, a 90° turn of ``radius`` to the right (the heading goes from π to
    π/2), a straight segment along world +y. The speed profile runs it at up to ``speed`` with
    minimum-jerk ramps of ``ramp`` s.

    The tiller's heading along it comes from the jack's kinematics, as the thesis' planner
    derives the EE trajectory from the jack's (Eqs. 3.45–3.50): the tiller is a drawbar of
    horizontal length ``tiller`` from the front wheel's steering axis f to the grip h, and the
    front wheel rolls along the tiller, ḟ = ((ḣ · u) u), u = (h − f)/|h − f| (integrated at
    100 Hz, second order). :meth:`at` gives the grip's position and velocity, the tiller's
    heading (rad, of u) and its rate at time t (s from the start of the pull)."""

    start: F
    tiller: float = CART_TILLER
    straight_1: float = CART_STRAIGHT_1
    radius: float = CART_TURN_RADIUS
    straight_2: float = CART_STRAIGHT_2
    speed: float = CART_SPEED
    ramp: float = CART_RAMP

    def __post_init__(self) -> None:
        dt = 1.0 / COMMAND_RATE_HZ
        n = int(math.ceil(self.duration / dt)) + 2
        self._dt = dt
        f = np.asarray(self.start, dtype=np.float64)[:2] + np.array([self.tiller, 0.0])
        heads = np.empty(n)
        for i in range(n):
            h, _, v, _ = self._grip(i * dt)
            u = (h - f) / np.linalg.norm(h - f)
            heads[i] = math.atan2(u[1], u[0])
            # midpoint step of ḟ = (v·u) u
            h2, _, v2, _ = self._grip((i + 0.5) * dt)
            f_mid = f + 0.5 * dt * (v @ u) * u
            u2 = (h2 - f_mid) / np.linalg.norm(h2 - f_mid)
            f = f + dt * (v2 @ u2) * u2
        self._heading = np.unwrap(heads)

    @property
    def length(self) -> float:
        return self.straight_1 + 0.5 * math.pi * self.radius + self.straight_2

    @property
    def duration(self) -> float:
        """s: two ramps (each covers speed · ramp / 2) and the cruise in between."""
        return 2.0 * self.ramp + (self.length - self.speed * self.ramp) / self.speed

    def distance(self, t: float) -> tuple[float, float]:
        """(s m, ds/dt m/s) at time t: speed · min_jerk ramp up, cruise, ramp down."""
        v, r, T = self.speed, self.ramp, self.duration
        t = min(max(t, 0.0), T)

        def ramp_in(u: float) -> tuple[float, float]:
            # ∫ v mj(u/r) du: the min-jerk position's integral, and the speed
            x = u / r
            a = x**4 * (2.5 - 3.0 * x + x * x)  # ∫0^x (10ξ³ − 15ξ⁴ + 6ξ⁵) dξ
            return v * r * a, v * min_jerk(x)[0]

        if t <= r:
            return ramp_in(t)
        if t >= T - r:
            s_back, v_back = ramp_in(T - t)
            return self.length - s_back, v_back
        s_r, _ = ramp_in(r)
        return s_r + v * (t - r), v

    def point(self, s: float) -> tuple[F, float]:
        """(xy position (2,) m, path heading ψ rad) at arc length s."""
        s = min(max(s, 0.0), self.length)
        p0 = np.asarray(self.start, dtype=np.float64)[:2]
        if s <= self.straight_1:
            return p0 + np.array([-s, 0.0]), math.pi
        p1 = p0 + np.array([-self.straight_1, 0.0])
        centre = p1 + np.array([0.0, self.radius])
        arc = 0.5 * math.pi * self.radius
        if s <= self.straight_1 + arc:
            phi = (s - self.straight_1) / self.radius  # turned so far
            # start at the centre's −y side, turning clockwise about it
            p = centre + self.radius * np.array([-math.sin(phi), -math.cos(phi)])
            return p, math.pi - phi
        p2 = centre + np.array([-self.radius, 0.0])
        return p2 + np.array([0.0, s - self.straight_1 - arc]), 0.5 * math.pi

    def _grip(self, t: float) -> tuple[F, float, F, float]:
        s, sd = self.distance(t)
        p, psi = self.point(s)
        return p, psi, sd * np.array([math.cos(psi), math.sin(psi)]), sd

    def at(self, t: float) -> tuple[F, F, float, float]:
        """(grip xy (2,) m, its velocity (2,) m/s, tiller heading rad, its rate rad/s) at t."""
        p, _, v, _ = self._grip(t)
        x = min(max(t, 0.0), self.duration) / self._dt
        i = min(int(x), len(self._heading) - 2)
        a = x - i
        h = self._heading
        heading = (1.0 - a) * h[i] + a * h[i + 1]
        rate = (h[i + 1] - h[i]) / self._dt if 0.0 < t < self.duration else 0.0
        return p, v, heading, rate


def simulate_cart(
    priority: str = "pallet_jack",
    save: str | None = None,
    *,
    k_null: float | None = None,
    hold: float = CART_HOLD,
) -> ScenarioRun:
    """Run scenario (c) under ``priority`` (a preset of :data:`hitl.commands.PRIORITY_PRESETS`:
    ``balanced`` is the plain whole-body controller, ``pallet_jack`` the weighted one) and
    return its summary and 100 Hz series (see :func:`run_cart`)."""
    if priority not in PRIORITY_PRESETS:
        raise ValueError(f"priority must be one of {sorted(PRIORITY_PRESETS)}")
    wall0 = time.perf_counter()
    core = _core("cart", True, k_null)
    w = core.world
    grip = w.site_position("cart_grip")
    R0 = door_hand_rotation(CART_HAND_PITCH)
    seed = w.q.copy()
    seed[3:] = (0.0, -0.7, 0.0, -2.4, 0.0, -0.7 + 2.4 - (math.pi / 2 - CART_HAND_PITCH), 0.785)
    _place_arm(core, grip, R0, [seed])
    core.request_mode(Mode.MANIPULATION, "scenario")
    core.apply(PriorityCommand(np.array(PRIORITY_PRESETS[priority]), priority))
    core.apply(StiffnessCommand(stiffness_matrix(CART_STIFFNESS, CART_ROTATIONAL_STIFFNESS)))
    p0 = core.snapshot().ee_pos.copy()
    core.apply(PoseCommand(p0, rot_to_quat(R0)))
    core.apply(HandCommand(CART_HAND_CLOSURE))
    w.grasp("cart_grip")
    view = _viz(save, w)
    path = CartPath(p0)
    samples = Samples()
    ticks = int(round(core.cfg.rate_hz / COMMAND_RATE_HZ))
    base0 = core.base_pose()
    saturated = 0
    chassis = w.body_geoms("cart")
    base = w.body_geoms("base")
    cart_base = w.watch_contacts(chassis, base)
    n_settle = int(round(CART_SETTLE * COMMAND_RATE_HZ))
    n = n_settle + int(round((path.duration + hold) * COMMAND_RATE_HZ))
    for k in range(n + 1):
        t = (k - n_settle) / COMMAND_RATE_HZ  # from the start of the pull
        xy, vxy, psi, wz = path.at(t)
        target = np.array([xy[0], xy[1], p0[2]])
        R = rot_z(psi - math.pi) @ R0  # the hand turns with the tiller
        core.apply(PoseCommand(target, rot_to_quat(R)))
        core.apply(TwistCommand(np.array([vxy[0], vxy[1], 0.0]), np.array([0.0, 0.0, wz])))
        for _ in range(ticks):
            saturated += core.tick().saturated
        ee = core.model.ee_pos
        rear = w.site_position("cart_rear_axle")
        _, R_cart = w.body_pose("cart")
        extra = {
            "t_pull": t,
            "error": float(np.linalg.norm(ee - target)),
            "error_xy": float(np.linalg.norm(ee[:2] - target[:2])),
            "target_x": target[0],
            "target_y": target[1],
            "heading_target": psi,
            "steer": w.joint_position("cart_steer"),
            "cart_x": rear[0],
            "cart_y": rear[1],
            "cart_heading": math.atan2(R_cart[1, 0], R_cart[0, 0]),
            "cart_lateral_x": R_cart[0, 1],
            "cart_lateral_y": R_cart[1, 1],
            "cart_base_force": cart_base.take()[0],
        }
        samples.add(core, extra)
        if view is not None:
            b = samples.base[-1]
            view.log(
                core.snapshot(),
                {
                    "cart/error/m": extra["error"],
                    "cart/steer/rad": extra["steer"],
                    "base/dx": b[0] - base0[0],
                    "base/dy": b[1] - base0[1],
                    "base/yaw": b[2] - base0[2],
                },
            )
    if view is not None:
        view.close()

    tp = samples.array("t_pull")
    err = samples.array("error")
    pulling = tp >= 0.0
    late = tp >= CART_SETTLED_AFTER
    holding = tp >= path.duration
    bs = np.asarray(samples.base)
    ts = np.asarray(samples.t)
    yaw = bs[:, 2] - base0[2]
    yaw_rate = np.gradient(yaw, ts)
    # the rear axle's velocity across the chassis (Eq. 3.34: zero for wheels that roll)
    cx, cy = samples.array("cart_x"), samples.array("cart_y")
    lateral = np.stack([samples.array("cart_lateral_x"), samples.array("cart_lateral_y")], 1)
    v_rear = np.stack([np.gradient(cx, ts), np.gradient(cy, ts)], axis=1)
    slip = np.abs(np.sum(v_rear * lateral, axis=1))
    heading = np.unwrap(samples.array("cart_heading"))
    summary: dict[str, Any] = {
        "scenario": "cart",
        "priority": priority,
        "eta": list(PRIORITY_PRESETS[priority]),
        "k_null": core.ctrl.cfg.k_null,
        "path_length_m": path.length,
        "path_duration_s": path.duration,
        "error_rms_m": float(np.sqrt(np.mean(err[pulling] ** 2))),
        "error_max_m": float(err[pulling].max()),
        "error_max_after_15s_m": float(err[late].max()),
        "error_rms_after_15s_m": float(np.sqrt(np.mean(err[late] ** 2))),
        "settles_below_3cm_after_15s": bool(err[late].max() < 0.03),
        "base_yaw_final_rad": float(yaw[-1]),
        "base_yaw_max_abs_rad": float(np.abs(yaw).max()),
        "base_yaw_rate_rms_rad_s": float(np.sqrt(np.mean(yaw_rate[pulling] ** 2))),
        "base_yaw_drift_in_hold_rad": float(yaw[-1] - yaw[holding][0]),
        "base_travel_m": float(np.sum(np.linalg.norm(np.diff(bs[:, :2], axis=0), axis=1))),
        "cart_travel_m": float(np.sum(np.hypot(np.diff(cx), np.diff(cy)))),
        "cart_turn_rad": float(heading[-1] - heading[0]),
        "cart_rear_slip_max_m_s": float(slip[pulling].max()),
        "cart_rear_speed_max_m_s": float(np.linalg.norm(v_rear, axis=1).max()),
        "cart_base_contact": bool(cart_base.ever),
        "torque_saturated_fraction": saturated / float(ticks * (n + 1)),
        "sim_time_s": core.time,
        "wall_time_s": time.perf_counter() - wall0,
        "mujoco_warnings": w.warnings(),
    }
    return ScenarioRun(summary, samples)


def run_cart(priority: str = "pallet_jack", save: str | None = None) -> dict:
    """Scenario (c): grip the jack's tiller and pull it 3.17 m along :class:`CartPath` (up to
    0.2 m/s, 90° turn), then hold 5 s, under ``priority`` (``balanced``: plain whole-body;
    ``pallet_jack``: weighted, η_Byaw = √20). Stiffness diag(1500, 1500, 600) N/m, 50 N m/rad.
    Returns the summary: the EE's error against the path (RMS, max, and max after 15 s, m;
    whether it stays below 3 cm after 15 s), base yaw (final, max, RMS rate, drift in the
    hold), base and jack travel, the jack's turn (rad) and its rear axle's sideways speed
    (Eq. 3.34), torque saturation, timings."""
    return simulate_cart(priority, save).summary
