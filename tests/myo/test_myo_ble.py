"""The Myo gesture link: classifier-event bytes from myohw.h, and the live device driven over
the real bleak code path by a fake peripheral that sends real indication/notification bytes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices.myo.device import MyoDevice
from devices.myo.protocol import (
    CLASSIFIER_EVENT_CHAR,
    COMMAND_CHAR,
    EMG_CHARS,
    Arm,
    ClassifierEvent,
    ClassifierEventType,
    Pose,
    XDirection,
    encode_classifier_event,
    encode_emg_notification,
    parse_classifier_event,
    set_mode_command,
    sleep_mode_command,
    unlock_command,
)
from devices.myo.sources import LiveMyoGestures, synthetic_model
from devices.myo.synthetic import GestureScript, synthetic_emg

E = ClassifierEventType


def test_command_bytes_follow_myohw() -> None:
    assert CLASSIFIER_EVENT_CHAR == "d5060103-a904-deb9-4748-2c7f4a124842"
    # set mode {emg raw, imu none, classifier enabled}
    assert set_mode_command(0x03, 0x00, 0x01) == b"\x01\x03\x03\x00\x01"
    assert unlock_command() == b"\x0a\x01\x02"  # unlock, payload 1, hold
    assert sleep_mode_command() == b"\x09\x01\x01"  # set sleep mode, never sleep


def test_classifier_event_bytes() -> None:
    # type pose (3), pose u16 little-endian: fist = 01 00; firmware sends 6 bytes
    assert parse_classifier_event(b"\x03\x01\x00\x00\x00\x00").pose is Pose.FIST
    assert parse_classifier_event(b"\x03\x05\x00").pose is Pose.DOUBLE_TAP
    assert parse_classifier_event(b"\x03\xff\xff").pose is Pose.UNKNOWN
    ev = parse_classifier_event(b"\x01\x02\x01\x00\x00\x00")  # synced, left arm, toward wrist
    assert ev.type is E.ARM_SYNCED and ev.arm is Arm.LEFT
    assert ev.x_direction is XDirection.TOWARD_WRIST
    assert parse_classifier_event(b"\x05\x00\x00").type is E.LOCKED
    for bad in (b"", b"\x03\x01", b"\x09\x00\x00", b"\x03\x07\x00"):
        with pytest.raises(ValueError):
            parse_classifier_event(bad)
    for pose in Pose:
        ev = ClassifierEvent(E.POSE, pose=pose)
        assert parse_classifier_event(encode_classifier_event(ev)) == ev
    assert Pose.WAVE_OUT.label == "wave_out"


class FakeMyo:
    """Stand-in for bleak.BleakClient: records writes, keeps the notify callbacks, delivers
    real Myo bytes to them."""

    def __init__(self, address: str) -> None:
        self.address = address
        self.writes: list[bytes] = []
        self.callbacks: dict[str, object] = {}
        self.connected = False

    async def connect(self) -> None:
        self.connected = True

    async def write_gatt_char(self, uuid: str, data: bytes, response: bool = False) -> None:
        assert uuid == COMMAND_CHAR
        self.writes.append(bytes(data))

    async def start_notify(self, uuid: str, cb) -> None:
        self.callbacks[uuid] = cb

    async def stop_notify(self, uuid: str) -> None:
        self.callbacks.pop(uuid)

    async def disconnect(self) -> None:
        self.connected = False

    def indicate(self, data: bytes) -> None:
        self.callbacks[CLASSIFIER_EVENT_CHAR](CLASSIFIER_EVENT_CHAR, bytearray(data))

    def emg(self, payloads: list[bytes]) -> None:
        for k, p in enumerate(payloads):
            self.callbacks[EMG_CHARS[k % 4]](EMG_CHARS[k % 4], bytearray(p))


def _pose(p: Pose) -> bytes:
    return encode_classifier_event(ClassifierEvent(E.POSE, pose=p))


def _ev(k: ClassifierEventType, **kw) -> bytes:
    return encode_classifier_event(ClassifierEvent(k, **kw))


def test_onboard_classifier_over_a_fake_peripheral() -> None:
    fakes: list[FakeMyo] = []
    now = [0.0]

    def factory(addr: str) -> FakeMyo:
        fakes.append(FakeMyo(addr))
        return fakes[-1]

    src = LiveMyoGestures("AA:BB", lambda: now[0], mode="onboard", client_factory=factory)
    dev = MyoDevice(src)
    with dev:
        f = fakes[0]
        assert f.writes == [b"\x09\x01\x01", b"\x01\x03\x00\x00\x01", b"\x0a\x01\x02"]
        assert set(f.callbacks) == {CLASSIFIER_EVENT_CHAR}
        f.indicate(_pose(Pose.FIST))  # before the arm sync: dropped
        now[0] = 1.0
        f.indicate(_ev(E.ARM_SYNCED, arm=Arm.RIGHT, x_direction=XDirection.TOWARD_ELBOW))
        now[0] = 2.0
        f.indicate(_pose(Pose.DOUBLE_TAP))
        f.indicate(_pose(Pose.DOUBLE_TAP))  # the same pose again: one gesture, one event
        now[0] = 3.0
        f.indicate(_pose(Pose.REST))
        now[0] = 4.0
        f.indicate(_ev(E.LOCKED))
        f.indicate(_pose(Pose.WAVE_IN))  # locked: dropped
        f.indicate(_ev(E.UNLOCKED))
        now[0] = 5.0
        f.indicate(_pose(Pose.FIST))
        f.indicate(b"\x03\x01")  # truncated
        f.indicate(b"\x42\x00\x00")  # unknown type
        now[0] = 5.5
        f.indicate(_ev(E.ARM_UNSYNCED))
        f.indicate(_pose(Pose.WAVE_OUT))  # off the arm: dropped
        out = dev.poll(10.0)
        # the arm sync re-sent unlock hold from the notification thread
        assert f.writes.count(b"\x0a\x01\x02") == 2
    assert [(o.pose, o.stamp) for o in out] == [("double_tap", 2.0), ("fist", 5.0)]
    assert all(o.confidence == 1.0 for o in out)
    assert dev.rejected.counts == {"arm_unsynced": 2, "repeat": 1, "locked": 1, "malformed": 2}
    assert not f.connected
    assert f.writes[-2:] == [b"\x01\x03\x00\x00\x00", b"\x09\x01\x00"]


def test_project_classifier_on_raw_emg_over_a_fake_peripheral() -> None:
    fakes: list[FakeMyo] = []
    model = synthetic_model(seed=1)
    script = GestureScript((("rest", 1.0), ("wave_in", 1.0), ("rest", 1.0), ("fist", 1.0)))
    _, x, _ = synthetic_emg(script, seed=7)
    x = x[: len(x) // 2 * 2].astype(int)
    payloads = [encode_emg_notification(x[k : k + 2]) for k in range(0, len(x), 2)]
    payloads.insert(3, b"\x00" * 15)  # a short notification
    src = LiveMyoGestures(
        "AA:BB",
        lambda: 100.0,
        mode="emg",
        model=model,
        unlock="none",
        client_factory=lambda a: fakes.append(FakeMyo(a)) or fakes[-1],
    )
    with MyoDevice(src) as dev:
        f = fakes[0]
        assert f.writes == [b"\x09\x01\x01", b"\x01\x03\x03\x00\x01"]
        assert set(f.callbacks) == {CLASSIFIER_EVENT_CHAR, *EMG_CHARS}
        f.indicate(_pose(Pose.DOUBLE_TAP))  # the onboard pose is ignored in this mode
        f.emg(payloads)
        out = [o for k in range(500) for o in dev.poll(100.0 + 0.01 * k)]
    assert [o.pose for o in out] == ["wave_in", "fist"]
    # a decision needs 3 of 5 votes of 200 ms windows: within 0.4 s of each onset
    for o, onset in zip(out, (1.0, 3.0), strict=True):
        assert 0.0 < o.stamp - (100.0 + onset) < 0.4
        assert 0.7 <= o.confidence <= 1.0
    assert dev.rejected.counts == {"emg_malformed": 1}
    assert np.isfinite([o.stamp for o in out]).all()


@settings(max_examples=150, deadline=None)
@given(st.lists(st.binary(min_size=0, max_size=24), max_size=30))
def test_fuzzed_indications_never_crash(payloads: list[bytes]) -> None:
    src = LiveMyoGestures(
        "AA:BB", lambda: 1.0, mode="onboard", unlock="none", client_factory=FakeMyo
    )
    for p in payloads:
        src.handle_classifier(None, bytearray(p))  # the BLE callback never raises
    out = src.events_until(2.0)
    assert all(
        o.pose in ("fist", "wave_in", "wave_out", "fingers_spread", "double_tap") for o in out
    )
    assert src.indications + src.rejected.counts.get("malformed", 0) == len(payloads)
