"""Eq. 4.4 full model, simple mode and the shaper (SPD, bounds, rate limit, geometry)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices.emg.arm_model import LOWER, UPPER, HumanArm
from devices.emg.muscles import MuscleSet
from devices.emg.stiffness import (
    FullStiffnessModel,
    StiffnessShaper,
    calibrate_tele_impedance,
    rotation_z,
    simple_stiffness,
)

MODEL = FullStiffnessModel()


def _is_spd(K: np.ndarray) -> bool:
    return bool(
        np.allclose(K, K.T, atol=1e-9 * max(1.0, np.abs(K).max()))
        and np.linalg.eigvalsh(K).min() > 0
    )


# postures away from the straight-line elbow singularity (elbow >= 20 deg) and from the shoulder
# chain's gimbal lock at 90 deg abduction, where the humerus lies along the flexion axis, so
# that flexion and humeral rotation turn about one axis and no muscle can tell them apart
# (K_q has rank 6 there: a property of the coordinates, not of the muscles)
q_strategy = (
    st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7)
    .map(lambda u: LOWER + np.array(u) * (UPPER - LOWER))
    .filter(lambda q: q[3] > np.radians(20) and abs(q[1] - np.pi / 2) > np.radians(5))
)


@settings(max_examples=60, deadline=None)
@given(q_strategy, st.floats(0.01, 1.0))
def test_full_model_spd(q: np.ndarray, a_cc: float) -> None:
    """J_a^{+T} K_q J_a^+ with full-rank K_q and rank-3 J_a^+ is SPD."""
    assert _is_spd(MODEL.endpoint_stiffness(q, a_cc))


@settings(max_examples=60, deadline=None)
@given(q_strategy)
def test_joint_stiffness_full_rank(q: np.ndarray) -> None:
    """20 muscles: J_musc^T K_syn J_musc has rank 7 (biceps+triceps alone would give <= 2)."""
    Kq = MODEL.joint_stiffness(q, 1.0)
    assert np.linalg.matrix_rank(Kq, tol=1e-8 * np.abs(Kq).max()) == 7
    Jm = MuscleSet(HumanArm()).jacobian(q)
    two = Jm[[9, 10]]  # BIC, TRI_long
    assert np.linalg.matrix_rank(two.T @ two) <= 2


def test_muscle_jacobian_is_length_derivative() -> None:
    """J_musc = dl/dq (finite differences)."""
    ms = MuscleSet(HumanArm())
    q = np.radians([40, 20, 10, 80, 20, 10, 5])
    J = ms.jacobian(q)
    eps = 1e-6
    Jfd = np.column_stack(
        [(ms.lengths(q + eps * e) - ms.lengths(q - eps * e)) / (2 * eps) for e in np.eye(7)]
    )
    np.testing.assert_allclose(J, Jfd, atol=1e-7)


def test_major_axis_along_hand_shoulder_line(arm_fit) -> None:
    """Mussa-Ivaldi, Hogan & Bizzi 1985: the endpoint-stiffness ellipse's major axis points
    roughly toward the shoulder (their measured orientations deviate by up to ~30 deg);
    checked on IK postures of the real marker recording spread over its duration, within
    their workspace: hand 0.3-0.6 m from the shoulder, elbow flexion 25-110 deg. Outside it
    the straight-line paths fail: near-straight elbow (flexor lines pass through the joint)
    and deep flexion > 110 deg (the triceps wraps over the olecranon in Holzbaur's model; a
    straight line cannot, and the major axis then deviates by 26-47 deg on this recording)."""
    model = FullStiffnessModel(arm_fit.arm)
    q = arm_fit.q
    dist = np.array([np.linalg.norm(model.arm.hand_position(qi)) for qi in q])
    picks = [
        i
        for i in range(0, len(q), 29)
        if np.radians(25) < q[i, 3] < np.radians(110) and 0.3 <= dist[i] <= 0.6
    ]
    assert len(picks) >= 8
    angles = []
    for i in picks:
        K = model.endpoint_stiffness(q[i], 0.5)
        w, V = np.linalg.eigh(K)
        h = model.arm.hand_position(q[i])
        angles.append(np.degrees(np.arccos(abs(V[:, -1] @ h / np.linalg.norm(h)))))
    assert np.median(angles) < 20.0
    assert np.max(angles) < 35.0


def test_volume_grows_with_acc(arm_fit) -> None:
    """Eq. 4.4 is linear in a_cc: ellipsoid volume ∝ det(K)^(1/2) ∝ a_cc^(3/2)."""
    model = FullStiffnessModel(arm_fit.arm)
    q = arm_fit.q[200]
    vols = [np.sqrt(np.linalg.det(model.endpoint_stiffness(q, a))) for a in (0.1, 0.3, 0.6, 1.0)]
    assert np.all(np.diff(vols) > 0)
    assert vols[-1] / vols[0] == pytest.approx(10**1.5, rel=1e-6)


@given(st.floats(0, 1))
def test_simple_mode_spd_and_endpoints(a: float) -> None:
    K = simple_stiffness(a)
    assert _is_spd(K)
    np.testing.assert_allclose(simple_stiffness(0.0), np.diag([100.0] * 3))
    np.testing.assert_allclose(simple_stiffness(1.0), np.diag([1500.0, 400.0, 400.0]))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=5, max_size=30), st.floats(-np.pi, np.pi))
def test_shaper_output_spd_bounded_and_rate_limited(accs: list[float], yaw: float) -> None:
    sh = StiffnessShaper(R_ws=rotation_z(yaw), max_rate=20000.0)
    prev = None
    q = np.radians([40, 20, 10, 80, 20, 10, 5])
    for k, a in enumerate(accs):
        K = sh(
            MODEL.endpoint_stiffness(q, max(a, 1e-3)) if k % 2 else simple_stiffness(a), k * 0.01
        )
        w = np.linalg.eigvalsh(K)
        assert _is_spd(K) and w.min() >= 10 - 1e-6 and w.max() <= 3000 + 1e-6
        if prev is not None:
            assert np.linalg.norm(K - prev) <= 20000.0 * 0.01 + 1e-6
        prev = K
        cmd = sh.command(K, k * 0.01).stiffness
        assert cmd.shape == (6, 6) and _is_spd(cmd)
        np.testing.assert_allclose(cmd[3:, 3:], 10.0 * np.eye(3))


def test_world_rotation_maps_major_axis() -> None:
    """R_ws rotates the ellipsoid: x_S major axis -> world y for a 90 deg yaw."""
    sh = StiffnessShaper(R_ws=rotation_z(np.pi / 2))
    K = sh(simple_stiffness(1.0), 0.0)
    w, V = np.linalg.eigh(K)
    assert abs(V[1, -1]) == pytest.approx(1.0, abs=1e-9)


def test_shaper_rejects_nonfinite_and_holds() -> None:
    sh = StiffnessShaper()
    K0 = sh(simple_stiffness(0.5), 0.0)
    K1 = sh(np.full((3, 3), np.nan), 0.01)
    np.testing.assert_allclose(K1, K0)
    assert sh.rejected == 1


def test_calibrate_tele_impedance_recovers_scale() -> None:
    """Least-squares scale: measurements = 2.5 x model -> c = 2.5, then the model matches."""
    model = FullStiffnessModel()
    postures = [
        np.radians(v)
        for v in ([30, 20, 0, 90, 0, 0, 0], [60, 30, 30, 60, 40, 0, 0], [90, 10, -20, 45, 0, 10, 0])
    ]
    accs = [0.3, 0.6, 1.0]
    measured = [2.5 * model.endpoint_stiffness(q, a) for q, a in zip(postures, accs, strict=True)]
    c = calibrate_tele_impedance(model, postures, accs, measured)
    assert c == pytest.approx(2.5, rel=1e-9)
    np.testing.assert_allclose(model.endpoint_stiffness(postures[0], 0.3), measured[0], rtol=1e-9)


def test_joint_stiffness_loses_one_rank_at_the_shoulders_gimbal_lock():
    """At 90 deg abduction shoulder flexion (q1) and humeral rotation (q3) turn about one axis:
    K_q's null direction mixes the two equally, whatever the muscles do."""
    q = (LOWER + UPPER) / 2
    q[1], q[3] = np.pi / 2, np.radians(90)
    w, V = np.linalg.eigh(MODEL.joint_stiffness(q, 1.0))
    assert w[0] < 1e-12 * w[-1] < w[1]
    null = V[:, 0] * np.sign(V[0, 0])
    np.testing.assert_allclose(np.abs(null[[0, 2]]), [np.sqrt(0.5)] * 2, atol=1e-6)
    assert np.abs(null[[1, 3, 4, 5, 6]]).max() < 1e-6
