"""The one validation layer between the bus and the robot.

Every incoming sample goes through :class:`CommandIntake`: it decodes the CDR bytes, checks the
attachment (sequence, source), the frame, finiteness, unit quaternions, symmetric positive
definite stiffness, the operating area and value bounds, staleness and order. A sample that
fails is rejected with a reason and counted; it never reaches the controller, and nothing here
raises.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hitl import messages as m
from hitl.commands import (
    GESTURE_POSES,
    INTENT_VALUES,
    KEYWORD_RE,
    PRIORITY_BOUNDS,
    PRIORITY_PRESETS,
    TARGET_RE,
    BaseWrenchCommand,
    Command,
    GestureCommand,
    HandCommand,
    HandleCommand,
    IntentCommand,
    IntentKind,
    Mode,
    ModeCommand,
    PoseCommand,
    PriorityCommand,
    RejectionCounter,
    StiffnessCommand,
    TwistCommand,
)

QUAT_TOL = 1e-5
"""|‖q‖ − 1| allowed for a unit quaternion."""


class Rejected(Exception):
    """A command failed validation; ``reason`` is a short machine-readable tag."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True, slots=True)
class IntakeLimits:
    """Bounds applied at the bus boundary (world frame, SI units).

    area_min/area_max: the operating area for EE targets (m, world); the base moves, so this is
    the room the robot may work in, not the arm's reach. max_base_force: N (each of x, y);
    max_base_torque: N m; max_twist: m/s and rad/s; max_stiffness_entry: N/m (a sanity bound
    far above the clipping bounds, against absurd inputs); stale_after: s of the robot's clock
    (None: no staleness check; a stamp more than this ahead of the robot's clock is rejected
    too, as ``future``). max_pose_speed (m/s) and max_pose_rotation_speed (rad/s): the speed a
    pose target may imply against the previous accepted one of the same source,
    ‖Δp‖ ≤ v_max · max(Δt, rate_window) (Δt from the stamps; ``rate_window`` s keeps stamps
    that arrive close together from reading as infinite speeds), rejected as ``rate``.
    """

    area_min: tuple[float, float, float] = (-20.0, -20.0, 0.0)
    area_max: tuple[float, float, float] = (20.0, 20.0, 2.0)
    max_base_force: float = 1000.0
    max_base_torque: float = 300.0
    max_twist_linear: float = 2.0
    max_twist_angular: float = 4.0
    max_stiffness_entry: float = 1e6
    stale_after: float | None = None
    max_pose_speed: float = 2.0
    max_pose_rotation_speed: float = 4.0
    rate_window: float = 0.05


def _finite(*arrays: np.ndarray | float) -> None:
    for a in arrays:
        if not np.all(np.isfinite(a)):
            raise Rejected("non_finite", "NaN or Inf in message")


def _frame(msg_frame: str, expected: str) -> None:
    if msg_frame != expected:
        raise Rejected("wrong_frame", f"frame_id {msg_frame!r}, expected {expected!r}")


def check_stiffness(k: np.ndarray) -> np.ndarray:
    """Validate a 6x6 stiffness: finite, symmetric, positive definite. Returns it symmetrized."""
    k = np.asarray(k, dtype=np.float64)
    if k.shape != (6, 6):
        try:
            k = k.reshape(6, 6)
        except ValueError:
            raise Rejected("bad_shape", f"stiffness has {k.size} values, expected 36") from None
    _finite(k)
    scale = max(1.0, float(np.max(np.abs(k))))
    if np.max(np.abs(k - k.T)) > 1e-9 * scale:
        raise Rejected("not_symmetric", "stiffness K != K^T")
    ksym = 0.5 * (k + k.T)
    if np.linalg.eigvalsh(ksym)[0] <= 0.0:
        raise Rejected("not_positive_definite", "stiffness has an eigenvalue <= 0")
    return ksym


def check_quaternion(q: np.ndarray) -> np.ndarray:
    _finite(q)
    n = float(np.linalg.norm(q))
    if abs(n - 1.0) > QUAT_TOL:
        raise Rejected("non_unit_quaternion", f"|q| = {n:.6g}")
    return q


