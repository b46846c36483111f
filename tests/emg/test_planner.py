"""HandMotionPlanner: no jump at start, scaling, bound, frame mapping."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from devices.emg.planner import HandMotionPlanner
from devices.emg.stiffness import rotation_z

EE0 = np.array([0.6, -0.1, 0.9])
Q0 = np.array([0.0, 1.0, 0.0, 0.0])
H0 = np.array([0.3, -0.2, -0.25])


def test_no_jump_at_start() -> None:
    p = HandMotionPlanner(scale=2.0)
    p.start(H0, EE0, Q0)
    cmd = p.target(H0)
    np.testing.assert_array_equal(cmd.position, EE0)
    np.testing.assert_array_equal(cmd.quaternion, Q0)


vec = st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3).map(np.array)


@given(vec, st.floats(0.1, 3.0))
def test_scaled_and_bounded(d: np.ndarray, s: float) -> None:
    p = HandMotionPlanner(scale=s, max_displacement=0.4)
    p.start(H0, EE0, Q0)
    disp = p.target(H0 + d).position - EE0
    assert np.linalg.norm(disp) <= 0.4 + 1e-12
    if np.linalg.norm(s * d) <= 0.4:
        np.testing.assert_allclose(disp, s * d, atol=1e-12)
    else:  # bounded along the same direction
        np.testing.assert_allclose(disp / np.linalg.norm(disp), d / np.linalg.norm(d), atol=1e-9)


def test_frame_mapping_and_rejection() -> None:
    p = HandMotionPlanner(R_ws=rotation_z(np.pi / 2))
    p.start(H0, EE0, Q0)
    cmd = p.target(H0 + np.array([0.1, 0.0, 0.0]))  # hand forward in Σ_S
    np.testing.assert_allclose(cmd.position - EE0, [0.0, 0.1, 0.0], atol=1e-12)
    held = p.target(np.array([np.nan, 0.0, 0.0]))
    np.testing.assert_allclose(held.position, cmd.position)
    assert p.rejected == 1


def test_restart_records_new_reference() -> None:
    p = HandMotionPlanner()
    p.start(H0, EE0, Q0)
    p.target(H0 + 0.1)
    p.stop()
    with pytest.raises(RuntimeError):
        p.target(H0)
    p.start(H0 + 0.3, EE0 + 1.0, Q0)
    np.testing.assert_allclose(p.target(H0 + 0.3).position, EE0 + 1.0)


def test_twist_is_the_targets_velocity() -> None:
    """The feed-forward twist is the target's velocity in the world: a hand moving at a
    constant 0.1 m/s forward in Σ_S, with the shoulder frame turned 90° (world +y), polled at
    100 Hz, gives 0.1 m/s along world y once the low-pass (α = dt/(τ + dt) per poll) has
    settled; a rejected sample holds the target, so its twist is zero."""
    p = HandMotionPlanner(R_ws=rotation_z(np.pi / 2), scale=2.0)
    p.start(H0, EE0, Q0)
    for k in range(40):
        t = k * 0.01
        p.target(H0 + np.array([0.05 * t, 0.0, 0.0]), t)
    tw = p.twist(0.4)
    decay = (1.0 - 0.01 / (0.05 + 0.01)) ** 39  # 39 velocity updates
    np.testing.assert_allclose(tw.linear, [0.0, 0.1, 0.0], atol=0.1 * decay + 1e-12)
    np.testing.assert_array_equal(tw.angular, np.zeros(3))
    p.target(np.array([np.nan, 0.0, 0.0]), 0.41)
    np.testing.assert_array_equal(p.twist(0.41).linear, np.zeros(3))
