"""The F/T handle device end to end: frames through the shared decoder into the handle model,
on a python-can virtual bus (and vcan0 where the kernel allows), from CAN logs, from the real
Panda co-manipulation recording, and from the synthetic script; clamp and release."""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

import can
import numpy as np
import pytest

from devices.ft_handle.device import FtHandleConfig, FtHandleDevice, make_ft_handle
from devices.ft_handle.model import HandleConfig, HandleModel, handle_weight_on_sensor
from devices.ft_handle.sources import (
    BusSamples,
    LogSamples,
    MatSamples,
    ScriptedSamples,
    WrenchScript,
    default_script,
)
from hitl.commands import HandleCommand, PoseCommand, TwistCommand
from hitl.device import RobotFeedback, make_device
from hitl.ftcan import FtCanDecoder, Jr3Encoder, SwitchEncoder

DATA = Path(__file__).parents[1] / "data" / "ft"
Q0 = np.array([0.0, 0.0, 0.0, 1.0])
WEIGHT = handle_weight_on_sensor(np.eye(3), 0.47, np.array([0.0, -0.06, 0.0]))


def _drive(dev, seconds: float, dt: float = 0.01, follow: bool = True, t0: float = 0.0):
    """Poll at 100 Hz with a robot that tracks the target perfectly (follow) or stands."""
    pos = np.array([0.5, 0.0, 0.9])
    out = []
    with dev:
        for k in range(int(round(seconds / dt)) + 1):
            t = t0 + k * dt
            dev.observe(RobotFeedback(t=t, ee_pos=pos, ee_quat_xyzw=Q0))
            got = dev.poll(t)
            out += got
            if follow:
                for c in got:
                    if isinstance(c, PoseCommand):
                        pos = c.position
    return out


def _kinds(out, kind):
    return [c for c in out if isinstance(c, kind)]


def test_synthetic_script_through_real_frames() -> None:
    dev = make_device("ft_handle", FtHandleConfig(source="synthetic"))
    out = _drive(dev, 6.0, t0=20.0)
    clamps = _kinds(out, HandleCommand)
    assert [(c.clamped, round(c.stamp - 20.0, 3)) for c in clamps] == [(True, 0.5), (False, 5.0)]
    poses, twists = _kinds(out, PoseCommand), _kinds(out, TwistCommand)
    assert len(poses) == len(twists) > 0
    assert all(20.5 <= p.stamp < 25.0 for p in poses)  # only while clamped
    v = np.array([tw.linear for tw in twists])
    assert np.max(np.linalg.norm(v, axis=1)) <= 0.25 + 1e-12
    push = [tw for tw in twists if 21.8 <= tw.stamp <= 23.0]  # 10 N along +x
    assert all(tw.linear[0] == pytest.approx(0.25) for tw in push)
    lift = [tw for tw in twists if 24.0 <= tw.stamp <= 24.2]  # 8 N along +z
    assert all(tw.linear[2] > 0.2 and abs(tw.linear[0]) < 0.05 for tw in lift)
    assert dev.rejected.total == 0
    # the first target is the measured EE pose: nothing jumps at the clamp
    np.testing.assert_allclose(poses[0].position, [0.5, 0, 0.9], atol=1e-3)


def test_release_stops_the_commands_at_once() -> None:
    script = WrenchScript(
        (
            (0.0, tuple(WEIGHT), True),
            (1.0, tuple(WEIGHT + [15, 0, 0, 0, 0, 0]), True),
            (1.005, tuple(WEIGHT + [15, 0, 0, 0, 0, 0]), False),  # let go mid-poll, pushing
            (2.0, tuple(WEIGHT + [15, 0, 0, 0, 0, 0]), False),
        )
    )
    enc, dec = Jr3Encoder(), FtCanDecoder("jr3")
    dev = FtHandleDevice(ScriptedSamples(script, enc, dec, rate_hz=1000.0), HandleModel())
    out = _drive(dev, 2.0)
    rel = [c for c in _kinds(out, HandleCommand) if not c.clamped][0]
    assert rel.stamp == pytest.approx(1.005)
    # the poll that saw the release (t = 1.01) sends no pose, though samples before it moved
    after = [c for c in out if isinstance(c, PoseCommand | TwistCommand) and c.stamp > 1.0]
    assert after == []
    assert not dev.model.clamped and np.all(dev.model.twist == 0)


