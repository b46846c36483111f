"""The ``cmd/intent`` stream: IntentCommand ⇄ hitl_msgs/msg/Intent through the bus intake."""

from __future__ import annotations

import numpy as np
import pytest

from hitl import messages as m
from hitl import streams
from hitl.commands import IntentCommand, IntentKind
from hitl.device import check_output_types
from hitl.validation import CommandIntake, encode_command


def _accept(intake: CommandIntake, cmd: IntentCommand, seq: int) -> IntentCommand | None:
    stream, msg = encode_command(cmd)
    assert stream == "intent"
    out = intake.accept(stream, m.encode(msg), m.encode_attachment(seq, "ar"))
    assert out is None or isinstance(out, IntentCommand)
    return out


def test_intents_round_trip_through_the_intake() -> None:
    intake = CommandIntake()
    cmds = [
        IntentCommand(
            IntentKind.VOICE, "start", confidence=0.87, device="hl2", device_seq=12, stamp=3.5
        ),
        IntentCommand(IntentKind.GESTURE, "tap", "beaker_a", stamp=3.6),
        IntentCommand(
            IntentKind.GAZE,
            "",
            "scale",
            origin=np.array([0.1, -0.2, 1.6]),
            direction=np.array([0.6, 0.0, -0.8]),
            stamp=3.7,
        ),
        IntentCommand(IntentKind.PRESENCE, "lost", stamp=3.8),
        IntentCommand(IntentKind.HEARTBEAT, stamp=3.9),
    ]
    for i, c in enumerate(cmds, 1):
        out = _accept(intake, c, i)
        assert out is not None, intake.last_error
        assert (out.kind, out.value, out.target, out.device, out.device_seq) == (
            c.kind,
            c.value,
            c.target,
            c.device,
            c.device_seq,
        )
        assert out.confidence == pytest.approx(c.confidence) and out.stamp == pytest.approx(c.stamp)
        if c.origin is None:
            assert out.origin is None and out.direction is None
        else:
            np.testing.assert_allclose(out.origin, c.origin)
            np.testing.assert_allclose(out.direction, c.direction)
    assert intake.rejected.total == 0


@pytest.mark.parametrize(
    ("cmd", "reason"),
    [
        (IntentCommand("teleport", "x"), "unknown_intent"),  # type: ignore[arg-type]
        (IntentCommand(IntentKind.VOICE, "Start!"), "bad_value"),
        (IntentCommand(IntentKind.GESTURE, "wave"), "bad_value"),
        (IntentCommand(IntentKind.PRESENCE, "maybe"), "bad_value"),
        (IntentCommand(IntentKind.GESTURE, "tap", "a b"), "bad_value"),
        (IntentCommand(IntentKind.VOICE, "go", confidence=1.5), "out_of_bounds"),
        (IntentCommand(IntentKind.VOICE, "go", confidence=float("nan")), "non_finite"),
        (
            IntentCommand(IntentKind.GAZE, origin=np.zeros(3), direction=np.array([0, 0, 2.0])),
            "out_of_bounds",
        ),
        (
            IntentCommand(
                IntentKind.GAZE, origin=np.array([np.inf, 0, 0]), direction=np.array([0, 0, 1.0])
            ),
            "non_finite",
        ),
    ],
)
def test_bad_intents_are_rejected_with_their_reason(cmd: IntentCommand, reason: str) -> None:
    intake = CommandIntake()
    assert _accept(intake, cmd, 1) is None
    assert intake.rejected.counts == {reason: 1}


def test_intents_are_an_event_stream_in_order_per_source() -> None:
    s = streams.stream("cmd", "intent")
    assert s.event and s.msgtype == "hitl_msgs/msg/Intent" and s.command is IntentCommand
    check_output_types("ARDevice", (IntentCommand,))
    intake = CommandIntake()
    c = IntentCommand(IntentKind.VOICE, "stop")
    assert _accept(intake, c, 5) is not None
    assert _accept(intake, c, 5) is None
    assert intake.rejected.counts == {"out_of_order": 1}
    stream, msg = encode_command(c)
    msg.header.frame_id = "base"
    assert intake.accept(stream, m.encode(msg), m.encode_attachment(6, "ar")) is None
    assert intake.rejected.counts["wrong_frame"] == 1
