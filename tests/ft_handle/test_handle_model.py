"""The handle model against its equations: the handle's weight, the adjoint into Σ_EE,
the dead-band, Eq. 4.1's exact discretization, the speed limit, tare on clamp, integration."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices.ft_handle.model import (
    CONTACT_EE_SPEED,
    HandleConfig,
    HandleModel,
    admittance_step,
    deadband,
    handle_weight_on_sensor,
    limit_twist,
    wrench_to_ee,
)

ROT = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(lambda v: pin.exp3(np.array(v)))


def test_thesis_defaults() -> None:
    c = HandleConfig()
    assert c.sensor_offset == (0.0, -0.21, 0.0) and c.mass == 0.47
    assert c.inertia == (3, 3, 3, 0.1, 0.1, 0.1) and c.damping == (20, 20, 20, 0.5, 0.5, 0.5)
    from robot_side.limits import CONTACT_EE_SPEED as ROBOT_CONTACT

    assert c.max_speed == CONTACT_EE_SPEED == ROBOT_CONTACT
    for bad in (
        dict(mass=-1.0),
        dict(inertia=(0, 3, 3, 1, 1, 1)),
        dict(max_speed=0.0),
        dict(sensor_quat_xyzw=(0, 0, 0, 2.0)),
    ):
        with pytest.raises(ValueError):
            HandleConfig(**bad)


@settings(max_examples=100, deadline=None)
@given(ROT, st.lists(st.floats(-50, 50), min_size=6, max_size=6))
def test_adjoint_into_the_ee_frame(r: np.ndarray, w: list[float]) -> None:
    p = np.array([0.0, -0.21, 0.0])
    m = pin.SE3(r, p)
    w = np.array(w)
    got = wrench_to_ee(w, m)
    f = r @ w[:3]
    np.testing.assert_allclose(got[:3], f, atol=1e-9)
    np.testing.assert_allclose(got[3:], r @ w[3:] + np.cross(p, f), atol=1e-9)


def test_a_push_at_the_handle_is_a_force_and_a_moment_at_the_ee() -> None:
    # 10 N along x at the sensor, 0.21 m along -y of the EE: 2.1 N m about +z at the EE
    got = wrench_to_ee(np.array([10.0, 0, 0, 0, 0, 0]), HandleConfig().ee_to_sensor)
    np.testing.assert_allclose(got, [10, 0, 0, 0, 0, 2.1], atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(ROT)
def test_the_handle_weight_is_compensated_in_any_orientation(r: np.ndarray) -> None:
    model = HandleModel()
    c = model.cfg
    measured = handle_weight_on_sensor(r @ c.ee_to_sensor.rotation, c.mass, np.array(c.com))
    assert np.linalg.norm(measured[:3]) == pytest.approx(0.47 * 9.81)
    np.testing.assert_allclose(model.compensated(measured, r), 0.0, atol=1e-12)
    # with a level EE the weight pulls the sensor along -z, and the CoM offset makes a moment
    lvl = handle_weight_on_sensor(np.eye(3), 0.47, np.array([0.0, -0.06, 0.0]))
    np.testing.assert_allclose(lvl, [0, 0, -4.6107, 0.06 * 4.6107, 0, 0], atol=1e-4)


def test_deadband_is_continuous_and_removes_small_wrenches() -> None:
    assert np.all(deadband(np.array([0.6, 0.6, 0.3, 0.05, 0, 0]), 1.0, 0.1) == 0)
    w = deadband(np.array([3.0, 4.0, 0, 0, 0, 0.3]), 1.0, 0.1)
    np.testing.assert_allclose(w, [2.4, 3.2, 0, 0, 0, 0.2])  # ‖f‖ 5 -> 4, direction kept
    edge = deadband(np.array([1.0 + 1e-9, 0, 0, 0, 0, 0]), 1.0, 0.1)
    assert abs(edge[0]) < 1e-8


def test_eq_4_1_step_response_is_exact() -> None:
    lam, d = np.array(HandleConfig().inertia), np.array(HandleConfig().damping)
    f = np.array([10.0, 0, -4, 0.2, 0, 0])
    v, dt = np.zeros(6), 0.002
    for k in range(1, 501):
        v = admittance_step(v, f, dt, lam, d)
        t = k * dt
        np.testing.assert_allclose(v, f / d * (1 - np.exp(-t * d / lam)), rtol=1e-12, atol=1e-15)
    # time constants Λ/D: 0.15 s (translation), 0.2 s (rotation)
    assert (lam / d)[0] == pytest.approx(0.15) and (lam / d)[3] == pytest.approx(0.2)


def test_speed_limit_keeps_the_direction() -> None:
    v = limit_twist(np.array([0.3, 0.4, 0, 0, 0, 2.0]), 0.25, 0.5)
    np.testing.assert_allclose(v, [0.15, 0.2, 0, 0, 0, 0.5])


def _level_model(**kw) -> tuple[HandleModel, np.ndarray]:
    m = HandleModel(HandleConfig(**kw))
    c = m.cfg
    weight = handle_weight_on_sensor(c.ee_to_sensor.rotation, c.mass, np.array(c.com))
    return m, weight


def test_clamp_seats_the_target_and_tare_removes_the_offset() -> None:
    m, weight = _level_model(max_lead=None, rotation=False)
    bias = np.array([1.5, -0.7, 2.0, 0.05, 0.02, -0.04])  # the sensor's own offset
    p0 = np.array([0.5, 0.1, 0.9])
    for k in range(100):  # 0.2 s at 500 Hz before the clamp, the wearable part not attached
        assert m.update(k * 0.002, weight + bias, p0, np.eye(3)) is None
    m.clamp(0.2, p0, np.eye(3))
    np.testing.assert_allclose(m.tare, bias, atol=1e-12)
    o = None
    for k in range(1, 500):  # 1 s with no human force: nothing moves
        o = m.update(0.2 + k * 0.002, weight + bias, p0, np.eye(3))
    assert o is not None and np.allclose(o.position, p0) and np.allclose(o.linear, 0)
    # a human push of 4 N along +y: v -> (4 - 1 N dead-band) / 20 = 0.15 m/s, under the limit
    push = weight + bias + np.array([0, 4.0, 0, 0, 0, 0])
    positions, t = [], 1.2
    for k in range(1, 2001):
        o = m.update(t + k * 0.002, push, p0, np.eye(3))
        positions.append(o.position.copy())
    assert o.linear[1] == pytest.approx(0.15, rel=1e-6) and abs(o.linear[0]) < 1e-12
    # the target is the integral of the twist: x(t) = v∞ (t − τ (1 − e^(−t/τ)))
    tt = 4.0
    expected = 0.15 * (tt - 0.15 * (1 - np.exp(-tt / 0.15)))
    assert positions[-1][1] - p0[1] == pytest.approx(expected, rel=2e-3)


def test_the_target_stays_within_its_lead_of_the_measured_ee() -> None:
    m, weight = _level_model(max_lead=0.05)
    p0 = np.array([0.5, 0.0, 0.9])
    m.clamp(0.0, p0, np.eye(3))
    for k in range(1, 3000):  # the robot does not move (blocked)
        o = m.update(k * 0.002, weight + np.array([30.0, 0, 0, 0, 0, 0]), p0, np.eye(3))
    assert np.linalg.norm(o.position - p0) == pytest.approx(0.05)
    assert np.linalg.norm(o.linear) == pytest.approx(0.25)  # the contact-mode EE limit
    ang = np.linalg.norm(
        pin.log3(pin.Quaternion(o.quaternion[3], *o.quaternion[:3]).toRotationMatrix())
    )
    assert ang == pytest.approx(0.2)  # the 2.1 N m·(30/10) moment turned it to its bound
