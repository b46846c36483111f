"""A declarative task machine whose break states wait for the user (thesis §4.1.2, Fig. 4.7).

A task (:class:`TaskDef`) is a set of :class:`State` s. Entering a state starts its
``actions`` (abstract names such as ``move_to(target)``, ``close_hand()``, that the robot core
binds); the robot acknowledges that they finished with :meth:`TaskMachine.on_done` (the
"motion ending acknowledgement" of Fig. 4.14). Then the state's ``activity`` (e.g.
``teleoperate``) runs until the state is left, and the state either moves on by itself (a
:class:`Done` transition: an *action state*) or becomes a **break state** that waits for one
of its guard events: a user intent (:class:`On`: a voice keyword, a tap or hold, a gaze, each
optionally on named targets) or a time in the break (:class:`After`).

The machine is pure: no clock of its own, no I/O, no Zenoh, no MuJoCo. Every call takes the
robot's time ``t`` (s). Each change yields a :class:`Directive` (what the robot must do now,
with a ``token`` its ``on_done`` must quote); :meth:`TaskMachine.snapshot` gives the state, the
phase, the prompt and the intents expected, for the AR feedback.

Ignored and counted (``ignored``, by reason), never acted on: an intent while the robot is
still acting (``not_waiting``), one no guard of the break state matches (``unexpected``; gaze
changes are context, not commands, and are not counted), one older than ``max_intent_age``
(``stale``) or stamped before the break began (``early``: the user spoke before being asked),
a voice keyword below ``min_confidence`` (``low_confidence``), anything but ``resume`` while
paused (``paused``), a done with an old token (``wrong_token``).

**A silent headset pauses the task safely**: on a ``presence lost`` intent, or when no intent
at all (the bridge relays heartbeats) has come for ``headset_timeout`` s, the machine pauses:
the directive becomes the single action ``hold`` (stop moving, stop the activity, stay
compliant) and nothing moves on. When the headset is heard again the prompt asks for the voice
keyword ``resume``; it re-enters the state it paused in (its actions run again from the
measured state, so they must be idempotent: ``move_to`` plans from where the robot is,
``teleoperate`` re-captures its initial frames as Eq. 4.2 says), keeping the time already
spent in the break.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from hitl.commands import IntentCommand, IntentKind, RejectionCounter

ArgValue = str | float | int | bool


@dataclass(frozen=True, slots=True)
class Ref:
    """An action argument bound at run time: the context value ``name`` (set by an
    :class:`On` with ``bind=name``, e.g. the beaker the user tapped)."""

    name: str


@dataclass(frozen=True, slots=True)
class Action:
    """An abstract action: a name and keyword arguments (values or :class:`Ref`)."""

    name: str
    args: tuple[tuple[str, ArgValue | Ref], ...] = ()

    def resolve(self, context: dict[str, str]) -> Action:
        """This action with every :class:`Ref` replaced by its context value."""
        out: list[tuple[str, ArgValue | Ref]] = []
        for k, v in self.args:
            if isinstance(v, Ref):
                if v.name not in context:
                    raise KeyError(f"action {self.name}: {v.name!r} is not bound yet")
                out.append((k, context[v.name]))
            else:
                out.append((k, v))
        return Action(self.name, tuple(out))

    def arg(self, key: str) -> Any:
        for k, v in self.args:
            if k == key:
                return v
        raise KeyError(key)

    def __str__(self) -> str:
        inner = ", ".join(f"{k}={v.name if isinstance(v, Ref) else v!r}" for k, v in self.args)
        return f"{self.name}({inner})"


def act(name: str, **args: ArgValue | Ref) -> Action:
    """``act("move_to", target="home")`` → the action ``move_to(target='home')``."""
    return Action(name, tuple(args.items()))


HOLD = act("hold")
"""The pause action: stop moving and stop the activity, stay compliant where the robot is."""


@dataclass(frozen=True, slots=True)
class On:
    """A guard event: a user intent of ``kind`` (voice, gesture, gaze) with ``value`` (the
    keyword; tap or hold; "" for gaze), on one of ``targets`` (empty: on anything or nothing).
    ``bind`` stores the intent's target in the context under that name."""

    kind: IntentKind
    value: str = ""
    targets: tuple[str, ...] = ()
    bind: str | None = None

    def matches(self, intent: IntentCommand) -> bool:
        if intent.kind != self.kind:
            return False
        if self.kind != IntentKind.GAZE and intent.value != self.value:
            return False
        return not self.targets or intent.target in self.targets

    def __str__(self) -> str:
        on = f" on {'|'.join(self.targets)}" if self.targets else ""
        return f"{self.kind.value} {self.value}{on}".replace("  ", " ")


