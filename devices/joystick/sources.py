"""Replay (an event log) and synthetic (a script or a policy) joystick sources.

Both give the same :class:`~devices.joystick.events.JoyEvent` stream a live device gives,
with raw values in declared ranges, so the mapping, dead-zones and commands are the same code.
``read(t)`` takes the operator's time (s); a source's clock starts at its first read.

**Synthetic** sources start with the pad at rest (sent as its initial state), so a script's
first step moves or presses like any other; after a scripted ``unplug`` the state is re-read
(a button held across it is not a press). Positions are normalised: b ∈ [-1, 1] for every
axis (a stick's centre is 0; a trigger at rest is −1, fully pressed +1), sent as
raw = round(b · 32767) on a ±32767 range.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from devices.joystick.events import JS_AXIS_RANGE, AxisRange, JoyEvent, SourceGone
from devices.joystick.log import EventLog, read_event_log
from hitl.device import DeviceError, RobotFeedback

TAP_S = 0.1
"""s a scripted button press is held."""


class ReplaySource:
    """Replays an event log (:mod:`devices.joystick.log`) at ``speed`` × its time: the same
    events at the same times, the dropouts included."""

    api = "replay"

    def __init__(self, path: str | Path, speed: float = 1.0) -> None:
        if not speed > 0:
            raise DeviceError(f"replay speed must be > 0, got {speed}")
        self.path = Path(path)
        self.speed = speed
        self.log: EventLog | None = None
        self.device_name = str(path)
        self.rejected: list[str] = []
        self._i = 0
        self._t0: float | None = None
        self._gone = False
        self._finished = False

    def open(self) -> None:
        self._finished = False
        self.log = read_event_log(self.path)
        if not self.log.entries:
            raise DeviceError(f"{self.path}: the joystick event log has no events")
        self.device_name = f"{self.log.device} (replay of {self.path.name})"
        self._i, self._t0, self._gone = 0, None, False

    def close(self) -> None:
        self.log = None

    def ranges(self, names: object = None) -> dict[str, AxisRange]:
        assert self.log is not None
        return dict(self.log.axes)

    def _now(self, t: float) -> float:
        if self._t0 is None:
            self._t0 = t
        return (t - self._t0) * self.speed

    def read(self, t: float) -> list[JoyEvent]:
        """The logged events up to t; raises SourceGone at a logged dropout."""
        assert self.log is not None
        now = self._now(t)
        out: list[JoyEvent] = []
        entries = self.log.entries
        while self._i < len(entries) and entries[self._i].t <= now + 1e-9:
            e = entries[self._i]
            if e.gone is not None:
                self._i += 1
                self._gone = True
                raise SourceGone(f"logged dropout: {e.gone}")
            self._i += 1
            if e.end:
                self._i = len(entries)
                break
            if e.event is not None:
                out.append(e.event)
        return out

    def reconnect(self, t: float) -> bool:
        """After a logged dropout: True once the log's ``back`` entry is reached."""
        assert self.log is not None
        now = self._now(t)
        entries = self.log.entries
        while self._i < len(entries) and entries[self._i].t <= now + 1e-9:
            e = entries[self._i]
            self._i += 1
            if e.back:
                self._gone = False
                return True
        return False

    @property
    def finished(self) -> bool:
        if self.log is not None and self._i >= len(self.log.entries):
            self._finished = True
        return self._finished


@dataclass(frozen=True, slots=True)
class Step:
    """Hold ``axes`` (control → b ∈ [-1, 1]; others at rest) for ``duration`` s, reached by a
    linear ramp over ``ramp`` s; tap ``press`` at the start (held ``TAP_S``), hold ``hold``
    all along; ``unplug``: the device is gone for the whole step (read errors)."""

    duration: float
    axes: Mapping[str, float] = field(default_factory=dict)
    press: tuple[str, ...] = ()
    hold: tuple[str, ...] = ()
    ramp: float = 0.25
    unplug: bool = False
    name: str = ""

    def __post_init__(self) -> None:
        if not self.duration > 0 or self.ramp < 0:
            raise ValueError(f"step {self.name!r}: duration must be > 0 s and ramp >= 0 s")
        for k, v in self.axes.items():
            if not -1.0 <= v <= 1.0:
                raise ValueError(f"step {self.name!r}: {k} = {v} is outside [-1, 1]")


TRIGGERS_AT_REST = {"ABS_Z": -1.0, "ABS_RZ": -1.0}
"""Xbox-layout triggers rest at the bottom of their range."""


def drive_script() -> list[Step]:
    """Request locomotion, drive forward, turn left, slide right, stop (the default mapping)."""
    return [
        Step(0.5, name="rest"),
        Step(1.0, press=("BTN_SOUTH",), name="locomotion"),
        Step(3.0, {"ABS_Y": -0.7}, name="forward"),
        Step(2.0, {"ABS_RX": -0.5}, name="turn left"),
        Step(2.0, {"ABS_X": 0.6}, name="slide right"),
        Step(1.0, name="stop"),
    ]


def buttons_script() -> list[Step]:
    """Every default-mapping button once, and the trigger closing the hand halfway."""
    return [
        Step(0.5, name="rest"),
        Step(0.5, press=("BTN_SOUTH",), name="locomotion"),
        Step(0.5, press=("BTN_EAST",), name="manipulation"),
        Step(1.0, {"ABS_RZ": 0.0}, name="hand half closed"),
        Step(0.5, press=("BTN_THUMBR",), name="pallet jack preset"),
        Step(0.5, press=("BTN_NORTH",), name="idle"),
    ]


