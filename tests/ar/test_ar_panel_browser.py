"""The browser panel in real headless Chromium (Debian's, driven by Playwright): it clicks
through the pouring task's break states, the intents arrive on the bus validated, the task
machine moves on, and the panel shows the prompts, the force colour and the scale reading.

The robot core does not bind the task's actions yet: a stand-in in this test runs the pouring
task machine on the robot's side of a real Zenoh session, finishes each action after 0.2 s,
publishes the EE pose and the wrench on the robot's state streams, and hands the machine's
snapshot to the AR feedback as plain values (what the task-state stream will carry).
"""

from __future__ import annotations

import json
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from PIL import Image

from devices.ar import protocol as p
from devices.ar.device import ARConfig, ARDevice
from devices.ar.feedback import ForceDisplay
from devices.ar.frames import Y_UP_TO_Z_UP, Registration, Target
from devices.ar.intake import IntakeConfig
from hitl import messages as m
from hitl.bus import Bus, BusConfig
from hitl.commands import IntentCommand, IntentKind
from hitl.relay import DeviceRelay
from hitl.validation import CommandIntake
from robot_side.tasks import POURING
from robot_side.tasks.fsm import Phase, TaskConfig, TaskMachine

CHROMIUM = Path("/usr/bin/chromium")
pytestmark = pytest.mark.skipif(
    not CHROMIUM.exists(),
    reason="Debian's chromium is not installed at /usr/bin/chromium (.ci/run installs it)",
)
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--headless",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
TARGETS = (
    Target("home", (0.45, 0.0, 1.0), 0.04, "home"),
    Target("beaker_a", (0.65, 0.25, 0.8), 0.05, "CuCl2"),
    Target("beaker_b", (0.65, -0.25, 0.8), 0.05, "MoS2"),
    Target("scale", (0.8, 0.0, 0.78), 0.06, "scale"),
)
# the headset world: y up, yawed 0.4 rad and offset from the robot's world
REGISTRATION = Registration(
    pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.4), np.array([0.3, -0.5, 0.0])) * Y_UP_TO_Z_UP.T_W_H
)


class RobotStandIn:
    """The robot side of the test (module docstring), on its own clock."""

    def __init__(self, bus: Bus, device: ARDevice) -> None:
        self.bus = bus
        self.device = device
        # timing limits a busy machine cannot reach by accident (the rules themselves are
        # tested on a simulated clock in tests/tasks)
        self.machine = TaskMachine(POURING, TaskConfig(headset_timeout=10.0, max_intent_age=10.0))
        self.intake = CommandIntake()
        self.received: list[IntentCommand] = []
        self.wrench = np.zeros(6)
        self.cond = threading.Condition()
        self._sub = bus.subscribe_events("cmd", "intent")
        self._ee = bus.publisher("state", "ee_pose")
        self._w = bus.publisher("state", "wrench")
        self._t0 = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def now(self) -> float:
        return time.monotonic() - self._t0

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)

    def wait_for(self, pred: Callable[[], bool], timeout: float = 30.0) -> None:
        with self.cond:
            assert self.cond.wait_for(pred, timeout), (
                f"robot side: {self.machine.snapshot()}; intents {self.received}"
            )

    def _run(self) -> None:
        """The task starts when the headset is first heard (before, it would only pause)."""
        m_ = self.machine
        token, done_at, started = -1, 0.0, False
        while not self._stop.wait(0.01):
            t = self.now()
            self._ee.put(m.pose_stamped(t, "world", np.array([0.5, 0.0, 0.9]), np.eye(4)[3]))
            self._w.put(m.wrench_stamped(t, "world", self.wrench[:3], self.wrench[3:]))
            with self.cond:
                while (s := self._sub.try_recv()) is not None:
                    c = self.intake.accept("intent", s.payload.to_bytes(), s.attachment.to_bytes())
                    assert isinstance(c, IntentCommand), self.intake.last_error
                    self.received.append(c)
                    if not started:
                        m_.start(t)
                        started = True
                    m_.on_intent(c, t)
                if not started:
                    continue
                m_.tick(t)
                if m_.directive.token != token:
                    token, done_at = m_.directive.token, t + 0.2
                if m_.phase is Phase.ACTING and t >= done_at:
                    m_.on_done(token, t)
                snap = m_.snapshot()
                self.device.feedback.set_task(
                    snap.task,
                    snap.state,
                    snap.phase.value,
                    snap.prompt,
                    tuple(p.Expected(e.kind.value, e.value, e.targets) for e in snap.expect),
                )
                self.cond.notify_all()


