"""Myo raw-EMG BLE protocol (myohw.h): parser on real-format bytes, bleak code path on a fake
peripheral that delivers real notification bytes to the same handler."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
from _emg_data import MYO_TXT

from devices.emg.calibration import EmgCalibration
from devices.emg.device import EmgLiveMyo
from devices.emg.myo_ble import (
    COMMAND_CHAR,
    EMG_CHARS,
    MyoEmgReceiver,
    encode_emg_notification,
    parse_emg_notification,
    set_mode_command,
)


def _real_myo_samples() -> np.ndarray:
    rows = [list(map(int, ln.split(","))) for ln in MYO_TXT.read_text().splitlines() if ln]
    return np.array(rows)[:, :8]  # 8 int8 channels (last column is the gesture label)


def test_uuids_and_set_mode_bytes_follow_myohw() -> None:
    assert COMMAND_CHAR == "d5060401-a904-deb9-4748-2c7f4a124842"
    assert EMG_CHARS[0] == "d5060105-a904-deb9-4748-2c7f4a124842"
    assert EMG_CHARS[3] == "d5060405-a904-deb9-4748-2c7f4a124842"
    # myohw_command_set_mode_t: set_mode 0x01, payload 3, emg raw 0x03, imu none, classifier off
    assert set_mode_command() == b"\x01\x03\x03\x00\x00"


def test_parse_real_recorded_samples_roundtrip() -> None:
    s = _real_myo_samples()[:200]
    assert s.min() >= -128 and s.max() <= 127
    for k in range(0, 200, 2):
        payload = encode_emg_notification(s[k : k + 2])
        assert len(payload) == 16
        # int8 two's complement, sample1 then sample2, channel order 0..7
        assert payload[0] == s[k, 0] & 0xFF and payload[8] == s[k + 1, 0] & 0xFF
        np.testing.assert_array_equal(parse_emg_notification(payload), s[k : k + 2])


def test_handwritten_bytes() -> None:
    raw = bytes([0x7F, 0x80, 0xFF, 0x00, 1, 2, 3, 4, 0xFE, 5, 6, 7, 8, 9, 10, 11])
    s = parse_emg_notification(raw)
    assert s[0].tolist() == [127, -128, -1, 0, 1, 2, 3, 4]
    assert s[1].tolist() == [-2, 5, 6, 7, 8, 9, 10, 11]


@pytest.mark.parametrize("bad", [b"", b"\x00" * 15, b"\x00" * 17, b"\x00" * 20])
def test_malformed_rejected_and_counted(bad: bytes) -> None:
    with pytest.raises(ValueError):
        parse_emg_notification(bad)
    rx = MyoEmgReceiver(clock=lambda: 0.0)
    rx.handle_notification(None, bytearray(bad))
    assert rx.rejected == {"malformed": 1}
    assert rx.read_until(1e9)[0].size == 0


def test_receiver_timestamps_at_200hz() -> None:
    rx = MyoEmgReceiver(clock=lambda: 10.0)
    s = _real_myo_samples()[:20]
    for k in range(0, 20, 2):
        rx.handle_notification(None, bytearray(encode_emg_notification(s[k : k + 2])))
    t, x = rx.read_until(100.0)
    np.testing.assert_allclose(np.diff(t), 1 / 200)
    assert t[0] == 10.0
    np.testing.assert_array_equal(x, s)


class FakeMyoPeripheral:
    """Stand-in for bleak.BleakClient: records GATT writes, keeps the notify callbacks and
    delivers real Myo notification bytes to them (round-robin over the 4 EMG characteristics)."""

    def __init__(self, address: str) -> None:
        self.address = address
        self.writes: list[tuple[str, bytes]] = []
        self.callbacks: dict[str, object] = {}
        self.connected = False

    async def connect(self) -> None:
        self.connected = True

    async def write_gatt_char(self, uuid: str, data: bytes, response: bool = False) -> None:
        self.writes.append((uuid, bytes(data)))

    async def start_notify(self, uuid: str, cb) -> None:
        self.callbacks[uuid] = cb

    async def stop_notify(self, uuid: str) -> None:
        self.callbacks.pop(uuid, None)

    async def disconnect(self) -> None:
        self.connected = False

    def deliver(self, payloads: list[bytes]) -> None:
        for k, p in enumerate(payloads):
            uuid = EMG_CHARS[k % 4]
            self.callbacks[uuid](uuid, bytearray(p))


def test_live_device_over_fake_ble_peripheral() -> None:
    fakes: list[FakeMyoPeripheral] = []

    def factory(addr: str) -> FakeMyoPeripheral:
        fakes.append(FakeMyoPeripheral(addr))
        return fakes[-1]

    cal = EmgCalibration(("pod0", "pod4"), (1.0, 1.0), (30.0, 30.0), "count")
    dev = EmgLiveMyo(
        "AA:BB:CC:DD:EE:FF", cal, clock=lambda: 0.0, channels=(0, 4), client_factory=factory
    )
    with dev:
        fake = fakes[0]
        assert fake.connected
        assert fake.writes[0] == (COMMAND_CHAR, b"\x01\x03\x03\x00\x00")
        assert set(fake.callbacks) == set(EMG_CHARS)
        s = _real_myo_samples()[:1000]  # 5 s of real fist-gesture EMG
        payloads = [encode_emg_notification(s[k : k + 2]) for k in range(0, 1000, 2)]
        payloads.insert(7, b"\x01\x02\x03")  # a malformed notification in the stream
        fake.deliver(payloads)
        outs = [o for k in range(500) for o in dev.poll(k / 100)]
        assert dev.rejected.get("myo_malformed") == 1
        assert len(outs) == 500
        for o in outs:
            K = o.command.stiffness
            assert np.allclose(K, K.T) and np.linalg.eigvalsh(K).min() > 0
    assert not fake.connected
    assert fake.writes[-1] == (COMMAND_CHAR, b"\x01\x03\x00\x00\x00")  # EMG off at close


def test_bleak_is_the_real_client() -> None:
    bleak = pytest.importorskip("bleak")
    assert asyncio.iscoroutinefunction(bleak.BleakClient.start_notify)
    assert asyncio.iscoroutinefunction(bleak.BleakClient.write_gatt_char)