@dataclass(slots=True)
class CommandIntake:
    """Decode and validate ``cmd`` samples; count rejections per reason.

    ``clock`` returns the robot's time (s); stamps are compared with it when ``stale_after``
    is set.
    """

    limits: IntakeLimits = field(default_factory=IntakeLimits)
    clock: Callable[[], float] | None = None
    rejected: RejectionCounter = field(default_factory=RejectionCounter)
    accepted: int = 0
    last_error: str = ""
    last_source: str = ""
    """Source id of the last accepted command (from its attachment)."""
    _last_seq: dict[tuple[str, str], int] = field(default_factory=dict)
    _last_pose: dict[str, PoseCommand] = field(default_factory=dict)

    def accept(self, stream: str, payload: bytes, attachment: bytes | None) -> Command | None:
        """The validated command, or None (rejected and counted). Never raises."""
        try:
            seq, source = m.decode_attachment(attachment)
        except Exception as exc:  # noqa: BLE001 - any malformed attachment is a rejection
            self._reject(Rejected("no_attachment", str(exc)))
            return None
        try:
            parser = _PARSERS.get(stream)
            if parser is None:
                raise Rejected("unknown_stream", stream)
            msgtype, fn = parser
            try:
                msg = m.decode(payload, msgtype)
            except Exception as exc:  # noqa: BLE001
                raise Rejected("decode", f"{msgtype}: {exc}") from None
            command = fn(msg, self.limits)
            self._check_order(stream, source, seq)
            self._check_stale(command)
            if isinstance(command, PoseCommand):
                self._check_pose_rate(source, command)
        except Rejected as r:
            self._reject(r)
            return None
        except Exception as exc:  # noqa: BLE001 - defensive: never crash the robot loop
            self._reject(Rejected("invalid", repr(exc)))
            return None
        self._last_seq[(stream, source)] = seq
        self.last_source = source
        if isinstance(command, PoseCommand):
            self._last_pose[source] = command
        self.accepted += 1
        return command

    def forget_source(self, source: str) -> None:
        """Drop what is remembered of ``source`` (its sequence numbers, its last pose): a node
        that left the bus and comes back (same id, new session) starts again at sequence 1."""
        for key in [k for k in self._last_seq if k[1] == source]:
            del self._last_seq[key]
        self._last_pose.pop(source, None)

    def _check_pose_rate(self, source: str, cmd: PoseCommand) -> None:
        prev = self._last_pose.get(source)
        if prev is None:
            return
        lim = self.limits
        dt = max(cmd.stamp - prev.stamp, lim.rate_window)
        dp = float(np.linalg.norm(cmd.position - prev.position))
        # rotation angle between the two unit quaternions
        dq = min(1.0, abs(float(np.dot(cmd.quaternion, prev.quaternion))))
        dth = 2.0 * float(np.arccos(dq))
        if dp > lim.max_pose_speed * dt or dth > lim.max_pose_rotation_speed * dt:
            raise Rejected(
                "rate", f"pose target moves {dp:.3f} m, {dth:.3f} rad in {dt * 1e3:.0f} ms"
            )

    def _check_order(self, stream: str, source: str, seq: int) -> None:
        last = self._last_seq.get((stream, source))
        if last is not None and seq <= last:
            raise Rejected("out_of_order", f"{stream} from {source}: seq {seq} <= {last}")

    def _check_stale(self, command: Command) -> None:
        if self.limits.stale_after is None or self.clock is None:
            return
        age = self.clock() - command.stamp
        if age > self.limits.stale_after:
            raise Rejected("stale", f"{age * 1e3:.0f} ms old")
        if -age > self.limits.stale_after:
            raise Rejected("future", f"stamped {-age * 1e3:.0f} ms ahead of the robot's clock")

    def _reject(self, r: Rejected) -> None:
        self.rejected.add(r.reason)
        self.last_error = str(r)


# ------------------------------------------------------------------ per-type parsers
def _pose(msg: Any, lim: IntakeLimits) -> PoseCommand:
    _frame(msg.header.frame_id, "world")
    p = m.vec3(msg.pose.position)
    q = m.quat_xyzw(msg.pose.orientation)
    _finite(p, q)
    check_quaternion(q)
    if np.any(p < np.asarray(lim.area_min)) or np.any(p > np.asarray(lim.area_max)):
        raise Rejected("out_of_area", f"target {np.round(p, 3).tolist()} outside operating area")
    return PoseCommand(p, q, m.time_to_stamp(msg.header.stamp))


def _twist(msg: Any, lim: IntakeLimits) -> TwistCommand:
    _frame(msg.header.frame_id, "world")
    lin, ang = m.vec3(msg.twist.linear), m.vec3(msg.twist.angular)
    _finite(lin, ang)
    if np.linalg.norm(lin) > lim.max_twist_linear or np.linalg.norm(ang) > lim.max_twist_angular:
        raise Rejected("out_of_bounds", "twist beyond limits")
    return TwistCommand(lin, ang, m.time_to_stamp(msg.header.stamp))


