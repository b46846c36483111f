"""The AR protocol's schema in code (devices/ar/protocol.py): round trips, each rejection
reason, and a fuzzer that may only ever get a ProtocolError back."""

from __future__ import annotations

import json
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices.ar import protocol as p
from devices.ar.intake import DatagramIntake

BODIES_TO_ROBOT: list[p.Body] = [
    p.Voice("start", 0.93),
    p.Gesture("tap"),
    p.Gesture("hold", "beaker_a"),
    p.Gaze((0.1, 1.6, 0.5), (0.0, -0.6, -0.8)),
    p.Gaze(target="scale"),
    p.Gaze((0.0, 1.0, 0.0), (1.0, 0.0, 0.0), "beaker_b"),
    p.Head((0.0, 1.6, 0.6), (0.0, 0.0, 0.0, 1.0)),
    p.Heartbeat(),
    p.Register((1.0, 2.0, 0.0), (0.5, -0.5, -0.5, 0.5)),
]
BODIES_TO_HEADSET: list[p.Body] = [
    p.Task(
        "pouring",
        "homing",
        "waiting",
        "Look at a beaker and tap to pick it.",
        (p.Expected("gesture", "tap", ("beaker_a", "beaker_b")),),
    ),
    p.Task("pouring", "pick", "acting"),
    p.Holograms(
        (
            p.Marker("beaker_a", (0.2, 0.8, -0.6), 0.05, "CuCl2"),
            p.Arrow("force", (0.0, 0.9, -0.5), (0.0, 0.0, -0.1), "green", 10.2, 10.0, 1.0),
            p.Text("panel", "hello", None),
            p.Scale("scale", 12.5, "g", 20.0, (0.0, 0.75, -0.8)),
        )
    ),
    p.State(12.5, (0.0, 0.9, -0.5), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, -10.0), (0.0, 0.0, 0.0)),
    p.Ack(42, False, "stale"),
    p.Heartbeat(),
]


@pytest.mark.parametrize("body", BODIES_TO_ROBOT, ids=lambda b: type(b).__name__)
def test_every_intent_round_trips(body: p.Body) -> None:
    data = p.encode(body, seq=7, t=1.25, session="hl2-a")
    msg = p.parse(data, to="robot")
    assert (msg.type, msg.seq, msg.t, msg.session, msg.v) == (
        p.body_type(body),
        7,
        1.25,
        "hl2-a",
        1,
    )
    assert msg.body == body
    assert len(data) < 1400


@pytest.mark.parametrize("body", BODIES_TO_HEADSET, ids=lambda b: type(b).__name__)
def test_every_feedback_round_trips(body: p.Body) -> None:
    data = p.encode(body, seq=3, t=0.5, session="bridge")
    assert p.parse(data, to="headset").body == body
    assert len(data) < 1400


def _dgram(**over: Any) -> bytes:
    obj: dict[str, Any] = {"v": 1, "type": "voice", "seq": 1, "t": 0.5, "session": "s"}
    obj.update(keyword="start", confidence=0.9)
    obj.update(over)
    return json.dumps({k: v for k, v in obj.items() if v is not ...}).encode()


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"x" * (p.MAX_DATAGRAM + 1), "oversized"),
        (b"\xff\xfe not utf-8", "unparsable"),
        (b"{not json", "unparsable"),
        (b"[1, 2, 3]", "unparsable"),
        (b"[" * 2000 + b"]" * 2000, "unparsable"),
        (_dgram(v=2), "wrong_version"),
        (_dgram(v=True), "wrong_version"),
        (_dgram(v=...), "wrong_version"),
        (_dgram(type="teleport"), "unknown_type"),
        (_dgram(type="task"), "wrong_direction"),
        (_dgram(seq=-1), "bad_field"),
        (_dgram(seq=1.5), "bad_field"),
        (_dgram(seq=2**60), "bad_field"),
        (_dgram(session="a/b"), "bad_field"),
        (_dgram(keyword="Start!"), "bad_field"),
        (_dgram(confidence=1.5), "bad_field"),
        (_dgram(confidence="high"), "bad_field"),
        (
            b'{"v":1,"type":"voice","seq":1,"t":NaN,"session":"s","keyword":"a","confidence":1}',
            "non_finite",
        ),
        (
            b'{"v":1,"type":"gaze","seq":1,"t":0,"session":"s","origin":[0,0,Infinity],'
            b'"direction":[0,0,1]}',
            "non_finite",
        ),
        (_dgram(type="gaze"), "bad_field"),  # neither ray nor target
        (_dgram(type="gaze", origin=[0, 0, 0]), "bad_field"),  # half a ray
        (_dgram(type="gaze", origin=[0, 0, 0], direction=[0, 0, 0]), "bad_field"),
        (_dgram(type="head", position=[0, 1, 0], orientation=[0, 0, 0, 2]), "bad_field"),
        (_dgram(type="gesture", gesture="wave"), "bad_field"),
        (_dgram(type="gesture", gesture="tap", target="no spaces"), "bad_field"),
    ],
)
def test_bad_datagrams_are_refused_with_their_reason(data: bytes, reason: str) -> None:
    with pytest.raises(p.ProtocolError) as exc:
        p.parse(data)
    assert exc.value.reason == reason
    intake = DatagramIntake()
    fed = intake.feed(data, 1.0)
    assert fed.reason == reason and not fed.intents
    assert intake.rejected.counts == {reason: 1}


