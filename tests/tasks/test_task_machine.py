"""The declarative task machine (robot_side/tasks): every transition of both tasks, wrong and
stale intents, the silent headset, and the checks a task definition gets on construction."""

from __future__ import annotations

import subprocess
import sys
from collections import deque
from pathlib import Path

import pytest

from hitl.commands import IntentCommand, IntentKind
from robot_side.tasks import TASKS
from robot_side.tasks.fsm import (
    HOLD,
    After,
    Done,
    On,
    Phase,
    Ref,
    State,
    TaskConfig,
    TaskDef,
    TaskMachine,
    Transition,
    act,
    tap,
    voice,
)
from robot_side.tasks.polishing import POLISHING
from robot_side.tasks.pouring import POURING

ROOT = Path(__file__).resolve().parents[2]
K = IntentKind


def intent(kind: IntentKind, value: str = "", target: str = "", *, t: float, conf: float = 0.9):
    return IntentCommand(kind, value, target, confidence=conf if kind == K.VOICE else 1.0, stamp=t)


class Driver:
    """Runs a machine on a simulated robot clock with a headset that heartbeats."""

    def __init__(self, task: TaskDef, config: TaskConfig | None = None) -> None:
        self.m = TaskMachine(task, config or TaskConfig())
        self.t = 0.0
        self.directives = [self.m.start(self.t)]
        self.hb(0.0)

    def advance(self, dt: float, heartbeat: bool = True) -> None:
        """Move the clock on in 0.1 s steps, heartbeating every 0.5 s, ticking every step."""
        end = self.t + dt
        while self.t < end - 1e-9:
            self.t = round(min(end, self.t + 0.1), 9)
            if heartbeat and round(self.t * 10) % 5 == 0:
                self.hb(self.t)
            d = self.m.tick(self.t)
            if d is not None:
                self.directives.append(d)

    def hb(self, t: float) -> None:
        assert self.m.on_intent(intent(K.HEARTBEAT, t=t), t) is None

    def send(self, i: IntentCommand):
        d = self.m.on_intent(i, self.t)
        if d is not None:
            self.directives.append(d)
        return d

    def done(self):
        d = self.m.on_done(self.m.directive.token, self.t)
        if d is not None:
            self.directives.append(d)
        return d

    def fire(self, event: On | Done | After) -> None:
        """Cause ``event`` the way the robot or the user would."""
        self.advance(0.2)
        if isinstance(event, Done):
            self.done()
        elif isinstance(event, After):
            self.advance(event.seconds + 0.1)
        else:
            target = event.targets[0] if event.targets else ""
            self.send(intent(event.kind, event.value, target, t=self.t))

    def settle(self) -> None:
        """Let the robot finish the current state's actions."""
        if self.m.phase is Phase.ACTING:
            self.fire(Done())


def _paths(task: TaskDef) -> dict[str, list[On | Done | After]]:
    """A shortest event path from the initial state to every state (BFS)."""
    paths: dict[str, list] = {task.initial: []}
    todo = deque([task.initial])
    while todo:
        name = todo.popleft()
        for tr in task.state(name).transitions:
            if tr.to not in paths:
                paths[tr.to] = [*paths[name], tr.event]
                todo.append(tr.to)
    return paths


ALL_TRANSITIONS = [
    (task.name, s.name, i)
    for task in TASKS.values()
    for s in task.states
    for i in range(len(s.transitions))
]


@pytest.mark.parametrize(("task_name", "state", "index"), ALL_TRANSITIONS)
def test_every_transition(task_name: str, state: str, index: int) -> None:
    task = TASKS[task_name]
    tr = task.state(state).transitions[index]
    drv = Driver(task)
    for ev in _paths(task)[state]:
        if not isinstance(ev, Done):
            drv.settle()
        drv.fire(ev)
    assert drv.m.state.name == state
    if not isinstance(tr.event, Done):
        drv.settle()
        assert drv.m.phase is Phase.WAITING
    else:
        assert drv.m.phase is Phase.ACTING
    token = drv.m.directive.token
    drv.fire(tr.event)
    assert drv.m.state.name == tr.to, (state, tr)
    assert drv.m.directive.token > token
    assert drv.m.history[-1][1:3] == (state, tr.to)
    assert drv.m.ignored.total == 0


