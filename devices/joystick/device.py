"""The joystick/gamepad operator device (hitl.device contract): live, replay, synthetic.

Per ``poll(t)`` it reads the source's events, applies them to the stick state (normalised by
each axis' raw range, then the mapping's dead-zone, :mod:`devices.joystick.mapping`) and
returns, while the device is alive:

- :class:`~hitl.commands.ModeCommand` for each mode button pressed since the last poll (a
  press is a 0 → 1 change that is not an ``init`` state);
- :class:`~hitl.commands.BaseWrenchCommand`: the base virtual torque τ_v^vir (base frame:
  force x forward, y left, N; torque z, N m), the stream the CoP interface drives, every poll
  (a held stick sends no events, the robot's watchdog needs the stream);
- :class:`~hitl.commands.HandCommand` (closure 0..1) every poll, when the mapping has a hand.

**No output without a sample**: nothing before the source has reported its state, nothing
after a dropout (device gone, read error, end of a pipe), nothing once a replay or a script
has ended, so the robot's command watchdog sees the loss. A live device is reopened every
``reconnect_s`` after a dropout; its state is then read afresh (nothing held is a press).

``record``: every event read, the dropouts and returns, go to an event log
(:mod:`devices.joystick.log`) that :class:`~devices.joystick.sources.ReplaySource` replays.
"""

from __future__ import annotations

import glob
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from devices.joystick.evdev_source import EvdevReader
from devices.joystick.events import AxisRange, JoyEvent, SourceGone
from devices.joystick.js_api import JsReader
from devices.joystick.log import EventLogWriter
from devices.joystick.mapping import JoystickMapping, apply_dead_zone, load_mapping
from devices.joystick.sources import SCRIPTS, ReplaySource, SyntheticSource
from hitl.commands import BaseWrenchCommand, Command, HandCommand, ModeCommand
from hitl.device import Device, DeviceConfig, DeviceError, RobotFeedback, register_device

APIS = ("evdev", "js")