def test_a_silent_switch_releases_and_no_feedback_gives_no_output() -> None:
    class _Script(ScriptedSamples):
        def frames_at(self, ts):  # the switch frame stops at 1 s (a cut cable)
            return [m for m in super().frames_at(ts) if ts < 1.0 or m.arbitration_id != 0x050]

    script = WrenchScript(((0.0, tuple(WEIGHT), True), (3.0, tuple(WEIGHT), True)))
    dev = FtHandleDevice(_Script(script, Jr3Encoder(), FtCanDecoder("jr3")), HandleModel(), 0.1)
    out = _drive(dev, 3.0)
    rel = [c for c in _kinds(out, HandleCommand) if not c.clamped]
    assert len(rel) == 1 and 1.0 < rel[0].stamp <= 1.12
    assert dev.rejected.counts == {"switch_timeout": 1}
    assert not [c for c in _kinds(out, PoseCommand) if c.stamp > rel[0].stamp]
    # no feedback from the robot: clamped, but no target to start from
    dev = FtHandleDevice(ScriptedSamples(script, Jr3Encoder(), FtCanDecoder("jr3")))
    with dev:
        got = [c for k in range(100) for c in dev.poll(k * 0.01)]
    assert [type(c) for c in got] == [HandleCommand] and dev.rejected.counts["no_feedback"] > 0


def test_a_sensor_dropout_is_a_command_dropout() -> None:
    class _Gap(ScriptedSamples):
        def frames_at(self, ts):
            frames = super().frames_at(ts)
            return [m for m in frames if not (1.0 <= ts < 1.5 and m.arbitration_id != 0x050)]

    script = WrenchScript(
        (
            (0.0, tuple(WEIGHT + [5, 0, 0, 0, 0, 0]), True),
            (2.0, tuple(WEIGHT + [5, 0, 0, 0, 0, 0]), True),
        )
    )
    out = _drive(FtHandleDevice(_Gap(script, Jr3Encoder(), FtCanDecoder("jr3"))), 2.0)
    stamps = np.array([c.stamp for c in _kinds(out, PoseCommand)])
    assert not np.any((stamps > 1.0) & (stamps < 1.5)) and np.any(stamps > 1.5)


def test_panda_comanipulation_recording_drives_the_admittance() -> None:
    path = DATA / "panda_comanipulation" / "symbol17_rec1.mat"
    src = MatSamples(path)
    cfg = HandleConfig(mass=0.0, force_deadband=0.5, rotation=False, max_lead=None)
    dev = FtHandleDevice(src, HandleModel(cfg))
    out = _drive(dev, 5.6)
    twists = _kinds(out, TwistCommand)
    assert len(twists) > 500 and dev.finished and dev.rejected.total == 0
    from devices.ft_handle.sources import read_mat

    force, _ = read_mat(path)
    # Eq. 4.1 at steady state: v ≈ F_db / D; compare with the recorded force at each stamp
    # (the sensor axes are the EE's: the force, rotated into Σ_EE, keeps its direction here
    # because the sensor's rotation is identity and a pure force gains only a moment)
    k = np.array([int(round(tw.stamp * 1000)) for tw in twists])
    v = np.array([tw.linear for tw in twists])
    moving = np.linalg.norm(v, axis=1) > 0.01
    cos = np.sum(v[moving] * force[k[moving]], axis=1) / (
        np.linalg.norm(v[moving], axis=1) * np.linalg.norm(force[k[moving]], axis=1)
    )
    assert np.median(cos) > 0.9  # the target moves where the human pushes
    assert np.max(np.linalg.norm(v, axis=1)) <= 0.25 + 1e-12
    with pytest.raises(ValueError, match="out of range"):
        MatSamples(path, index=3)


