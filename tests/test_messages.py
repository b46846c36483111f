"""Messages on the wire (ROS 2 CDR) and the one validation layer at the bus boundary."""

from __future__ import annotations

import numpy as np
import pytest

from hitl import keys, streams
from hitl import messages as m
from hitl.commands import (
    BaseWrenchCommand,
    HandCommand,
    Mode,
    ModeCommand,
    PoseCommand,
    PriorityCommand,
    StiffnessCommand,
    TwistCommand,
)
from hitl.validation import CommandIntake, encode_command

Q_ID = np.array([0.0, 0.0, 0.0, 1.0])


def _send(intake: CommandIntake, msg_stream: str, msg, seq: int, source: str = "op"):
    return intake.accept(msg_stream, m.encode(msg), m.encode_attachment(seq, source))


@pytest.mark.parametrize(
    "command",
    [
        PoseCommand(
            np.array([1.0, -0.5, 0.8]), np.array([0.0, 0.0, np.sin(0.2), np.cos(0.2)]), 1.5
        ),
        TwistCommand(np.array([0.1, 0.0, -0.1]), np.array([0.0, 0.2, 0.0]), 2.0),
        StiffnessCommand(np.diag([1500.0, 200.0, 200.0, 20.0, 20.0, 20.0]), 3.25),
        BaseWrenchCommand(np.array([30.0, -10.0]), 2.5, 4.0),
        HandCommand(0.75, 5.0),
        ModeCommand(Mode.MANIPULATION, "right arm up", 6.0),
        PriorityCommand(np.array([1.0, 1.0, 20.0**0.5, 1.0]), "pallet_jack", 7.0),
        PriorityCommand(np.array([0.5, 2.0, 3.0, 1.5]), "custom", 8.0),
    ],
    ids=lambda c: type(c).__name__,
)
def test_every_command_round_trips_through_cdr(command) -> None:
    stream, msg = encode_command(command)
    got = CommandIntake().accept(stream, m.encode(msg), m.encode_attachment(1, "op"))
    assert type(got) is type(command)
    for f in command.__dataclass_fields__:
        a, b = getattr(got, f), getattr(command, f)
        if isinstance(b, np.ndarray):
            np.testing.assert_allclose(a, b)
        elif isinstance(b, float):
            assert a == pytest.approx(b, abs=1e-9)
        else:
            assert a == b


def test_attachment_and_time_encoding() -> None:
    assert m.decode_attachment(m.encode_attachment(2**40 + 3, "operator")) == (
        2**40 + 3,
        "operator",
    )
    with pytest.raises(ValueError):
        m.decode_attachment(b"\x01\x02")
    t = m.stamp_to_time(12.999999999_7)
    assert (t.sec, t.nanosec) == (13, 0)
    assert m.time_to_stamp(m.stamp_to_time(0.123456789)) == pytest.approx(0.123456789, abs=1e-9)


def _k(values: np.ndarray):
    return m.stiffness(0.0, "world", values)


BAD = {
    "non_finite": ("pose", m.pose_stamped(0.0, "world", np.array([np.nan, 0, 0.5]), Q_ID)),
    "non_unit_quaternion": (
        "pose",
        m.pose_stamped(0.0, "world", np.array([1.0, 0, 0.5]), np.array([0.0, 0.0, 0.0, 1.001])),
    ),
    "out_of_area": ("pose", m.pose_stamped(0.0, "world", np.array([1.0, 0, 50.0]), Q_ID)),
    "wrong_frame": ("pose", m.pose_stamped(0.0, "base", np.array([1.0, 0, 0.5]), Q_ID)),
    "not_symmetric": ("stiffness", _k(np.diag([300.0] * 6) + np.triu(np.ones((6, 6)), 1))),
    "not_positive_definite": ("stiffness", _k(np.diag([300.0, -1.0, 300.0, 10.0, 10.0, 10.0]))),
    "out_of_bounds": ("hand", m.hand(0.0, 1.5)),
    "unknown_mode": ("mode", m.mode(0.0, "dance")),
    "unknown_preset": ("priority", m.priority(0.0, "forklift", np.ones(4))),
}
# priority weights: finite always, explicit ones in [0.1, 10]
BAD_PRIORITY = {
    "nan weight": ("non_finite", m.priority(0.0, "", np.array([1.0, np.nan, 1.0, 1.0]))),
    "inf with a preset": ("non_finite", m.priority(0.0, "arm", np.array([np.inf, 1, 1, 1]))),
    "zero weight": ("out_of_bounds", m.priority(0.0, "", np.array([1.0, 1.0, 0.0, 1.0]))),
    "negative weight": ("out_of_bounds", m.priority(0.0, "", np.array([-1.0, 1.0, 1.0, 1.0]))),
    "weight above 10": ("out_of_bounds", m.priority(0.0, "", np.array([1.0, 1.0, 11.0, 1.0]))),
}


