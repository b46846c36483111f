"""The AR bridge over real sockets on loopback: UDP round trip to the bus, bad datagrams,
a silent headset, the WebSocket transport and the panel's files."""

from __future__ import annotations

import json
import queue
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from websockets.sync.client import connect as ws_connect

from devices.ar import protocol as p
from devices.ar.device import ARConfig, ARDevice
from devices.ar.frames import Target
from devices.ar.intake import IntakeConfig
from hitl.bus import Bus, BusConfig
from hitl.commands import IntentCommand, IntentKind
from hitl.device import DeviceError, RobotFeedback
from hitl.record.recorder import Recorder
from hitl.relay import DeviceRelay
from hitl.validation import CommandIntake

ROOT = Path(__file__).resolve().parents[2]
TARGETS = (Target("beaker_a", (0.6, 0.2, 0.8), 0.05), Target("beaker_b", (0.6, -0.2, 0.8), 0.05))


class UdpHeadset:
    """A stand-in for the HoloLens app: a UDP socket speaking the protocol's bytes."""

    def __init__(self, bridge_addr: tuple[str, int], session: str = "hl2-test") -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.addr = bridge_addr
        self.sender = p.Sender(session)
        self.t0 = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self.t0 + 500.0  # the headset's clock is not the bridge's

    def send(self, body: p.Body, *, t: float | None = None) -> int:
        self.sock.sendto(self.sender.encode(body, self.now() if t is None else t), self.addr)
        return self.sender.seq

    def raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.addr)

    def until(self, pred, timeout: float = 10.0) -> list[p.Message]:
        """Receive feedback until ``pred(msg)`` holds; everything received meanwhile."""
        got: list[p.Message] = []
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.sock.settimeout(max(0.01, end - time.monotonic()))
            try:
                data, _ = self.sock.recvfrom(65536)
            except TimeoutError:
                break
            msg = p.parse(data, to="headset")
            got.append(msg)
            if pred(msg):
                return got
        raise AssertionError(f"feedback never came; got {[m.type for m in got]}")

    def close(self) -> None:
        self.sock.close()


def _acked(seq: int):
    return lambda m: m.type == "ack" and m.body.ack == seq


def _live(**intake: float) -> ARDevice:
    d = ARDevice(
        ARConfig(
            source="live",
            udp_port=0,
            http_port=0,
            targets=TARGETS,
            intake=IntakeConfig(**intake),  # type: ignore[arg-type]
        )
    )
    d.connect()
    return d


@pytest.fixture()
def live() -> Iterator[ARDevice]:
    """A live bridge whose timing limits a busy machine cannot reach by accident (stale after
    2 s, silent after 10 s); the rules themselves are tested on a simulated clock."""
    d = _live(stale_after=2.0, silent_after=10.0)
    yield d
    d.disconnect()


def _drain(d: ARDevice, until, timeout: float = 10.0) -> list[IntentCommand]:
    out: list[IntentCommand] = []
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        d.intent_ready.wait(0.05)
        out += d.poll(time.monotonic())
        if until(out):
            return out
    raise AssertionError(f"intents never came: {out}")