def test_the_pouring_cycle_binds_the_tapped_beaker_and_says_what_it_expects() -> None:
    drv = Driver(POURING)
    d = drv.directives[-1]
    assert [str(a) for a in d.actions] == ["open_hand()", "move_to(target='home', offset='home')"]
    assert drv.m.expected == () and drv.m.snapshot().prompt == ""
    drv.done()
    snap = drv.m.snapshot()
    assert (snap.state, snap.phase) == ("homing", Phase.WAITING)
    assert snap.expect == (tap("beaker_a", "beaker_b", bind="beaker"),)
    assert "tap" in snap.prompt
    drv.advance(0.3)
    d = drv.send(intent(K.GESTURE, "tap", "beaker_b", t=drv.t))
    assert d is not None and d.state == "pick"
    assert [a.arg("target") for a in d.actions if a.name == "move_to"] == ["beaker_b"] * 3
    assert drv.m.snapshot().context == (("beaker", "beaker_b"),)
    drv.done()
    assert drv.m.directive.actions == (act("move_to", target="scale", offset="pour"),)
    drv.done()
    assert drv.m.expected == (voice("start"),)
    drv.advance(0.5)
    d = drv.send(intent(K.VOICE, "start", t=drv.t))
    assert d.state == "teleoperation" and d.activity == act(
        "teleoperate", law="eq_4_2", free_axis="forearm"
    )
    drv.done()  # show_scale done; the activity runs while waiting for 'stop'
    assert drv.m.phase is Phase.WAITING and drv.m.expected == (voice("stop"),)
    drv.advance(5.0)
    d = drv.send(intent(K.VOICE, "stop", t=drv.t))
    assert d.state == "place_back" and d.activity is None
    assert [str(a) for a in d.actions][2] == "open_hand()"
    assert all(a.arg("target") == "beaker_b" for a in d.actions if a.name == "move_to")
    d = drv.done()
    assert d.state == "homing"
    assert [h[1:] for h in drv.m.history] == [
        ("homing", "pick", "gesture tap on beaker_a|beaker_b"),
        ("pick", "move_over_scale", "done"),
        ("move_over_scale", "teleoperation", "voice start"),
        ("teleoperation", "place_back", "voice stop"),
        ("place_back", "homing", "done"),
    ]


def test_wrong_stale_early_and_unsure_intents_are_ignored_and_counted() -> None:
    drv = Driver(POURING)
    drv.advance(0.2)
    assert drv.send(intent(K.GESTURE, "tap", "beaker_a", t=drv.t)) is None  # still homing
    assert drv.m.ignored.counts == {"not_waiting": 1}
    early = intent(K.GESTURE, "tap", "beaker_a", t=drv.t)  # said before the break began
    drv.advance(0.3)
    drv.done()
    drv.advance(0.2)
    wrong = [
        intent(K.VOICE, "start", t=drv.t),  # not what homing waits for
        intent(K.GESTURE, "tap", "", t=drv.t),  # a tap on nothing
        intent(K.GESTURE, "tap", "scale", t=drv.t),  # on the wrong target
        intent(K.GESTURE, "hold", "beaker_a", t=drv.t),  # the wrong gesture
    ]
    for i in wrong:
        assert drv.send(i) is None
    assert drv.send(early) is None
    assert drv.send(intent(K.GESTURE, "tap", "beaker_a", t=drv.t - 1.5)) is None  # stale
    assert drv.send(intent(K.GAZE, "", "scale", t=drv.t)) is None  # context, not counted
    assert drv.m.gazed == "scale"
    assert drv.m.on_done(drv.m.directive.token - 1, drv.t) is None
    assert drv.m.on_done(drv.m.directive.token, drv.t) is None  # nothing is running
    assert drv.m.ignored.counts == {
        "not_waiting": 1,
        "unexpected": 4,
        "early": 1,
        "stale": 1,
        "wrong_token": 2,
    }
    assert (drv.m.state.name, drv.m.phase) == ("homing", Phase.WAITING)
    drv.send(intent(K.GESTURE, "tap", "beaker_a", t=drv.t))
    drv.done()
    drv.done()
    drv.advance(0.2)
    assert drv.send(intent(K.VOICE, "start", t=drv.t, conf=0.4)) is None
    assert drv.m.ignored.counts["low_confidence"] == 1
    assert drv.send(intent(K.VOICE, "start", t=drv.t, conf=0.7)).state == "teleoperation"


def test_a_silent_headset_pauses_the_task_until_it_is_back_and_says_resume() -> None:
    drv = Driver(POURING, TaskConfig(headset_timeout=1.5))
    drv.done()
    drv.send(intent(K.GESTURE, "tap", "beaker_a", t=drv.t + 0.1))
    drv.advance(0.1)
    assert drv.m.state.name == "pick"
    token = drv.m.directive.token
    drv.advance(1.4, heartbeat=False)
    assert drv.m.phase is Phase.ACTING  # 1.4 s of silence: fine
    drv.advance(0.2, heartbeat=False)
    d = drv.directives[-1]
    assert d.paused and d.actions == (HOLD,) and d.activity is None and d.state == "pick"
    snap = drv.m.snapshot()
    assert snap.phase is Phase.PAUSED and snap.pause_reason == "headset_silent"
    assert snap.expect == () and "Headset lost" in snap.prompt
    assert drv.m.on_done(token, drv.t) is None  # the interrupted motion's late ack
    drv.advance(5.0, heartbeat=False)
    assert drv.m.phase is Phase.PAUSED and len(drv.directives) == 3  # no repeated pause
    # back: only 'resume' moves on
    drv.send(intent(K.PRESENCE, "present", t=drv.t))
    assert drv.m.expected == (voice("resume"),) and "resume" in drv.m.snapshot().prompt
    assert drv.send(intent(K.VOICE, "stop", t=drv.t)) is None
    assert drv.send(intent(K.GESTURE, "tap", "beaker_a", t=drv.t)) is None
    assert drv.m.ignored.counts == {"wrong_token": 1, "paused": 2}
    d = drv.send(intent(K.VOICE, "resume", t=drv.t))
    assert d.state == "pick" and not d.paused and d.token > token
    assert d.actions == drv.directives[1].actions  # the state's actions again
    drv.done()
    assert drv.m.state.name == "move_over_scale"