def voice(keyword: str) -> On:
    return On(IntentKind.VOICE, keyword)


def tap(*targets: str, bind: str | None = None) -> On:
    return On(IntentKind.GESTURE, "tap", tuple(targets), bind)


def hold(*targets: str, bind: str | None = None) -> On:
    return On(IntentKind.GESTURE, "hold", tuple(targets), bind)


def gaze(*targets: str, bind: str | None = None) -> On:
    return On(IntentKind.GAZE, "", tuple(targets), bind)


@dataclass(frozen=True, slots=True)
class Done:
    """The state's actions finished (the robot acknowledged them)."""


@dataclass(frozen=True, slots=True)
class After:
    """``seconds`` in the break (robot time, paused time excluded)."""

    seconds: float


Event = On | Done | After


@dataclass(frozen=True, slots=True)
class Transition:
    event: Event
    to: str


@dataclass(frozen=True, slots=True)
class State:
    """A state: entry ``actions`` (in order), an ``activity`` that runs after them while in
    the state, the ``prompt`` its break shows, and its transitions."""

    name: str
    actions: tuple[Action, ...] = ()
    activity: Action | None = None
    prompt: str = ""
    transitions: tuple[Transition, ...] = ()

    @property
    def guards(self) -> tuple[On, ...]:
        """The intents this state's break waits for."""
        return tuple(tr.event for tr in self.transitions if isinstance(tr.event, On))

    @property
    def is_break(self) -> bool:
        return any(isinstance(tr.event, On | After) for tr in self.transitions)

    @property
    def is_final(self) -> bool:
        return not self.transitions


@dataclass(frozen=True)
class TaskDef:
    """A task: its states, the initial one, and the named targets its actions and guards use
    (the scene must provide them; the AR device shows them as markers). Checked on
    construction: unique state names, known transition targets, every state reachable, a
    :class:`Done` transition only in a state with actions and never beside a break guard, and
    every :class:`Ref` bound by some guard."""

    name: str
    initial: str
    states: tuple[State, ...]
    targets: tuple[str, ...] = ()
    description: str = ""

    def __post_init__(self) -> None:
        names = [s.name for s in self.states]
        if len(set(names)) != len(names):
            raise ValueError(f"task {self.name}: duplicate state names")
        if self.initial not in names:
            raise ValueError(f"task {self.name}: initial state {self.initial!r} is not defined")
        binds = {g.bind for s in self.states for g in s.guards if g.bind}
        for s in self.states:
            dones = [tr for tr in s.transitions if isinstance(tr.event, Done)]
            if dones and (len(dones) > 1 or s.is_break):
                raise ValueError(f"task {self.name}, {s.name}: one Done and no break guards")
            if dones and not s.actions:
                raise ValueError(f"task {self.name}, {s.name}: Done needs actions to finish")
            for tr in s.transitions:
                if tr.to not in names:
                    raise ValueError(f"task {self.name}, {s.name}: unknown state {tr.to!r}")
                if isinstance(tr.event, After) and not (
                    math.isfinite(tr.event.seconds) and tr.event.seconds > 0
                ):
                    raise ValueError(f"task {self.name}, {s.name}: After needs seconds > 0")
                if isinstance(tr.event, On) and tr.event.kind not in (
                    IntentKind.VOICE,
                    IntentKind.GESTURE,
                    IntentKind.GAZE,
                ):
                    raise ValueError(f"task {self.name}, {s.name}: guard on {tr.event.kind}")
            for a in (*s.actions, *((s.activity,) if s.activity else ())):
                for _, v in a.args:
                    if isinstance(v, Ref) and v.name not in binds:
                        raise ValueError(f"task {self.name}: {a.name} uses unbound {v.name!r}")
        seen, todo = {self.initial}, [self.initial]
        while todo:
            for tr in self.state(todo.pop()).transitions:
                if tr.to not in seen:
                    seen.add(tr.to)
                    todo.append(tr.to)
        if unreachable := set(names) - seen:
            raise ValueError(f"task {self.name}: unreachable states {sorted(unreachable)}")

    def state(self, name: str) -> State:
        for s in self.states:
            if s.name == name:
                return s
        raise KeyError(f"task {self.name} has no state {name!r}")