def test_udp_intents_reach_the_bus_validated_and_feedback_comes_back(
    live: ARDevice, endpoint: str, tmp_path: Path
) -> None:
    robot_bus = Bus(BusConfig.robot_default(endpoint), node="robot")
    relay_bus = Bus(BusConfig.client_default(endpoint), node="ar")
    got: queue.Queue = queue.Queue()
    intake = CommandIntake()
    robot_bus.subscribe_callback(
        "hitl/moca/cmd/intent",
        lambda s: got.put(intake.accept("intent", s.payload.to_bytes(), s.attachment.to_bytes())),
    )
    relay = DeviceRelay(relay_bus, live)
    th = threading.Thread(target=relay.run, daemon=True)
    th.start()
    hs = UdpHeadset(live.bridge.udp_address)
    mcap = tmp_path / "intents.mcap"
    rec = Recorder(robot_bus, mcap, key_expr="hitl/moca/cmd/intent").start()
    try:
        live.feedback.set_task(
            "pouring",
            "homing",
            "waiting",
            "tap a beaker",
            (p.Expected("gesture", "tap", ("beaker_a", "beaker_b")),),
        )
        live.observe(
            RobotFeedback(
                t=3.0,
                ee_pos=np.array([0.5, 0.0, 0.9]),
                ee_quat_xyzw=np.array([0.0, 0.0, 0.0, 1.0]),
                wrench=np.array([0.0, 0.0, -4.0, 0.0, 0.0, 0.0]),
            )
        )
        seq = hs.send(p.Gesture("tap", "beaker_b"))
        fb = hs.until(_acked(seq))
        seq = hs.send(p.Voice("start", 0.91))
        fb += hs.until(_acked(seq))
        fb += hs.until(lambda m: m.type == "heartbeat")  # the last of the first tick's messages
        types = {m.type for m in fb}
        assert {"ack", "task", "holograms", "heartbeat", "state"} <= types
        task = next(m.body for m in fb if m.type == "task")
        assert task.state == "homing" and task.expect[0].targets == ("beaker_a", "beaker_b")
        state = next(m.body for m in fb if m.type == "state")
        # W's -z force is H's -y (the default registration: H y-up on W z-up)
        np.testing.assert_allclose(state.force, (0.0, -4.0, 0.0), atol=1e-9)
        assert all(m.session == fb[0].session for m in fb)
        arrived: list[IntentCommand] = []
        while not any(c.kind == IntentKind.VOICE for c in arrived):
            c = got.get(timeout=10)
            assert c is not None, intake.last_error
            arrived.append(c)
        kinds = [(str(c.kind), c.value, c.target) for c in arrived if c.kind != "heartbeat"]
        assert kinds == [
            ("presence", "present", ""),
            ("gesture", "tap", "beaker_b"),
            ("voice", "start", ""),
        ]
        voice = arrived[-1]
        assert voice.device == "hl2-test" and voice.device_seq == 2
        assert voice.confidence == pytest.approx(0.91)
        assert intake.rejected.total == 0
        assert rec.wait_for(len(arrived), 10.0)
        rec.stop()
        # the intents are in the MCAP session with their ROS 2 schema
        with mcap.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            recorded = [
                (sch.name, ch.topic, msg.kind, msg.value, msg.target)
                for sch, ch, _, msg in reader.iter_decoded_messages()
            ]
        assert [r[2:] for r in recorded if r[2] != "heartbeat"] == kinds
        assert {r[:2] for r in recorded} == {("hitl_msgs/msg/Intent", "/hitl/moca/cmd/intent")}
    finally:
        relay.stop()
        th.join(5)
        hs.close()
        relay_bus.close()
        robot_bus.close()


def test_bad_udp_datagrams_are_rejected_counted_and_the_bridge_goes_on(live) -> None:
    hs = UdpHeadset(live.bridge.udp_address, "hl2-bad")
    try:
        seq = hs.send(p.Heartbeat())
        hs.send(p.Voice("next", 0.9))
        hs.until(_acked(seq + 1))
        hs.raw(b"{" + b" " * 5000 + b"}")  # oversized
        hs.raw(b"\x00\x01garbage")  # unparsable
        hs.raw(json.dumps({"v": 9, "type": "voice", "seq": 50, "t": 1, "session": "x"}).encode())
        hs.raw(json.dumps({"v": 1, "type": "fly", "seq": 51, "t": 1, "session": "x"}).encode())
        stale = hs.send(p.Voice("stop", 0.9), t=hs.now() - 5.0)  # sent 5 s ago
        hs.sender.seq = 1  # a repeat of an old sequence number
        old = hs.send(p.Voice("stop", 0.9))
        hs.sender.seq = 100
        good = hs.send(p.Voice("home", 0.9))
        fb = hs.until(_acked(good))
        acks = {m.body.ack: m.body for m in fb if m.type == "ack"}
        assert acks[50].reason == "wrong_version" and acks[51].reason == "unknown_type"
        assert acks[stale] == p.Ack(stale, False, "stale")
        assert acks[old] == p.Ack(old, False, "out_of_order")
        assert acks[good] == p.Ack(good, True, "")
        assert live.rejected.counts == {
            "oversized": 1,
            "unparsable": 1,
            "wrong_version": 1,
            "unknown_type": 1,
            "stale": 1,
            "out_of_order": 1,
        }
        voices = [
            c.value
            for c in _drain(live, lambda o: any(c.value == "home" for c in o))
            if c.kind == IntentKind.VOICE
        ]
        assert voices == ["next", "home"]
    finally:
        hs.close()