def _stiffness(msg: Any, lim: IntakeLimits) -> StiffnessCommand:
    _frame(msg.header.frame_id, "world")
    k = np.asarray(msg.stiffness, dtype=np.float64)
    k = check_stiffness(k)
    if np.max(np.abs(k)) > lim.max_stiffness_entry:
        raise Rejected("out_of_bounds", "stiffness entry beyond sanity bound")
    return StiffnessCommand(k, m.time_to_stamp(msg.header.stamp))


def _base_wrench(msg: Any, lim: IntakeLimits) -> BaseWrenchCommand:
    _frame(msg.header.frame_id, "base")
    f, tq = m.vec3(msg.wrench.force), m.vec3(msg.wrench.torque)
    _finite(f, tq)
    if np.max(np.abs(f[:2])) > lim.max_base_force or abs(tq[2]) > lim.max_base_torque:
        raise Rejected("out_of_bounds", "base wrench beyond limits")
    return BaseWrenchCommand(f[:2].copy(), float(tq[2]), m.time_to_stamp(msg.header.stamp))


def _hand(msg: Any, lim: IntakeLimits) -> HandCommand:
    c = float(msg.closure)
    _finite(c)
    if not 0.0 <= c <= 1.0:
        raise Rejected("out_of_bounds", f"hand closure {c} outside [0, 1]")
    return HandCommand(c, m.time_to_stamp(msg.header.stamp))


def _mode(msg: Any, lim: IntakeLimits) -> ModeCommand:
    try:
        mode = Mode(msg.mode)
    except ValueError:
        raise Rejected("unknown_mode", repr(msg.mode)) from None
    return ModeCommand(mode, msg.reason, m.time_to_stamp(msg.header.stamp))


def check_intent(cmd: IntentCommand) -> IntentCommand:
    """Validate an intent's fields (the bus intake and the AR bridge share this): a known kind
    (``unknown_intent``), a value that kind allows and a well-formed target (``bad_value``), a
    finite confidence in [0, 1] and a finite ray with a unit direction (``non_finite``,
    ``out_of_bounds``)."""
    try:
        kind = IntentKind(cmd.kind)
    except ValueError:
        raise Rejected("unknown_intent", repr(cmd.kind)) from None
    allowed = INTENT_VALUES[kind]
    if (allowed is None and not KEYWORD_RE.match(cmd.value)) or (
        allowed is not None and cmd.value not in allowed
    ):
        raise Rejected("bad_value", f"{kind.value} value {cmd.value!r}")
    if cmd.target and not TARGET_RE.match(cmd.target):
        raise Rejected("bad_value", f"target {cmd.target!r}")
    _finite(cmd.confidence)
    if not 0.0 <= cmd.confidence <= 1.0:
        raise Rejected("out_of_bounds", f"confidence {cmd.confidence} outside [0, 1]")
    if (cmd.origin is None) != (cmd.direction is None):
        raise Rejected("bad_value", "a ray needs both origin and direction")
    if cmd.origin is not None and cmd.direction is not None:
        _finite(cmd.origin, cmd.direction)
        n = float(np.linalg.norm(cmd.direction))
        if abs(n - 1.0) > 1e-6:
            raise Rejected("out_of_bounds", f"gaze direction |d| = {n:.6g}, expected 1")
    return cmd if cmd.kind is kind else replace(cmd, kind=kind)


def _intent(msg: Any, lim: IntakeLimits) -> IntentCommand:
    _frame(msg.header.frame_id, "world")
    ray = bool(msg.has_ray)
    return check_intent(
        IntentCommand(
            kind=msg.kind,
            value=msg.value,
            target=msg.target,
            confidence=float(msg.confidence),
            origin=m.vec3(msg.origin) if ray else None,
            direction=m.vec3(msg.direction) if ray else None,
            device=msg.device,
            device_seq=int(msg.device_seq),
            stamp=m.time_to_stamp(msg.header.stamp),
        )
    )


def _gesture(msg: Any, lim: IntakeLimits) -> GestureCommand:
    if msg.pose not in GESTURE_POSES:
        raise Rejected("unknown_gesture", repr(msg.pose))
    c = float(msg.confidence)
    _finite(c)
    if not 0.0 <= c <= 1.0:
        raise Rejected("out_of_bounds", f"gesture confidence {c} outside [0, 1]")
    return GestureCommand(str(msg.pose), c, m.time_to_stamp(msg.header.stamp))


def _handle(msg: Any, lim: IntakeLimits) -> HandleCommand:
    return HandleCommand(bool(msg.clamped), m.time_to_stamp(msg.header.stamp))


