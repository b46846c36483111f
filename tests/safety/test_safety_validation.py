"""Validation at the bus boundary: staleness and future stamps on the robot's clock, pose rate
(implied speed), operating area, order per source, and forgetting a node that left."""

from __future__ import annotations

import numpy as np

from hitl import messages as m
from hitl.commands import PoseCommand, StiffnessCommand
from hitl.validation import CommandIntake, IntakeLimits, encode_command

Q = np.array([0.0, 0.0, 0.0, 1.0])


class Clock:
    t = 5.0

    def __call__(self) -> float:
        return self.t


def _send(intake: CommandIntake, cmd, seq: int, source: str = "op"):
    stream, msg = encode_command(cmd)
    return intake.accept(stream, m.encode(msg), m.encode_attachment(seq, source))


def test_stale_and_future_stamps_are_rejected_on_the_robot_clock():
    clock = Clock()
    intake = CommandIntake(limits=IntakeLimits(stale_after=0.1), clock=clock)
    p = np.array([0.5, 0.0, 0.8])
    assert _send(intake, PoseCommand(p, Q, 4.95), 1) is not None  # 50 ms old
    assert _send(intake, PoseCommand(p, Q, 4.899), 2) is None  # 101 ms old
    assert _send(intake, PoseCommand(p, Q, 5.2), 3) is None  # from the future
    assert intake.rejected.counts == {"stale": 1, "future": 1}


def test_pose_rate_rejects_implied_speed_beyond_the_limit():
    """‖Δp‖ ≤ 2 m/s · max(Δt, 50 ms) against the last accepted pose of the same source."""
    clock = Clock()
    intake = CommandIntake(limits=IntakeLimits(stale_after=0.1), clock=clock)
    p = np.array([0.5, 0.0, 0.8])
    assert _send(intake, PoseCommand(p, Q, 5.0), 1) is not None
    clock.t = 5.01
    assert _send(intake, PoseCommand(p + [0.099, 0, 0], Q, 5.01), 2) is not None  # in window
    clock.t = 5.02
    assert _send(intake, PoseCommand(p + [0.3, 0, 0], Q, 5.02), 3) is None  # 20 m/s
    assert intake.rejected.counts == {"rate": 1}
    # another source has its own history
    assert _send(intake, PoseCommand(p + [0.3, 0, 0], Q, 5.02), 1, "other") is not None
    # rotation: 0.3 rad in 10 ms > 4 rad/s · 50 ms
    th = 0.3
    q_rot = np.array([0.0, 0.0, np.sin(th / 2), np.cos(th / 2)])
    clock.t = 5.03
    assert _send(intake, PoseCommand(p + [0.099, 0, 0], q_rot, 5.03), 4) is None
    assert intake.rejected.counts == {"rate": 2}


def test_operating_area_and_counts_per_reason():
    intake = CommandIntake(limits=IntakeLimits(area_min=(-1, -1, 0), area_max=(1, 1, 1.5)))
    assert _send(intake, PoseCommand(np.array([1.2, 0.0, 0.5]), Q), 1) is None
    assert _send(intake, PoseCommand(np.array([0.5, 0.0, -0.1]), Q), 2) is None
    assert _send(intake, PoseCommand(np.array([0.5, 0.0, 0.5]), Q * 1.1), 3) is None
    k_bad = np.diag([100.0, 100.0, -1.0, 10.0, 10.0, 10.0])
    assert _send(intake, StiffnessCommand(k_bad), 1) is None
    assert intake.rejected.counts == {
        "out_of_area": 2,
        "non_unit_quaternion": 1,
        "not_positive_definite": 1,
    }


def test_out_of_order_until_the_node_is_forgotten():
    intake = CommandIntake()
    p = np.array([0.5, 0.0, 0.8])
    assert _send(intake, PoseCommand(p, Q), 10) is not None
    assert _send(intake, PoseCommand(p, Q), 3) is None
    assert intake.rejected.counts == {"out_of_order": 1}
    intake.forget_source("op")  # its liveliness went away; it comes back, new session
    assert _send(intake, PoseCommand(p, Q), 1) is not None
    assert intake.last_source == "op"
