"""Replay: republish a session's operator streams (``cmd/*``) so the robot cannot tell a replay
from a live operator.

**When each input is due** (:func:`schedule`), in seconds of the robot's clock since the
session's start (the first robot stamp in the file):

* a source that ran in lockstep (its ``cmd/ack`` messages are in the file): an input is due at
  the clock time t of the first acknowledgement that source sent after it — exactly the
  robot tick it was published for (acks and inputs of one source arrive in order);
* any other source (real time): its receive time mapped to the robot's clock by a
  least-squares line through the robot's ``state/*`` (receive time, header stamp) pairs; with
  no robot state in the file, its receive time relative to the first message.

**A replay is a new source**: inputs go out through :class:`hitl.bus.Publisher` with the
replay's own source id and sequence numbers (a new source id per ``--loop`` pass, so the
robot's per-source order check accepts each pass), and with fresh stamps on the robot's clock:
the clock time t in lockstep; in real time the latest robot state stamp plus the wall time
since it arrived (or, with no robot state seen, the recorded relative time).

**Lockstep** (:meth:`Replayer.run` with ``lockstep=True``): the robot (``hitl robot --lockstep
--lockstep-sources replay``) owns the clock; for every new ``state/clock`` t the replay
publishes every input due at or before t + ``lookahead`` (50 ms), each stamped with its due
time, then acknowledges t + ``lookahead`` on ``cmd/ack``. The robot applies each input once its
clock reaches the stamp, so it need not wait for the replay each period, and the trajectory is
the one a replay without lookahead gives. No wall time enters, so two replays of one session
give bit-identical robot trajectories.
"""

from __future__ import annotations

import secrets
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hitl import keys
from hitl import messages as m
from hitl.bus import Bus, Publisher
from hitl.clock import WallClock
from hitl.record import schema as sc
from hitl.record.reader import Record, Session

REPLAYED_STREAMS = ("pose", "twist", "stiffness", "base_wrench", "hand", "mode")
"""The operator's streams a replay republishes (``cmd/ack`` is the replay's own)."""
EVENT_STREAMS = ("mode",)
TOL_NS = 1_000
"""Clock comparisons in ns allow 1 µs (stamps go through float seconds on the way)."""


@dataclass(frozen=True, slots=True)
class Input:
    """One input to republish: due ``t_ns`` after the session's start (robot clock)."""

    t_ns: int
    stream: str
    msgtype: str
    data: bytes
    source: str


@dataclass(slots=True)
class Schedule:
    inputs: list[Input]
    duration_ns: int
    """Session length on the robot's clock: from its start to its last stamp or input."""
    origin_ns: int
    """Robot time (ns) of the session's start."""
    timelines: dict[str, str] = field(default_factory=dict)
    """Per recorded source: "ack" (lockstep ticks) or "receive" (receive times)."""

    @property
    def duration_s(self) -> float:
        return self.duration_ns * 1e-9


def _fit_robot_clock(session: Session) -> tuple[float, float] | None:
    """(a, b) with robot_time ≈ a · log_time + b (ns), from the robot's stamped state."""
    pts = [
        (r.log_time, r.publish_time)
        for r in session.records
        if r.kind == "state" and r.stream == "joints"
    ]
    if len(pts) < 2:
        pts = [(r.log_time, r.publish_time) for r in session.records if r.kind == "state"]
    if len(pts) < 2:
        return None
    x = np.array([p[0] for p in pts], dtype=np.float64)
    y = np.array([p[1] for p in pts], dtype=np.float64)
    x0, y0 = x[0], y[0]
    if np.ptp(x) <= 0:
        return None
    a, b = np.polyfit(x - x0, y - y0, 1)
    return float(a), float(y0 + b - a * x0)


