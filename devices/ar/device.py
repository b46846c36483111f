"""The AR device (thesis §4.1.2): headset intents in, task and force feedback out.

:class:`ARDevice` implements the :mod:`hitl.device` contract. Its output is
:class:`hitl.commands.IntentCommand` (the ``cmd/intent`` FIFO stream); its three sources feed
the same :class:`~devices.ar.intake.DatagramIntake` with datagram bytes:

* ``live``: the :class:`~devices.ar.bridge.ARBridge` (UDP for a headset, and with
  ``http_port`` the WebSocket panel), in its own thread; intents are stamped on arrival and
  converted to the operator's clock in :meth:`ARDevice.poll`;
* ``replay``: a datagram log (:mod:`devices.ar.datalog`) fed at its recorded receive times
  (× ``speed``), with the registration and targets of its header;
* ``synthetic``: a :class:`~devices.ar.synthetic.ScriptedUser` stepped in :meth:`poll`, which
  also receives the feedback datagrams, so it reacts to the task's prompts.

Feedback (plain values, from any thread) goes through ``device.feedback``, a
:class:`~devices.ar.feedback.FeedbackOutbox`: ``set_task``, ``set_force_display``,
``set_scale``, ``set_text``, ``set_targets``; :meth:`observe` passes the robot's EE pose and
wrench (:class:`hitl.device.RobotFeedback`) to ``set_robot_state``.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections import deque
from dataclasses import dataclass, field

from devices.ar import protocol as p
from devices.ar.bridge import ARBridge, BridgeConfig
from devices.ar.datalog import DatagramLogWriter, LogRecord, read_log
from devices.ar.feedback import FeedbackConfig, FeedbackOutbox
from devices.ar.frames import Y_UP_TO_Z_UP, Frames, Registration, Target, targets_from_file
from devices.ar.intake import DatagramIntake, IntakeConfig
from devices.ar.synthetic import ScriptedUser, parse_script
from hitl.commands import Command, IntentCommand
from hitl.device import Device, DeviceConfig, DeviceError, RobotFeedback, register_device


@dataclass(kw_only=True, frozen=True)
class ARConfig(DeviceConfig):
    """Configuration of the AR device (validated on construction).

    live: ``host`` to bind (127.0.0.1; 0.0.0.0 for a headset on WiFi), ``udp_port`` (0: any
    free port; None: no UDP), ``http_port`` (the panel and its WebSocket; None: off),
    ``feedback_to``: fixed UDP (host, port) feedback destinations. replay: ``file`` (a datagram
    log), ``speed`` (> 0, × real time). synthetic: ``script`` (a name from
    :data:`devices.ar.synthetic.SCRIPTS` or steps, see :func:`~devices.ar.synthetic.parse_script`),
    ``seed``. All: ``registration`` (a JSON file with T_W_H; default: H y-up on W z-up,
    :data:`~devices.ar.frames.Y_UP_TO_Z_UP`), ``targets`` and ``targets_file`` (named targets in
    W), ``log`` (write a datagram log, live and synthetic), ``intake`` and ``feedback`` (see
    their classes)."""

    host: str = "127.0.0.1"
    udp_port: int | None = 9871
    http_port: int | None = None
    feedback_to: tuple[tuple[str, int], ...] = ()
    file: str | None = None
    speed: float = 1.0
    script: str = "pouring"
    seed: int = 0
    registration: str | None = None
    targets: tuple[Target, ...] = ()
    targets_file: str | None = None
    log: str | None = None
    intake: IntakeConfig = field(default_factory=IntakeConfig)
    feedback: FeedbackConfig = field(default_factory=FeedbackConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.source == "replay" and not self.file:
            raise ValueError("AR replay needs a datagram log (--file LOG.arlog.jsonl)")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"AR replay speed {self.speed} must be > 0")
        if self.source == "synthetic":
            parse_script(self.script)
        if self.source == "live":
            BridgeConfig(
                host=self.host,
                udp_port=self.udp_port,
                http_port=self.http_port,
                feedback_to=self.feedback_to,
            )


@register_device("ar", ARConfig)
class ARDevice(Device):
    """Headset intents → :class:`IntentCommand` (module docstring)."""

    name = "ar"
    output_types = (IntentCommand,)

    def __init__(self, config: ARConfig) -> None:
        super().__init__()
        self.cfg = config
        reg = Registration.from_file(config.registration) if config.registration else Y_UP_TO_Z_UP
        targets = tuple(config.targets)
        if config.targets_file:
            targets += targets_from_file(config.targets_file)
        self.frames = Frames(reg, targets)
        self.intake = DatagramIntake(config.intake, self.frames)
        self.rejected = self.intake.rejected
        self.feedback = FeedbackOutbox(config.feedback, self.frames)
        self.intent_ready = threading.Event()
        """Set when live intents are waiting for :meth:`poll` (a relay may wait on it)."""
        self.bridge: ARBridge | None = None
        self.user: ScriptedUser | None = None
        self.log: DatagramLogWriter | None = None
        self.log_skipped = 0
        """Replay: log lines that could not be read."""
        self._queue: deque[IntentCommand] = deque()
        self._records: list[LogRecord] = []
        self._next = 0
        self._t0: float | None = None
        self._fb_sender = p.Sender("synthetic-bridge")

    # -------------------------------------------------------------- life cycle
    def _open(self) -> None:
        c = self.cfg
        if c.source == "replay":
            assert c.file is not None
            header, records, self.log_skipped = read_log(c.file)
            self.frames.registration = header.registration
            if not c.targets and not c.targets_file:
                self.frames.targets.replace(header.targets)
            self._records = [r for r in records if r.dir == "in"]
            return
        if c.log:
            self.log = DatagramLogWriter(
                c.log, self.frames.registration, self.frames.targets.targets, {"source": c.source}
            )
        if c.source == "synthetic":
            self.user = ScriptedUser(parse_script(c.script), seed=c.seed)
            return
        self.bridge = ARBridge(
            BridgeConfig(
                host=c.host, udp_port=c.udp_port, http_port=c.http_port, feedback_to=c.feedback_to
            ),
            self.intake,
            self.feedback,
            self._sink,
            self.log,
        )
        try:
            self.bridge.start()
        except DeviceError:
            self.bridge = None
            if self.log is not None:
                self.log.close()
            raise

    def _close(self) -> None:
        if self.bridge is not None:
            self.bridge.stop()
            self.bridge = None
        if self.log is not None:
            self.log.close()
            self.log = None

    def _sink(self, intents: list[IntentCommand]) -> None:
        self._queue.extend(intents)
        self.intent_ready.set()

    # -------------------------------------------------------------------- loop
    def poll(self, t: float) -> list[Command]:
        """The intents that arrived up to operator time ``t`` (s), stamped on its clock."""
        if self.cfg.source == "live":
            return list(self._poll_live(t))
        if self.cfg.source == "replay":
            return list(self._poll_replay(t))
        return list(self._poll_synthetic(t))

    def _poll_live(self, t: float) -> list[IntentCommand]:
        if self.bridge is None:
            return []
        self.intent_ready.clear()
        now = self.bridge.now()
        out = []
        while self._queue:
            c = self._queue.popleft()
            out.append(dataclasses.replace(c, stamp=max(0.0, t - (now - c.stamp))))
        return out

    def _poll_replay(self, t: float) -> list[IntentCommand]:
        if self._t0 is None:
            self._t0 = t
        t0, speed = self._t0, self.cfg.speed
        tl = (t - t0) * speed
        out: list[IntentCommand] = []
        while self._next < len(self._records) and self._records[self._next].t <= tl:
            r = self._records[self._next]
            self._next += 1
            out.extend(self.intake.feed(r.data, r.t, r.peer).intents)
        out.extend(self.intake.check(tl))
        return [dataclasses.replace(c, stamp=t0 + c.stamp / speed) for c in out]

    def _poll_synthetic(self, t: float) -> list[IntentCommand]:
        user = self.user
        if user is None:
            return []
        out: list[IntentCommand] = []
        for data in user.step(t):
            if self.log is not None:
                self.log.record(t, "in", "synthetic", user.session, data)
            fed = self.intake.feed(data, t, user.session)
            out.extend(fed.intents)
            if fed.ack is not None:
                self._deliver(fed.ack, t)
        out.extend(self.intake.check(t))
        for body in self.feedback.due(t):
            self._deliver(body, t)
        return out

    def _deliver(self, body: p.Body, t: float) -> None:
        assert self.user is not None
        data = self._fb_sender.encode(body, t)
        if self.log is not None:
            self.log.record(t, "out", "synthetic", self.user.session, data)
        self.user.receive(data)

    def observe(self, feedback: RobotFeedback) -> None:
        """The robot's EE pose and wrench → the ``state`` feedback and the force arrow."""
        if feedback.ee_pos is not None and feedback.ee_quat_xyzw is not None:
            self.feedback.set_robot_state(
                feedback.t, feedback.ee_pos, feedback.ee_quat_xyzw, feedback.wrench
            )

    @property
    def finished(self) -> bool:
        if self.cfg.source == "replay":
            return self._t0 is not None and self._next >= len(self._records)
        if self.cfg.source == "synthetic":
            return self.user is not None and self.user.finished
        return False
