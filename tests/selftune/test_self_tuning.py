"""The self-tuning laws (thesis §3.2, Eqs. 3.4–3.21, Algorithm 1) against transcriptions of
the thesis' formulas written here, not copied from the implementation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robot_side.controllers.self_tuning import (
    AxisTuningParams,
    ForceChange,
    VectorTuningParams,
    along_direction,
    axis_update,
    motion_frame,
    vector_update,
)
from robot_side.controllers.stiffness import damping_factorization, sqrtm_spd

finite = st.floats(-50.0, 50.0, allow_nan=False)
vec3 = st.lists(finite, min_size=3, max_size=3).map(np.array)


@pytest.mark.parametrize("window", [1, 3, 50])
def test_force_change_is_the_change_of_the_windowed_mean(window: int) -> None:
    rng = np.random.default_rng(window)
    f = np.cumsum(rng.normal(0, 1, (700, 3)), axis=0)
    fc = ForceChange(window)
    for t in range(len(f)):
        got = fc.push(f[t]).copy()
        if t + 1 < 2 * window:
            assert np.all(got == 0.0)
            continue
        recent = f[t - window + 1 : t + 1].mean(axis=0)
        older = f[t - 2 * window + 1 : t - window + 1].mean(axis=0)
        assert np.allclose(got, recent - older, atol=1e-9)
    if window == 1:  # Eq. 3.4 literally: F_t − F_{t−1}
        assert np.allclose(got, f[-1] - f[-2], atol=1e-12)


def test_force_change_refuses_a_bad_window() -> None:
    for w in (0, -1, 2.5):
        with pytest.raises(ValueError):
            ForceChange(w)  # type: ignore[arg-type]


def axis_transcription(k, x_d, x_a, f_t, f_prev, dt, p: AxisTuningParams):
    """Eqs. 3.4–3.7 per axis, as written in §3.2.1."""
    out = []
    for i in range(3):
        df = f_t[i] - f_prev[i]  # (3.4)
        dx = abs(x_d[i] - x_a[i])  # (3.5)
        ki = k[i]
        if p.increase_on == "force_drop":
            up = df < -p.epsilon
        else:
            up = f_t[i] < -p.epsilon and not df > p.epsilon
        if up and -p.f_max < f_t[i] < p.f_max:
            ki = ki + p.alpha * dx * dt  # (3.6)
        elif df > p.epsilon and dx < p.dx_max:
            ki = ki - p.beta * df * dt  # (3.7)
        out.append(min(max(ki, p.k_min), p.k_max))
    return np.array(out)


@settings(max_examples=300)
@given(
    k=st.lists(st.floats(100.0, 3000.0), min_size=3, max_size=3).map(np.array),
    x_d=vec3,
    dx=st.lists(st.floats(-0.2, 0.2), min_size=3, max_size=3).map(np.array),
    f_t=vec3,
    df=st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3).map(np.array),
    mode=st.sampled_from(["force_drop", "load"]),
)
def test_axis_law_matches_eqs_3_4_to_3_7(k, x_d, dx, f_t, df, mode) -> None:
    p = AxisTuningParams(increase_on=mode)
    x_a = x_d - dx
    f_prev = f_t - df
    expected = axis_transcription(k, x_d, x_a, f_t, f_prev, 1e-3, p)
    got = axis_update(k, x_d - x_a, f_t - f_prev, f_t, 1e-3, p)
    assert np.allclose(got, expected, rtol=0, atol=1e-9)


def test_axis_law_uses_the_thesis_values() -> None:
    p = AxisTuningParams()
    assert (p.alpha, p.beta, p.k_min, p.k_rot) == (5000.0, 50.0, 100.0, 20.0)
    # a 2 cm sag on z while a load builds up (ΔF_z < 0): +α·0.02·ΔT per tick, x and y kept
    k = axis_update(
        np.full(3, 100.0),
        np.array([0, 0, 0.02]),
        np.array([0, 0, -1.0]),
        np.array([0, 0, -5.0]),
        1e-3,
        p,
    )
    assert np.allclose(k, [100.0, 100.0, 100.0 + 5000 * 0.02 * 1e-3])
    # beyond f_max no stiffening; beyond δx_max no softening
    assert (
        axis_update(
            np.full(3, 500.0), np.full(3, 0.02), np.full(3, -1.0), np.full(3, -p.f_max), 1e-3, p
        ).tolist()
        == [500.0] * 3
    )
    assert (
        axis_update(
            np.full(3, 500.0), np.full(3, p.dx_max), np.full(3, 1.0), np.zeros(3), 1e-3, p
        ).tolist()
        == [500.0] * 3
    )


def algorithm_1(k_st, p_vec, x_d, x_a, df_vec, dt, p: VectorTuningParams):
    """Algorithm 1's adaptation block (inside I_e, no fault)."""
    p_hat = p_vec / np.linalg.norm(p_vec)
    dP = abs(np.dot(x_d - x_a, p_hat))  # (3.18), (3.19)
    df = np.dot(df_vec, p_hat)  # (3.21)
    if dP >= p.dp_threshold:
        k_st = k_st + p.alpha * dP * dt  # (3.17)
    elif df >= p.epsilon:
        k_st = k_st - 0.01 * p.alpha * df * dt  # (3.20), β = 10⁻² α
    return min(max(k_st, p.k_min), p.k_max)


