"""The AR device protocol, version 1: JSON datagrams between a headset and the AR bridge.

One message per datagram (UDP) or per text frame (WebSocket), UTF-8 JSON, one object, at most
:data:`MAX_DATAGRAM` bytes. Every message carries the envelope ``v`` (protocol version),
``type``, ``seq`` (the sender's sequence number, strictly increasing within its ``session``),
``t`` (the sender's clock, s) and ``session`` (an id the sender picks at start). The full
specification, for a Unity/HoloLens app, is ``devices/ar/PROTOCOL.md``; this module is its
schema in code: one frozen dataclass per message body and explicit checks per field.

Why dataclasses and explicit checks rather than pydantic or jsonschema: the checks map one to
one to the rejection reasons the bridge counts (:data:`REASONS`), they are the schema the
PROTOCOL.md tables describe, there is no new compiled dependency on the 1 kHz machine, and a
fuzzer can reach every branch. Fields a receiver does not know are ignored (a newer app may
add fields within version 1); a missing or mistyped known field is a rejection.

Frames: every position and direction here is in the frame its message names: intents from the
headset in the headset's world frame H (right-handed, y up, metres; PROTOCOL.md says how a
Unity app converts), feedback to the headset also in H (the bridge applies the registration,
:mod:`devices.ar.frames`).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from hitl.commands import KEYWORD_RE, TARGET_RE

PROTOCOL_VERSION = 1
MAX_DATAGRAM = 4096
"""Bytes: the largest datagram either side accepts (feedback the bridge sends stays under it;
it aims at < 1400 bytes so that a datagram fits one WiFi frame)."""
MAX_SEQ = 2**53 - 1
"""Sequence numbers and counters stay exact in a JavaScript number and a C# double."""
MAX_COORD = 1e4
"""m: no position component may exceed this (a sanity bound, not a workspace)."""
QUAT_TOL = 1e-3
"""|‖q‖ − 1| allowed for a quaternion from the headset (single-precision floats); it is then
normalised."""
SESSION_RE = re.compile(r"^[A-Za-z0-9_.\-]{1,64}$")

REASONS: tuple[str, ...] = (
    "oversized",  # more than MAX_DATAGRAM bytes
    "unparsable",  # not UTF-8, not JSON, not one JSON object
    "wrong_version",  # v is not PROTOCOL_VERSION
    "unknown_type",  # no such message type
    "wrong_direction",  # a feedback type sent to the bridge (or an intent type to a headset)
    "bad_field",  # a missing, mistyped or out-of-range field
    "non_finite",  # NaN or Infinity (JSON has neither; some encoders write them anyway)
)
"""Why :func:`parse` rejects a datagram (the intake adds stale, out_of_order, ...)."""


class ProtocolError(Exception):
    """A datagram that breaks the protocol; ``reason`` is one of :data:`REASONS`."""

    def __init__(self, reason: str, detail: str = "", seq: int | None = None) -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason
        self.detail = detail
        self.seq = seq
        """The datagram's sequence number when it could be read (the bridge acks it)."""


Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
"""(x, y, z, w), unit."""


# ----------------------------------------------------------------- headset -> robot
@dataclass(frozen=True, slots=True)
class Voice:
    """A keyword the headset's speech recogniser heard, with its confidence in [0, 1]."""

    keyword: str
    confidence: float


@dataclass(frozen=True, slots=True)
class Gesture:
    """An air-tap or a hold, optionally on the hologram the headset had in focus."""

    gesture: Literal["tap", "hold"]
    target: str | None = None


@dataclass(frozen=True, slots=True)
class Gaze:
    """The gaze: a ray in H (origin m, unit direction), the gazed hologram's id, or both."""

    origin: Vec3 | None = None
    direction: Vec3 | None = None
    target: str | None = None


@dataclass(frozen=True, slots=True)
class Head:
    """The head pose in H: position (m) and orientation (unit quaternion x, y, z, w)."""

    position: Vec3
    orientation: Quat


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """I am alive (either direction); any valid message counts as one too."""


@dataclass(frozen=True, slots=True)
class Register:
    """The frame registration: the pose of the headset's world H in the robot's world W
    (T_W_H: p_W = R p_H + position). Refused unless the bridge allows it."""

    position: Vec3
    orientation: Quat


# ----------------------------------------------------------------- robot -> headset
@dataclass(frozen=True, slots=True)
class Expected:
    """One intent a break state waits for: kind voice|gesture|gaze, the keyword or gesture
    (value, "" for gaze) and the targets it must be on (empty: any)."""

    kind: Literal["voice", "gesture", "gaze"]
    value: str = ""
    targets: tuple[str, ...] = ()