def test_unknown_fields_are_ignored_within_version_1() -> None:
    msg = p.parse(_dgram(future_field={"x": 1}))
    assert msg.body == p.Voice("start", 0.9)


def test_a_quaternion_within_single_precision_is_normalised() -> None:
    d = _dgram(type="head", position=[0, 1.6, 0], orientation=[0, 0, 0, 1.0004])
    b = p.parse(d).body
    assert isinstance(b, p.Head) and b.orientation == (0.0, 0.0, 0.0, 1.0)


def test_the_sequence_number_of_a_bad_datagram_is_kept_for_the_ack() -> None:
    with pytest.raises(p.ProtocolError) as exc:
        p.parse(_dgram(seq=99, confidence=7))
    assert exc.value.seq == 99


def test_oversized_feedback_is_refused_at_encoding() -> None:
    with pytest.raises(ValueError, match="bytes"):
        p.encode(
            p.Holograms(tuple(p.Text(f"t{i}", "x" * 400) for i in range(12))),
            seq=1,
            t=0,
            session="b",
        )


# ------------------------------------------------------------------------ fuzzing
_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=20),
    lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=10), c, max_size=5),
    max_leaves=20,
)
_KEYS = [
    "v",
    "type",
    "seq",
    "t",
    "session",
    "keyword",
    "confidence",
    "gesture",
    "target",
    "origin",
    "direction",
    "position",
    "orientation",
    "items",
    "phase",
    "expect",
    "ok",
]


@st.composite
def _mutated(draw: st.DrawFn) -> bytes:
    """A valid message of either direction with some fields replaced by arbitrary JSON."""
    body = draw(st.sampled_from(BODIES_TO_ROBOT + BODIES_TO_HEADSET))
    obj = json.loads(p.encode(body, seq=draw(st.integers(0, 100)), t=1.0, session="fz"))
    for key in draw(st.lists(st.sampled_from(_KEYS + list(obj)), max_size=4)):
        if draw(st.booleans()):
            obj[key] = draw(_json)
        else:
            obj.pop(key, None)
    return json.dumps(obj).encode()


@settings(max_examples=400, deadline=None)
@given(
    data=st.binary(max_size=600)
    | _json.map(lambda x: json.dumps(x).encode())
    | _mutated()
    | st.text(max_size=300).map(str.encode)
)
def test_fuzz_parse_raises_only_protocol_errors_and_the_intake_never_raises(data: bytes) -> None:
    for to in ("robot", "headset"):
        try:
            msg = p.parse(data, to=to)
        except p.ProtocolError as exc:
            assert exc.reason in p.REASONS
        else:
            # what parses re-encodes to the same message
            again = p.parse(p.encode(msg.body, seq=msg.seq, t=msg.t, session=msg.session), to=to)
            assert again.body == msg.body
    intake = DatagramIntake()
    fed = intake.feed(data, 5.0, "fuzz")
    assert (fed.reason is None) == (fed.message is not None)
    assert intake.rejected.total == (0 if fed.reason is None else 1)
