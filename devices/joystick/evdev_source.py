"""Linux evdev (``/dev/input/event*``) through the ``evdev`` package.

An evdev device reports ``struct input_event`` records (a timeval, u16 type, u16 code, s32
value; the ``evdev`` package's C reader parses them) grouped into frames by ``SYN_REPORT``.
Here:

- ``EV_ABS`` events are axis changes (raw, in the axis' ``absinfo`` min..max, with its
  ``flat`` band), ``EV_KEY`` events are button changes (1 press, 0 release; 2, the key
  repeat, is ignored);
- events are handed on per complete frame, at its ``SYN_REPORT``;
- ``SYN_DROPPED`` (the kernel's buffer overflowed) discards the frame being read and
  everything up to the next ``SYN_REPORT``, then re-reads the state (``absinfo`` values and
  ``active_keys``) as ``init`` events, as the kernel documentation prescribes;
- at open the current state is read the same way (a button held at open is not a press);
- a read error (``ENODEV`` when the pad is unplugged) raises :class:`SourceGone`.
"""

from __future__ import annotations

import errno
from typing import Any

from devices.joystick.events import AxisRange, JoyEvent, SourceGone, code_names


class EvdevReader:
    """An evdev source. ``path``: ``/dev/input/eventN``, or ``device``: an object with the
    ``evdev.InputDevice`` reading interface (``fd``, ``read()``, ``capabilities(absinfo=True)``,
    ``absinfo(code)``, ``active_keys()``, ``name``, ``close()``)."""

    api = "evdev"

    def __init__(self, path: str | None = None, *, device: Any = None) -> None:
        if (path is None) == (device is None):
            raise ValueError("give a device path or an opened device")
        self.path = path
        self._given = device
        self.dev: Any = None
        self.device_name = path or "device"
        self._ranges: dict[int, AxisRange] = {}
        self._keys: list[int] = []
        self._frame: list[JoyEvent] = []
        self._dropping = False
        self._pending: list[JoyEvent] = []
        self.rejected: list[str] = []

    def open(self) -> None:
        """Open the device and read its axes' ranges and current state (raises OSError)."""
        from evdev import InputDevice, ecodes

        self.dev = self._given if self._given is not None else InputDevice(self.path)
        self.device_name = str(getattr(self.dev, "name", self.device_name))
        caps = self.dev.capabilities(absinfo=True)
        self._ranges = {}
        for code, info in caps.get(ecodes.EV_ABS, []):
            self._ranges[code] = AxisRange(info.min, info.max, info.flat)
        self._keys = list(caps.get(ecodes.EV_KEY, []))
        self._frame, self._dropping = [], False
        self._pending = self._state()

    def close(self) -> None:
        if self.dev is not None and self._given is None:
            self.dev.close()
        self.dev = None

    def ranges(self, names: Any = None) -> dict[str, AxisRange]:
        """Axis name (every alias) → its raw range."""
        out: dict[str, AxisRange] = {}
        for code, r in self._ranges.items():
            for n in code_names("axis", code):
                out[n] = r
        return out

    def _state(self) -> list[JoyEvent]:
        """The current state of every axis and button as ``init`` events."""
        held = set(self.dev.active_keys())
        events = [
            JoyEvent(code_names("axis", c), "axis", int(self.dev.absinfo(c).value), init=True)
            for c in self._ranges
        ]
        events += [
            JoyEvent(code_names("button", k), "button", int(k in held), init=True)
            for k in self._keys
        ]
        return [e for e in events if e.names]

    def read(self, t: float = 0.0) -> list[JoyEvent]:
        """The events of every frame completed since the last call; raises SourceGone. ``t``,
        the operator's time, is unused: the events are what the device sent."""
        from evdev import ecodes

        if self.dev is None:
            raise SourceGone("not open")
        out, self._pending = self._pending, []
        try:
            for ev in self.dev.read():
                if ev.type == ecodes.EV_SYN:
                    if ev.code == ecodes.SYN_DROPPED:
                        self._frame, self._dropping = [], True
                        self.rejected.append("syn_dropped")
                    elif ev.code == ecodes.SYN_REPORT:
                        if self._dropping:
                            self._dropping = False
                            out += self._state()
                        else:
                            out += self._frame
                        self._frame = []
                    continue
                if self._dropping:
                    continue
                stamp = 1000.0 * ev.sec + ev.usec / 1000.0
                if ev.type == ecodes.EV_ABS:
                    names = code_names("axis", ev.code)
                    if ev.code in self._ranges and names:
                        self._frame.append(JoyEvent(names, "axis", ev.value, False, stamp))
                elif ev.type == ecodes.EV_KEY and ev.value in (0, 1):
                    names = code_names("button", ev.code)
                    if names:
                        self._frame.append(JoyEvent(names, "button", ev.value, False, stamp))
        except BlockingIOError:
            pass
        except OSError as e:
            raise SourceGone(f"read error: {errno.errorcode.get(e.errno or 0, e.errno)}") from e
        return out
