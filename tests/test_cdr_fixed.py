"""hitl.cdr_fixed: the fixed-layout encoder of the state streams gives exactly the bytes of the
reference encoder (rosbags, hitl.messages.encode) and decodes back to the values; a builder
that does not copy its values unchanged is refused."""

from __future__ import annotations

import numpy as np
import pytest

from hitl import cdr_fixed
from hitl import messages as m
from robot_side.model import JOINT_NAMES

NAMES = list(JOINT_NAMES)
CASES = {
    "pose": (
        cdr_fixed.pose_stamped("world"),
        7,
        lambda t, v: m.pose_stamped(t, "world", v[:3], v[3:]),
    ),
    "twist": (
        cdr_fixed.twist_stamped("base"),
        6,
        lambda t, v: m.twist_stamped(t, "base", v[:3], v[3:]),
    ),
    "wrench": (
        cdr_fixed.wrench_stamped("world"),
        6,
        lambda t, v: m.wrench_stamped(t, "world", v[:3], v[3:]),
    ),
    "stiffness": (
        cdr_fixed.stiffness("world"),
        36,
        lambda t, v: m.stiffness(t, "world", v.reshape(6, 6)),
    ),
    "joints": (
        cdr_fixed.joint_state(NAMES),
        30,
        lambda t, v: m.joint_state(t, NAMES, v[:10], v[10:20], v[20:]),
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_bytes_are_identical_to_rosbags_for_random_values_and_stamps(name):
    enc, n, build = CASES[name]
    rng = np.random.default_rng(7)
    # stamps across second boundaries and the nanosecond rounding edge
    stamps = [0.0, 0.001, 1.0, 12.345678912, 59.9999999996, 3600.5, *rng.uniform(0, 1e5, 20)]
    for t in stamps:
        v = rng.normal(scale=rng.choice([1e-3, 1.0, 1e4]), size=n)
        v[rng.integers(n)] = 0.0
        assert enc.encode(t, v) == m.encode(build(t, v)), (name, t)


def test_decoding_gives_back_the_values_and_the_stamp():
    enc, _, _ = CASES["joints"]
    v = np.arange(30, dtype=float) * 0.5 - 3.0
    msg = m.decode(enc.encode(7.25, v), "sensor_msgs/msg/JointState")
    assert m.time_to_stamp(msg.header.stamp) == 7.25
    assert list(msg.name) == NAMES
    np.testing.assert_array_equal(np.concatenate([msg.position, msg.velocity, msg.effort]), v)


def test_a_builder_that_changes_or_drops_its_values_is_refused():
    with pytest.raises(ValueError, match="exactly once"):  # scales the quaternion
        cdr_fixed.FixedCdr(lambda t, v: m.pose_stamped(t, "world", v[:3], 2.0 * v[3:]), 7)
    with pytest.raises(ValueError, match="exactly once"):  # a value never reaches the message
        cdr_fixed.FixedCdr(lambda t, v: m.twist_stamped(t, "world", v[:3], np.zeros(3)), 6)
