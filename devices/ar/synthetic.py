"""The synthetic source: a scripted headset user that speaks the protocol both ways.

:class:`ScriptedUser` sends what a HoloLens app would (heartbeats at 5 Hz, the head pose and a
gaze ray at 10 Hz, and the script's voice keywords and gestures) as datagram bytes, and reads
the bridge's feedback datagrams. A step of its script waits, by default, until the task
feedback says a break state (or the paused task) expects it (the prompt, in machine form), then
the user reacts
after ``reaction`` s (± ``jitter``, seeded): a ``tap`` on a target first turns the gaze ray to
that target's marker (its position in H, from the holograms feedback: the ray goes through the
registration in the bridge like a real one) and taps ``dwell`` s later without naming the
target, so the bridge must resolve it from the gaze. ``silent`` stops every datagram for a
while: the silent headset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from devices.ar import protocol as p

Action = Literal["say", "tap", "hold", "look", "silent"]
ACTIONS: tuple[str, ...] = ("say", "tap", "hold", "look", "silent")


@dataclass(frozen=True, slots=True)
class UserStep:
    """``say <keyword>``, ``tap [target]``, ``hold [target]``, ``look <target>`` or
    ``silent`` for ``duration`` s. when: ``expected`` waits until a waiting break state expects
    it (``silent`` never is: it runs as ``next``); ``next`` runs it right after the previous
    step (after the reaction time), expected or not."""

    action: Action
    arg: str = ""
    duration: float = 0.0
    when: Literal["expected", "next"] = "expected"

    def __post_init__(self) -> None:
        if self.action not in ACTIONS:
            raise ValueError(f"user step: {self.action!r} is not one of {ACTIONS}")
        if self.action in ("say", "look") and not self.arg:
            raise ValueError(f"user step: {self.action} needs an argument")
        if self.action == "silent" and not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError("user step: silent needs a duration > 0 s")


SCRIPTS: dict[str, tuple[UserStep, ...]] = {
    "pouring": (UserStep("tap", "beaker_a"), UserStep("say", "start"), UserStep("say", "stop")),
    "polishing": (UserStep("say", "start"), UserStep("say", "home")),
}
"""The issue's two tasks, as a user who does what each break state asks."""


def parse_script(text: str) -> tuple[UserStep, ...]:
    """A script name from :data:`SCRIPTS`, or steps separated by ``;``: ``tap beaker_a; say
    start; silent 2; next say stop`` (a leading ``next`` runs the step unprompted)."""
    if text in SCRIPTS:
        return SCRIPTS[text]
    steps: list[UserStep] = []
    for part in (s.strip() for s in text.split(";")):
        if not part:
            continue
        words = part.split()
        when: Literal["expected", "next"] = "expected"
        if words[0] == "next":
            when, words = "next", words[1:]
        if not words or words[0] not in ACTIONS or len(words) > 2:
            raise ValueError(
                f"AR script step {part!r}: use say K | tap [T] | hold [T] | look T | silent S"
                f" (or a script name: {', '.join(SCRIPTS)})"
            )
        action: Action = words[0]  # type: ignore[assignment]
        arg = words[1] if len(words) > 1 else ""
        if action == "silent":
            try:
                steps.append(UserStep("silent", duration=float(arg), when="next"))
            except ValueError:
                raise ValueError(f"AR script step {part!r}: silent needs seconds") from None
        else:
            steps.append(UserStep(action, arg, when=when))
    if not steps:
        raise ValueError("AR script is empty")
    return tuple(steps)


