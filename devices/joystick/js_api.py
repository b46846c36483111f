"""The Linux joystick API (``/dev/input/js*``, joydev): ``struct js_event`` over a file.

Layout (linux/joystick.h, Documentation/input/joydev/joystick-api.rst), native byte order,
8 bytes, no padding::

    struct js_event { __u32 time;   /* event timestamp in milliseconds */
                      __s16 value;  /* axis: -32767..32767; button: 0/1 */
                      __u8  type;   /* BUTTON 0x01 | AXIS 0x02, or'd with INIT 0x80 */
                      __u8  number; /* axis or button number */ };

At open the driver sends one INIT event per axis and button with the current state. Metadata
by ioctl: ``JSIOCGAXES``/``JSIOCGBUTTONS`` (counts, u8), ``JSIOCGNAME(len)``, ``JSIOCGAXMAP``
(u8[ABS_CNT = 64]: the evdev ABS code of each axis) and ``JSIOCGBTNMAP``
(u16[KEY_MAX − BTN_MISC + 1 = 512]: the evdev key code of each button); with the maps, events
answer to the evdev names too (``ABS_Y`` as well as ``axis1``). Any of these ioctls failing
(a pipe, an old kernel) leaves the numbered names only.

:class:`JsReader` reads non-blocking; a read error (``ENODEV`` when the pad is unplugged) or
an end of file (the writer of a pipe/FIFO closed) raises :class:`SourceGone`.
"""

from __future__ import annotations

import errno
import fcntl
import os
import struct
from collections.abc import Iterable

from devices.joystick.events import JS_AXIS_RANGE, AxisRange, JoyEvent, SourceGone, code_names

JS_EVENT = struct.Struct("=IhBB")
"""u32 time (ms), s16 value, u8 type, u8 number: 8 bytes."""
JS_EVENT_BUTTON = 0x01
JS_EVENT_AXIS = 0x02
JS_EVENT_INIT = 0x80

ABS_CNT = 0x40
KEY_MAX = 0x2FF
BTN_MISC = 0x100
_IOC_READ = 2


def _ior(kind: str, nr: int, size: int) -> int:
    """Linux ``_IOR``/``_IOC(_IOC_READ, …)``: dir << 30 | size << 16 | type << 8 | nr."""
    return (_IOC_READ << 30) | (size << 16) | (ord(kind) << 8) | nr


JSIOCGAXES = _ior("j", 0x11, 1)
JSIOCGBUTTONS = _ior("j", 0x12, 1)
JSIOCGAXMAP = _ior("j", 0x32, ABS_CNT)
JSIOCGBTNMAP = _ior("j", 0x34, 2 * (KEY_MAX - BTN_MISC + 1))


def JSIOCGNAME(length: int) -> int:  # noqa: N802 - the kernel's macro name
    return _ior("j", 0x13, length)


def pack_js_event(time_ms: int, value: int, kind: int, number: int) -> bytes:
    """One ``struct js_event`` as the driver writes it."""
    return JS_EVENT.pack(time_ms & 0xFFFFFFFF, value, kind, number)


def unpack_js_events(buf: bytes) -> tuple[list[tuple[int, int, int, int]], bytes]:
    """Complete (time_ms, value, type, number) events of ``buf`` and the incomplete rest."""
    n = len(buf) // JS_EVENT.size
    events = [JS_EVENT.unpack_from(buf, k * JS_EVENT.size) for k in range(n)]
    return events, buf[n * JS_EVENT.size :]


class JsReader:
    """A joystick-API source: a ``/dev/input/jsN`` path, or an already open file descriptor
    (a pipe or FIFO carrying the same bytes). ``ranges``: every axis is ±32767."""

    api = "js"

    def __init__(self, path: str | None = None, *, fd: int | None = None) -> None:
        if (path is None) == (fd is None):
            raise ValueError("give a device path or a file descriptor")
        self.path = path
        self._given_fd = fd
        self.fd: int | None = None
        self._rest = b""
        self.device_name = path or f"fd {fd}"
        self.axis_names: dict[int, tuple[str, ...]] = {}
        self.button_names: dict[int, tuple[str, ...]] = {}
        self.rejected: list[str] = []

    # ---------------------------------------------------------------- lifecycle
    def open(self) -> None:
        """Open (non-blocking) and read the kernel's name and axis/button maps if it has them.
        Raises OSError when the path cannot be opened."""
        if self._given_fd is not None:
            fd = self._given_fd
            os.set_blocking(fd, False)
        else:
            assert self.path is not None
            fd = os.open(self.path, os.O_RDONLY | os.O_NONBLOCK)
        self.fd, self._rest = fd, b""
        self._query_maps()

    def close(self) -> None:
        if self.fd is not None and self._given_fd is None:
            os.close(self.fd)
        self.fd = None

    def _query_maps(self) -> None:
        assert self.fd is not None
        try:
            n_axes = bytearray(1)
            n_buttons = bytearray(1)
            fcntl.ioctl(self.fd, JSIOCGAXES, n_axes)
            fcntl.ioctl(self.fd, JSIOCGBUTTONS, n_buttons)
            axmap = bytearray(ABS_CNT)
            btnmap = bytearray(2 * (KEY_MAX - BTN_MISC + 1))
            fcntl.ioctl(self.fd, JSIOCGAXMAP, axmap)
            fcntl.ioctl(self.fd, JSIOCGBTNMAP, btnmap)
            name = bytearray(128)
            fcntl.ioctl(self.fd, JSIOCGNAME(len(name)), name)
        except OSError:  # not a joydev device (a pipe): numbered names only
            return
        self.device_name = bytes(name).split(b"\0", 1)[0].decode(errors="replace")
        keys = struct.unpack(f"={len(btnmap) // 2}H", btnmap)
        for i in range(n_axes[0]):
            self.axis_names[i] = code_names("axis", axmap[i])
        for i in range(n_buttons[0]):
            self.button_names[i] = code_names("button", keys[i])

    def ranges(self, names: Iterable[str]) -> dict[str, AxisRange]:
        return {n: JS_AXIS_RANGE for n in names}

    # -------------------------------------------------------------------- read
    def read(self, t: float = 0.0) -> list[JoyEvent]:
        """Every event available now (possibly none); raises :class:`SourceGone`. ``t``, the
        operator's time, is unused: the events are what the device sent."""
        if self.fd is None:
            raise SourceGone("not open")
        chunks = []
        while True:
            try:
                data = os.read(self.fd, 64 * JS_EVENT.size)
            except BlockingIOError:
                break
            except OSError as e:  # ENODEV: unplugged
                raise SourceGone(f"read error: {errno.errorcode.get(e.errno or 0, e.errno)}") from e
            if not data:
                raise SourceGone("end of stream (the device or the writer closed)")
            chunks.append(data)
            if len(data) < 64 * JS_EVENT.size:
                break
        raw, self._rest = unpack_js_events(self._rest + b"".join(chunks))
        out = []
        for time_ms, value, kind, number in raw:
            init = bool(kind & JS_EVENT_INIT)
            base = kind & ~JS_EVENT_INIT
            if base == JS_EVENT_AXIS:
                names = (*self.axis_names.get(number, ()), f"axis{number}")
                out.append(JoyEvent(names, "axis", value, init, float(time_ms)))
            elif base == JS_EVENT_BUTTON:
                if value not in (0, 1):
                    self.rejected.append("bad_button_value")
                    continue
                names = (*self.button_names.get(number, ()), f"button{number}")
                out.append(JoyEvent(names, "button", value, init, float(time_ms)))
            else:
                self.rejected.append("unknown_event_type")
        return out