class Phase(StrEnum):
    ACTING = "acting"
    """The robot runs the state's actions."""
    WAITING = "waiting"
    """A break state waits for a guard event (the activity, if any, runs)."""
    PAUSED = "paused"
    """The headset went silent: the robot holds; only ``resume`` moves on."""
    FINISHED = "finished"
    """A final state's actions are done."""


@dataclass(frozen=True, slots=True)
class Directive:
    """What the robot must do now: run ``actions`` in order (then call ``on_done(token)``),
    then run ``activity`` until the next directive. A new directive cancels the previous one."""

    token: int
    state: str
    actions: tuple[Action, ...]
    activity: Action | None
    paused: bool = False


@dataclass(frozen=True, slots=True)
class Snapshot:
    """The machine as the AR device and the robot's state stream show it."""

    task: str
    state: str
    phase: Phase
    prompt: str
    expect: tuple[On, ...]
    token: int
    context: tuple[tuple[str, str], ...]
    ignored: tuple[tuple[str, int], ...]
    pause_reason: str = ""


@dataclass(frozen=True, kw_only=True)
class TaskConfig:
    """headset_timeout: s without any intent (the bridge relays heartbeats every 0.5 s) before
    the task pauses (≥ 0.1). max_intent_age: s after its stamp an intent is stale (> 0).
    min_confidence: voice keywords below it are ignored ([0, 1])."""

    headset_timeout: float = 1.5
    max_intent_age: float = 1.0
    min_confidence: float = 0.6

    def __post_init__(self) -> None:
        if not self.headset_timeout >= 0.1:
            raise ValueError("task: headset_timeout >= 0.1 s")
        if not self.max_intent_age > 0:
            raise ValueError("task: max_intent_age > 0 s")
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ValueError("task: min_confidence in [0, 1]")


RESUME = voice("resume")
PAUSED_PROMPT = "Headset lost: the robot holds still. Look at the robot to reconnect."
RESUME_PROMPT = "Headset back. Say 'resume' to carry on."


