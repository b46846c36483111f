"""The robot side's safety supervisor: command watchdog, operator liveliness, re-engagement.

:class:`SafetySupervisor` sits between validation (:class:`hitl.validation.CommandIntake`) and
the robot core. Every validated command goes through :meth:`SafetySupervisor.take`, and
:meth:`SafetySupervisor.step` runs once per control tick, before the core's tick. Everything is
timed on the robot's clock (``core.time``: simulation time, which the real-time loop keeps on
the wall clock and the lockstep loop on the acknowledged clock), never the wall clock.

Watchdog (issue 6, §1)
    A setpoint stream (``pose``, ``twist``, ``stiffness``, ``base_wrench``) is *armed* once a
    command on it is accepted. When an armed stream's last command is older than its timeout
    (default: the core's ``command_timeout``, 100 ms, MoveIt Servo's
    ``incoming_command_timeout``), the robot goes to ``hold``: the base command ramps to zero
    at the acceleration limit (so the base stops within timeout + v/a_max), the arm holds its
    measured pose, fixed in the base frame, with a compliant stiffness, and the mode event is
    published. ``hand`` is not watched: the hand keeps its last closure.

Liveliness
    The node forwards the liveliness of ``hitl/<robot>/alive/*`` (:meth:`on_liveliness`). When
    a node that has sent setpoints since the robot last engaged loses its token (process
    killed, session closed, lease expired), the robot goes to ``hold`` as well
    (``no_operator``). Nodes that only watch (a recorder, a viewer) or only sent a mode event do
    not. A lost node's sequence numbers are forgotten, so a restarted operator with the same id
    is not rejected as out of order.

Re-engagement
    Leaving hold needs fresh commands. Either an explicit mode request (a validated, not stale,
    in-order mode event) re-engages at once into the requested mode, or, for a hold the
    watchdog or the liveliness caused (``auto_resume``), the robot returns to the mode it was in
    once every stream that was armed has delivered ``resume_after`` fresh commands (accepted
    after the hold began, the last one within its timeout) from nodes whose session is alive
    (what a closed session still had in flight does not count). A hold
    the operator requested (a ``hold`` mode event) is left only by a mode request. Either way
    the core re-seats the equilibrium on the measured state and the stiffness ramps from the
    hold's value (first-order filter, 50 ms); the latest fresh setpoints are then applied, and
    the equilibrium moves toward the pose target at the mode's EE speed limit. Nothing jumps.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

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

WATCHED_STREAMS: tuple[str, ...] = ("pose", "twist", "stiffness", "base_wrench")
"""Setpoint streams the watchdog watches (``hand`` is not: the hand keeps its closure)."""

STATE_CODES: dict[str, int] = {"ok": 0, "hold": 1, "no_operator": 2, "requested": 3}
"""Watchdog states and the numbers Rerun plots for them."""

_STREAM_OF: dict[type, str] = {
    PoseCommand: "pose",
    TwistCommand: "twist",
    StiffnessCommand: "stiffness",
    BaseWrenchCommand: "base_wrench",
    HandCommand: "hand",
    ModeCommand: "mode",
    PriorityCommand: "priority",
}


@dataclass(kw_only=True)
class SafetyConfig:
    """Watchdog and re-engagement settings (s of the robot's clock).

    timeouts: per-stream timeout overrides (s); a watched stream not listed uses the core's
    ``command_timeout``. watched: the streams the watchdog arms on. watch_liveliness: hold
    when a commanding node's liveliness is lost. auto_resume: leave a watchdog/liveliness hold
    by itself once fresh commands flow again (else only a mode request re-engages).
    resume_after: fresh commands needed on every previously armed stream to auto-resume.
    """

    timeouts: dict[str, float] = field(default_factory=dict)
    watched: tuple[str, ...] = WATCHED_STREAMS
    watch_liveliness: bool = True
    auto_resume: bool = True
    resume_after: int = 3

    def __post_init__(self) -> None:
        if any(not (t > 0 and math.isfinite(t)) for t in self.timeouts.values()):
            raise ValueError("stream timeouts must be finite and > 0")
        if self.resume_after < 1:
            raise ValueError("resume_after must be >= 1")


@dataclass(slots=True)
class SafetyStatus:
    """What the supervisor reports (published in ``state/status``; robot clock, s)."""

    state: str = "ok"
    reason: str = ""
    hold_since: float = -1.0
    hold_base_speed: float = -1.0
    """m/s: the base command's linear speed when the current hold began (-1: not holding);
    the hold ramps it to 0 at a_max, so the base stops hold_base_speed / a_max after it."""
    last_command_time: float = -1.0
    trips: int = 0
    resumes: int = 0
    lost: tuple[str, ...] = ()


class SafetySupervisor:
    """Watchdog + liveliness + re-engagement around a :class:`~robot_side.core.RobotCore`.

    ``intake``: the node's :class:`~hitl.validation.CommandIntake` (to forget a lost node's
    sequence numbers); ``robot_node``: this process's own liveliness id (ignored).
    """

    def __init__(
        self,
        core: Any,
        config: SafetyConfig | None = None,
        intake: Any | None = None,
        robot_node: str = "robot",
    ) -> None:
        self.core = core
        self.cfg = config or SafetyConfig()
        self.intake = intake
        self.robot_node = robot_node
        default = float(core.cfg.command_timeout)
        self.timeout: dict[str, float] = {
            s: float(self.cfg.timeouts.get(s, default)) for s in self.cfg.watched
        }
        self.status = SafetyStatus()
        self._last: dict[str, float] = {}
        self._armed: set[str] = set()
        self._deadline = math.inf
        self._deadline_stream = ""
        self._sources: set[str] = set()
        self._required: set[str] = set()
        self._prior_mode: Mode = Mode.IDLE
        self._fresh: dict[str, int] = {}
        self._fresh_sources: set[str] = set()
        self._buffer: dict[str, Command] = {}
        self._lost: set[str] = set()
        self._events: deque[tuple[str, bool]] = deque()
        self._lock = threading.Lock()

    # ------------------------------------------------------------------ input
    @property
    def holding(self) -> bool:
        return self.status.state != "ok"

    def on_liveliness(self, node: str, alive: bool) -> None:
        """A liveliness token appeared (``alive``) or went away; thread-safe (Zenoh thread)."""
        if node == self.robot_node:
            return
        with self._lock:
            self._events.append((node, alive))

    def take(self, command: Command, source: str) -> bool:
        """One validated command from ``source``; applies it to the core unless holding.
        Returns whether it reached the core."""
        core = self.core
        now = core.time
        if isinstance(command, ModeCommand):
            return self._take_mode(command, now, source)
        stream = _STREAM_OF.get(type(command), "")
        watched = stream in self.timeout
        if watched:
            self.status.last_command_time = now
        if not self.holding:
            if watched:
                self._arm(stream, now)
                self._sources.add(source)
            core.apply(command)
            return True
        # holding: count fresh commands toward re-engagement, keep the latest of each stream
        if stream in ("hand", "priority"):
            # the hand keeps following (it moves nothing else); a priority is a setting that
            # takes effect in the whole-body modes, kept through the hold
            core.apply(command)
            return True
        if source in self._lost:
            return False  # from a session that is gone (in flight when it closed)
        self._buffer[stream] = command
        if watched:
            self._last[stream] = now
            self._fresh[stream] = self._fresh.get(stream, 0) + 1
            self._fresh_sources.add(source)
        return False

    def _take_mode(self, command: ModeCommand, now: float, source: str) -> bool:
        core = self.core
        if command.mode is Mode.HOLD:
            if core.mode is not Mode.HOLD:
                self._enter_hold(now, "requested", f"operator: {command.reason}".strip(": "))
            else:
                self.status.state = "requested"
                self.status.reason = "operator"
            return True
        if not self.holding:
            core.apply(command)
            return True
        # an explicit request (from a live session) re-engages into the requested mode
        if source in self._lost:
            return False
        if core.request_mode(command.mode, command.reason or "operator"):
            self._engaged(now, explicit=True)
            return True
        return False

    # ------------------------------------------------------------------- tick
    def step(self) -> None:
        """Once per control tick, before the core's tick: liveliness, watchdog, resume."""
        core = self.core
        now = core.time
        if self._events:
            self._process_events(now)
        if self.holding:
            if core.mode is not Mode.HOLD:  # someone else switched the core out of hold
                self._engaged(now, explicit=True)
            elif self._can_resume(now):
                if core.request_mode(self._prior_mode, "resume: fresh commands"):
                    self._engaged(now, explicit=False)
            return
        if core.mode is Mode.HOLD:  # hold requested through the core directly
            self._enter_hold(now, "requested", "core")
        elif now > self._deadline:
            self._enter_hold(now, "hold", f"timeout:{self._deadline_stream}")

    def _arm(self, stream: str, now: float) -> None:
        self._last[stream] = now
        self._armed.add(stream)
        deadline = now + self.timeout[stream]
        if stream == self._deadline_stream or deadline < self._deadline:
            self._update_deadline()

    def _update_deadline(self) -> None:
        best, which = math.inf, ""
        for s in self._armed:
            d = self._last[s] + self.timeout[s]
            if d < best:
                best, which = d, s
        self._deadline, self._deadline_stream = best, which

    def _process_events(self, now: float) -> None:
        with self._lock:
            events = list(self._events)
            self._events.clear()
        for node, alive in events:
            if alive:
                self._lost.discard(node)
                continue
            self._lost.add(node)
            if self.intake is not None:
                self.intake.forget_source(node)
            if node in self._fresh_sources:  # fresh commands count from live sessions only
                self._fresh.clear()
                self._fresh_sources.clear()
                self._buffer.clear()
            if (
                self.cfg.watch_liveliness
                and not self.holding
                and node in self._sources
                and self._armed
            ):
                self._enter_hold(now, "no_operator", f"operator_lost:{node}")
        self.status.lost = tuple(sorted(self._lost))

    def _enter_hold(self, now: float, state: str, reason: str) -> None:
        core = self.core
        if core.mode is not Mode.HOLD:
            self._prior_mode = core.mode
        self._required = set(self._armed) if state != "requested" else set()
        self._armed.clear()
        self._sources.clear()
        self._deadline, self._deadline_stream = math.inf, ""
        self._fresh.clear()
        self._fresh_sources.clear()
        self._buffer.clear()
        core.request_mode(Mode.HOLD, reason)
        st = self.status
        st.state, st.reason, st.hold_since = state, reason, now
        v = core.v_base_out
        st.hold_base_speed = math.hypot(float(v[0]), float(v[1]))
        st.trips += 1

    def _can_resume(self, now: float) -> bool:
        if not self.cfg.auto_resume or self.status.state == "requested" or not self._required:
            return False
        n = self.cfg.resume_after
        for s in self._required:
            if self._fresh.get(s, 0) < n or now - self._last[s] > self.timeout[s]:
                return False
        return not (self._fresh_sources & self._lost)

    def _engaged(self, now: float, *, explicit: bool) -> None:
        """Out of hold: apply the latest fresh setpoints, re-arm on them."""
        core = self.core
        st = self.status
        st.state, st.hold_since, st.hold_base_speed = "ok", -1.0, -1.0
        st.reason = "" if explicit else st.reason
        st.resumes += 1
        buffered = self._buffer
        self._buffer = {}
        for stream in ("stiffness", "pose", "twist", "base_wrench"):
            cmd = buffered.get(stream)
            if cmd is None:
                continue
            core.apply(cmd)
            if stream in self.timeout:
                self._arm(stream, self._last.get(stream, now))
        self._sources = set(self._fresh_sources)
        self._fresh.clear()
        self._fresh_sources.clear()
        self._required.clear()

    # ----------------------------------------------------------------- report
    @property
    def state_code(self) -> int:
        return STATE_CODES.get(self.status.state, -1)

    def command_age(self) -> float:
        """s since the last accepted setpoint on a watched stream (inf if none)."""
        t = self.status.last_command_time
        return self.core.time - t if t >= 0 else math.inf
