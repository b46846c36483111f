"""``hitl robot``: the robot process. RobotCore at 1 kHz behind the bus.

Intake: latest-only subscribers (a ring of one) for setpoint streams, FIFO subscribers for
event streams (mode, lockstep acks), every sample through :class:`hitl.validation.CommandIntake`.
Output: the robot state at 100 Hz (robot clock) on ``hitl/<robot>/state/*``, status with the
loop rate, overruns and rejections, and (optionally) Rerun feedback.

Time: real time on the wall clock by default (``realtime_factor`` scales it); in lockstep the
robot owns a simulation clock, publishes it on ``state/clock`` every input period, and steps
past time t only once every expected source has acknowledged t on ``cmd/ack``.
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hitl import messages as m
from hitl.bus import Bus
from hitl.clock import RateLoop, SimClock, WallClock
from hitl.commands import Mode, ModeCommand
from hitl.validation import CommandIntake, IntakeLimits
from robot_side.core import RobotCore, RobotSnapshot, rot_to_quat
from robot_side.model import JOINT_NAMES

SETPOINT_STREAMS = ("pose", "twist", "stiffness", "base_wrench", "hand")
EVENT_STREAMS = ("mode",)


@dataclass(kw_only=True)
class NodeConfig:
    """state_rate_hz: robot state publication rate (robot clock). lockstep_sources: node ids
    whose acks the robot waits for in lockstep. lockstep_period: s of sim time between clock
    ticks (the inputs' period)."""

    state_rate_hz: float = 100.0
    realtime_factor: float = 1.0
    lockstep: bool = False
    lockstep_sources: tuple[str, ...] = ("operator",)
    lockstep_period: float = 0.01
    ack_timeout: float = 10.0
    feedback_every: int = 3  # log every 3rd state to Rerun (about 33 Hz)
    limits: IntakeLimits = field(default_factory=IntakeLimits)


class RobotNode:
    """Wires a RobotCore to the bus."""

    def __init__(
        self,
        core: RobotCore,
        bus: Bus,
        config: NodeConfig | None = None,
        feedback: Any | None = None,
    ) -> None:
        self.core = core
        self.bus = bus
        self.cfg = config or NodeConfig()
        self.feedback = feedback
        self.intake = CommandIntake(limits=self.cfg.limits, clock=lambda: self.core.time)
        self._setpoint_subs = {s: bus.subscribe_latest("cmd", s) for s in SETPOINT_STREAMS}
        self._event_subs = {s: bus.subscribe_events("cmd", s) for s in EVENT_STREAMS}
        self._pubs = {
            name: bus.publisher("state", name)
            for name in (
                "joints",
                "base_pose",
                "base_twist",
                "ee_pose",
                "ee_target",
                "ee_twist",
                "wrench",
                "stiffness_commanded",
                "stiffness_rendered",
                "status",
            )
        }
        self._mode_pub = bus.publisher("state", "mode", block=True)
        self._clock_pub = bus.publisher("state", "clock", block=True)
        self._acks: dict[str, float] = {}
        self._ack_cv = threading.Condition()
        if self.cfg.lockstep:
            bus.subscribe_callback(f"hitl/{bus.robot}/cmd/ack", self._on_ack)
        self._stop = threading.Event()
        self.received = 0
        self.state_published = 0
        self.ack_timeouts = 0
        self.loop: RateLoop | None = None
        self._mode_seen = len(core.mode_events)
        self._rate_window: list[float] = []
        self.loop_rate_hz = 0.0

    # --------------------------------------------------------------- intake
    def _on_ack(self, sample: Any) -> None:
        try:
            msg = m.decode(sample.payload.to_bytes(), "hitl_msgs/msg/ClockAck")
        except Exception:  # noqa: BLE001
            self.intake.rejected.add("decode")
            return
        with self._ack_cv:
            self._acks[msg.source] = max(
                self._acks.get(msg.source, -1.0), m.time_to_stamp(msg.header.stamp)
            )
            self._ack_cv.notify_all()

    def drain(self) -> int:
        """Take every pending command through validation into the core. Returns how many."""
        n = 0
        for stream, sub in self._event_subs.items():
            while (s := sub.try_recv()) is not None:
                n += self._take(stream, s)
        for stream, sub in self._setpoint_subs.items():
            s = sub.try_recv()
            if s is not None:
                n += self._take(stream, s)
        return n

    def _take(self, stream: str, sample: Any) -> int:
        att = sample.attachment
        cmd = self.intake.accept(
            stream, sample.payload.to_bytes(), att.to_bytes() if att is not None else None
        )
        self.received += 1
        if cmd is None:
            return 0
        self.core.apply(cmd)
        return 1

    # --------------------------------------------------------------- output
    def publish_state(self) -> RobotSnapshot:
        s = self.core.snapshot()
        t = s.t
        p = self._pubs
        p["joints"].put(m.joint_state(t, list(JOINT_NAMES), s.q, s.v, s.tau))
        bq = rot_to_quat(_rz(s.base_pose[2]))
        p["base_pose"].put(
            m.pose_stamped(t, "world", np.array([s.base_pose[0], s.base_pose[1], 0.0]), bq)
        )
        p["base_twist"].put(
            m.twist_stamped(
                t,
                "base",
                np.array([*s.base_velocity_cmd[:2], 0.0]),
                np.array([0.0, 0.0, s.base_velocity_cmd[2]]),
            )
        )
        p["ee_pose"].put(m.pose_stamped(t, "world", s.ee_pos, rot_to_quat(s.ee_rot)))
        p["ee_target"].put(
            m.pose_stamped(t, "world", s.ee_target_pos, rot_to_quat(s.ee_target_rot))
        )
        p["ee_twist"].put(m.twist_stamped(t, "world", s.ee_twist[:3], s.ee_twist[3:]))
        p["wrench"].put(m.wrench_stamped(t, "world", s.wrench[:3], s.wrench[3:]))
        p["stiffness_commanded"].put(m.stiffness(t, "world", s.k_commanded))
        p["stiffness_rendered"].put(m.stiffness(t, "world", s.k_rendered))
        p["status"].put(self._status(t))
        while self._mode_seen < len(self.core.mode_events):
            te, mode, reason = self.core.mode_events[self._mode_seen]
            self._mode_pub.put(m.mode(te, mode.value, reason))
            self._mode_seen += 1
        self.state_published += 1
        if self.feedback is not None and self.state_published % self.cfg.feedback_every == 0:
            self.feedback.log(
                s,
                {
                    "rejected": float(self.intake.rejected.total),
                    "overruns": float(self.loop.stats.overruns if self.loop else 0),
                },
            )
        return s

    def _status(self, t: float) -> Any:
        rej = self.intake.rejected.counts
        stats = self.loop.stats if self.loop is not None else None
        return m.T.RobotStatus(
            header=m.header(t, ""),
            mode=self.core.mode.value,
            sim_time=float(t),
            loop_rate_hz=float(self.loop_rate_hz),
            ticks=int(self.core.tick_count),
            overruns=int(stats.overruns if stats else 0),
            watchdog="ok",
            reject_reasons=list(rej.keys()),
            reject_counts=np.array(list(rej.values()), dtype=np.uint64),
            stiffness_clipped=int(self.core.ctrl.clipped_count),
            accepted=int(self.intake.accepted),
        )

    # ----------------------------------------------------------------- run
    def stop(self) -> None:
        self._stop.set()
        with self._ack_cv:
            self._ack_cv.notify_all()

    def run(
        self, duration: float | None = None, on_state: Callable[[RobotSnapshot], None] | None = None
    ) -> None:
        """Run until ``duration`` (s of robot time) has passed or :meth:`stop` is called."""
        core = self.core
        ticks_per_state = max(1, int(round(core.cfg.rate_hz / self.cfg.state_rate_hz)))
        end_tick = (
            None if duration is None else core.tick_count + int(round(duration * core.cfg.rate_hz))
        )
        gc.collect()
        gc.freeze()
        if self.cfg.lockstep:
            self._run_lockstep(end_tick, ticks_per_state, on_state)
            return
        clock = WallClock(self.cfg.realtime_factor)
        self.loop = RateLoop(core.cfg.rate_hz, clock)
        import time as _time

        wall0 = _time.perf_counter()
        tick0 = core.tick_count
        while not self._stop.is_set() and (end_tick is None or core.tick_count < end_tick):
            self.loop.wait()
            self.drain()
            core.tick()
            if core.tick_count % ticks_per_state == 0:
                now = _time.perf_counter()
                if now > wall0:
                    self.loop_rate_hz = (core.tick_count - tick0) / (now - wall0)
                s = self.publish_state()
                if on_state is not None:
                    on_state(s)

    def _run_lockstep(
        self,
        end_tick: int | None,
        ticks_per_state: int,
        on_state: Callable[[RobotSnapshot], None] | None,
    ) -> None:
        core = self.core
        clock = SimClock(core.time)
        self.loop = RateLoop(core.cfg.rate_hz, clock)
        ticks_per_period = max(1, int(round(self.cfg.lockstep_period * core.cfg.rate_hz)))
        while not self._stop.is_set() and (end_tick is None or core.tick_count < end_tick):
            t = core.time
            if not self._publish_clock_until_acked(t):
                break
            self.drain()
            for _ in range(ticks_per_period):
                core.tick()
                clock.t = core.time
                if core.tick_count % ticks_per_state == 0:
                    s = self.publish_state()
                    if on_state is not None:
                        on_state(s)
                if end_tick is not None and core.tick_count >= end_tick:
                    break
        self.loop_rate_hz = core.cfg.rate_hz

    def _publish_clock_until_acked(self, t: float) -> bool:
        """Publish clock t and wait for every expected source's ack of t; the clock is re-sent
        every 50 ms of waiting (a source that joins late sees it). False on timeout/stop."""
        import time as _time

        eps = 1e-9

        def acked() -> bool:
            return self._stop.is_set() or all(
                self._acks.get(src, -1.0) >= t - eps for src in self.cfg.lockstep_sources
            )

        deadline = _time.monotonic() + self.cfg.ack_timeout
        while True:
            self._clock_pub.put(m.clock(t))
            with self._ack_cv:
                if self._ack_cv.wait_for(acked, timeout=0.05):
                    return not self._stop.is_set()
            if _time.monotonic() > deadline:
                self.ack_timeouts += 1
                return False


def _rz(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def mode_command(mode: Mode, reason: str = "") -> ModeCommand:
    return ModeCommand(mode, reason)
