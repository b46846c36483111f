"""``hitl robot``: the robot process. RobotCore at 1 kHz behind the bus.

Intake: latest-only subscribers (a ring of one) for setpoint streams, FIFO subscribers for
event streams (mode, lockstep acks), every sample through :class:`hitl.validation.CommandIntake`.
Output: the robot state at 100 Hz (robot clock) on ``hitl/<robot>/state/*``, status with the
loop rate, overruns and rejections, and (optionally) Rerun feedback.

Time: real time on the wall clock by default (``realtime_factor`` scales it); in lockstep the
robot owns a simulation clock, publishes it on ``state/clock`` every input period, and steps
past time t only once every expected source has acknowledged t on ``cmd/ack``. A lockstep
source whose liveliness is lost, or that does not answer within ``ack_timeout``, is no longer
waited for (the robot goes on, in hold, on simulation time) until it acknowledges again.

Safety (:mod:`robot_side.safety`): every validated command goes through the
:class:`~robot_side.safety.SafetySupervisor`, which runs the command watchdog on the robot's
clock and follows the liveliness of ``hitl/<robot>/alive/*``. Commands older than the core's
``command_timeout`` are rejected as ``stale`` at the intake.

Timing: each real-time tick's lateness and duration are kept in :class:`TickTiming`
(preallocated histograms, no allocation per tick); the status stream reports the loop rate,
overruns, deadline misses, the longest tick since the last status, rejections by reason and
the watchdog's state. The cyclic garbage collector is frozen after start-up and disabled in the
loop (``gc_disable``); a young-generation collection runs once per ``gc_every`` s right after a
state publication (where the tick has slack).
"""

from __future__ import annotations

import dataclasses
import gc
import heapq
import math
import os
import threading
import time
import warnings
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hitl import cdr_fixed
from hitl import messages as m
from hitl.bus import Bus
from hitl.clock import RateLoop, SimClock, WallClock
from hitl.commands import Mode, ModeCommand
from hitl.validation import CommandIntake, IntakeLimits
from robot_side.core import RobotConfig, RobotCore, RobotSnapshot, rot_to_quat, rot_z
from robot_side.model import JOINT_NAMES
from robot_side.safety import SafetyConfig, SafetySupervisor

