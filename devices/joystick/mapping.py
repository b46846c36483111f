"""The joystick mapping file (TOML): axes → base velocity or base virtual torque, buttons →
modes, hand, priority presets; and the per-axis dead-zone.

Format (every key but the sections is optional; defaults in brackets)::

    output = "torque"          # "torque": base virtual torque τ_v^vir (N, N m), the stream the
                               # CoP interface drives (Eq. 4.3 → Eq. 2.17); "velocity": a base
                               # velocity, sent as the torque whose steady state it is, τ = D v
    force = 30.0               # N at full deflection along base x and y [30]    (torque)
    torque_z = 6.0             # N m at full deflection about z [6]               (torque)
    speed = 0.3                # m/s at full deflection [0.3]                     (velocity)
    yaw_rate = 0.5             # rad/s at full deflection [0.5]                   (velocity)
    damping = [104.0, 104.0, 20.8]  # D_adm, N s/m, N s/m, N m s/rad [thesis §4.2.1] (velocity)
    dead_zone = 0.1            # default per-axis dead-zone, fraction of the half range [0.1]

    [axes.ABS_Y]               # a control name (evdev code name, or axisN on the js API)
    target = "x"               # x (forward) | y (left) | yaw (CCW) | hand (closure)
    scale = -1.0               # gain and sign [1]; stick up is negative on evdev
    dead_zone = 0.12           # this axis' dead-zone [the default above]
    range = "bipolar"          # bipolar (centred stick) | unipolar (a trigger at rest at one end)

    [buttons]
    BTN_SOUTH = { mode = "locomotion" }    # a ModeCommand on press
    BTN_WEST = { hand = "toggle" }         # toggle | hold (closed while held) | a closure 0..1
    BTN_TL = { priority = "arm" }          # arm | base | balanced | pallet_jack

**Dead-zone** (per axis, on the normalised value b ∈ [-1, 1]): out = sign(b) · max(0, |b| − d)
/ (1 − d), continuous at |b| = d and reaching ±1 at full deflection; a unipolar axis maps
u = (b + 1)/2 the same way on [0, 1]. d is the larger of the mapping's and the driver's own
``flat`` band. Several axes on one target add up, clipped to [-1, 1].

**Velocity output.** The base admittance (Eq. 2.17) M v̇ + D v = τ settles at v = τ/D with time
constant M/D (0.31 s along x, y with the thesis' M, D): the device sends τ = D ⊙ v_des, so in
locomotion mode the base reaches the commanded velocity. The robot's own base limits (1 m/s,
1.5 rad/s) still apply.

**Priority presets** name the weighted whole-body priorities of issue 10. There is no
``priority`` command stream yet, so a preset button is validated and its presses counted
(``JoystickDevice.priority_requests``) but it sends nothing.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from hitl.commands import Mode
from hitl.device import DeviceError

AxisTarget = Literal["x", "y", "yaw", "hand"]
TARGETS: tuple[str, ...] = ("x", "y", "yaw", "hand")
PRIORITY_PRESETS: tuple[str, ...] = ("arm", "base", "balanced", "pallet_jack")
HAND_ACTIONS: tuple[str, ...] = ("toggle", "hold")
D_ADM_THESIS = (104.0, 104.0, 20.8)
"""Base admittance damping D_adm (N s/m, N s/m, N m s/rad), thesis §4.2.1."""
DEFAULT_MAPPING = Path(__file__).parent / "mappings" / "gamepad.toml"


def apply_dead_zone(b: float, d: float, unipolar: bool = False) -> float:
    """The dead-zoned value (module doc) of a normalised axis value b ∈ [-1, 1]."""
    if unipolar:
        u = 0.5 * (b + 1.0)
        return max(0.0, u - d) / (1.0 - d)
    return math.copysign(max(0.0, abs(b) - d) / (1.0 - d), b)


@dataclass(frozen=True, slots=True)
class AxisMap:
    target: AxisTarget
    scale: float = 1.0
    dead_zone: float = 0.1
    unipolar: bool = False


@dataclass(frozen=True, slots=True)
class ButtonMap:
    mode: Mode | None = None
    hand: str | float | None = None
    priority: str | None = None


@dataclass(frozen=True, slots=True)
class JoystickMapping:
    """A validated mapping (module doc). ``axes``/``buttons``: control name → action."""

    axes: dict[str, AxisMap] = field(default_factory=dict)
    buttons: dict[str, ButtonMap] = field(default_factory=dict)
    output: Literal["torque", "velocity"] = "torque"
    force: float = 30.0
    torque_z: float = 6.0
    speed: float = 0.3
    yaw_rate: float = 0.5
    damping: tuple[float, float, float] = D_ADM_THESIS
    source: str = ""

    @property
    def drives_base(self) -> bool:
        return any(a.target != "hand" for a in self.axes.values())

    @property
    def drives_hand(self) -> bool:
        return any(a.target == "hand" for a in self.axes.values()) or any(
            b.hand is not None for b in self.buttons.values()
        )

    def base_command(self, v: tuple[float, float, float]) -> tuple[float, float, float]:
        """(force x N, force y N, torque z N m) for the deflections v ∈ [-1, 1]³."""
        if self.output == "torque":
            return (v[0] * self.force, v[1] * self.force, v[2] * self.torque_z)
        dx, dy, dz = self.damping
        return (dx * v[0] * self.speed, dy * v[1] * self.speed, dz * v[2] * self.yaw_rate)


def _positive(where: str, key: str, v: object) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
        raise DeviceError(f"{where}: {key} must be a number > 0, got {v!r}")
    return float(v)


def _fraction(where: str, key: str, v: object) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 <= v < 1.0:
        raise DeviceError(f"{where}: {key} must be in [0, 1), got {v!r}")
    return float(v)


def parse_mapping(data: dict, where: str = "mapping") -> JoystickMapping:
    """Validate a mapping's TOML table; raises DeviceError (one line: where and what)."""
    data = dict(data)
    top = {"output", "force", "torque_z", "speed", "yaw_rate", "damping", "dead_zone"}
    top |= {"axes", "buttons"}
    unknown = sorted(set(data) - top)
    if unknown:
        raise DeviceError(f"{where}: unknown key {unknown[0]!r} (keys: {', '.join(sorted(top))})")
    output = data.get("output", "torque")
    if output not in ("torque", "velocity"):
        raise DeviceError(f"{where}: output must be 'torque' or 'velocity', got {output!r}")
    kw: dict = {"output": output, "source": where}
    for key in ("force", "torque_z", "speed", "yaw_rate"):
        if key in data:
            kw[key] = _positive(where, key, data[key])
    if "damping" in data:
        d = data["damping"]
        if not isinstance(d, list) or len(d) != 3:
            raise DeviceError(f"{where}: damping must be [D_x, D_y, D_yaw], got {d!r}")
        kw["damping"] = tuple(_positive(where, "damping", v) for v in d)
    default_dz = _fraction(where, "dead_zone", data.get("dead_zone", 0.1))
    axes: dict[str, AxisMap] = {}
    raw_axes = data.get("axes", {})
    if not isinstance(raw_axes, dict):
        raise DeviceError(f"{where}: [axes] must be a table of controls")
    for name, spec in raw_axes.items():
        w = f"{where}: [axes.{name}]"
        if not isinstance(spec, dict):
            raise DeviceError(f"{w} must be a table")
        extra = sorted(set(spec) - {"target", "scale", "dead_zone", "range"})
        if extra:
            raise DeviceError(f"{w}: unknown key {extra[0]!r} (target, scale, dead_zone, range)")
        target = spec.get("target")
        if target not in TARGETS:
            raise DeviceError(f"{w}: target must be one of {', '.join(TARGETS)}, got {target!r}")
        scale = spec.get("scale", 1.0)
        if isinstance(scale, bool) or not isinstance(scale, int | float):
            raise DeviceError(f"{w}: scale must be a number, got {scale!r}")
        if not math.isfinite(scale) or scale == 0:
            raise DeviceError(f"{w}: scale must be finite and non-zero, got {scale!r}")
        rng = spec.get("range", "unipolar" if target == "hand" else "bipolar")
        if rng not in ("bipolar", "unipolar"):
            raise DeviceError(f"{w}: range must be 'bipolar' or 'unipolar', got {rng!r}")
        dz = _fraction(w, "dead_zone", spec.get("dead_zone", default_dz))
        axes[name] = AxisMap(target, float(scale), dz, rng == "unipolar")
    buttons: dict[str, ButtonMap] = {}
    raw_buttons = data.get("buttons", {})
    if not isinstance(raw_buttons, dict):
        raise DeviceError(f"{where}: [buttons] must be a table of controls")
    for name, spec in raw_buttons.items():
        w = f"{where}: [buttons] {name}"
        if not isinstance(spec, dict) or len(spec) != 1:
            raise DeviceError(
                f"{w} must be one of {{ mode = … }}, {{ hand = … }}, {{ priority = … }}"
            )
        ((action, value),) = spec.items()
        if action == "mode":
            try:
                buttons[name] = ButtonMap(mode=Mode(value))
            except ValueError:
                modes = ", ".join(m.value for m in Mode)
                raise DeviceError(f"{w}: mode must be one of {modes}, got {value!r}") from None
        elif action == "hand":
            number = isinstance(value, int | float) and not isinstance(value, bool)
            if value in HAND_ACTIONS or (number and 0.0 <= value <= 1.0):
                buttons[name] = ButtonMap(hand=float(value) if number else value)
            else:
                raise DeviceError(f"{w}: hand must be toggle, hold or a closure in [0, 1]")
        elif action == "priority":
            if value not in PRIORITY_PRESETS:
                presets = ", ".join(PRIORITY_PRESETS)
                raise DeviceError(f"{w}: priority must be one of {presets}, got {value!r}")
            buttons[name] = ButtonMap(priority=value)
        else:
            raise DeviceError(f"{w}: unknown action {action!r} (mode, hand, priority)")
    both = sorted(set(axes) & set(buttons))
    if both:
        raise DeviceError(f"{where}: {both[0]} is mapped as an axis and as a button")
    if not axes and not buttons:
        raise DeviceError(f"{where}: maps no axis and no button")
    return JoystickMapping(axes=axes, buttons=buttons, **kw)


def load_mapping(path: str | Path | None = None) -> JoystickMapping:
    """Load and validate a mapping file (None: the default gamepad mapping)."""
    p = Path(path) if path is not None else DEFAULT_MAPPING
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DeviceError(f"joystick mapping not found: {p}") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise DeviceError(f"{p}: not a readable TOML mapping ({e})") from None
    return parse_mapping(data, str(p))
