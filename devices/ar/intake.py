"""The bridge's intake: datagrams from the headset (any transport) → validated user intents.

Every datagram goes through :meth:`DatagramIntake.feed` with its receive time ``now`` on the
source's clock (s). It is parsed (:func:`devices.ar.protocol.parse`), then checked against its
sender's session: its sequence number must be higher than the last accepted one
(``out_of_order``) and it must not be stale. The headset's clock is not the bridge's, so the
age of a message is its one-way delay above the smallest delay seen from that session in the
last ``clock_window`` s: with o = now − t, age = o − min(o) (the minimum is the best estimate of
the clock offset plus the fastest transit), and a message older than ``stale_after`` is
``stale``. A voice keyword below ``min_confidence`` is ``low_confidence``; a gaze or gesture on a
target id the bridge does not know is ``unknown_target``; a ``register`` message when the config
does not allow it is ``registration_refused``. Rejections are counted per reason; nothing here
raises.

What comes out, as :class:`hitl.commands.IntentCommand` (stamped ``now``, frames in the robot's
world W after the registration):

* ``voice`` for every accepted keyword; ``gesture`` for every tap or hold, on the target named
  in it or else on the target gazed at then;
* ``gaze`` when the gazed target changes (a ray that hits a target names it, see
  :meth:`devices.ar.frames.TargetSet.resolve`; a target id in the message wins), with the ray;
* ``presence`` ``present`` at the first valid datagram and ``lost`` when no valid datagram has
  come for ``silent_after`` s (:meth:`check`); ``heartbeat`` at most every ``heartbeat_every`` s
  while valid datagrams come, so that the task machine can time out a silent headset by itself.

The head pose is kept (``head_world``), not forwarded.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from devices.ar import protocol as p
from devices.ar.frames import Frames, Registration
from hitl.commands import IntentCommand, IntentKind, RejectionCounter

ACKED = frozenset({"voice", "gesture", "register"})
"""Message types the bridge acknowledges when accepted (rejections with a readable ``seq`` are
acknowledged whatever their type)."""


@dataclass(frozen=True, kw_only=True)
class IntakeConfig:
    """stale_after: s of extra one-way delay before a message is stale (0 < · ≤ 10).
    min_confidence: voice keywords below it are rejected ([0, 1]). silent_after: s without a
    valid datagram before the headset counts as silent (0.05 ≤ · ≤ 60). heartbeat_every: s
    between relayed heartbeats (> 0). clock_window: s over which the smallest delay is taken
    (≥ 1). allow_registration: accept ``register`` messages. max_sessions: sessions remembered
    (≥ 1; the least recently heard is forgotten)."""

    stale_after: float = 0.5
    min_confidence: float = 0.5
    silent_after: float = 1.0
    heartbeat_every: float = 0.5
    clock_window: float = 10.0
    allow_registration: bool = False
    max_sessions: int = 16

    def __post_init__(self) -> None:
        checks = (
            (0.0 < self.stale_after <= 10.0, "stale_after in (0, 10] s"),
            (0.0 <= self.min_confidence <= 1.0, "min_confidence in [0, 1]"),
            (0.05 <= self.silent_after <= 60.0, "silent_after in [0.05, 60] s"),
            (0.0 < self.heartbeat_every <= 60.0, "heartbeat_every in (0, 60] s"),
            (1.0 <= self.clock_window <= 3600.0, "clock_window in [1, 3600] s"),
            (self.max_sessions >= 1, "max_sessions >= 1"),
        )
        for ok, what in checks:
            if not ok:
                raise ValueError(f"AR intake: {what}")


@dataclass(slots=True)
class _Session:
    last_seq: int = -1
    last_seen: float = -math.inf
    # (receive time, offset) with increasing offsets: the sliding-window minimum
    offsets: deque[tuple[float, float]] = field(default_factory=deque)

    def age(self, now: float, t: float, window: float) -> float:
        off = now - t
        while self.offsets and self.offsets[0][0] < now - window:
            self.offsets.popleft()
        lowest = self.offsets[0][1] if self.offsets else off
        return max(0.0, off - min(lowest, off))

    def push(self, now: float, t: float) -> None:
        off = now - t
        while self.offsets and self.offsets[-1][1] >= off:
            self.offsets.pop()
        self.offsets.append((now, off))


@dataclass(frozen=True, slots=True)
class Fed:
    """What one datagram produced: the intents, the ack to send back to its sender (or None),
    the parsed message when accepted, the rejection reason when not."""

    intents: tuple[IntentCommand, ...] = ()
    ack: p.Ack | None = None
    message: p.Message | None = None
    reason: str | None = None


class DatagramIntake:
    """Datagrams in, intents out (module docstring). Not thread-safe: one caller at a time."""

    def __init__(self, config: IntakeConfig | None = None, frames: Frames | None = None) -> None:
        self.cfg = config or IntakeConfig()
        self.frames = frames or Frames()
        self.rejected = RejectionCounter()
        self.accepted: dict[str, int] = {}
        self.last_error = ""
        self.present = False
        self.head_world: tuple[np.ndarray, np.ndarray] | None = None
        """The last head pose in W: (position m, quaternion x, y, z, w)."""
        self.gaze_target: str | None = None
        self.gaze_ray_world: tuple[np.ndarray, np.ndarray] | None = None
        self._sessions: dict[str, _Session] = {}
        self._last_valid = -math.inf
        self._last_heartbeat = -math.inf

    # ------------------------------------------------------------------ feed
    def feed(self, data: bytes | str, now: float, peer: str = "") -> Fed:
        """Parse and check one datagram received at ``now`` (s); never raises."""
        try:
            msg = p.parse(data, to="robot")
        except p.ProtocolError as exc:
            return self._reject(exc.reason, str(exc), exc.seq)
        try:
            return self._accept(msg, now)
        except p.ProtocolError as exc:
            return self._reject(exc.reason, str(exc), msg.seq)
        except Exception as exc:  # noqa: BLE001 - defensive: a bug must not stop the bridge
            return self._reject("invalid", repr(exc)[:120], msg.seq)

    def _accept(self, msg: p.Message, now: float) -> Fed:
        s = self._session(msg.session)
        if msg.seq <= s.last_seq:
            raise p.ProtocolError("out_of_order", f"seq {msg.seq} <= {s.last_seq}")
        age = s.age(now, msg.t, self.cfg.clock_window)
        if age > self.cfg.stale_after:
            raise p.ProtocolError("stale", f"{age * 1e3:.0f} ms older than the fastest")
        intents = self._intents(msg, now)  # may reject (confidence, target, registration)
        s.last_seq = msg.seq
        s.last_seen = now
        s.push(now, msg.t)
        self.accepted[msg.type] = self.accepted.get(msg.type, 0) + 1
        out: list[IntentCommand] = []
        if not self.present:
            self.present = True
            out.append(self._presence("present", msg, now))
        self._last_valid = now
        if now - self._last_heartbeat >= self.cfg.heartbeat_every:
            self._last_heartbeat = now
            out.append(self._make(IntentKind.HEARTBEAT, msg, now))
        out.extend(intents)
        ack = p.Ack(msg.seq, True) if msg.type in ACKED else None
        return Fed(tuple(out), ack, msg)

    def _intents(self, msg: p.Message, now: float) -> list[IntentCommand]:
        b = msg.body
        reg = self.frames.registration
        if isinstance(b, p.Voice):
            if b.confidence < self.cfg.min_confidence:
                raise p.ProtocolError(
                    "low_confidence",
                    f"{b.keyword!r} at {b.confidence:.2f} < {self.cfg.min_confidence:.2f}",
                )
            return [self._make(IntentKind.VOICE, msg, now, b.keyword, confidence=b.confidence)]
        if isinstance(b, p.Gesture):
            on = self._known(b.target) if b.target else self.gaze_target
            return [self._make(IntentKind.GESTURE, msg, now, b.gesture, on or "")]
        if isinstance(b, p.Gaze):
            ray = None
            if b.origin is not None and b.direction is not None:
                o, d = reg.point_to_world(b.origin), reg.dir_to_world(b.direction)
                ray = (o, d / np.linalg.norm(d))
            if b.target is not None:
                target: str | None = self._known(b.target)
            elif ray is not None:
                target = self.frames.targets.resolve(*ray)
            else:  # unreachable: the parser requires a ray or a target
                target = None
            self.gaze_ray_world = ray
            if target == self.gaze_target:
                return []
            self.gaze_target = target
            return [self._make(IntentKind.GAZE, msg, now, "", target or "", ray=ray)]
        if isinstance(b, p.Head):
            self.head_world = reg.pose_to_world(b.position, b.orientation)
            return []
        if isinstance(b, p.Register):
            if not self.cfg.allow_registration:
                raise p.ProtocolError(
                    "registration_refused", "this bridge has a fixed registration"
                )
            self.frames.registration = Registration.from_pose(b.position, b.orientation)
            return []
        return []  # heartbeat

    def _known(self, target: str) -> str:
        if target not in self.frames.targets:
            raise p.ProtocolError("unknown_target", f"{target!r} is not a known target")
        return target

    def _make(
        self,
        kind: IntentKind,
        msg: p.Message,
        now: float,
        value: str = "",
        target: str = "",
        *,
        confidence: float = 1.0,
        ray: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> IntentCommand:
        return IntentCommand(
            kind=kind,
            value=value,
            target=target,
            confidence=confidence,
            origin=None if ray is None else ray[0],
            direction=None if ray is None else ray[1],
            device=msg.session,
            device_seq=msg.seq,
            stamp=now,
        )

    def _presence(self, value: str, msg: p.Message | None, now: float) -> IntentCommand:
        return IntentCommand(
            kind=IntentKind.PRESENCE,
            value=value,
            device="" if msg is None else msg.session,
            device_seq=0 if msg is None else msg.seq,
            stamp=now,
        )

    def _session(self, sid: str) -> _Session:
        s = self._sessions.get(sid)
        if s is None:
            if len(self._sessions) >= self.cfg.max_sessions:
                oldest = min(self._sessions, key=lambda k: self._sessions[k].last_seen)
                del self._sessions[oldest]
            s = self._sessions[sid] = _Session()
        return s

    def _reject(self, reason: str, detail: str, seq: int | None) -> Fed:
        self.rejected.add(reason)
        self.last_error = detail
        ack = p.Ack(seq, False, reason) if seq is not None and 0 <= seq <= p.MAX_SEQ else None
        return Fed(ack=ack, reason=reason)

    # ------------------------------------------------------------- silence
    def check(self, now: float) -> list[IntentCommand]:
        """``presence lost`` once no valid datagram has come for ``silent_after`` s."""
        if self.present and now - self._last_valid > self.cfg.silent_after:
            self.present = False
            self.gaze_target = None
            return [self._presence("lost", None, now)]
        return []

    @property
    def sessions(self) -> int:
        return len(self._sessions)