SETPOINT_STREAMS = ("pose", "twist", "stiffness", "base_wrench", "hand")
EVENT_STREAMS = ("mode", "priority")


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
    """Intake bounds; ``stale_after`` None means: the core's ``command_timeout``."""
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    gc_freeze: bool = True
    """gc.freeze() after start-up: the start-up objects are never scanned again."""
    gc_disable: bool = True
    """No automatic collection in the loop; a young-generation one every ``gc_every`` s."""
    gc_every: float = 1.0
    spin: float = 2e-4
    """s of wall time the real-time loop busy-waits before each deadline (the rest sleeps)."""
    lockstep_spin: float = 0.005
    """s the lockstep loop busy-polls for the acks of a period before it polls every 0.2 ms."""
    rt_priority: int | None = None
    """SCHED_FIFO priority (1..99) for the loop thread in real time (None: the normal
    scheduler). Needs root or CAP_SYS_NICE; without them the loop runs normally and
    ``rt_priority_error`` says why. The loop sleeps between ticks, so it never starves the
    machine."""
    flush_per_tick: int = 2
    """State messages built, encoded and sent per real-time tick (a snapshot every 10 ticks
    gives 11 messages: the work spreads over the ticks)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.spin) and self.spin >= 0.0):
            raise ValueError(f"spin must be a finite number of seconds >= 0, got {self.spin}")
        if self.rt_priority is not None and not 1 <= self.rt_priority <= 99:
            raise ValueError(f"rt_priority must be in 1..99, got {self.rt_priority}")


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
        limits = self.cfg.limits
        if limits.stale_after is None:
            limits = dataclasses.replace(limits, stale_after=core.cfg.command_timeout)
        self.intake = CommandIntake(limits=limits, clock=lambda: self.core.time)
        self.safety = SafetySupervisor(core, self.cfg.safety, self.intake, robot_node=bus.node)
        self.timing = TickTiming(1.0 / core.cfg.rate_hz)
        # real time: setpoints latest-only. Lockstep: every sample in order (a source may publish
        # ahead of the clock; each input waits in _pending until the clock reaches its stamp)
        subscribe = bus.subscribe_events if self.cfg.lockstep else bus.subscribe_latest
        self._setpoint_subs = {s: subscribe("cmd", s) for s in SETPOINT_STREAMS}
        self._pending: list[tuple[float, int, int, Any, str]] = []
        self._pending_n = 0
        self._event_subs = {s: bus.subscribe_events("cmd", s) for s in EVENT_STREAMS}
        # lockstep is lossless: state publishers block instead of dropping under congestion,
        # so two lockstep runs publish (and record) the same samples
        self._pubs = {
            name: bus.publisher("state", name, block=self.cfg.lockstep)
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
        self._enc = {
            "ee_pose": cdr_fixed.pose_stamped("world"),
            "ee_target": cdr_fixed.pose_stamped("world"),
            "base_pose": cdr_fixed.pose_stamped("world"),
            "base_twist": cdr_fixed.twist_stamped("base"),
            "ee_twist": cdr_fixed.twist_stamped("world"),
            "wrench": cdr_fixed.wrench_stamped("world"),
            "stiffness": cdr_fixed.stiffness("world"),
            "joints": cdr_fixed.joint_state(list(JOINT_NAMES)),
        }
        self._mode_pub = bus.publisher("state", "mode", block=True)
        self._clock_pub = bus.publisher("state", "clock", block=True)
        self._acks: dict[str, float] = {}
        self._ack_lock = threading.Lock()  # _acks, _unresponsive (loop and Zenoh threads)
        self._unresponsive: set[str] = set()  # lockstep sources not waited for (lost, timed out)
        # lockstep acks: a FIFO the loop thread polls itself while it waits (see
        # _publish_clock_until_acked), so the loop never sleeps through a period
        self._ack_sub = bus.subscribe_events("cmd", "ack") if self.cfg.lockstep else None
        bus.subscribe_liveliness(None, self._on_liveliness)
        self._stop = threading.Event()
        self.received = 0
        self.state_published = 0
        self.ack_timeouts = 0
        self.loop: RateLoop | None = None
        self._mode_seen = len(core.mode_events)
        self._outbox: deque[tuple[Any, Callable[[], bytes]]] = deque()
        self._rate_window: list[float] = []
        self.rt_priority_error = ""
        """Why the requested real-time priority could not be set ("" if it was, or none asked)."""
        self.loop_rate_hz = 0.0

    # --------------------------------------------------------------- intake
    def _take_acks(self) -> None:
        """Every pending ``cmd/ack`` into ``_acks`` (the newest time per source)."""
        sub = self._ack_sub
        while sub is not None and (sample := sub.try_recv()) is not None:
            try:
                msg = m.decode(sample.payload.to_bytes(), "hitl_msgs/msg/ClockAck")
            except Exception:  # noqa: BLE001
                self.intake.rejected.add("decode")
                continue
            with self._ack_lock:
                self._acks[msg.source] = max(
                    self._acks.get(msg.source, -1.0), m.time_to_stamp(msg.header.stamp)
                )
                self._unresponsive.discard(msg.source)

    def _on_liveliness(self, sample: Any) -> None:
        """Liveliness of ``hitl/<robot>/alive/<node>`` (Zenoh thread)."""
        import zenoh

        try:
            node = str(sample.key_expr).rsplit("/", 1)[-1]
            alive = sample.kind == zenoh.SampleKind.PUT
        except Exception:  # noqa: BLE001 - a malformed sample is ignored
            return
        self.safety.on_liveliness(node, alive)
        if not alive:
            with self._ack_lock:
                self._unresponsive.add(node)

    def drain(self) -> int:
        """Take every pending command through validation into the core. Returns how many.

        Lockstep: every command is validated on arrival and applied once the clock reaches its
        stamp, in the order (stamp, stream, arrival): the same order whatever the timing of
        the arrivals, so a source may publish ahead of the clock (``hitl replay`` does)."""
        if self.cfg.lockstep:
            return self._drain_lockstep()
        n = 0
        for stream, sub in self._event_subs.items():
            while (s := sub.try_recv()) is not None:
                n += self._take(stream, s)
        for stream, sub in self._setpoint_subs.items():
            s = sub.try_recv()
            if s is not None:
                n += self._take(stream, s)
        return n

    def _drain_lockstep(self) -> int:
        pending = self._pending
        rank = 0
        for subs in (self._event_subs, self._setpoint_subs):
            for stream, sub in subs.items():
                while (sample := sub.try_recv()) is not None:
                    cmd = self._accept(stream, sample)
                    if cmd is not None:
                        self._pending_n += 1
                        heapq.heappush(
                            pending,
                            (cmd.stamp, rank, self._pending_n, cmd, self.intake.last_source),
                        )
                rank += 1
        n = 0
        due = self.core.time + 1e-6
        while pending and pending[0][0] <= due:
            _, _, _, cmd, source = heapq.heappop(pending)
            self.safety.take(cmd, source)
            n += 1
        return n

    def _accept(self, stream: str, sample: Any) -> Any:
        att = sample.attachment
        cmd = self.intake.accept(
            stream, sample.payload.to_bytes(), att.to_bytes() if att is not None else None
        )
        self.received += 1
        return cmd

    def _take(self, stream: str, sample: Any) -> int:
        cmd = self._accept(stream, sample)
        if cmd is None:
            return 0
        self.safety.take(cmd, self.intake.last_source)
        return 1

    # --------------------------------------------------------------- output
    def publish_state(self) -> RobotSnapshot:
        """Take a snapshot and publish all of it now."""
        s = self.stage_state()
        self.flush(len(self._outbox))
        return s

    def stage_state(self) -> RobotSnapshot:
        """Take a snapshot; its messages are queued and go out with :meth:`flush` over the
        next ticks (the real-time loop sends ``flush_per_tick`` a tick, EE pose first, so no
        tick carries all the encoding). Mode events go out at once."""
        self.flush(len(self._outbox))  # whatever is left of the last snapshot first
        s = self.core.snapshot()
        while self._mode_seen < len(self.core.mode_events):
            te, mode, reason = self.core.mode_events[self._mode_seen]
            self._mode_pub.put(m.mode(te, mode.value, reason))
            self._mode_seen += 1
        self._outbox.extend(self._messages(s))
        self.state_published += 1
        if self.feedback is not None and self.state_published % self.cfg.feedback_every == 0:
            self.feedback.log(s, self.extra())
        return s

    def _messages(self, s: RobotSnapshot) -> tuple[tuple[Any, Callable[[], bytes]], ...]:
        """(publisher, CDR encoder) of every state stream for snapshot ``s``, EE pose first; an
        encoder makes the bytes when they are sent (the work spreads over ticks). The fixed-
        layout streams go through :mod:`hitl.cdr_fixed` (byte-identical to rosbags, ~10×
        faster), the status (variable strings) through rosbags."""
        t = s.t
        p = self._pubs
        e = self._enc
        buf = np.empty(30)

        def pose(enc: Any, pos: np.ndarray, rot: np.ndarray) -> bytes:
            buf[:3] = pos
            buf[3:7] = rot_to_quat(rot)
            return enc.encode(t, buf[:7])

        def six(enc: Any, a: np.ndarray, b: np.ndarray) -> bytes:
            buf[:3] = a
            buf[3:6] = b
            return enc.encode(t, buf[:6])

        def base_pose() -> bytes:
            buf[:3] = (s.base_pose[0], s.base_pose[1], 0.0)
            buf[3:7] = rot_to_quat(rot_z(s.base_pose[2]))
            return e["base_pose"].encode(t, buf[:7])

        def base_twist() -> bytes:
            v = s.base_velocity_cmd
            buf[:6] = (v[0], v[1], 0.0, 0.0, 0.0, v[2])
            return e["base_twist"].encode(t, buf[:6])

        def joints() -> bytes:
            buf[:10], buf[10:20], buf[20:30] = s.q, s.v, s.tau
            return e["joints"].encode(t, buf)

        return (
            (p["ee_pose"], lambda: pose(e["ee_pose"], s.ee_pos, s.ee_rot)),
            (p["joints"], joints),
            (p["base_pose"], base_pose),
            (p["base_twist"], base_twist),
            (p["ee_target"], lambda: pose(e["ee_target"], s.ee_target_pos, s.ee_target_rot)),
            (p["ee_twist"], lambda: six(e["ee_twist"], s.ee_twist[:3], s.ee_twist[3:])),
            (p["wrench"], lambda: six(e["wrench"], s.wrench[:3], s.wrench[3:])),
            (p["stiffness_commanded"], lambda: e["stiffness"].encode(t, s.k_commanded.ravel())),
            (p["stiffness_rendered"], lambda: e["stiffness"].encode(t, s.k_rendered.ravel())),
            (p["status"], lambda: m.encode(self._status(t))),
        )

    def flush(self, n: int) -> None:
        """Encode and send up to ``n`` queued state messages."""
        out = self._outbox
        for _ in range(min(n, len(out))):
            pub, encode = out.popleft()
            pub.put_bytes(encode())

    def extra(self) -> dict[str, float]:
        """Status scalars for Rerun (``plots/status/<name>``)."""
        lim = self.core.limits
        out = {
            "rejected": float(self.intake.rejected.total),
            "overruns": float(self.loop.stats.overruns if self.loop else 0),
            "loop_rate_hz": float(self.loop_rate_hz),
            "watchdog": float(self.safety.state_code),
            "command_age_ms": min(1e3 * self.safety.command_age(), 1e4),
            "tick_max_us": 1e6 * self.timing.window_max,
            "deadline_misses": float(self.timing.misses),
            "ee_speed": float(lim.ee_speed),
            "ee_speed_limit": float(lim.ee_speed_limit),
            "condition_number": min(float(lim.condition_number), 1e3),
            "singularity_scale": float(lim.singularity_scale),
            "joint_limits_active": float(lim.joint_limits_active),
        }
        for reason, n in self.intake.rejected.counts.items():
            out[f"rejected_{reason}"] = float(n)
        return out

    def _status(self, t: float) -> Any:
        rej = self.intake.rejected.counts
        stats = self.loop.stats if self.loop is not None else None
        st = self.safety.status
        lim = self.core.limits
        timing = self.timing
        msg = m.T.RobotStatus(
            header=m.header(t, ""),
            mode=self.core.mode.value,
            sim_time=float(t),
            loop_rate_hz=float(self.loop_rate_hz),
            ticks=int(self.core.tick_count),
            overruns=int(stats.overruns if stats else 0),
            watchdog=st.state,
            reject_reasons=list(rej.keys()),
            reject_counts=np.array(list(rej.values()), dtype=np.uint64),
            stiffness_clipped=int(self.core.ctrl.clipped_count),
            accepted=int(self.intake.accepted),
            watchdog_reason=st.reason,
            hold_since=float(st.hold_since),
            hold_base_speed=float(st.hold_base_speed),
            last_command_time=float(st.last_command_time),
            watchdog_trips=int(st.trips),
            watchdog_resumes=int(st.resumes),
            nodes_lost=list(st.lost),
            deadline_misses=int(timing.misses),
            tick_max=float(timing.window_max),
            lateness_max=float(timing.window_late_max),
            ee_speed=float(lim.ee_speed) if math.isfinite(lim.ee_speed) else -1.0,
            ee_speed_limit=float(lim.ee_speed_limit),
            condition_number=float(min(lim.condition_number, 1e12)),
            singularity_scale=float(lim.singularity_scale),
            joint_limits_active=int(lim.joint_limits_active),
            base_limited=int(lim.base_limited),
            controller_rejected=int(self.core.ctrl.rejected_inputs),
            last_rejection=self.intake.last_error,
        )
        timing.new_window()
        return msg

    # ----------------------------------------------------------------- run
    def stop(self) -> None:
        self._stop.set()

    def run(
        self, duration: float | None = None, on_state: Callable[[RobotSnapshot], None] | None = None
    ) -> None:
        """Run until ``duration`` (s of robot time) has passed or :meth:`stop` is called."""
        core = self.core
        ticks_per_state = max(1, int(round(core.cfg.rate_hz / self.cfg.state_rate_hz)))
        end_tick = (
            None if duration is None else core.tick_count + int(round(duration * core.cfg.rate_hz))
        )
        warm_up()
        for _, encode in self._messages(self.core.snapshot()):  # the encoders' first use
            encode()
        self.timing.new_window()
        if self.cfg.gc_freeze:
            gc.collect()
            gc.freeze()
        if self.cfg.rt_priority is not None and not self.cfg.lockstep:
            self.rt_priority_error = set_fifo_priority(self.cfg.rt_priority)
            if self.rt_priority_error:
                warnings.warn(
                    f"{self.rt_priority_error}; the loop runs under the normal scheduler",
                    RuntimeWarning,
                    stacklevel=2,
                )
        gc_was_enabled = gc.isenabled()
        if self.cfg.gc_disable:
            gc.disable()
        try:
            if self.cfg.lockstep:
                self._run_lockstep(end_tick, ticks_per_state, on_state)
            else:
                self._run_realtime(end_tick, ticks_per_state, on_state)
        finally:
            if gc_was_enabled:
                gc.enable()

    def _run_realtime(
        self,
        end_tick: int | None,
        ticks_per_state: int,
        on_state: Callable[[RobotSnapshot], None] | None,
    ) -> None:
        core = self.core
        factor = self.cfg.realtime_factor
        clock = WallClock(factor, spin=self.cfg.spin)
        self.loop = loop = RateLoop(core.cfg.rate_hz, clock)
        timing = self.timing
        safety = self.safety
        gc_ticks = max(1, int(round(self.cfg.gc_every * core.cfg.rate_hz / factor)))
        gc_manual = self.cfg.gc_disable
        per_tick = self.cfg.flush_per_tick
        perf = time.perf_counter
        rate_t0, rate_n0 = perf(), core.tick_count
        while not self._stop.is_set() and (end_tick is None or core.tick_count < end_tick):
            deadline = loop.wait()
            start = clock.now()
            self.drain()
            safety.step()
            core.tick()
            if self._outbox:
                self.flush(per_tick)
            if core.tick_count % ticks_per_state == 0:
                now = perf()
                if now - rate_t0 >= 1.0:  # the rate over the last second of wall time
                    self.loop_rate_hz = (core.tick_count - rate_n0) / (now - rate_t0)
                    rate_t0, rate_n0 = now, core.tick_count
                s = self.stage_state()
                if on_state is not None:
                    on_state(s)
                if gc_manual and core.tick_count % gc_ticks < ticks_per_state:
                    gc.collect(0)
            timing.add((start - deadline) / factor, (clock.now() - start) / factor)
        timing.skipped = loop.stats.skipped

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
        gc_ticks = max(1, int(round(self.cfg.gc_every * core.cfg.rate_hz)))
        gc_manual = self.cfg.gc_disable
        while not self._stop.is_set() and (end_tick is None or core.tick_count < end_tick):
            t = core.time
            if not self._publish_clock_until_acked(t):
                break
            self.drain()
            for _ in range(ticks_per_period):
                self.safety.step()
                core.tick()
                clock.t = core.time
                if core.tick_count % ticks_per_state == 0:
                    s = self.publish_state()
                    if on_state is not None:
                        on_state(s)
                    if gc_manual and core.tick_count % gc_ticks < ticks_per_state:
                        gc.collect(0)
                if end_tick is not None and core.tick_count >= end_tick:
                    break
        self.loop_rate_hz = core.cfg.rate_hz

    def _publish_clock_until_acked(self, t: float) -> bool:
        """Publish clock t and wait for every expected source's ack of t; the clock is re-sent
        every 50 ms of waiting (a source that joins late sees it). A source whose liveliness
        was lost, or that has not answered within ``ack_timeout``, is not waited for until it
        acknowledges again. False only on stop.

        The wait polls the ack FIFO: busily for the first ``lockstep_spin`` s (an ack normally
        comes within a millisecond, and a thread that sleeps comes back to a cold CPU: the
        next ten ticks then run up to twice as slow on a virtual machine), then every 0.2 ms.
        The poll is a Rust call that does not need a Python callback, so spinning does not
        hold back the ack."""
        eps = 1e-9
        sources = self.cfg.lockstep_sources

        def acked() -> bool:
            return self._stop.is_set() or all(
                self._acks.get(src, -1.0) >= t - eps or src in self._unresponsive for src in sources
            )

        now = time.monotonic
        start = now()
        deadline = start + self.cfg.ack_timeout
        spin_until = start + self.cfg.lockstep_spin
        while True:
            self._clock_pub.put(m.clock(t))
            resend = now() + 0.05
            while True:
                self._take_acks()
                if acked():
                    return not self._stop.is_set()
                tn = now()
                if tn > deadline:
                    self.ack_timeouts += 1
                    with self._ack_lock:
                        for src in sources:
                            if self._acks.get(src, -1.0) < t - eps:
                                self._unresponsive.add(src)
                    return not self._stop.is_set()
                if tn > resend:
                    break
                if tn > spin_until:
                    time.sleep(2e-4)


def set_fifo_priority(priority: int) -> str:
    """Put the calling thread under SCHED_FIFO at ``priority``; "" on success, else why not
    (the thread keeps its scheduler)."""
    if not 1 <= priority <= 99:
        return f"SCHED_FIFO priority must be in 1..99, got {priority}"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError, AttributeError) as exc:
        return f"SCHED_FIFO {priority} not set: {exc}"
    return ""


def warm_up() -> None:
    """Do once, before the loop, what is slow the first time in a process: load every compiled
    kernel of the tick (about 0.5 s for the first numba call) on a throwaway robot, and build
    the CDR decoders of every command stream (rosbags generates them on first use, tens of ms
    each), so that no tick of the loop pays for it."""
    from hitl.commands import Mode as _Mode
    from hitl.validation import warm_codecs

    core = RobotCore(RobotConfig(scene="empty"))
    for mode in (_Mode.IDLE, _Mode.MANIPULATION, _Mode.HOLD):
        core.request_mode(mode)
        core.run(0.02)  # > damping_every and check_every ticks: every code path
    warm_codecs()


class TickTiming:
    """Per-tick lateness and duration (s of wall time) in preallocated histograms.

    A tick *misses its deadline* when it ends after the next tick's deadline
    (lateness + duration > period); periods the loop skipped (see
    :class:`hitl.clock.RateLoop`) are counted in ``skipped``. ``window_max`` and
    ``window_late_max`` are the maxima since :meth:`new_window` (one status period).
    """

    BIN = 1e-6  # s
    NBINS = 100_000  # up to 100 ms; longer ticks land in the last bin

    def __init__(self, period: float) -> None:
        self.period = period
        self.duration_hist = np.zeros(self.NBINS, dtype=np.int64)
        self.lateness_hist = np.zeros(self.NBINS, dtype=np.int64)
        self.ticks = 0
        self.misses = 0
        self.skipped = 0
        self.max = 0.0
        self.late_max = 0.0
        self.window_max = 0.0
        self.window_late_max = 0.0

    def add(self, lateness: float, duration: float) -> None:
        self.ticks += 1
        if lateness + duration > self.period:
            self.misses += 1
        nb = self.NBINS - 1
        self.duration_hist[min(int(duration * 1e6), nb)] += 1
        self.lateness_hist[min(int(max(lateness, 0.0) * 1e6), nb)] += 1
        if duration > self.window_max:
            self.window_max = duration
            if duration > self.max:
                self.max = duration
        if lateness > self.window_late_max:
            self.window_late_max = lateness
            if lateness > self.late_max:
                self.late_max = lateness

    def new_window(self) -> None:
        self.window_max = 0.0
        self.window_late_max = 0.0

    @staticmethod
    def _quantile(hist: np.ndarray, q: float) -> float:
        n = int(hist.sum())
        if n == 0:
            return 0.0
        i = int(np.searchsorted(np.cumsum(hist), q * n))
        return (i + 1) * TickTiming.BIN  # upper edge of the bin

    def summary(self) -> dict[str, float]:
        """Ticks, deadline misses (%), skipped periods, tick duration p50/p99/max and lateness
        p99/max (µs)."""
        expected = self.ticks + self.skipped
        return {
            "ticks": self.ticks,
            "skipped_periods": self.skipped,
            "deadline_misses": self.misses,
            "deadline_miss_pct": 100.0 * (self.misses + self.skipped) / max(1, expected),
            "tick_p50_us": 1e6 * self._quantile(self.duration_hist, 0.5),
            "tick_p99_us": 1e6 * self._quantile(self.duration_hist, 0.99),
            "tick_max_us": 1e6 * self.max,
            "lateness_p99_us": 1e6 * self._quantile(self.lateness_hist, 0.99),
            "lateness_max_us": 1e6 * self.late_max,
        }


def mode_command(mode: Mode, reason: str = "") -> ModeCommand:
    return ModeCommand(mode, reason)
