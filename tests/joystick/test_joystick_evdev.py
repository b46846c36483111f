"""evdev: a virtual gamepad through the kernel (uinput) where the kernel allows it, and the
``struct input_event`` bytes through the evdev package's own parser over a pipe."""

from __future__ import annotations

import gzip
import os
import select
import shutil
import struct
from pathlib import Path

import evdev
import pytest
from evdev import AbsInfo, ecodes
from evdev.eventio import EventIO

from devices.joystick.device import JoystickDevice
from devices.joystick.evdev_source import EvdevReader
from devices.joystick.mapping import load_mapping
from hitl.commands import Mode

STICK = AbsInfo(value=0, min=-32768, max=32767, fuzz=16, flat=128, resolution=0)
TRIGGER = AbsInfo(value=0, min=0, max=1023, fuzz=0, flat=0, resolution=0)
AXES = {
    ecodes.ABS_X: STICK,
    ecodes.ABS_Y: STICK,
    ecodes.ABS_RX: STICK,
    ecodes.ABS_RY: STICK,
    ecodes.ABS_Z: TRIGGER,
    ecodes.ABS_RZ: TRIGGER,
}
KEYS = [ecodes.BTN_SOUTH, ecodes.BTN_EAST, ecodes.BTN_NORTH, ecodes.BTN_TL, ecodes.BTN_THUMBR]
DEFAULT = load_mapping()  # the shipped gamepad mapping (evdev code names)


def _dz(b: float, d: float) -> float:
    return max(0.0, abs(b) - d) / (1 - d) * (1 if b >= 0 else -1)


def _stick(raw: int) -> float:
    """A stick value normalised on its absinfo range (−32768..32767)."""
    return (2 * raw - (STICK.max + STICK.min)) / (STICK.max - STICK.min)


def _uinput_unavailable() -> str | None:
    """Why a uinput device cannot be made here, or None."""
    try:
        evdev.UInput({ecodes.EV_KEY: [ecodes.BTN_SOUTH]}, name="hitl-probe").close()
        return None
    except (evdev.UInputError, OSError) as e:
        why = [str(e)]
    config = Path("/proc/config.gz")
    if config.exists():
        with gzip.open(config, "rt") as fh:
            line = next((x.strip() for x in fh if "CONFIG_INPUT_UINPUT" in x), "")
        why.append(f"kernel config: {line or 'no CONFIG_INPUT_UINPUT'}")
    if not Path("/dev/uinput").exists():
        why.append("no /dev/uinput")
    if shutil.which("modprobe") is None or not Path("/lib/modules").exists():
        why.append("no modprobe/modules to load it")
    return "; ".join(why)


UINPUT_REASON = _uinput_unavailable()


def _by_type(out: list) -> dict[str, list]:
    d: dict[str, list] = {}
    for c in out:
        d.setdefault(type(c).__name__, []).append(c)
    return d


@pytest.mark.skipif(UINPUT_REASON is not None, reason=f"uinput unavailable: {UINPUT_REASON}")
def test_a_virtual_gamepad_through_the_kernel():
    """A uinput gamepad with Xbox-layout codes, read through /dev/input/eventN by the evdev
    source and the default mapping; unplugging it drops the output."""
    ui = evdev.UInput(
        {ecodes.EV_ABS: list(AXES.items()), ecodes.EV_KEY: KEYS}, name="hitl-test-pad"
    )
    dev = JoystickDevice(EvdevReader(ui.device.path), DEFAULT)
    try:
        dev.connect()
        fd = dev.source.dev.fd
        out = _by_type(dev.poll(0.0))  # the state read at open
        assert out["BaseWrenchCommand"][0].force.tolist() == [0.0, 0.0]
        ui.write(ecodes.EV_ABS, ecodes.ABS_Y, -20000)
        ui.write(ecodes.EV_KEY, ecodes.BTN_SOUTH, 1)
        ui.syn()
        assert select.select([fd], [], [], 5.0)[0]  # the kernel delivered the frame
        out = _by_type(dev.poll(0.01))
        expect = 30.0 * _dz(-_stick(-20000), max(0.1, STICK.flat / 32767.5))
        assert out["BaseWrenchCommand"][0].force[0] == pytest.approx(expect, rel=1e-9)
        assert [c.mode for c in out["ModeCommand"]] == [Mode.LOCOMOTION]
    finally:
        ui.close()
    assert dev.poll(0.02) == []  # the device node went away: nothing is sent
    assert dev.rejected.counts.get("device_gone") == 1
    dev.disconnect()