Phase = Literal["acting", "waiting", "paused", "finished"]
PHASES: tuple[str, ...] = ("acting", "waiting", "paused", "finished")


@dataclass(frozen=True, slots=True)
class Task:
    """The task machine's state: the task, its state, its phase (acting: the robot runs the
    state's actions; waiting: a break state waits for one of ``expect``; paused: the headset
    was silent, nothing moves), the prompt to show."""

    task: str
    state: str
    phase: Phase
    prompt: str = ""
    expect: tuple[Expected, ...] = ()


Color = Literal["green", "yellow", "red", "white"]
COLORS: tuple[str, ...] = ("green", "yellow", "red", "white")


@dataclass(frozen=True, slots=True)
class Marker:
    """A target marker (a sphere) at a position in H, with a label; gaze on it names it."""

    id: str
    position: Vec3
    radius: float
    label: str = ""


@dataclass(frozen=True, slots=True)
class Arrow:
    """The force arrow: from origin (H, m) along vector (H, m; the force times the bridge's
    metres-per-newton scale), its colour, the force value (N), its target and the tolerance
    band that makes it green (N, or None)."""

    id: str
    origin: Vec3
    vector: Vec3
    color: Color
    value: float
    target: float | None = None
    tolerance: float | None = None


@dataclass(frozen=True, slots=True)
class Text:
    """A text panel, at a position in H or head-locked (position None)."""

    id: str
    text: str
    position: Vec3 | None = None


@dataclass(frozen=True, slots=True)
class Scale:
    """A scale reading (value in ``unit``), its target, at a position in H (or head-locked)."""

    id: str
    value: float
    unit: str = "g"
    target: float | None = None
    position: Vec3 | None = None


Hologram = Marker | Arrow | Text | Scale


@dataclass(frozen=True, slots=True)
class Holograms:
    """The full set of holograms to show now (it replaces the previous set)."""

    items: tuple[Hologram, ...] = ()


@dataclass(frozen=True, slots=True)
class State:
    """The robot's EE pose and the measured external force/torque at the EE, in H."""

    robot_t: float
    ee_position: Vec3
    ee_orientation: Quat
    force: Vec3
    torque: Vec3


@dataclass(frozen=True, slots=True)
class Ack:
    """The bridge's answer to the headset message with sequence ``ack``: accepted or not."""

    ack: int
    ok: bool
    reason: str = ""


Body = Voice | Gesture | Gaze | Head | Heartbeat | Register | Task | Holograms | State | Ack

TO_ROBOT: frozenset[str] = frozenset({"voice", "gesture", "gaze", "head", "heartbeat", "register"})
TO_HEADSET: frozenset[str] = frozenset({"task", "holograms", "state", "ack", "heartbeat"})


@dataclass(frozen=True, slots=True)
class Message:
    """One parsed datagram: the envelope and the typed body."""

    type: str
    seq: int
    t: float
    session: str
    body: Body
    v: int = PROTOCOL_VERSION


# ------------------------------------------------------------------ field checks
def _bad(key: str, what: str) -> ProtocolError:
    return ProtocolError("bad_field", f"{key}: {what}")