@settings(max_examples=300)
@given(
    k_st=st.floats(500.0, 3000.0),
    p_vec=vec3.filter(lambda v: np.linalg.norm(v) > 1e-3),
    x_d=vec3,
    dx=st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3).map(np.array),
    df=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array),
)
def test_vector_law_matches_algorithm_1(k_st, p_vec, x_d, dx, df) -> None:
    p = VectorTuningParams()
    x_a = x_d - dx
    p_hat = p_vec / np.linalg.norm(p_vec)
    got = vector_update(k_st, abs(float((x_d - x_a) @ p_hat)), float(df @ p_hat), 1e-3, p)
    assert got == pytest.approx(algorithm_1(k_st, p_vec, x_d, x_a, df, 1e-3, p), abs=1e-9)


def test_vector_law_uses_the_thesis_values() -> None:
    p = VectorTuningParams()
    assert p.alpha == 20000.0  # Table 3.2's mean, Eq. 3.26
    assert np.mean([16200, 16800, 19400, 22300, 21800, 23500]) == pytest.approx(20000, rel=0.001)
    assert (p.beta_value, p.k_min, p.dp_threshold) == (200.0, 500.0, 0.01)
    assert p.d_min == pytest.approx(2 * 0.7 * math.sqrt(500.0))
    # a 2 cm lag along the motion for 1 s at 1 kHz raises k_st by α · 0.02 = 400 N/m
    k = 500.0
    for _ in range(1000):
        k = vector_update(k, 0.02, 0.0, 1e-3, p)
    assert k == pytest.approx(900.0)
    # below ΔP_t nothing changes unless the force along P̂ grows by ε or more
    assert vector_update(900.0, 0.0099, 0.19, 1e-3, p) == 900.0
    assert vector_update(900.0, 0.0099, 1.0, 1e-3, p) == pytest.approx(900.0 - 200 * 1.0e-3)


@settings(max_examples=300)
@given(
    p_vec=vec3.filter(lambda v: np.linalg.norm(v) > 1e-6),
    k_st=st.floats(500.0, 3000.0),
    k_min=st.floats(10.0, 500.0),
)
def test_motion_frame_and_eqs_3_13_to_3_16(p_vec, k_st, k_min) -> None:
    p_hat = p_vec / np.linalg.norm(p_vec)
    U = motion_frame(p_hat)
    assert np.allclose(U.T @ U, np.eye(3), atol=1e-12)
    assert np.linalg.det(U) == pytest.approx(1.0)
    assert np.allclose(U[:, 0], p_hat)
    # (3.13, 3.15): K_c = U Σ_k Uᵀ
    K_thesis = U @ np.diag([k_st, k_min, k_min]) @ U.T
    K = along_direction(p_hat, k_st, k_min, np.empty((3, 3)))
    assert np.allclose(K, K_thesis, rtol=1e-12, atol=1e-9)
    assert np.allclose(along_direction(-p_hat, k_st, k_min, np.empty((3, 3))), K, atol=1e-9)
    assert np.linalg.eigvalsh(K)[0] > 0
    # Fig. 3.16: the diagonal adds up to k_st (plus the two other axes' k_min)
    assert np.trace(K) == pytest.approx(k_st + 2 * k_min)
    # (3.14, 3.16): D_c = U Σ_d Uᵀ with d = 2ζ√k is Eq. 3.8's factorization with Λ = I
    zeta = 0.7
    D = along_direction(
        p_hat, 2 * zeta * math.sqrt(k_st), 2 * zeta * math.sqrt(k_min), np.empty((3, 3))
    )
    D_thesis = U @ np.diag([2 * zeta * math.sqrt(k_st)] + [2 * zeta * math.sqrt(k_min)] * 2) @ U.T
    assert np.allclose(D, D_thesis, atol=1e-9)
    assert np.allclose(D, damping_factorization(np.eye(3), sqrtm_spd(K), zeta), atol=1e-9)


def test_motion_frame_is_defined_on_the_axes() -> None:
    for axis in np.eye(3):
        for sign in (1.0, -1.0):
            U = motion_frame(sign * axis)
            assert np.allclose(U.T @ U, np.eye(3)) and np.allclose(U[:, 0], sign * axis)


@pytest.mark.parametrize(
    "kw",
    [
        {"alpha": 0.0},
        {"k_min": 600.0, "k_max": 500.0},
        {"epsilon": -1.0},
        {"dp_threshold": math.nan},
        {"beta": -1.0},
        {"delta_t": 0.0},
    ],
)
def test_vector_params_are_validated(kw: dict) -> None:
    with pytest.raises(ValueError):
        VectorTuningParams(**kw)


@pytest.mark.parametrize(
    "kw", [{"beta": 0.0}, {"f_max": -1.0}, {"increase_on": "always"}, {"k_rot": math.inf}]
)
def test_axis_params_are_validated(kw: dict) -> None:
    with pytest.raises(ValueError):
        AxisTuningParams(**kw)