class JoystickDevice(Device):
    """A joystick or gamepad (module doc) from a source (``JsReader``, ``EvdevReader``,
    ``ReplaySource``, ``SyntheticSource``) and a mapping (None: the default gamepad)."""

    name = "joystick"
    output_types = (BaseWrenchCommand, ModeCommand, HandCommand)

    def __init__(
        self,
        source: Any,
        mapping: JoystickMapping | None = None,
        *,
        record: str | Path | None = None,
        reconnect_s: float = 1.0,
    ) -> None:
        super().__init__()
        self.source = source
        self.mapping = mapping or load_mapping()
        self.record = Path(record) if record is not None else None
        self.reconnect_s = reconnect_s
        self.alive = False
        self.dropouts: list[tuple[float, str]] = []
        """(operator time s, why) of each dropout."""
        self.priority_requests: list[tuple[float, str]] = []
        """(operator time s, preset) of each priority preset pressed (sent nowhere yet)."""
        self._writer: EventLogWriter | None = None
        self._reset_state()

    # ---------------------------------------------------------------- lifecycle
    def _reset_state(self) -> None:
        self.deflection: dict[str, float] = {}
        """Mapped axis → its dead-zoned value (bipolar [-1, 1], unipolar [0, 1])."""
        self.pressed: dict[str, bool] = {}
        self.closure = 0.0
        self._have_state = False
        self._ranges: dict[str, AxisRange] = {}
        self._t_rec0: float | None = None
        self._gone_at = 0.0
        self._last_t = 0.0

    def _open(self) -> None:
        self._reset_state()
        self._open_source()
        if self.record is not None:
            self._writer = EventLogWriter(
                self.record, self.source.api, self.source.device_name, self._ranges
            )

    def _open_source(self) -> None:
        try:
            self.source.open()
        except FileNotFoundError:
            raise DeviceError(
                f"no joystick at {getattr(self.source, 'path', '?')} "
                "(is it plugged in? `ls /dev/input` lists the devices)"
            ) from None
        except PermissionError:
            raise DeviceError(
                f"no permission to read {getattr(self.source, 'path', '?')} "
                "(add yourself to the 'input' group, or use a udev rule)"
            ) from None
        except OSError as e:
            raise DeviceError(
                f"cannot open joystick {getattr(self.source, 'path', '?')}: {e.strerror}"
            ) from None
        self._ranges = dict(self.source.ranges(list(self.mapping.axes)))
        self.alive = True

    def _close(self) -> None:
        self.source.close()
        if self._writer is not None:
            self._writer.end(self._rec_t(self._last_t))
            self._writer.close()
            self._writer = None
        self.alive = False

    def observe(self, feedback: RobotFeedback) -> None:
        obs = getattr(self.source, "observe", None)
        if obs is not None:
            obs(feedback)

    @property
    def finished(self) -> bool:
        return bool(getattr(self.source, "finished", False))

    # -------------------------------------------------------------------- loop
    def _rec_t(self, t: float) -> float:
        if self._t_rec0 is None:
            self._t_rec0 = t
        return t - self._t_rec0

    def _drop(self, t: float, why: str) -> None:
        self.alive = False
        self._have_state = False
        self._gone_at = t
        self.dropouts.append((t, why))
        self._reject("device_gone")
        if self._writer is not None:
            self._writer.gone(self._rec_t(t), why)

    def _try_reconnect(self, t: float) -> bool:
        reconnect = getattr(self.source, "reconnect", None)
        if reconnect is not None:
            ok = bool(reconnect(t))
        else:  # a live device: reopen it, at most every reconnect_s
            if t - self._gone_at < self.reconnect_s:
                return False
            self._gone_at = t
            self.source.close()
            try:
                self._open_source()
            except DeviceError:
                return False
            ok = True
        if ok:
            self.alive = True
            if self._writer is not None:
                self._writer.back(self._rec_t(t))
        return ok

    def poll(self, t: float) -> list[Command]:
        if not self._connected:
            raise DeviceError("joystick: poll() before connect()")
        self._rec_t(t)
        self._last_t = t
        if not self.alive and not self._try_reconnect(t):
            return []
        try:
            events = self.source.read(t)
        except SourceGone as gone:
            self._drop(t, str(gone))
            return []
        for reason in self.source.rejected:
            self._reject(reason)
        self.source.rejected.clear()
        modes: list[Command] = []
        for e in events:
            if self._writer is not None:
                self._writer.event(self._rec_t(t), e)
            modes += self._apply(t, e)
            self._have_state = True
        if not self._have_state or self.finished:
            return []
        out = modes
        if self.mapping.drives_base:
            fx, fy, tz = self.mapping.base_command(self.base_deflection())
            out.append(BaseWrenchCommand(force=np.array([fx, fy]), torque_z=tz, stamp=t))
        if self.mapping.drives_hand:
            out.append(HandCommand(closure=self.closure, stamp=t))
        return out

    def base_deflection(self) -> tuple[float, float, float]:
        """(x, y, yaw) ∈ [-1, 1]³: the axes on each target, scaled and summed, clipped."""
        v = {"x": 0.0, "y": 0.0, "yaw": 0.0}
        for name, a in self.mapping.axes.items():
            if a.target != "hand":
                v[a.target] += a.scale * self.deflection.get(name, 0.0)
        x, y, yaw = (min(1.0, max(-1.0, v[k])) for k in ("x", "y", "yaw"))
        return x, y, yaw

    def _mapped(self, e: JoyEvent, table: dict) -> str | None:
        for n in e.names:
            if n in table:
                return n
        return None

    def _apply(self, t: float, e: JoyEvent) -> list[Command]:
        """Update the state with one event; the ModeCommands it causes."""
        if e.kind == "axis":
            name = self._mapped(e, self.mapping.axes)
            if name is None:
                return []
            rng = next((self._ranges[n] for n in e.names if n in self._ranges), None)
            if rng is None:
                self._reject("axis_without_range")
                return []
            a = self.mapping.axes[name]
            d = max(a.dead_zone, rng.flat_fraction)
            value = apply_dead_zone(rng.normalize(e.value), min(d, 0.99), a.unipolar)
            self.deflection[name] = value
            if a.target == "hand":
                self.closure = min(1.0, max(0.0, a.scale * value))
            return []
        name = self._mapped(e, self.mapping.buttons)
        if name is None:
            return []
        was = self.pressed.get(name, False)
        down = e.value == 1
        self.pressed[name] = down
        b = self.mapping.buttons[name]
        if b.hand == "hold":
            self.closure = 1.0 if down else 0.0
        if e.init or not down or was:
            return []
        if b.mode is not None:
            return [ModeCommand(b.mode, reason=f"joystick {name}", stamp=t)]
        if b.hand == "toggle":
            self.closure = 0.0 if self.closure >= 0.5 else 1.0
        elif isinstance(b.hand, float):
            self.closure = b.hand
        elif b.priority is not None:
            self.priority_requests.append((t, b.priority))
            self._reject("priority_stream_absent")
        return []