def _num(d: Mapping[str, Any], key: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    x = d.get(key)
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise _bad(key, "expected a number")
    x = float(x)
    if not math.isfinite(x):
        raise ProtocolError("non_finite", key)
    if not lo <= x <= hi:
        raise _bad(key, f"{x} outside [{lo}, {hi}]")
    return x


def _opt_num(d: Mapping[str, Any], key: str) -> float | None:
    return None if d.get(key) is None else _num(d, key, -MAX_COORD, MAX_COORD)


def _int(d: Mapping[str, Any], key: str, lo: int = 0, hi: int = MAX_SEQ) -> int:
    x = d.get(key)
    if isinstance(x, bool) or not isinstance(x, int):
        raise _bad(key, "expected an integer")
    if not lo <= x <= hi:
        raise _bad(key, f"{x} outside [{lo}, {hi}]")
    return x


def _str(d: Mapping[str, Any], key: str, *, pattern: re.Pattern[str] | None, maxlen: int) -> str:
    x = d.get(key)
    if not isinstance(x, str):
        raise _bad(key, "expected a string")
    if len(x) > maxlen:
        raise _bad(key, f"longer than {maxlen} characters")
    if pattern is not None and not pattern.match(x):
        raise _bad(key, f"{x[:40]!r} does not match {pattern.pattern}")
    return x


def _opt_target(d: Mapping[str, Any], key: str = "target") -> str | None:
    if d.get(key) in (None, ""):
        return None
    return _str(d, key, pattern=TARGET_RE, maxlen=64)


def _floats(d: Mapping[str, Any], key: str, n: int, bound: float) -> tuple[float, ...]:
    x = d.get(key)
    if not isinstance(x, list) or len(x) != n:
        raise _bad(key, f"expected a list of {n} numbers")
    out = []
    for v in x:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise _bad(key, f"expected a list of {n} numbers")
        f = float(v)
        if not math.isfinite(f):
            raise ProtocolError("non_finite", key)
        if abs(f) > bound:
            raise _bad(key, f"component {f} beyond ±{bound}")
        out.append(f)
    return tuple(out)


def _vec3(d: Mapping[str, Any], key: str, bound: float = MAX_COORD) -> Vec3:
    x, y, z = _floats(d, key, 3, bound)
    return (x, y, z)


def _opt_vec3(d: Mapping[str, Any], key: str) -> Vec3 | None:
    return None if d.get(key) is None else _vec3(d, key)


def _unit(d: Mapping[str, Any], key: str) -> Vec3:
    x, y, z = _vec3(d, key)
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-6:
        raise _bad(key, "zero-length direction")
    return (x / n, y / n, z / n)


def _quat(d: Mapping[str, Any], key: str) -> Quat:
    x, y, z, w = _floats(d, key, 4, 2.0)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if abs(n - 1.0) > QUAT_TOL:
        raise _bad(key, f"|q| = {n:.6g}, expected 1 (x, y, z, w)")
    return (x / n, y / n, z / n, w / n)


def _list(d: Mapping[str, Any], key: str, maxlen: int) -> list[Any]:
    x = d.get(key, [])
    if not isinstance(x, list) or len(x) > maxlen:
        raise _bad(key, f"expected a list of at most {maxlen}")
    return x


def _obj(x: Any, key: str) -> Mapping[str, Any]:
    if not isinstance(x, dict):
        raise _bad(key, "expected an object")
    return x


# ------------------------------------------------------------------ body parsers
def _p_voice(d: Mapping[str, Any]) -> Voice:
    return Voice(_str(d, "keyword", pattern=KEYWORD_RE, maxlen=32), _num(d, "confidence", 0, 1))


def _p_gesture(d: Mapping[str, Any]) -> Gesture:
    g = d.get("gesture")
    if g not in ("tap", "hold"):
        raise _bad("gesture", f"{str(g)[:20]!r} is not tap or hold")
    return Gesture(g, _opt_target(d))


def _p_gaze(d: Mapping[str, Any]) -> Gaze:
    has_o, has_d = d.get("origin") is not None, d.get("direction") is not None
    if has_o != has_d:
        raise _bad("origin", "a ray needs both origin and direction")
    target = _opt_target(d)
    if not has_o and target is None:
        raise _bad("direction", "a gaze needs a ray (origin, direction) or a target")
    if has_o:
        return Gaze(_vec3(d, "origin"), _unit(d, "direction"), target)
    return Gaze(None, None, target)


def _p_head(d: Mapping[str, Any]) -> Head:
    return Head(_vec3(d, "position"), _quat(d, "orientation"))


def _p_heartbeat(d: Mapping[str, Any]) -> Heartbeat:
    return Heartbeat()


def _p_register(d: Mapping[str, Any]) -> Register:
    return Register(_vec3(d, "position"), _quat(d, "orientation"))


def _p_expected(x: Any) -> Expected:
    d = _obj(x, "expect[]")
    kind = d.get("kind")
    if kind not in ("voice", "gesture", "gaze"):
        raise _bad("expect.kind", f"{str(kind)[:20]!r}")
    value = _str(d, "value", pattern=None, maxlen=32) if "value" in d else ""
    targets = tuple(
        _str({"t": t}, "t", pattern=TARGET_RE, maxlen=64) for t in _list(d, "targets", 16)
    )
    return Expected(kind, value, targets)


def _p_task(d: Mapping[str, Any]) -> Task:
    phase = d.get("phase")
    if phase not in PHASES:
        raise _bad("phase", f"{str(phase)[:20]!r} is not one of {PHASES}")
    return Task(
        _str(d, "task", pattern=TARGET_RE, maxlen=64),
        _str(d, "state", pattern=TARGET_RE, maxlen=64),
        phase,
        _str(d, "prompt", pattern=None, maxlen=200) if "prompt" in d else "",
        tuple(_p_expected(e) for e in _list(d, "expect", 8)),
    )


def _p_hologram(x: Any) -> Hologram:
    d = _obj(x, "items[]")
    hid = _str(d, "id", pattern=TARGET_RE, maxlen=64)
    kind = d.get("kind")
    if kind == "marker":
        return Marker(
            hid,
            _vec3(d, "position"),
            _num(d, "radius", 0.0, 10.0),
            _str(d, "label", pattern=None, maxlen=64) if "label" in d else "",
        )
    if kind == "arrow":
        color = d.get("color")
        if color not in COLORS:
            raise _bad("color", f"{str(color)[:20]!r}")
        return Arrow(
            hid,
            _vec3(d, "origin"),
            _vec3(d, "vector"),
            color,
            _num(d, "value", -MAX_COORD, MAX_COORD),
            _opt_num(d, "target"),
            _opt_num(d, "tolerance"),
        )
    if kind == "text":
        return Text(hid, _str(d, "text", pattern=None, maxlen=400), _opt_vec3(d, "position"))
    if kind == "scale":
        return Scale(
            hid,
            _num(d, "value", -MAX_COORD, MAX_COORD),
            _str(d, "unit", pattern=None, maxlen=8) if "unit" in d else "g",
            _opt_num(d, "target"),
            _opt_vec3(d, "position"),
        )
    raise _bad("kind", f"{str(kind)[:20]!r} is not marker, arrow, text or scale")


def _p_holograms(d: Mapping[str, Any]) -> Holograms:
    return Holograms(tuple(_p_hologram(x) for x in _list(d, "items", 32)))


def _p_state(d: Mapping[str, Any]) -> State:
    return State(
        _num(d, "robot_t", 0.0, 1e12),
        _vec3(d, "ee_position"),
        _quat(d, "ee_orientation"),
        _vec3(d, "force", 1e6),
        _vec3(d, "torque", 1e6),
    )


def _p_ack(d: Mapping[str, Any]) -> Ack:
    ok = d.get("ok")
    if not isinstance(ok, bool):
        raise _bad("ok", "expected true or false")
    reason = _str(d, "reason", pattern=None, maxlen=64) if "reason" in d else ""
    return Ack(_int(d, "ack"), ok, reason)


_PARSERS: dict[str, Callable[[Mapping[str, Any]], Body]] = {
    "voice": _p_voice,
    "gesture": _p_gesture,
    "gaze": _p_gaze,
    "head": _p_head,
    "heartbeat": _p_heartbeat,
    "register": _p_register,
    "task": _p_task,
    "holograms": _p_holograms,
    "state": _p_state,
    "ack": _p_ack,
}


def _reject_constant(name: str) -> Any:
    raise ProtocolError("non_finite", f"JSON constant {name}")


def parse(data: bytes | bytearray | memoryview | str, *, to: str = "robot") -> Message:
    """Parse one datagram sent to ``to`` ("robot": from a headset; "headset": from the bridge).

    Raises :class:`ProtocolError` (and nothing else) for anything that breaks the protocol."""
    if len(data) > MAX_DATAGRAM:
        raise ProtocolError("oversized", f"{len(data)} bytes > {MAX_DATAGRAM}")
    try:
        text = data if isinstance(data, str) else bytes(data).decode("utf-8")
        if isinstance(data, str) and len(text.encode("utf-8")) > MAX_DATAGRAM:
            raise ProtocolError("oversized", f"more than {MAX_DATAGRAM} bytes")
        obj = json.loads(text, parse_constant=_reject_constant)
    except ProtocolError:
        raise
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise ProtocolError("unparsable", str(exc)[:80]) from None
    if not isinstance(obj, dict):
        raise ProtocolError("unparsable", "not a JSON object")
    seq = obj.get("seq")
    seq_known = seq if isinstance(seq, int) and not isinstance(seq, bool) else None
    try:
        v = obj.get("v")
        if v != PROTOCOL_VERSION or isinstance(v, bool):
            raise ProtocolError("wrong_version", f"v={str(v)[:20]!r}, this bridge speaks 1")
        mtype = obj.get("type")
        if not isinstance(mtype, str) or mtype not in _PARSERS:
            raise ProtocolError("unknown_type", repr(mtype)[:40])
        allowed = TO_ROBOT if to == "robot" else TO_HEADSET
        if mtype not in allowed:
            raise ProtocolError("wrong_direction", f"{mtype} is not sent to the {to}")
        seq_i = _int(obj, "seq")
        t = _num(obj, "t", 0.0, 1e12)
        session = _str(obj, "session", pattern=SESSION_RE, maxlen=64)
        body = _PARSERS[mtype](obj)
    except ProtocolError as exc:
        exc.seq = seq_known
        raise
    return Message(mtype, seq_i, t, session, body)


# ------------------------------------------------------------------------ encoding
def _r(x: float) -> float:
    """Round for the wire (µm, µrad, mN): smaller datagrams, no loss that matters."""
    return round(float(x), 6)


def _v(v: Any) -> list[float]:
    return [_r(c) for c in v]


def body_type(body: Body) -> str:
    return _TYPE_OF[type(body)]


def body_dict(body: Body) -> dict[str, Any]:
    """The body's JSON fields (without the envelope)."""
    if isinstance(body, Voice):
        return {"keyword": body.keyword, "confidence": _r(body.confidence)}
    if isinstance(body, Gesture):
        return {"gesture": body.gesture, **({"target": body.target} if body.target else {})}
    if isinstance(body, Gaze):
        out: dict[str, Any] = {}
        if body.origin is not None and body.direction is not None:
            out.update(origin=_v(body.origin), direction=_v(body.direction))
        if body.target:
            out["target"] = body.target
        return out
    if isinstance(body, Head | Register):
        return {"position": _v(body.position), "orientation": _v(body.orientation)}
    if isinstance(body, Heartbeat):
        return {}
    if isinstance(body, Task):
        return {
            "task": body.task,
            "state": body.state,
            "phase": body.phase,
            "prompt": body.prompt,
            "expect": [
                {"kind": e.kind, "value": e.value, "targets": list(e.targets)} for e in body.expect
            ],
        }
    if isinstance(body, Holograms):
        return {"items": [_hologram_dict(h) for h in body.items]}
    if isinstance(body, State):
        return {
            "robot_t": _r(body.robot_t),
            "ee_position": _v(body.ee_position),
            "ee_orientation": _v(body.ee_orientation),
            "force": _v(body.force),
            "torque": _v(body.torque),
        }
    if isinstance(body, Ack):
        return {"ack": body.ack, "ok": body.ok, "reason": body.reason}
    raise TypeError(f"not a message body: {body!r}")


def _hologram_dict(h: Hologram) -> dict[str, Any]:
    if isinstance(h, Marker):
        return {
            "id": h.id,
            "kind": "marker",
            "position": _v(h.position),
            "radius": _r(h.radius),
            "label": h.label,
        }
    if isinstance(h, Arrow):
        return {
            "id": h.id,
            "kind": "arrow",
            "origin": _v(h.origin),
            "vector": _v(h.vector),
            "color": h.color,
            "value": _r(h.value),
            "target": None if h.target is None else _r(h.target),
            "tolerance": None if h.tolerance is None else _r(h.tolerance),
        }
    if isinstance(h, Text):
        return {
            "id": h.id,
            "kind": "text",
            "text": h.text,
            "position": None if h.position is None else _v(h.position),
        }
    return {
        "id": h.id,
        "kind": "scale",
        "value": _r(h.value),
        "unit": h.unit,
        "target": None if h.target is None else _r(h.target),
        "position": None if h.position is None else _v(h.position),
    }


_TYPE_OF: dict[type, str] = {
    Voice: "voice",
    Gesture: "gesture",
    Gaze: "gaze",
    Head: "head",
    Heartbeat: "heartbeat",
    Register: "register",
    Task: "task",
    Holograms: "holograms",
    State: "state",
    Ack: "ack",
}


def encode(body: Body, *, seq: int, t: float, session: str) -> bytes:
    """One datagram for ``body``. Raises ValueError if it would exceed :data:`MAX_DATAGRAM`."""
    obj = {"v": PROTOCOL_VERSION, "type": body_type(body), "seq": seq, "t": _r(t)}
    obj["session"] = session
    obj.update(body_dict(body))
    data = json.dumps(obj, separators=(",", ":"), allow_nan=False, ensure_ascii=False).encode()
    if len(data) > MAX_DATAGRAM:
        raise ValueError(f"{obj['type']} message of {len(data)} bytes > {MAX_DATAGRAM}")
    return data


@dataclass(slots=True)
class Sender:
    """Stamps outgoing messages with one session id and increasing sequence numbers."""

    session: str
    seq: int = 0
    sizes: dict[str, int] = field(default_factory=dict)
    """Largest datagram sent per type (bytes)."""

    def encode(self, body: Body, t: float) -> bytes:
        self.seq += 1
        data = encode(body, seq=self.seq, t=t, session=self.session)
        kind = body_type(body)
        self.sizes[kind] = max(self.sizes.get(kind, 0), len(data))
        return data
