"""The joystick API's ``struct js_event`` through the real reader, over a pipe and a FIFO:
the byte layout, INIT state, presses, partial reads, and a writer that goes away."""

from __future__ import annotations

import os
import struct
import sys

import numpy as np
import pytest

from devices.joystick.device import JoystickDevice
from devices.joystick.js_api import (
    JS_EVENT,
    JS_EVENT_AXIS,
    JS_EVENT_BUTTON,
    JS_EVENT_INIT,
    JsReader,
    pack_js_event,
    unpack_js_events,
)
from devices.joystick.mapping import parse_mapping
from hitl.commands import BaseWrenchCommand, HandCommand, Mode, ModeCommand

# numbered controls: the names a js device has when the kernel's axis/button maps are absent
MAPPING = parse_mapping(
    {
        "force": 40.0,
        "dead_zone": 0.1,
        "axes": {
            "axis1": {"target": "x", "scale": -1.0},
            "axis0": {"target": "y", "scale": -1.0},
            "axis5": {"target": "hand", "range": "unipolar", "dead_zone": 0.0},
        },
        "buttons": {"button0": {"mode": "locomotion"}, "button1": {"mode": "manipulation"}},
    },
    "test mapping",
)


def test_js_event_is_8_bytes_u32_time_s16_value_u8_type_u8_number_native_order():
    assert JS_EVENT.size == 8
    raw = pack_js_event(0x01020304, -2, JS_EVENT_AXIS | JS_EVENT_INIT, 5)
    time_b = (0x01020304).to_bytes(4, sys.byteorder)
    value_b = (-2).to_bytes(2, sys.byteorder, signed=True)
    assert raw == time_b + value_b + bytes([0x82, 5])
    assert struct.calcsize("=IhBB") == 8  # no padding in struct js_event
    events, rest = unpack_js_events(raw + raw[:3])
    assert events == [(0x01020304, -2, 0x82, 5)] and rest == raw[:3]
    assert (JS_EVENT_BUTTON, JS_EVENT_AXIS, JS_EVENT_INIT) == (0x01, 0x02, 0x80)


def _poll(dev: JoystickDevice, t: float) -> dict[str, list]:
    out: dict[str, list] = {}
    for c in dev.poll(t):
        out.setdefault(type(c).__name__, []).append(c)
    return out


def _dz(b: float, d: float = 0.1) -> float:
    """The mapping's dead-zone (devices/joystick/mapping.py) on a normalised value."""
    return float(np.sign(b) * max(0.0, abs(b) - d) / (1 - d))


def _init_burst(stick_y: int = 0, button0: int = 0) -> bytes:
    """What joydev writes at open: one INIT event per axis (6) and button (2)."""
    b = b"".join(
        pack_js_event(1000, stick_y if n == 1 else (-32767 if n == 5 else 0), 0x82, n)
        for n in range(6)
    )
    return b + pack_js_event(1000, button0, 0x81, 0) + pack_js_event(1000, 0, 0x81, 1)


def test_js_bytes_over_a_pipe_drive_the_device():
    r, w = os.pipe()
    dev = JoystickDevice(JsReader(fd=r), MAPPING)
    try:
        dev.connect()
        assert dev.poll(0.00) == []  # no state read yet: nothing to send
        # button 0 already held at open: an INIT state, not a press
        os.write(w, _init_burst(stick_y=-16000, button0=1))
        out = _poll(dev, 0.01)
        assert "ModeCommand" not in out
        (wrench,) = out["BaseWrenchCommand"]
        assert wrench.force[0] == pytest.approx(40.0 * _dz(16000 / 32767), rel=1e-12)
        assert wrench.force[1] == 0.0 and wrench.stamp == 0.01
        assert out["HandCommand"][0].closure == 0.0  # trigger at rest (-32767)
        # released, then pressed: a press
        os.write(w, pack_js_event(1100, 0, JS_EVENT_BUTTON, 0))
        os.write(w, pack_js_event(1110, 1, JS_EVENT_BUTTON, 0))
        out = _poll(dev, 0.02)
        assert [c.mode for c in out["ModeCommand"]] == [Mode.LOCOMOTION]
        # one event split over two writes: read when complete
        ev = pack_js_event(1200, 32767, JS_EVENT_AXIS, 0)
        os.write(w, ev[:5])
        assert _poll(dev, 0.03)["BaseWrenchCommand"][0].force[1] == 0.0
        os.write(w, ev[5:] + pack_js_event(1210, 0, JS_EVENT_AXIS, 5))
        out = _poll(dev, 0.04)
        assert out["BaseWrenchCommand"][0].force[1] == pytest.approx(-40.0)  # right = −y
        assert out["HandCommand"][0].closure == pytest.approx(0.5, abs=1e-4)  # trigger halfway
        # nothing new: the held state is sent again (the watchdog needs the stream)
        out = _poll(dev, 0.05)
        assert out["BaseWrenchCommand"][0].force[1] == pytest.approx(-40.0)
        # an unknown event type is counted and dropped
        os.write(w, pack_js_event(1300, 1, 0x04, 0))
        _poll(dev, 0.06)
        assert dev.rejected.counts.get("unknown_event_type") == 1
        # the writer goes away: end of stream = device gone, no output from then on
        os.close(w)
        w = -1
        assert dev.poll(0.07) == []
        assert dev.poll(0.08) == []
        assert dev.rejected.counts["device_gone"] == 1
        assert "end of stream" in dev.dropouts[0][1]
    finally:
        dev.disconnect()
        os.close(r)
        if w >= 0:
            os.close(w)


def test_a_fifo_as_the_device_node_and_its_return_after_a_dropout(tmp_path):
    """The reader opens a path like /dev/input/js0 (here a FIFO, with the same bytes); after
    the writer closes it is gone; reopened after reconnect_s, it reads the new INIT state and
    a button held across the return is not a press."""
    fifo = tmp_path / "js0"
    os.mkfifo(fifo)
    dev = JoystickDevice(JsReader(str(fifo)), MAPPING, reconnect_s=0.5)
    dev.connect()
    w = os.open(fifo, os.O_WRONLY)
    try:
        os.write(w, _init_burst(stick_y=0))
        assert _poll(dev, 0.0)["BaseWrenchCommand"][0].force[0] == 0.0
        os.write(w, pack_js_event(10, -32767, JS_EVENT_AXIS, 1))
        assert _poll(dev, 0.1)["BaseWrenchCommand"][0].force[0] == pytest.approx(40.0)
        os.close(w)
        assert dev.poll(0.2) == [] and not dev.alive
        w = os.open(fifo, os.O_WRONLY)  # the pad is plugged back in
        os.write(w, _init_burst(stick_y=0, button0=1))
        assert dev.poll(0.3) == []  # before reconnect_s: no reopen yet
        out = _poll(dev, 0.75)
        assert dev.alive and out["BaseWrenchCommand"][0].force[0] == 0.0
        assert "ModeCommand" not in out  # held across the return
    finally:
        dev.disconnect()
        os.close(w)


def test_opening_a_missing_device_is_one_clear_error(tmp_path):
    from hitl.device import DeviceError

    dev = JoystickDevice(JsReader(str(tmp_path / "js7")), MAPPING)
    with pytest.raises(DeviceError, match=r"no joystick at .*js7 \(is it plugged in"):
        dev.connect()


def test_outputs_are_the_declared_bus_types():
    dev = JoystickDevice(JsReader(fd=0), MAPPING)
    assert set(dev.output_types) == {BaseWrenchCommand, ModeCommand, HandCommand}
