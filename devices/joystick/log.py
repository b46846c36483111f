"""The joystick event log: what a live (or synthetic) joystick session read, for replay.

Format: JSON Lines, UTF-8, one object per line.

- Line 1, the header: ``{"format": "hitl-joystick-events", "version": 1, "api": "evdev" |
  "js" | "synthetic", "device": "<name>", "axes": {"ABS_X": {"min": -32768, "max": 32767,
  "flat": 128}, ...}}``: the source and every axis' raw range, so a replay normalises the
  values exactly as the live run did.
- Then one line per event, in order: ``{"t": 0.12, "names": ["ABS_Y", "axis1"], "kind":
  "axis" | "button", "value": -20000}`` plus ``"init": true`` for a state read at open or
  after a resync and ``"source_ms"`` for the source's own timestamp. ``t`` is the operator
  time (s) since the recording started at which the event was read (so events are quantised
  to the poll period, 10 ms at 100 Hz).
- ``{"t": 3.4, "gone": "read error: ENODEV"}`` when the device dropped out and
  ``{"t": 5.0, "back": true}`` when it was reopened (its init events follow): a replay drops
  out (no output) and comes back at the same times.
- ``{"t": 12.0, "end": true}``, the last line: when the recording stopped (the stick may have
  been held still since the last event); a replay ends there.

:func:`read_event_log` validates every line and raises :class:`~hitl.device.DeviceError`
naming the line on the first bad one.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from devices.joystick.events import AxisRange, JoyEvent
from hitl.device import DeviceError

FORMAT = "hitl-joystick-events"
VERSION = 1


@dataclass(frozen=True, slots=True)
class LogEntry:
    """One line after the header: an event, a dropout (``gone``: why), a return or the end."""

    t: float
    event: JoyEvent | None = None
    gone: str | None = None
    back: bool = False
    end: bool = False


@dataclass(frozen=True, slots=True)
class EventLog:
    api: str
    device: str
    axes: dict[str, AxisRange]
    entries: list[LogEntry]

    @property
    def duration(self) -> float:
        return self.entries[-1].t if self.entries else 0.0


class EventLogWriter:
    """Writes a log (module doc) as a session runs; flushes each line (a killed session leaves
    every line it wrote)."""

    def __init__(self, path: str | Path, api: str, device: str, axes: dict[str, AxisRange]):
        self.path = Path(path)
        try:
            self._fh: IO[str] = self.path.open("w", encoding="utf-8")
        except OSError as e:
            raise DeviceError(f"cannot write the joystick log {self.path}: {e.strerror}") from e
        header = {"format": FORMAT, "version": VERSION, "api": api, "device": device}
        header["axes"] = {
            n: {"min": r.minimum, "max": r.maximum, "flat": r.flat} for n, r in axes.items()
        }
        self._line(header)

    def _line(self, obj: dict[str, Any]) -> None:
        self._fh.write(json.dumps(obj) + "\n")
        self._fh.flush()

    def event(self, t: float, e: JoyEvent) -> None:
        obj: dict[str, Any] = {"t": round(t, 6), "names": list(e.names), "kind": e.kind}
        obj["value"] = e.value
        if e.init:
            obj["init"] = True
        if e.source_ms is not None:
            obj["source_ms"] = e.source_ms
        self._line(obj)

    def gone(self, t: float, why: str) -> None:
        self._line({"t": round(t, 6), "gone": why})

    def back(self, t: float) -> None:
        self._line({"t": round(t, 6), "back": True})

    def end(self, t: float) -> None:
        self._line({"t": round(t, 6), "end": True})

    def close(self) -> None:
        self._fh.close()


def read_event_log(path: str | Path) -> EventLog:
    """Read and validate an event log (module doc)."""
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise DeviceError(f"joystick event log not found: {p}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise DeviceError(f"{p}: not a readable joystick event log ({e})") from None

    def bad(n: int, what: str) -> DeviceError:
        return DeviceError(f"{p}: line {n}: {what}")

    objs = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line, parse_constant=lambda c: math.nan)
        except json.JSONDecodeError as e:
            raise bad(n, f"not JSON ({e.msg})") from None
        if not isinstance(obj, dict):
            raise bad(n, "not a JSON object")
        objs.append((n, obj))
    if not objs or objs[0][1].get("format") != FORMAT:
        raise DeviceError(f"{p}: not a joystick event log (no {FORMAT!r} header on line 1)")
    n0, head = objs[0]
    if head.get("version") != VERSION:
        raise bad(n0, f"version {head.get('version')!r}, this reader knows {VERSION}")
    axes: dict[str, AxisRange] = {}
    for name, r in dict(head.get("axes", {})).items():
        try:
            axes[name] = AxisRange(int(r["min"]), int(r["max"]), int(r.get("flat", 0)))
        except (KeyError, TypeError, ValueError) as e:
            raise bad(n0, f"axis {name}: a range needs integer min < max ({e})") from None
    entries: list[LogEntry] = []
    last = 0.0
    for n, obj in objs[1:]:
        t = obj.get("t")
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
            raise bad(n, f"t must be a finite time in s, got {t!r}")
        if t < last:
            raise bad(n, f"t {t} goes back in time (previous {last})")
        last = float(t)
        if "gone" in obj:
            entries.append(LogEntry(last, gone=str(obj["gone"])))
            continue
        if obj.get("back") is True:
            entries.append(LogEntry(last, back=True))
            continue
        if obj.get("end") is True:
            entries.append(LogEntry(last, end=True))
            break
        names, kind, value = obj.get("names"), obj.get("kind"), obj.get("value")
        if not isinstance(names, list) or not names or not all(isinstance(x, str) for x in names):
            raise bad(n, "names must be a non-empty list of control names")
        if kind not in ("axis", "button"):
            raise bad(n, f"kind must be axis or button, got {kind!r}")
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad(n, f"value must be an integer raw value, got {value!r}")
        src = obj.get("source_ms")
        entries.append(
            LogEntry(last, JoyEvent(tuple(names), kind, value, bool(obj.get("init")), src))
        )
    return EventLog(str(head.get("api", "")), str(head.get("device", "")), axes, entries)