def test_a_silent_headset_is_reported_lost_and_present_when_it_speaks_again() -> None:
    live = _live(silent_after=0.5)
    hs = UdpHeadset(live.bridge.udp_address)
    try:
        hs.send(p.Heartbeat())
        presence = [
            c
            for c in _drain(live, lambda o: any(c.value == "lost" for c in o))
            if c.kind == IntentKind.PRESENCE
        ]
        assert [c.value for c in presence] == ["present", "lost"]
        hs.send(p.Heartbeat())
        back = _drain(live, lambda o: any(c.value == "present" for c in o))
        assert [c.value for c in back if c.kind == IntentKind.PRESENCE] == ["present"]
    finally:
        hs.close()
        live.disconnect()


def test_the_websocket_speaks_the_same_messages_and_serves_the_panel(live) -> None:
    host, port = live.bridge.http_address
    base = f"http://{host}:{port}"
    page = urllib.request.urlopen(base + "/", timeout=10)
    assert page.headers["Content-Type"].startswith("text/html")
    assert b'src="panel.js"' in page.read()
    js = urllib.request.urlopen(base + "/panel.js", timeout=10)
    assert js.headers["Content-Type"].startswith("text/javascript") and b"WebSocket" in js.read()
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(base + "/../../etc/passwd", timeout=10)
    assert err.value.code == 404
    sender = p.Sender("ws-test")
    with ws_connect(f"ws://{host}:{port}/ws", open_timeout=10) as ws:
        ws.send(sender.encode(p.Voice("start", 0.99), 1.0).decode())
        ws.send("x" * 5000)  # oversized: counted, the connection stays
        ws.send(sender.encode(p.Gesture("tap", "beaker_a"), 1.1).decode())
        seen: list[p.Message] = []
        while not (
            any(m.type == "ack" and m.body.ack == 2 for m in seen)
            and any(m.type == "heartbeat" for m in seen)
        ):
            seen.append(p.parse(ws.recv(timeout=10), to="headset"))
        assert [m.body.ack for m in seen if m.type == "ack"] == [1, 2]
    assert live.rejected.counts == {"oversized": 1}
    got = _drain(live, lambda o: any(c.kind == IntentKind.GESTURE for c in o))
    assert [(str(c.kind), c.value, c.target) for c in got if c.kind in ("voice", "gesture")] == [
        ("voice", "start", ""),
        ("gesture", "tap", "beaker_a"),
    ]
    assert live.bridge.stats.received["ws"] == 3


def test_a_port_in_use_is_a_one_line_error(live) -> None:
    port = live.bridge.udp_address[1]
    other = ARDevice(ARConfig(source="live", udp_port=port))
    with pytest.raises(DeviceError, match="cannot bind"):
        other.connect()
    assert not other.is_connected
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "hitl.cli",
            "ar",
            "panel",
            "--udp-port",
            str(port),
            "--http-port",
            "0",
            "--duration",
            "1",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hitl: AR bridge: cannot bind"), r.stderr