def schedule(
    session: Session,
    only: Iterable[str] | None = None,
    timeline: str = "auto",
) -> Schedule:
    """When each recorded operator input is due (see the module docstring).

    only: stream names to keep (default: all of :data:`REPLAYED_STREAMS`). timeline: "auto",
    "ack" (lockstep ticks, fall back to stamps for sources without acks) or "receive".
    """
    if timeline not in ("auto", "ack", "receive"):
        raise ValueError("timeline must be auto, ack or receive")
    streams = set(only) if only is not None else set(REPLAYED_STREAMS)
    unknown = streams - set(REPLAYED_STREAMS)
    if unknown:
        raise ValueError(f"not a replayable stream: {sorted(unknown)}; use {REPLAYED_STREAMS}")
    recs = session.records
    acks: dict[str, list[int]] = {}
    for r in recs:
        if r.kind == "cmd" and r.stream == "ack":
            acks.setdefault(r.source, []).append(r.publish_time)
    fit = _fit_robot_clock(session)
    first_log = recs[0].log_time if recs else 0

    def receive_time(r: Record) -> int:
        if fit is None:
            return r.log_time - first_log
        return int(round(fit[0] * r.log_time + fit[1]))

    # walk the file backwards per source: an input is due at the next ack of its source
    next_ack: dict[str, int | None] = {}
    due: list[tuple[int, int, Record]] = []
    timelines: dict[str, str] = {}
    for idx in range(len(recs) - 1, -1, -1):
        r = recs[idx]
        if r.kind != "cmd":
            continue
        if r.stream == "ack":
            next_ack[r.source] = r.publish_time
            continue
        use_ack = timeline != "receive" and r.source in acks
        if timeline == "auto" and r.source not in acks:
            use_ack = False
        if use_ack:
            timelines[r.source] = "ack"
            t = next_ack.get(r.source)
            if t is None:  # published after the last recorded ack
                t = max(r.publish_time, acks[r.source][-1])
        else:
            timelines[r.source] = "receive"
            t = receive_time(r)
        if r.stream in streams and r.msgtype is not None:
            due.append((t, idx, r))
    robot_stamps = [r.publish_time for r in recs if r.kind == "state"]
    input_times = [t for t, _, _ in due]
    if robot_stamps:
        origin = min(robot_stamps)
    elif input_times:
        origin = min(input_times)
    else:
        origin = 0
    if fit is None and not robot_stamps:
        origin = min(input_times, default=0)
    due.sort(key=lambda x: (x[0], x[1]))
    inputs = [
        Input(max(0, t - origin), r.stream, str(r.msgtype), r.data, r.source) for t, _, r in due
    ]
    end = max([*robot_stamps, *input_times, origin])
    return Schedule(inputs, max(0, end - origin), origin, timelines)


@dataclass(slots=True)
class ReplayStats:
    published: dict[str, int] = field(default_factory=dict)
    passes: int = 0
    sources: list[str] = field(default_factory=list)
    acks: int = 0
    robot_time_end_s: float = 0.0
    wall_s: float = 0.0
    robot_span_s: float = 0.0
    """Lockstep: robot time (s) from the first to the latest new clock tick."""
    clock_wall_s: tuple[float, float] | None = None
    """Lockstep: perf_counter (s) at the first and the latest new clock tick."""
    lateness_s: list[float] = field(default_factory=list)
    """Real time: how late each input went out versus its due wall time (s)."""

    @property
    def lockstep_speed(self) -> float:
        """Robot time per wall time between the first and the last clock tick (0 if unknown)."""
        if self.clock_wall_s is None or self.clock_wall_s[1] <= self.clock_wall_s[0]:
            return 0.0
        return self.robot_span_s / (self.clock_wall_s[1] - self.clock_wall_s[0])

    def as_dict(self) -> dict[str, Any]:
        late = np.asarray(self.lateness_s) if self.lateness_s else np.zeros(1)
        return {
            "published": dict(sorted(self.published.items())),
            "passes": self.passes,
            "sources": self.sources,
            "acks": self.acks,
            "robot_time_end_s": round(self.robot_time_end_s, 6),
            "wall_s": round(self.wall_s, 3),
            "lockstep_speed": round(self.lockstep_speed, 3),
            "lateness_p99_ms": round(float(np.percentile(late, 99)) * 1e3, 4),
        }


@dataclass(slots=True)
class _LockstepState:
    end_ns: int | None
    lock: threading.Lock = field(default_factory=threading.Lock)
    done: threading.Event = field(default_factory=threading.Event)
    start: int | None = None
    session_t0: int | None = None
    last_t: int = -1
    i: int = 0
    finishing: bool = False
    ahead_ns: int = 0