def test_replay_of_a_can_log_with_the_switch(tmp_path: Path) -> None:
    enc, sw = Jr3Encoder(), SwitchEncoder()
    frames = []
    for k in range(1500):  # 3 s at 500 Hz; clamped from 0.5 to 2.5 s, pushing +y 6 N
        t = 100.0 + k * 0.002
        clamped = 0.5 <= t - 100.0 < 2.5
        if k % 10 == 0 or k in (250, 1250):
            frames.append(sw.encode(clamped, t))
        w = WEIGHT + (np.array([0, 6.0, 0, 0, 0, 0]) if clamped else 0)
        frames += enc.encode(w, t)
    with can.Logger(str(tmp_path / "h.asc")) as lg:
        for f in frames:
            lg.on_message_received(f)
    dev = make_ft_handle(FtHandleConfig(source="replay", file=str(tmp_path / "h.asc")))
    out = _drive(dev, 3.1)
    assert [c.clamped for c in _kinds(out, HandleCommand)] == [True, False]
    tw = _kinds(out, TwistCommand)
    assert tw and tw[-1].linear[1] == pytest.approx(0.25)  # 5 N / 20 = 0.25 at the limit
    # a log without switch frames: clamped from its first frame
    with can.Logger(str(tmp_path / "n.log")) as lg:
        for k in range(100):
            for f in enc.encode(WEIGHT, k * 0.002):
                lg.on_message_received(f)
    src = LogSamples(tmp_path / "n.log", FtCanDecoder("jr3"))
    assert not src.has_switch


def _bus_roundtrip(channel: str, interface: str) -> tuple[list, BusSamples]:
    """Frames written by a sender bus on ``channel`` reach the device through its own bus."""
    clock = time.monotonic
    src = BusSamples(can.Bus(interface=interface, channel=channel), FtCanDecoder("jr3"), clock)
    # no switch timeout here: wall-clock gaps on a busy machine are not this test's subject
    dev = FtHandleDevice(src, HandleModel(), switch_timeout=None)
    sender = can.Bus(interface=interface, channel=channel)
    enc, sw = Jr3Encoder(), SwitchEncoder()
    try:
        with dev:
            dev.observe(RobotFeedback(t=0.0, ee_pos=np.array([0.5, 0, 0.9]), ee_quat_xyzw=Q0))
            n = 0
            for _ in range(50):  # unclamped, the weight only: the tare window
                for f in enc.encode(WEIGHT):
                    sender.send(f)
                    n += 1
            sender.send(sw.encode(True))
            n += 1
            for _ in range(50):
                for f in enc.encode(WEIGHT + [0, 0, 6.0, 0, 0, 0]):
                    sender.send(f)
                    n += 1
            assert src.wait_received(n, timeout=10.0)
            out = dev.poll(clock())
    finally:
        sender.shutdown()
    return out, src


def test_live_on_a_python_can_virtual_bus() -> None:
    out, src = _bus_roundtrip(f"hitl-test-{threading.get_ident()}", "virtual")
    assert [c.clamped for c in _kinds(out, HandleCommand)] == [True]
    (tw,) = _kinds(out, TwistCommand)
    assert tw.linear[2] > 0 and abs(tw.linear[0]) < 1e-9  # lifting
    assert src.rejected.total == 0 and src.received == 201


def _vcan0() -> str | None:
    """Why vcan0 cannot be used here, or None if it is up."""
    if Path("/sys/class/net/vcan0").exists():
        return None
    r = subprocess.run(
        ["ip", "link", "add", "dev", "vcan0", "type", "vcan"], capture_output=True, text=True
    )
    if r.returncode != 0:
        err = r.stderr.strip() or "ip failed"
        return f"cannot create vcan0 ({err}; needs root and the kernel's vcan module)"
    subprocess.run(["ip", "link", "set", "up", "vcan0"], check=False)
    return None


def test_live_on_vcan0_socketcan() -> None:
    why = _vcan0()
    if why is not None:
        pytest.skip(why)
    out, src = _bus_roundtrip("vcan0", "socketcan")
    assert len(_kinds(out, TwistCommand)) == 1 and src.rejected.total == 0


def test_config_and_connect_errors() -> None:
    with pytest.raises(ValueError, match="calibration"):
        FtHandleConfig(protocol="ati")
    with pytest.raises(ValueError, match="--file"):
        FtHandleConfig(source="replay")
    dev = make_ft_handle(FtHandleConfig(source="synthetic"))
    dev.connect()
    dev.disconnect()
    from hitl.device import DeviceError

    with pytest.raises((DeviceError, OSError)):
        make_ft_handle(
            FtHandleConfig(source="live", can_interface="socketcan", channel="no-such-can9")
        ).connect()
    assert default_script().duration == 5.5