class _PipeDevice(EventIO):
    """The reading side of an ``evdev.InputDevice`` on a pipe: evdev's own reader
    (``EventIO.read``, its C ``device_read_many``) parses the bytes; what a real device
    answers by ioctl (ranges, current values, held keys) is given here."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.name = "pipe pad"
        self.values = {code: 0 for code in AXES}
        self.held: list[int] = []

    def capabilities(self, absinfo: bool = True) -> dict:
        return {ecodes.EV_ABS: list(AXES.items()), ecodes.EV_KEY: list(KEYS)}

    def absinfo(self, code: int) -> AbsInfo:
        return AXES[code]._replace(value=self.values[code])

    def active_keys(self) -> list[int]:
        return list(self.held)

    def close(self) -> None:
        pass


INPUT_EVENT = struct.Struct("llHHi")
"""struct input_event on 64-bit Linux: struct timeval (long sec, long usec), u16 type,
u16 code, s32 value: 24 bytes."""


def _ev(kind: int, code: int, value: int, sec: int = 1, usec: int = 0) -> bytes:
    return INPUT_EVENT.pack(sec, usec, kind, code, value)


def _syn(code: int = ecodes.SYN_REPORT) -> bytes:
    return _ev(ecodes.EV_SYN, code, 0)


def test_input_event_bytes_through_evdevs_parser_frames_and_syn_dropped():
    assert INPUT_EVENT.size == 24
    r, w = os.pipe()
    os.set_blocking(r, False)
    pipe = _PipeDevice(r)
    pipe.values[ecodes.ABS_Z] = 0
    pipe.held = [ecodes.BTN_EAST]  # held at open: not a press
    dev = JoystickDevice(EvdevReader(device=pipe), DEFAULT)
    try:
        dev.connect()
        out = _by_type(dev.poll(0.0))
        assert "ModeCommand" not in out and out["BaseWrenchCommand"][0].force.tolist() == [0, 0]
        # a frame counts at its SYN_REPORT, not before
        os.write(w, _ev(ecodes.EV_ABS, ecodes.ABS_X, 32767))
        assert _by_type(dev.poll(0.01))["BaseWrenchCommand"][0].force[1] == 0.0
        os.write(w, _ev(ecodes.EV_KEY, ecodes.BTN_SOUTH, 1) + _syn())
        out = _by_type(dev.poll(0.02))
        assert out["BaseWrenchCommand"][0].force[1] == pytest.approx(-30.0)  # full right
        assert [c.mode for c in out["ModeCommand"]] == [Mode.LOCOMOTION]
        # key repeat (value 2) is not a press
        os.write(w, _ev(ecodes.EV_KEY, ecodes.BTN_SOUTH, 2) + _syn())
        assert "ModeCommand" not in _by_type(dev.poll(0.03))
        # right trigger half down closes the hand halfway (unipolar, 5 % dead-zone)
        os.write(w, _ev(ecodes.EV_ABS, ecodes.ABS_RZ, 767) + _syn())
        u = (2 * 767 / 1023 - 1 + 1) / 2
        assert _by_type(dev.poll(0.04))["HandCommand"][0].closure == pytest.approx(
            (u - 0.05) / 0.95
        )
        # SYN_DROPPED: the frame in flight is dropped up to the next SYN_REPORT and the state
        # is re-read (the kernel's value now: ABS_X back at centre, BTN_NORTH held)
        pipe.values[ecodes.ABS_X] = 0
        pipe.held = [ecodes.BTN_NORTH]
        os.write(w, _ev(ecodes.EV_ABS, ecodes.ABS_Y, -32768) + _syn(ecodes.SYN_DROPPED))
        os.write(w, _ev(ecodes.EV_KEY, ecodes.BTN_EAST, 1) + _syn())
        out = _by_type(dev.poll(0.05))
        assert out["BaseWrenchCommand"][0].force.tolist() == [0.0, 0.0]  # ABS_Y dropped
        assert "ModeCommand" not in out  # neither the dropped press nor the held button
        assert dev.rejected.counts.get("syn_dropped") == 1
        # a read error (the descriptor is gone): no output from then on
        os.close(r)
        r = -1
        assert dev.poll(0.06) == [] and dev.poll(0.07) == []
        assert dev.dropouts and "EBADF" in dev.dropouts[0][1]
    finally:
        dev.disconnect()
        os.close(w)
        if r >= 0:
            os.close(r)