SCRIPTS: dict[str, Callable[[], list[Step]]] = {"drive": drive_script, "buttons": buttons_script}

Policy = Callable[[float, RobotFeedback | None], Mapping[str, float]]
"""(time since start s, latest robot feedback or None) → control → b ∈ [-1, 1]."""


class SyntheticSource:
    """A scripted (``script``: Steps or a name in SCRIPTS) or closed-loop (``policy`` for
    ``duration`` s) operator on the controls ``axes`` (names used; others never move)."""

    api = "synthetic"

    def __init__(
        self,
        script: str | Sequence[Step] | None = "drive",
        *,
        policy: Policy | None = None,
        duration: float | None = None,
        axes: Sequence[str] = ("ABS_X", "ABS_Y", "ABS_RX", "ABS_RY", "ABS_Z", "ABS_RZ"),
        buttons: Sequence[str] = (),
        rest: Mapping[str, float] | None = None,
    ) -> None:
        if policy is not None:
            if duration is None or not duration > 0:
                raise DeviceError("a synthetic joystick policy needs a duration > 0 s")
            self.steps: list[Step] = [Step(duration, name="policy")]
        else:
            if isinstance(script, str):
                if script not in SCRIPTS:
                    names = ", ".join(SCRIPTS)
                    raise DeviceError(f"unknown joystick script {script!r} (one of: {names})")
                script = SCRIPTS[script]()
            self.steps = list(script or [])
            if not self.steps:
                raise DeviceError("a synthetic joystick script needs at least one step")
        self.policy = policy
        self.rest = dict(TRIGGERS_AT_REST if rest is None else rest)
        named = {k for s in self.steps for k in s.axes}
        self.axes = tuple(dict.fromkeys([*axes, *sorted(named)]))
        pressed = {b for s in self.steps for b in (*s.press, *s.hold)}
        self.buttons = tuple(dict.fromkeys([*buttons, *sorted(pressed)]))
        self.device_name = "synthetic joystick"
        self.rejected: list[str] = []
        self.feedback: RobotFeedback | None = None
        self._t0: float | None = None
        self._raw: dict[str, int] = {}
        self._held: dict[str, int] = {}
        self._done = False
        self._first = True
        self._resync = False

    def open(self) -> None:
        self._t0, self._raw, self._held, self._done = None, {}, {}, False
        self._first, self._resync = True, False

    def close(self) -> None:
        pass

    def observe(self, feedback: RobotFeedback) -> None:
        self.feedback = feedback

    def ranges(self, names: object = None) -> dict[str, AxisRange]:
        return {n: JS_AXIS_RANGE for n in self.axes}

    def _step_at(self, tau: float) -> tuple[int, float]:
        start = 0.0
        for k, s in enumerate(self.steps):
            if tau < start + s.duration:
                return k, tau - start
            start += s.duration
        return len(self.steps), 0.0

    def _positions(self, k: int, into: float) -> dict[str, float]:
        def target(step: Step) -> dict[str, float]:
            return {a: step.axes.get(a, self.rest.get(a, 0.0)) for a in self.axes}

        now = target(self.steps[k])
        before = target(self.steps[k - 1]) if k > 0 else now
        s = self.steps[k]
        w = 1.0 if s.ramp == 0 else min(1.0, into / s.ramp)
        return {a: before[a] + w * (now[a] - before[a]) for a in self.axes}

    def read(self, t: float) -> list[JoyEvent]:
        if self._t0 is None:
            self._t0 = t
        tau = t - self._t0
        k, into = self._step_at(tau)
        if k >= len(self.steps):
            self._done = True
            return []
        step = self.steps[k]
        if step.unplug:
            raise SourceGone("scripted unplug")
        out: list[JoyEvent] = []
        if self._first:  # the pad at rest when "plugged in"; the script's moves start now
            self._first = False
            for a in self.axes:
                self._raw[a] = round(self.rest.get(a, 0.0) * JS_AXIS_RANGE.maximum)
                out.append(JoyEvent((a,), "axis", self._raw[a], init=True))
            for btn in self.buttons:
                self._held[btn] = 0
                out.append(JoyEvent((btn,), "button", 0, init=True))
        init, self._resync = self._resync, False  # after an unplug: the state is re-read
        if self.policy is not None:
            pos = {a: self.rest.get(a, 0.0) for a in self.axes}
            for a, b in self.policy(tau, self.feedback).items():
                if a not in pos:
                    raise DeviceError(f"the joystick policy moved {a!r}, not one of {self.axes}")
                pos[a] = min(1.0, max(-1.0, float(b)))
        else:
            pos = self._positions(k, into)
        for a, b in pos.items():
            raw = round(b * JS_AXIS_RANGE.maximum)
            if self._raw.get(a) != raw:
                self._raw[a] = raw
                out.append(JoyEvent((a,), "axis", raw, init))
        for btn in self.buttons:
            down = int(btn in step.hold or (btn in step.press and into < TAP_S))
            if self._held.get(btn) != down:
                self._held[btn] = down
                out.append(JoyEvent((btn,), "button", down, init))
        return out

    def reconnect(self, t: float) -> bool:
        """Back after an ``unplug`` step (its state is re-sent as init events)."""
        assert self._t0 is not None
        k, _ = self._step_at(t - self._t0)
        if k < len(self.steps) and self.steps[k].unplug:
            return False
        self._raw, self._held, self._resync = {}, {}, True
        return True

    @property
    def finished(self) -> bool:
        return self._done