@pytest.mark.parametrize("case", sorted(BAD_PRIORITY))
def test_invalid_priorities_are_rejected_with_their_reason(case: str) -> None:
    reason, msg = BAD_PRIORITY[case]
    intake = CommandIntake()
    assert _send(intake, "priority", msg, 1) is None
    assert intake.rejected.counts == {reason: 1}


def test_priority_presets_resolve_to_the_thesis_weights() -> None:
    """A named preset carries its weights (the message's fields are ignored); ``pallet_jack``
    is the thesis' η_A = η_Bx = η_By = 1, η_Byaw = √20 (§3.3.4)."""
    intake = CommandIntake()
    got = _send(intake, "priority", m.priority(0.0, "pallet_jack", np.zeros(4)), 1)
    assert isinstance(got, PriorityCommand) and got.preset == "pallet_jack"
    np.testing.assert_allclose(got.weights, [1.0, 1.0, np.sqrt(20.0), 1.0])
    got = _send(intake, "priority", m.priority(0.0, "", np.array([0.1, 10.0, 2.0, 1.0])), 2)
    assert isinstance(got, PriorityCommand) and got.preset == "custom"
    np.testing.assert_allclose(got.weights, [0.1, 10.0, 2.0, 1.0])
    assert streams.stream("cmd", "priority").event  # never latest-only: none may be lost


@pytest.mark.parametrize("reason", sorted(BAD))
def test_invalid_commands_are_rejected_with_their_reason(reason: str) -> None:
    stream, msg = BAD[reason]
    intake = CommandIntake()
    assert _send(intake, stream, msg, 1) is None
    assert intake.rejected.counts == {reason: 1}
    assert reason in intake.last_error


def test_malformed_bytes_missing_attachment_and_order() -> None:
    intake = CommandIntake()
    good = m.encode(m.hand(0.0, 0.5))
    assert intake.accept("hand", b"\x00\x01garbage", m.encode_attachment(1, "op")) is None
    assert intake.accept("hand", good[:7], m.encode_attachment(2, "op")) is None
    assert intake.accept("hand", good, None) is None
    assert intake.accept("nope", good, m.encode_attachment(3, "op")) is None
    assert intake.accept("hand", good, m.encode_attachment(5, "op")) is not None
    assert intake.accept("hand", good, m.encode_attachment(5, "op")) is None  # replayed
    assert intake.accept("hand", good, m.encode_attachment(4, "op")) is None  # older
    assert intake.accept("hand", good, m.encode_attachment(1, "other")) is not None  # new source
    assert intake.rejected.counts == {
        "decode": 2,
        "no_attachment": 1,
        "unknown_stream": 1,
        "out_of_order": 2,
    }
    assert intake.accepted == 2


def test_stale_commands_are_rejected_on_the_robot_clock() -> None:
    from hitl.validation import IntakeLimits

    now = [10.0]
    intake = CommandIntake(limits=IntakeLimits(stale_after=0.1), clock=lambda: now[0])
    assert _send(intake, "hand", m.hand(9.95, 0.5), 1) is not None
    assert _send(intake, "hand", m.hand(9.5, 0.5), 2) is None
    assert intake.rejected.counts == {"stale": 1}


def test_hitl_msgs_and_schema_text() -> None:
    store = m.typestore()
    for name in m.hitl_msg_files():
        assert name in store.types
    text = m.msg_definition("hitl_msgs/msg/Stiffness")
    assert "float64[36] stiffness" in text and "MSG: std_msgs/Header" in text
    for s in streams.STREAMS:
        assert s.msgtype in store.types, s


def test_keys() -> None:
    assert keys.cmd("moca", "pose") == "hitl/moca/cmd/pose"
    assert keys.parse("hitl/moca/state/ee_pose") == ("moca", "state", "ee_pose")
    assert keys.all_of("moca") == "hitl/moca/**"
    for bad in ("a/b", "", "x y"):
        with pytest.raises(ValueError):
            keys.cmd(bad, "pose")
    with pytest.raises(ValueError):
        keys.key("moca", "bogus", "pose")
    with pytest.raises(ValueError):
        keys.parse("other/moca/cmd/pose")