@pytest.fixture()
def rig(tmp_path: Path, endpoint: str) -> Iterator[tuple[ARDevice, RobotStandIn, DeviceRelay]]:
    reg = tmp_path / "registration.json"
    reg.write_text(json.dumps(REGISTRATION.to_json()))
    device = ARDevice(
        ARConfig(
            source="live",
            udp_port=0,
            http_port=0,
            targets=TARGETS,
            registration=str(reg),
            intake=IntakeConfig(stale_after=5.0, silent_after=10.0),
        )
    )
    robot_bus = Bus(BusConfig.robot_default(endpoint), node="robot")
    ar_bus = Bus(BusConfig.client_default(endpoint), node="ar")
    device.connect()
    relay = DeviceRelay(ar_bus, device)
    relay_thread = threading.Thread(target=relay.run, daemon=True)
    relay_thread.start()
    robot = RobotStandIn(robot_bus, device)
    robot.start()
    try:
        yield device, robot, relay
    finally:
        robot.stop()
        relay.stop()
        relay_thread.join(5)
        device.disconnect()
        ar_bus.close()
        robot_bus.close()


def test_the_panel_steps_the_pouring_task_through_its_break_states(rig, tmp_path: Path) -> None:
    from playwright.sync_api import sync_playwright

    device, robot, relay = rig
    url = device.bridge.url
    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            tempfile.mkdtemp(dir=tmp_path),
            executable_path=str(CHROMIUM),
            headless=True,
            args=CHROMIUM_ARGS,
            viewport={"width": 1100, "height": 720},
        )
        try:
            page = ctx.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(url)
            page.wait_for_selector("body[data-connected=true]")
            # Homing: the robot finishes its motion, then the break asks for a tap on a beaker
            page.wait_for_selector("body[data-state=homing][data-phase=waiting]")
            assert "tap" in page.inner_text("#prompt")
            assert "beaker_a|beaker_b" in page.inner_text("#expect")
            # a wrong intent: ignored and counted by the task machine
            page.click("#voice-start")
            robot.wait_for(lambda: robot.machine.ignored.counts.get("unexpected") == 1)
            assert robot.machine.state.name == "homing"
            # gaze at beaker_a on the view (a ray straight down in the headset's world), tap
            page.wait_for_function("window.hitlPanel.markerOnPage('beaker_a') !== null")
            x, y = page.evaluate("window.hitlPanel.markerOnPage('beaker_a')")
            page.mouse.click(x, y)
            assert page.inner_text("#gaze") == "beaker_a"
            robot.wait_for(lambda: any(c.kind == IntentKind.GAZE for c in robot.received))
            page.click("#tap")
            # Pick, then Move over the scale: its break waits for 'start'
            page.wait_for_selector("body[data-state=move_over_scale][data-phase=waiting]")
            assert robot.machine.context == {"beaker": "beaker_a"}
            page.fill("#voice-text", "start")
            page.press("#voice-text", "Enter")
            page.wait_for_selector("body[data-state=teleoperation][data-phase=waiting]")
            # the force display and the scale, as the robot core will set them
            device.feedback.set_force_display(ForceDisplay(target=10.0, axis=(1.0, 0.0, 0.0)))
            robot.wrench = np.array([10.4, 0.3, 0.0, 0.0, 0.0, 0.0])
            page.wait_for_selector("#force-bar[data-color=green]")
            fill = page.eval_on_selector("#force-fill", "e => getComputedStyle(e).backgroundColor")
            assert fill == "rgb(22, 163, 74)"
            device.feedback.set_scale(18.2, "g", 20.0, (0.8, 0.0, 0.9))
            page.wait_for_function(
                "document.getElementById('scale-value').textContent.includes('18.2 g')"
            )
            shot = tmp_path / "panel.png"
            page.screenshot(path=str(shot))
            robot.wrench = np.array([12.5, 0.0, 0.0, 0.0, 0.0, 0.0])
            page.wait_for_selector("#force-bar[data-color=red]")
            page.click("#voice-stop")
            # Place back, then Homing again
            page.wait_for_selector("body[data-state=place_back]")
            page.wait_for_selector("body[data-state=homing][data-phase=waiting]")
            assert errors == []
        finally:
            ctx.close()
    assert [h[1:3] for h in robot.machine.history] == [
        ("homing", "pick"),
        ("pick", "move_over_scale"),
        ("move_over_scale", "teleoperation"),
        ("teleoperation", "place_back"),
        ("place_back", "homing"),
    ]
    intents = [
        (str(c.kind), c.value, c.target)
        for c in robot.received
        if c.kind in (IntentKind.VOICE, IntentKind.GESTURE, IntentKind.GAZE)
    ]
    assert intents == [
        ("voice", "start", ""),  # the wrong one
        ("gaze", "", "beaker_a"),  # resolved by the bridge through the registration
        ("gesture", "tap", "beaker_a"),
        ("voice", "start", ""),
        ("voice", "stop", ""),
    ]
    assert robot.intake.rejected.total == 0 and device.rejected.total == 0
    assert robot.machine.ignored.counts == {"unexpected": 1}
    # the screenshot is a drawn page, not a blank one
    img = np.asarray(Image.open(shot).convert("RGB"), dtype=np.float64)
    assert img.shape[0] >= 700 and img.shape[1] >= 1000
    assert img.std() > 30.0
    colours = np.unique(img.reshape(-1, 3).astype(np.uint8), axis=0)
    assert len(colours) > 100
    green = np.all(np.abs(img - [22, 163, 74]) < 8, axis=2).sum()
    assert green > 500  # the force bar and the arrow