@dataclass
class TaskMachine:
    """Runs one :class:`TaskDef` (module docstring). Not thread-safe: one caller (the robot's
    loop) at a time."""

    task: TaskDef
    config: TaskConfig = field(default_factory=TaskConfig)
    ignored: RejectionCounter = field(default_factory=RejectionCounter)
    history: list[tuple[float, str, str, str]] = field(default_factory=list)
    """(t, from, to, why) of every transition, pause and resume."""
    context: dict[str, str] = field(default_factory=dict)
    gazed: str = ""
    """The target the user gazes at, as the last gaze intent said."""

    def __post_init__(self) -> None:
        self._state = self.task.state(self.task.initial)
        self._phase = Phase.ACTING
        self._token = 0
        self._directive: Directive | None = None
        self._waiting_since = 0.0
        self._waited = 0.0  # s already spent in this state's break before a pause
        self._armed_at = 0.0
        self._paused_reason = ""
        self._headset_present = False
        self._last_heard = 0.0
        self._started = False

    # --------------------------------------------------------------- queries
    @property
    def state(self) -> State:
        return self._state

    @property
    def phase(self) -> Phase:
        return self._phase

    @property
    def directive(self) -> Directive:
        if self._directive is None:
            raise RuntimeError("task machine not started")
        return self._directive

    @property
    def expected(self) -> tuple[On, ...]:
        """The intents that would move the task on now."""
        if self._phase is Phase.PAUSED:
            return (RESUME,) if self._headset_present else ()
        if self._phase is Phase.WAITING:
            return self._state.guards
        return ()

    def snapshot(self) -> Snapshot:
        if self._phase is Phase.PAUSED:
            prompt = RESUME_PROMPT if self._headset_present else PAUSED_PROMPT
        else:
            prompt = self._state.prompt if self._phase is Phase.WAITING else ""
        return Snapshot(
            self.task.name,
            self._state.name,
            self._phase,
            prompt,
            self.expected,
            self._token,
            tuple(sorted(self.context.items())),
            tuple(sorted(self.ignored.counts.items())),
            self._paused_reason,
        )

    # --------------------------------------------------------------- events
    def start(self, t: float) -> Directive:
        """Enter the initial state at robot time ``t``. The headset has ``headset_timeout``
        s to be heard before the task pauses."""
        self._started = True
        self._last_heard = t
        self._enter(self._state, t, "start")
        return self.directive

    def on_intent(self, intent: IntentCommand, t: float) -> Directive | None:
        """A user intent (validated by the bus intake) at robot time ``t``; the new directive
        if the task moved on or paused, else None (the intent may have been ignored)."""
        self._require_started()
        kind = intent.kind
        self._last_heard = t
        if kind == IntentKind.PRESENCE:
            if intent.value == "lost":
                self._headset_present = False
                return self._pause(t, "headset_lost")
            self._headset_present = True
            return None
        self._headset_present = True
        if kind == IntentKind.HEARTBEAT:
            return None
        if kind == IntentKind.GAZE:
            self.gazed = intent.target
        age = t - intent.stamp
        if self._phase is Phase.PAUSED:
            if RESUME.matches(intent) and self._fresh(intent, age):
                return self._resume(t)
            if kind != IntentKind.GAZE:
                self.ignored.add("paused")
            return None
        if self._phase is not Phase.WAITING:
            if kind != IntentKind.GAZE:
                self.ignored.add("not_waiting")
            return None
        for tr in self._state.transitions:
            ev = tr.event
            if isinstance(ev, On) and ev.matches(intent):
                if not self._fresh(intent, age):
                    return None
                if intent.stamp < self._armed_at:
                    self.ignored.add("early")
                    return None
                if ev.bind:
                    self.context[ev.bind] = intent.target
                return self._go(tr.to, t, str(ev))
        if kind != IntentKind.GAZE:
            self.ignored.add("unexpected")
        return None

    def _fresh(self, intent: IntentCommand, age: float) -> bool:
        if age > self.config.max_intent_age:
            self.ignored.add("stale")
            return False
        if intent.kind == IntentKind.VOICE and intent.confidence < self.config.min_confidence:
            self.ignored.add("low_confidence")
            return False
        return True

    def on_done(self, token: int, t: float) -> Directive | None:
        """The robot finished the actions of the directive ``token``."""
        self._require_started()
        if token != self._token or self._phase is not Phase.ACTING:
            self.ignored.add("wrong_token")
            return None
        return self._actions_done(t)

    def tick(self, t: float) -> Directive | None:
        """Timers at robot time ``t``: a silent headset pauses; :class:`After` guards fire."""
        self._require_started()
        if self._phase is Phase.PAUSED:
            return None
        if t - self._last_heard > self.config.headset_timeout:
            self._headset_present = False
            return self._pause(t, "headset_silent")
        if self._phase is Phase.WAITING:
            waited = self._waited + (t - self._waiting_since)
            for tr in self._state.transitions:
                if isinstance(tr.event, After) and waited >= tr.event.seconds:
                    return self._go(tr.to, t, f"after {tr.event.seconds:g} s")
        return None

    # ------------------------------------------------------------- internals
    def _require_started(self) -> None:
        if not self._started:
            raise RuntimeError("task machine not started: call start(t) first")

    def _go(self, to: str, t: float, why: str) -> Directive:
        self.history.append((t, self._state.name, to, why))
        self._waited = 0.0
        self._enter(self.task.state(to), t, why)
        return self.directive

    def _enter(self, state: State, t: float, why: str) -> None:
        self._state = state
        self._token += 1
        self._phase = Phase.ACTING
        self._directive = Directive(
            self._token,
            state.name,
            tuple(a.resolve(self.context) for a in state.actions),
            state.activity.resolve(self.context) if state.activity else None,
        )
        if not state.actions:
            self._actions_done(t)

    def _actions_done(self, t: float) -> Directive | None:
        s = self._state
        for tr in s.transitions:
            if isinstance(tr.event, Done):
                return self._go(tr.to, t, "done")
        if s.is_final:
            self._phase = Phase.FINISHED
            return None
        self._phase = Phase.WAITING
        self._waiting_since = t
        self._armed_at = t
        return None

    def _pause(self, t: float, reason: str) -> Directive | None:
        if self._phase is Phase.PAUSED:
            return None
        if self._phase is Phase.WAITING:
            self._waited += t - self._waiting_since
        self._paused_reason = reason
        self._phase = Phase.PAUSED
        self._token += 1
        self._directive = Directive(self._token, self._state.name, (HOLD,), None, paused=True)
        self.history.append((t, self._state.name, self._state.name, f"pause: {reason}"))
        return self._directive

    def _resume(self, t: float) -> Directive:
        self.history.append((t, self._state.name, self._state.name, "resume"))
        self._paused_reason = ""
        waited = self._waited
        self._enter(self._state, t, "resume")
        self._waited = waited
        return self.directive