@dataclass(slots=True)
class ScriptedUser:
    """A scripted headset user (module docstring). Drive it with :meth:`step` (datagrams to
    send at time ``t``) and :meth:`receive` (feedback datagrams from the bridge)."""

    script: tuple[UserStep, ...]
    reaction: float = 0.4
    """s between noticing what to do and doing it."""
    jitter: float = 0.1
    """s, uniform ± around the reaction time."""
    dwell: float = 0.2
    """s of gazing at a target before tapping it."""
    head: tuple[float, float, float] = (0.0, 1.6, 0.6)
    """The head's position in H (m): standing 0.6 m behind H's origin, eyes at 1.6 m."""
    seed: int = 0
    linger: float = 1.0
    """s the user stays (heartbeating) after the last step before it is finished."""
    session: str = "synthetic"
    task: p.Task | None = None
    markers: dict[str, p.Marker] = field(default_factory=dict)
    acks: list[p.Ack] = field(default_factory=list)
    feedback_rejected: int = 0
    received: dict[str, int] = field(default_factory=dict)
    done: list[tuple[float, UserStep]] = field(default_factory=list)
    _i: int = 0
    _due: float | None = None
    _tap_at: float | None = None
    _look: str | None = None
    _silent_until: float = -math.inf
    _next_hb: float = 0.0
    _next_gaze: float = 0.0
    _last_done: float = -math.inf
    _now: float = 0.0
    _sender: p.Sender | None = None
    _rng: np.random.Generator | None = None

    def __post_init__(self) -> None:
        self._sender = p.Sender(self.session)
        self._rng = np.random.default_rng(self.seed)

    # ------------------------------------------------------------- feedback in
    def receive(self, data: bytes) -> None:
        """One datagram from the bridge (a bad one is counted, as a real app would)."""
        try:
            msg = p.parse(data, to="headset")
        except p.ProtocolError:
            self.feedback_rejected += 1
            return
        self.received[msg.type] = self.received.get(msg.type, 0) + 1
        b = msg.body
        if isinstance(b, p.Task):
            self.task = b
        elif isinstance(b, p.Holograms):
            self.markers = {h.id: h for h in b.items if isinstance(h, p.Marker)}
        elif isinstance(b, p.Ack):
            self.acks.append(b)

    # ------------------------------------------------------------------ acting
    @property
    def finished(self) -> bool:
        return (
            self._i >= len(self.script)
            and self._tap_at is None
            and self._now - self._last_done >= self.linger
        )

    def _expected(self, s: UserStep) -> bool:
        task = self.task
        if task is None or task.phase not in ("waiting", "paused"):
            return False
        kind, value = {
            "say": ("voice", s.arg),
            "tap": ("gesture", "tap"),
            "hold": ("gesture", "hold"),
            "look": ("gaze", ""),
        }[s.action]
        for e in task.expect:
            if e.kind != kind or (kind != "gaze" and e.value != value):
                continue
            if not e.targets or not s.arg or s.arg in e.targets:
                return True
        return False

    def _ray_to(self, name: str | None) -> tuple[p.Vec3, p.Vec3]:
        o = np.asarray(self.head)
        m = self.markers.get(name) if name else None
        d = np.array([0.0, -0.5, -1.0]) if m is None else np.asarray(m.position) - o
        d = d / np.linalg.norm(d)
        return (float(o[0]), float(o[1]), float(o[2])), (float(d[0]), float(d[1]), float(d[2]))

    def step(self, t: float) -> list[bytes]:
        """The datagrams the user sends at time ``t`` (s, the source's clock)."""
        assert self._sender is not None and self._rng is not None
        self._now = t
        if t < self._silent_until:
            return []
        bodies: list[p.Body] = []
        if self._i < len(self.script) and self._tap_at is None:
            s = self.script[self._i]
            if self._due is None and (
                s.when == "next" or s.action == "silent" or self._expected(s)
            ):
                if s.when == "next" and t - self._last_done < self.reaction:
                    pass  # one reaction time after the previous step
                else:
                    jit = float(self._rng.uniform(-self.jitter, self.jitter))
                    self._due = t + max(0.0, self.reaction + jit)
            if self._due is not None and t >= self._due:
                self._due = None
                bodies.extend(self._act(s, t))
        if self._tap_at is not None and t >= self._tap_at:
            s = self.script[self._i]
            bodies.append(p.Gesture("tap" if s.action == "tap" else "hold"))
            self._finish_step(s, t)
        if t >= self._next_gaze:
            self._next_gaze = t + 0.1
            o, d = self._ray_to(self._look)
            bodies.append(p.Head(self.head, (0.0, 0.0, 0.0, 1.0)))
            bodies.append(p.Gaze(o, d))
        if t >= self._next_hb:
            self._next_hb = t + 0.2
            bodies.append(p.Heartbeat())
        return [self._sender.encode(b, t) for b in bodies]

    def _act(self, s: UserStep, t: float) -> list[p.Body]:
        assert self._rng is not None
        if s.action == "say":
            conf = float(self._rng.uniform(0.8, 0.99))
            self._finish_step(s, t)
            return [p.Voice(s.arg, conf)]
        if s.action == "silent":
            self._finish_step(s, t)
            self._silent_until = t + s.duration
            return []
        if s.action == "look":
            self._look = s.arg
            self._finish_step(s, t)
            o, d = self._ray_to(s.arg)
            return [p.Gaze(o, d)]
        # tap / hold: look at the target first when there is one, act after the dwell
        if s.arg:
            self._look = s.arg
            self._tap_at = t + self.dwell
            o, d = self._ray_to(s.arg)
            return [p.Gaze(o, d)]
        self._tap_at = t
        return []

    def _finish_step(self, s: UserStep, t: float) -> None:
        self.done.append((t, s))
        self._last_done = t
        self._tap_at = None
        self._i += 1
