"""The AR device's synthetic and replay sources, with the task machine in the loop on a
simulated clock: the scripted user reads the prompts, the bridge resolves its gaze, the task
runs through; the datagram log replays to the same intents."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from devices.ar import protocol as p
from devices.ar.datalog import read_log
from devices.ar.device import ARConfig, ARDevice
from devices.ar.frames import Target
from devices.ar.synthetic import parse_script
from hitl.commands import IntentCommand, IntentKind
from hitl.device import RobotFeedback, make_device
from robot_side.tasks import POURING
from robot_side.tasks.fsm import Phase, TaskMachine

TARGETS = (
    Target("home", (0.4, 0.0, 1.0), 0.05),
    Target("beaker_a", (0.6, 0.25, 0.8), 0.05, "CuCl2"),
    Target("beaker_b", (0.6, -0.25, 0.8), 0.05, "MoS2"),
    Target("scale", (0.75, 0.0, 0.78), 0.06),
)


@dataclass
class Loop:
    """The AR device polled at 100 Hz on simulated time, the pouring machine on the same clock,
    and a stand-in for the robot core that finishes each action in 0.5 s."""

    device: ARDevice
    machine: TaskMachine = field(default_factory=lambda: TaskMachine(POURING))
    intents: list[IntentCommand] = field(default_factory=list)
    t: float = 0.0

    def run(self, until: float) -> None:
        """Until ``until`` s, or once the task is back in its initial break after a cycle."""
        m = self.machine
        m.start(self.t)
        token, done_at = -1, 0.0
        while self.t < until and not (
            m.history and m.state.name == POURING.initial and m.phase is Phase.WAITING
        ):
            self.device.observe(
                RobotFeedback(
                    t=self.t,
                    ee_pos=np.array([0.5, 0.0, 0.9]),
                    ee_quat_xyzw=np.array([0.0, 0.0, 0.0, 1.0]),
                    wrench=np.zeros(6),
                )
            )
            for i in self.device.poll(self.t):
                self.intents.append(i)
                m.on_intent(i, self.t)
            m.tick(self.t)
            if m.directive.token != token:  # a new directive: its actions take 0.5 s each
                token, done_at = m.directive.token, self.t + 0.5 * len(m.directive.actions)
            if m.phase is Phase.ACTING and self.t >= done_at:
                m.on_done(token, self.t)
            s = m.snapshot()
            self.device.feedback.set_task(
                s.task,
                s.state,
                s.phase.value,
                s.prompt,
                tuple(p.Expected(e.kind.value, e.value, e.targets) for e in s.expect),
            )
            self.t = round(self.t + 0.01, 9)


def _trace(intents: list[IntentCommand]) -> list[tuple]:
    return [
        (str(i.kind), i.value, i.target, i.device_seq, round(i.stamp, 6))
        for i in intents
        if i.kind != IntentKind.HEARTBEAT
    ]


def test_a_scripted_user_runs_the_pouring_task_and_its_log_replays_identically(
    tmp_path: Path,
) -> None:
    log = tmp_path / "pouring.arlog.jsonl"
    dev = ARDevice(ARConfig(source="synthetic", script="pouring", targets=TARGETS, log=str(log)))
    loop = Loop(dev)
    with dev:
        loop.run(until=60.0)
    m = loop.machine
    assert [h[1:3] for h in m.history] == [
        ("homing", "pick"),
        ("pick", "move_over_scale"),
        ("move_over_scale", "teleoperation"),
        ("teleoperation", "place_back"),
        ("place_back", "homing"),
    ]
    # the user tapped without naming a target: the bridge named it from the gaze ray
    assert m.context == {"beaker": "beaker_a"}
    taps = [i for i in loop.intents if i.kind == IntentKind.GESTURE]
    assert len(taps) == 1 and taps[0].target == "beaker_a"
    user = dev.user
    assert user is not None and all(a.ok for a in user.acks) and len(user.acks) == 3
    assert user.received["state"] > 20 * loop.t * 0.9  # the force at >= 20 Hz all along
    assert m.ignored.total == 0 and dev.rejected.total == 0
    # replay the log: the same intents at the same times, the same counts
    header, records, skipped = read_log(log)
    assert skipped == 0 and {t.name for t in header.targets} == {t.name for t in TARGETS}
    assert {r.dir for r in records} == {"in", "out"}
    replay = ARDevice(ARConfig(source="replay", file=str(log)))
    got: list[IntentCommand] = []
    with replay:
        t = 0.0
        while not replay.finished:
            got += replay.poll(t)
            t = round(t + 0.01, 9)
    assert _trace(got) == _trace(loop.intents)
    assert replay.intake.accepted == dev.intake.accepted


def test_a_silent_user_pauses_the_task_and_resumes_it(tmp_path: Path) -> None:
    script = "tap beaker_b; next silent 2.5; say resume; say start; say stop"
    dev = ARDevice(ARConfig(source="synthetic", script=script, targets=TARGETS, seed=3))
    loop = Loop(dev)
    with dev:
        loop.run(until=60.0)
    why = [h[3] for h in loop.machine.history]
    assert why[1].startswith("pause: ") and why[2] == "resume"
    presence = [i.value for i in loop.intents if i.kind == IntentKind.PRESENCE]
    assert presence == ["present", "lost", "present"]
    assert loop.machine.state.name == "homing" and loop.machine.context == {"beaker": "beaker_b"}


def test_replay_skips_and_counts_bad_log_lines_and_refuses_a_bad_header(tmp_path: Path) -> None:
    log = tmp_path / "a.arlog.jsonl"
    dev = ARDevice(ARConfig(source="synthetic", script="say start", targets=TARGETS, log=str(log)))
    dev.connect()
    dev.feedback.set_task("pouring", "x", "waiting", "", (p.Expected("voice", "start"),))
    for i in range(200):
        dev.poll(i * 0.01)
    dev.disconnect()
    lines = log.read_text().splitlines()
    lines.insert(3, "{this is not json")
    lines.insert(5, '{"t": -1, "dir": "in", "via": "udp", "peer": "x", "data": "{}"}')
    log.write_text("\n".join(lines) + "\n")
    r = ARDevice(ARConfig(source="replay", file=str(log), speed=4.0))
    with r:
        got = []
        t = 0.0
        while not r.finished:
            got += r.poll(t)
            t += 0.01
    assert r.log_skipped == 2
    assert [i.value for i in got if i.kind == IntentKind.VOICE] == ["start"]
    assert t < 2.0 / 4.0 + 0.05  # 4x speed
    with pytest.raises(FileNotFoundError):
        ARDevice(ARConfig(source="replay", file=str(tmp_path / "none"))).connect()
    (tmp_path / "bad").write_text('{"format": "something else"}\n')
    with pytest.raises(ValueError, match="bad header"):
        ARDevice(ARConfig(source="replay", file=str(tmp_path / "bad"))).connect()


def test_config_and_script_errors_are_clear() -> None:
    dev = make_device("ar", ARConfig(source="synthetic", script="say start"))
    assert isinstance(dev, ARDevice) and dev.output_types == (IntentCommand,)
    with pytest.raises(ValueError, match="needs a datagram log"):
        ARConfig(source="replay")
    with pytest.raises(ValueError, match="AR script step"):
        ARConfig(source="synthetic", script="dance now please")
    with pytest.raises(ValueError, match="udp_port"):
        ARConfig(source="live", udp_port=70000)
    assert [s.action for s in parse_script("look scale; tap; next say go")] == [
        "look",
        "tap",
        "say",
    ]
