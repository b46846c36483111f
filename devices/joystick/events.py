"""What every joystick source produces: control events with raw values, and axis ranges.

A *control* is named the way the mapping file names it: the Linux input event code name
(``ABS_Y``, ``BTN_SOUTH``: what evdev reports, and what the joystick API reports too when the
kernel gives its axis/button maps) and, for the joystick API, its number (``axis1``,
``button0``). An event carries every name it answers to; the mapping may use any of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

ControlKind = Literal["axis", "button"]


class SourceGone(Exception):  # noqa: N818 - a state, not a programming error
    """The source stopped giving events: device unplugged, read error, end of stream."""


@dataclass(frozen=True, slots=True)
class AxisRange:
    """An axis' raw range (evdev ``absinfo`` min/max/flat; ±32767 on the joystick API)."""

    minimum: int
    maximum: int
    flat: int = 0
    """Half-width of the driver's own centre dead band, raw units (evdev ``flat``)."""

    def __post_init__(self) -> None:
        if not self.maximum > self.minimum:
            raise ValueError(f"axis range max {self.maximum} must exceed min {self.minimum}")

    def normalize(self, raw: float) -> float:
        """The raw value on [-1, 1] (min → −1, max → +1, clipped)."""
        b = (2.0 * raw - (self.maximum + self.minimum)) / (self.maximum - self.minimum)
        return min(1.0, max(-1.0, b))

    @property
    def flat_fraction(self) -> float:
        """The driver's flat band as a fraction of the half range."""
        return min(1.0, 2.0 * self.flat / (self.maximum - self.minimum))


JS_AXIS_RANGE = AxisRange(-32767, 32767)
"""The joystick API scales every axis to ±32767 (Documentation/input/joydev/joystick-api)."""


def code_names(kind: ControlKind, code: int) -> tuple[str, ...]:
    """Every kernel name of an input event code (``BTN_SOUTH`` is also ``BTN_A`` and
    ``BTN_GAMEPAD``), from the evdev package's copy of linux/input-event-codes.h; () if
    unknown."""
    from evdev import ecodes

    tables = (ecodes.ABS,) if kind == "axis" else (ecodes.BTN, ecodes.KEY)
    for table in tables:
        v = table.get(code)
        if v:
            return (v,) if isinstance(v, str) else tuple(v)
    return ()


@dataclass(frozen=True, slots=True)
class JoyEvent:
    """One control change. ``value``: raw (axis: in its range; button: 0 released, 1 pressed).
    ``init``: the state at open or after a resync, not something the user just did (a held
    button does not count as a press). ``source_ms``: the source's own timestamp (ms), if any.
    """

    names: tuple[str, ...]
    kind: ControlKind
    value: int
    init: bool = False
    source_ms: float | None = None

    @property
    def name(self) -> str:
        return self.names[0]