@dataclass(kw_only=True)
class ReplayConfig:
    """speed: real-time replay rate (2 = twice as fast). loop: start over at the end, each pass
    a new source. lockstep: follow the robot's clock. end_s: stop after this much session time
    (s, default: the session's length; with loop, the total over all passes; None with loop
    runs until the robot goes away). wait_robot: s to wait for the robot's liveliness.
    progress: a tqdm bar (None: only on a terminal)."""

    speed: float = 1.0
    loop: bool = False
    lockstep: bool = False
    end_s: float | None = None
    wait_robot: float = 30.0
    progress: bool | None = None
    lookahead: float = 0.05
    """Lockstep: s of session time published ahead of the robot's clock (each input stamped
    with its own due time, which the robot applies it at), and acknowledged; the robot then
    does not wait for the replay each period. 0: publish and acknowledge only up to the
    clock. Below the robot's staleness bound (0.1 s), which refuses stamps further ahead."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.lookahead < 0.1:
            raise ValueError("lookahead must be in [0, 0.1) s")


class Replayer:
    """Publishes a :class:`Schedule` on a bus (the replay's node id is ``bus.node``)."""

    def __init__(self, bus: Bus, plan: Schedule, config: ReplayConfig | None = None) -> None:
        self.bus = bus
        self.plan = plan
        self.cfg = config or ReplayConfig()
        if not self.cfg.speed > 0:
            raise ValueError("speed must be > 0")
        self.stats = ReplayStats()
        self.tag = secrets.token_hex(3)
        self._pubs: dict[str, Publisher] = {}
        self._stop = threading.Event()
        self.robot_alive = threading.Event()
        self.robot_lost = threading.Event()
        self._state_lock = threading.Lock()
        self._last_state: tuple[int, float] | None = None  # (robot stamp ns, perf_counter s)
        self._first_state = threading.Event()
        self._live = 0
        bus.subscribe_liveliness("robot", self._on_robot)
        if self.cfg.lockstep:
            self._ack_pub = bus.publisher("cmd", "ack", block=True)
            self._ack_template = m.encode(m.clock_ack(0.0, bus.node))
        else:
            bus.subscribe_callback(keys.state(bus.robot, "joints"), self._on_state)

    # ----------------------------------------------------------------- bus
    def _on_robot(self, sample: Any) -> None:
        import zenoh

        if sample.kind == zenoh.SampleKind.PUT:
            self.robot_alive.set()
            self.robot_lost.clear()
        else:
            self.robot_lost.set()

    def _on_state(self, sample: Any) -> None:
        """Track the robot's clock from its joint states; the estimate counts as live once
        three states in a row arrive at the pace their stamps say (not in a burst, as at a
        link's start)."""
        t = sc.stamp_ns(sample.payload.to_bytes(), "sensor_msgs/msg/JointState")
        if t is None:
            return
        now = time.perf_counter()
        with self._state_lock:
            prev = self._last_state
            if prev is not None and t > prev[0]:
                dstamp, drecv = (t - prev[0]) * 1e-9, now - prev[1]
                self._live = self._live + 1 if dstamp <= 1.5 * drecv + 0.003 else 0
            self._last_state = (t, now)
        if self._live >= 3:
            self._first_state.set()

    def stop(self) -> None:
        self._stop.set()

    def _new_pass(self) -> None:
        for p in self._pubs.values():
            p.undeclare()
        self._pubs = {}
        self.stats.passes += 1
        self.stats.sources.append(f"{self.bus.node}.{self.tag}.{self.stats.passes}")
        for stream in sorted({i.stream for i in self.plan.inputs}):
            self._publisher(stream)

    def _publisher(self, stream: str) -> Publisher:
        pub = self._pubs.get(stream)
        if pub is None:
            pub = Publisher(
                self.bus.session,
                keys.cmd(self.bus.robot, stream),
                self.stats.sources[-1],
                block=self.cfg.lockstep or stream in EVENT_STREAMS,
            )
            self._pubs[stream] = pub
        return pub

    def _publish(self, inp: Input, stamp_ns: int) -> None:
        pub = self._publisher(inp.stream)
        pub.put_bytes(sc.with_stamp(inp.data, inp.msgtype, max(0, stamp_ns)))
        self.stats.published[inp.stream] = self.stats.published.get(inp.stream, 0) + 1

    def _end_ns(self) -> int | None:
        if self.cfg.end_s is not None:
            return int(round(self.cfg.end_s * 1e9))
        return None if self.cfg.loop else self.plan.duration_ns

    def _bar(self, total_s: float | None) -> Any:
        from tqdm import tqdm

        disable = None if self.cfg.progress is None else not self.cfg.progress
        return tqdm(
            total=round(total_s, 2) if total_s else None,
            unit="s",
            desc="replay",
            disable=disable,
            bar_format="{l_bar}{bar}| {n:.2f}/{total_fmt} s [{elapsed}<{remaining}]",
        )

    # ----------------------------------------------------------------- run
    def run(self) -> ReplayStats:
        """Replay until the session (or ``end_s``) is over, the robot goes away, or stop()."""
        wall0 = time.perf_counter()
        if not self.robot_alive.wait(self.cfg.wait_robot):
            raise TimeoutError(
                f"no robot alive on the bus after {self.cfg.wait_robot:g} s "
                "(is `hitl robot` running? check --connect)"
            )
        try:
            if self.cfg.lockstep:
                self._run_lockstep()
            else:
                self._run_realtime()
        finally:
            for p in self._pubs.values():
                p.undeclare()
            self._pubs = {}
            self.stats.wall_s = time.perf_counter() - wall0
        return self.stats

    def _run_lockstep(self) -> None:
        """The clock callback does the work (no thread hand-off per tick); this thread waits
        for the end and draws the progress bar."""
        end = self._end_ns()
        self._ls = _LockstepState(end_ns=end, ahead_ns=int(round(self.cfg.lookahead * 1e9)))
        bar = self._bar(end * 1e-9 if end is not None else None)
        self._clock_sub = self.bus.subscribe_callback(
            keys.state(self.bus.robot, "clock"), self._on_clock
        )
        try:
            while not self._stop.is_set() and not self._ls.done.is_set():
                if self._ls.done.wait(0.1):
                    break
                if self.robot_lost.is_set():
                    break
                if self._ls.session_t0 is not None:
                    bar.update(round((self._ls.last_t - self._ls.session_t0) * 1e-9 - bar.n, 6))
        finally:
            self._clock_sub.undeclare()
            with self._ls.lock:
                self._ls.done.set()
            if self._ls.session_t0 is not None:
                bar.update(round((self._ls.last_t - self._ls.session_t0) * 1e-9 - bar.n, 6))
            bar.close()

    def _on_clock(self, sample: Any) -> None:
        """One lockstep tick: publish every input due at or before the clock time t, then
        acknowledge t (a re-sent t is only re-acknowledged)."""
        ls = self._ls
        t = sc.stamp_ns(sample.payload.to_bytes(), "rosgraph_msgs/msg/Clock")
        if t is None:
            return
        with ls.lock:
            if ls.done.is_set():
                return
            if t > ls.last_t:
                self._advance(t)
            ack = t + ls.ahead_ns
            self._ack_pub.put_bytes(
                sc.with_stamp(self._ack_template, "hitl_msgs/msg/ClockAck", ack)
            )
            self.stats.acks += 1
            if ls.finishing:
                ls.done.set()

    def _advance(self, t: int) -> None:
        ls = self._ls
        inputs = self.plan.inputs
        n = len(inputs)
        dur = self.plan.duration_ns
        if ls.start is None:
            ls.start = ls.session_t0 = t
            self._new_pass()
        assert ls.session_t0 is not None
        while True:
            # inputs due up to the clock plus the lookahead (not past the end), each stamped
            # with its due time on the robot's clock (never before the clock)
            rel = t - ls.start + ls.ahead_ns
            if ls.end_ns is not None and not self.cfg.loop:
                rel = min(rel, ls.end_ns - (ls.start - ls.session_t0))
            while ls.i < n and inputs[ls.i].t_ns <= rel + TOL_NS:
                inp = inputs[ls.i]
                self._publish(inp, max(t, ls.start + inp.t_ns))
                ls.i += 1
            if self.cfg.loop and ls.i >= n and rel + TOL_NS >= dur and dur > 0:
                ls.start += dur
                ls.i = 0
                self._new_pass()
                continue
            break
        elapsed = t - ls.session_t0
        if ls.end_ns is not None and elapsed + TOL_NS >= ls.end_ns and (self.cfg.loop or ls.i >= n):
            ls.finishing = True
        ls.last_t = t
        st = self.stats
        st.robot_time_end_s = t * 1e-9
        now = time.perf_counter()
        st.clock_wall_s = (now, now) if st.clock_wall_s is None else (st.clock_wall_s[0], now)
        st.robot_span_s = elapsed * 1e-9

    def _robot_time_ns(self, fallback_ns: int) -> int:
        with self._state_lock:
            last = self._last_state
        if last is None:
            return fallback_ns
        return last[0] + int((time.perf_counter() - last[1]) * 1e9)

    def _run_realtime(self) -> None:
        inputs = self.plan.inputs
        n = len(inputs)
        dur = self.plan.duration_ns
        end = self._end_ns()
        speed = self.cfg.speed
        bar = self._bar(end * 1e-9 if end is not None else None)
        # stamps go on the robot's clock: wait for its states to arrive live (a robot that
        # publishes none gets the recorded relative times)
        self._first_state.wait(min(self.cfg.wait_robot, 5.0))
        offset = 0  # session time (ns) at which the current pass started
        self._new_pass()
        clock = WallClock(speed)  # its time is session time (s): wall time x speed
        i = 0
        try:
            while not self._stop.is_set():
                if i >= n:
                    if self.cfg.loop and dur > 0:
                        offset += dur
                        i = 0
                        self._new_pass()
                        continue
                    break
                inp = inputs[i]
                due = offset + inp.t_ns
                if end is not None and due > end + TOL_NS:
                    break
                clock.wait_until(due * 1e-9)
                if self.robot_lost.is_set() or self._stop.is_set():
                    break
                self.stats.lateness_s.append(max(0.0, (clock.now() - due * 1e-9) / speed))
                self._publish(inp, self._robot_time_ns(due))
                i += 1
                now = clock.now()
                if now - bar.n > 0.1:
                    bar.update(round(now - bar.n, 6))
            if end is not None and not self._stop.is_set() and not self.robot_lost.is_set():
                clock.wait_until(end * 1e-9)
        finally:
            self.stats.robot_time_end_s = self._robot_time_ns(0) * 1e-9
            bar.close()