def _priority(msg: Any, lim: IntakeLimits) -> PriorityCommand:
    eta = np.array([msg.eta_base_x, msg.eta_base_y, msg.eta_base_yaw, msg.eta_arm], float)
    _finite(eta)
    name = str(msg.preset)
    if name:
        if name not in PRIORITY_PRESETS:
            raise Rejected("unknown_preset", f"{name!r} (one of {', '.join(PRIORITY_PRESETS)})")
        return PriorityCommand(
            np.array(PRIORITY_PRESETS[name]), name, m.time_to_stamp(msg.header.stamp)
        )
    lo, hi = PRIORITY_BOUNDS
    if np.any(eta < lo) or np.any(eta > hi):
        raise Rejected("out_of_bounds", f"priority weights {eta.tolist()} outside [{lo}, {hi}]")
    return PriorityCommand(eta, "custom", m.time_to_stamp(msg.header.stamp))


_PARSERS: dict[str, tuple[str, Callable[[Any, IntakeLimits], Command]]] = {
    "pose": ("geometry_msgs/msg/PoseStamped", _pose),
    "twist": ("geometry_msgs/msg/TwistStamped", _twist),
    "stiffness": ("hitl_msgs/msg/Stiffness", _stiffness),
    "base_wrench": ("geometry_msgs/msg/WrenchStamped", _base_wrench),
    "hand": ("hitl_msgs/msg/HandCommand", _hand),
    "mode": ("hitl_msgs/msg/Mode", _mode),
    "intent": ("hitl_msgs/msg/Intent", _intent),
    "gesture": ("hitl_msgs/msg/Gesture", _gesture),
    "handle": ("hitl_msgs/msg/HandleClamp", _handle),
    "priority": ("hitl_msgs/msg/Priority", _priority),
}


def warm_codecs() -> None:
    """Encode and decode one message of every command type (and the clock and its ack) once.

    rosbags generates a type's CDR (de)serializer on its first use, which takes tens of ms per
    type: a process that did it inside its loop would send its first commands that much after
    their stamp, and the robot would reject them as stale. Call this before the loop."""
    samples: tuple[Command, ...] = (
        PoseCommand(np.array([0.5, 0.0, 0.5]), np.array([0.0, 0.0, 0.0, 1.0])),
        TwistCommand(np.zeros(3), np.zeros(3)),
        StiffnessCommand(100.0 * np.eye(6)),
        BaseWrenchCommand(np.zeros(2)),
        HandCommand(0.0),
        ModeCommand(Mode.IDLE),
        IntentCommand(IntentKind.HEARTBEAT),
        GestureCommand("rest"),
        HandleCommand(False),
        PriorityCommand(np.ones(4), "balanced"),
    )
    intake = CommandIntake()
    for cmd in samples:
        stream, msg = encode_command(cmd)
        intake.accept(stream, m.encode(msg), m.encode_attachment(1, "warm"))
    m.decode(m.encode(m.clock_ack(0.0, "warm")), "hitl_msgs/msg/ClockAck")
    m.decode(m.encode(m.clock(0.0)), "rosgraph_msgs/msg/Clock")
    pose = m.pose_stamped(0.0, "world", np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    m.decode(m.encode(pose), "geometry_msgs/msg/PoseStamped")


def encode_command(command: Command) -> tuple[str, Any]:
    """(stream, message object) for a command — the operator side's inverse of ``accept``."""
    if isinstance(command, PoseCommand):
        return "pose", m.pose_stamped(command.stamp, "world", command.position, command.quaternion)
    if isinstance(command, TwistCommand):
        return "twist", m.twist_stamped(command.stamp, "world", command.linear, command.angular)
    if isinstance(command, StiffnessCommand):
        return "stiffness", m.stiffness(command.stamp, "world", command.stiffness)
    if isinstance(command, BaseWrenchCommand):
        f = np.array([command.force[0], command.force[1], 0.0])
        return "base_wrench", m.wrench_stamped(
            command.stamp, "base", f, np.array([0.0, 0.0, command.torque_z])
        )
    if isinstance(command, HandCommand):
        return "hand", m.hand(command.stamp, command.closure)
    if isinstance(command, ModeCommand):
        return "mode", m.mode(command.stamp, command.mode.value, command.reason)
    if isinstance(command, IntentCommand):
        return "intent", m.intent(
            command.stamp,
            str(command.kind),
            command.value,
            command.target,
            command.confidence,
            command.origin,
            command.direction,
            command.device,
            command.device_seq,
        )
    if isinstance(command, GestureCommand):
        return "gesture", m.gesture(command.stamp, command.pose, command.confidence)
    if isinstance(command, HandleCommand):
        return "handle", m.handle_clamp(command.stamp, command.clamped)
    if isinstance(command, PriorityCommand):
        name = command.preset if command.preset in PRIORITY_PRESETS else ""
        return "priority", m.priority(command.stamp, name, command.weights)
    raise TypeError(f"not a command: {command!r}")