def test_presence_lost_pauses_at_once_even_in_teleoperation() -> None:
    drv = Driver(POURING)
    drv.done()
    drv.send(intent(K.GESTURE, "tap", "beaker_a", t=drv.t + 0.1))
    drv.done()
    drv.done()
    drv.advance(0.1)
    drv.send(intent(K.VOICE, "start", t=drv.t))
    drv.done()
    assert drv.m.directive.activity is not None
    d = drv.send(intent(K.PRESENCE, "lost", t=drv.t))
    assert d.paused and d.activity is None and drv.m.snapshot().pause_reason == "headset_lost"
    drv.send(intent(K.PRESENCE, "present", t=drv.t))
    d = drv.send(intent(K.VOICE, "resume", t=drv.t))
    assert d.state == "teleoperation" and d.activity.name == "teleoperate"


def test_polishing_holds_30_s_of_break_time_excluding_a_pause() -> None:
    drv = Driver(POLISHING)
    drv.done()
    drv.advance(0.2)
    d = drv.send(intent(K.VOICE, "start", t=drv.t))
    assert [str(a) for a in d.actions] == [
        "set_impedance(profile='polishing')",
        "show_force(target_n=10.0, axis='x', tolerance_n=1.0)",
    ]
    assert d.activity == act("comply")
    drv.done()
    t_break = drv.t
    drv.advance(10.0)
    drv.send(intent(K.PRESENCE, "lost", t=drv.t))
    drv.advance(4.0, heartbeat=False)
    drv.send(intent(K.PRESENCE, "present", t=drv.t))
    drv.send(intent(K.VOICE, "resume", t=drv.t))
    drv.done()  # the polishing impedance set again
    resumed = drv.t
    drv.advance(19.8)
    assert drv.m.state.name == "polishing"
    drv.advance(0.4)
    assert drv.m.state.name == "retract"
    t_end = drv.m.history[-1][0]
    assert 19.9 < t_end - resumed <= 20.1  # 10 s before the pause + 20 s after = 30 s
    assert t_end - t_break == pytest.approx(34.0, abs=0.11)  # 30 s + the 4 s pause
    assert str(drv.m.directive.actions[0]) == "hide_force()"


def test_a_task_definition_is_checked_on_construction() -> None:
    s = State("a", actions=(act("x"),), transitions=(Transition(Done(), "b"),))
    with pytest.raises(ValueError, match="unknown state"):
        TaskDef("t", "a", (s,))
    with pytest.raises(ValueError, match="initial"):
        TaskDef("t", "zz", (s, State("b")))
    with pytest.raises(ValueError, match="unreachable"):
        TaskDef("t", "a", (s, State("b"), State("c")))
    with pytest.raises(ValueError, match="duplicate"):
        TaskDef("t", "a", (s, State("b"), State("b")))
    with pytest.raises(ValueError, match="Done needs actions"):
        TaskDef("t", "a", (State("a", transitions=(Transition(Done(), "a"),)),))
    with pytest.raises(ValueError, match="one Done and no break"):
        TaskDef(
            "t",
            "a",
            (
                State(
                    "a",
                    actions=(act("x"),),
                    transitions=(Transition(Done(), "a"), Transition(voice("go"), "a")),
                ),
            ),
        )
    with pytest.raises(ValueError, match="unbound"):
        TaskDef("t", "a", (State("a", actions=(act("move_to", target=Ref("cup")),)),))
    with pytest.raises(ValueError, match="seconds"):
        TaskDef("t", "a", (State("a", transitions=(Transition(After(0.0), "a"),)),))
    with pytest.raises(ValueError, match="guard on"):
        TaskDef("t", "a", (State("a", transitions=(Transition(On(K.HEARTBEAT), "a"),)),))
    with pytest.raises(RuntimeError, match="not started"):
        TaskMachine(POURING).tick(0.0)


def test_the_tasks_package_imports_neither_zenoh_nor_mujoco() -> None:
    code = (
        "import sys, robot_side.tasks\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('zenoh', 'mujoco', 'sim')]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