# ------------------------------------------------------------------- config
@dataclass(kw_only=True, frozen=True)
class JoystickConfig(DeviceConfig):
    """A joystick's configuration (validated).

    source: live | replay | synthetic. mapping: TOML mapping path (None: the default gamepad,
    ``devices/joystick/mappings/gamepad.toml``). api: live, ``evdev`` or ``js``. path: live,
    ``/dev/input/eventN`` or ``/dev/input/jsN`` (None: the first joystick found). file: replay,
    the event log. speed: replay speed factor (> 0). script: synthetic, a script name
    (``drive``, ``buttons``). record: write the events read to this event log. reconnect_s:
    s between reopen attempts of a live device after a dropout (> 0).
    """

    mapping: str | None = None
    api: str = "evdev"
    path: str | None = None
    file: str | None = None
    speed: float = 1.0
    script: str = "drive"
    record: str | None = None
    reconnect_s: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.api not in APIS:
            raise ValueError(f"joystick api {self.api!r} is not one of {', '.join(APIS)}")
        if self.source == "replay" and not self.file:
            raise ValueError("a joystick replay needs file= (an event log)")
        if self.source == "synthetic" and self.script not in SCRIPTS:
            raise ValueError(f"joystick script {self.script!r} is not one of {', '.join(SCRIPTS)}")
        if not self.speed > 0 or not self.reconnect_s > 0:
            raise ValueError("speed and reconnect_s must be > 0")


def find_device(api: str) -> str:
    """The first joystick node of the API (``/dev/input/js*`` or an evdev node with axes)."""
    if api == "js":
        nodes = sorted(glob.glob("/dev/input/js*"))
    else:
        from evdev import InputDevice, ecodes

        nodes = []
        for node in sorted(glob.glob("/dev/input/event*")):
            try:
                dev = InputDevice(node)
            except OSError:
                continue
            try:
                caps = dev.capabilities()
                if ecodes.EV_ABS in caps and ecodes.EV_KEY in caps:
                    nodes.append(node)
            finally:
                dev.close()
    if not nodes:
        raise DeviceError(
            f"no joystick found ({'/dev/input/js*' if api == 'js' else 'no evdev node with axes'}"
            "; plug one in, or give path=)"
        )
    return nodes[0]


@register_device("joystick", JoystickConfig)
def make_joystick(cfg: JoystickConfig) -> JoystickDevice:
    """Build the joystick device of a config (the registry's factory)."""
    mapping = load_mapping(cfg.mapping)
    source: Any
    if cfg.source == "replay":
        assert cfg.file is not None
        source = ReplaySource(cfg.file, cfg.speed)
    elif cfg.source == "synthetic":
        source = SyntheticSource(cfg.script)
    else:
        path = cfg.path or find_device(cfg.api)
        source = JsReader(path) if cfg.api == "js" else EvdevReader(path)
    return JoystickDevice(source, mapping, record=cfg.record, reconnect_s=cfg.reconnect_s)
