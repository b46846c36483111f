"""The compiled kernels against a direct NumPy transcription of thesis Eqs. 2.18–2.21, 3.8."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import block_diag, sqrtm

from robot_side.controllers import _kernels as k
from robot_side.model import MocaModel

M_ADM = np.array([32.5, 32.5, 6.5])
D_ADM = np.array([104.0, 104.0, 20.8])
LAM = 1e-3


def reference(model: MocaModel, q, v, p_d, R_d, v_d, K, D, q_null, k_null, mobile):
    M = block_diag(np.diag(M_ADM), model.M[3:, 3:]) if mobile else model.M[3:, 3:]
    C = block_diag(np.diag(D_ADM), model.C[3:, 3:]) if mobile else model.C[3:, 3:]
    J = model.J if mobile else model.J[:, 3:]
    dJ = model.dJ if mobile else model.dJ[:, 3:]
    vv = v if mobile else v[3:]
    Minv = np.linalg.inv(M)
    A = J @ Minv @ J.T
    s, U = np.linalg.eigh(A)
    Lam = U @ np.diag(s / (s**2 + LAM**2)) @ U.T
    Jbar = Minv @ J.T @ Lam
    mu = Lam @ (J @ Minv @ C - dJ) @ Jbar
    dx = np.concatenate([model.ee_pos - p_d, pin.log3(model.ee_rot @ R_d.T)])
    F = mu @ v_d - K @ dx - D @ (J @ vv - v_d)  # (2.19) with ẍ_d = 0
    n = J.shape[1]
    N = np.eye(n) - J.T @ Lam @ J @ Minv  # (2.21)
    tau0 = np.zeros(n)
    kn = k_null
    dn = 2 * np.sqrt(kn * np.diag(model.M)[3:])
    tau0[n - 7 :] = -dn * v[3:] - kn * (q[3:] - q_null)
    tau = J.T @ F + N @ tau0
    tau_arm = tau[n - 7 :] + model.g[3:]
    return tau_arm, (tau[:3] if mobile else np.zeros(3)), A


@pytest.mark.parametrize("mobile", [True, False])
@pytest.mark.parametrize("with_ff", [False, True])
def test_kernel_matches_numpy_reference(mobile: bool, with_ff: bool) -> None:
    model = MocaModel.from_mjcf()
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = np.concatenate(
            [rng.uniform(-1, 1, 3), rng.uniform(model.lower[3:] + 0.2, model.upper[3:] - 0.2)]
        )
        v = rng.normal(0, 0.3, 10)
        model.update(q, v)
        p_d = model.ee_pos + rng.normal(0, 0.05, 3)
        R_d = pin.exp3(rng.normal(0, 0.2, 3)) @ model.ee_rot
        v_d = rng.normal(0, 0.1, 6) if with_ff else np.zeros(6)
        G = rng.normal(size=(6, 6))
        K = G @ G.T + np.diag([800.0] * 3 + [30.0] * 3)
        s, U = np.linalg.eigh(model.J[:, 3:] @ np.linalg.inv(model.M[3:, 3:]) @ model.J[:, 3:].T)
        D = np.diag([50.0] * 3 + [5.0] * 3)
        q_null = rng.uniform(-0.5, 0.5, 7)
        tau = np.zeros(10)
        F = np.zeros(6)
        A = np.zeros((6, 6))
        k.whole_body_torque(
            mobile,
            model.M,
            model.C,
            model.g,
            model.J,
            model.dJ,
            model.ee_pos,
            model.ee_rot,
            q,
            v,
            p_d,
            R_d,
            v_d,
            np.zeros(6),
            with_ff,
            K,
            D,
            q_null,
            10.0,
            M_ADM,
            D_ADM,
            LAM**2,
            tau,
            F,
            A,
        )
        ref_arm, ref_base, ref_A = reference(model, q, v, p_d, R_d, v_d, K, D, q_null, 10.0, mobile)
        np.testing.assert_allclose(A, ref_A, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(tau[3:], ref_arm, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(tau[:3], ref_base, rtol=1e-6, atol=1e-7)


def test_damping_factorization_matches_eq_3_8() -> None:
    """D = ζ(Λ*K* + K*Λ*); for commuting diagonal Λ, K it is 2ζ√(λk) per axis."""
    rng = np.random.default_rng(3)
    G = rng.normal(size=(6, 6))
    A = G @ G.T + 0.1 * np.eye(6)
    H = rng.normal(size=(6, 6))
    K = H @ H.T + np.eye(6) * 100
    Ks = np.real(sqrtm(K))
    D = k.damping_from(A, Ks, 0.7, 0.0)
    Ls = np.real(sqrtm(np.linalg.inv(A)))
    np.testing.assert_allclose(D, 0.7 * (Ls @ Ks + Ks @ Ls), rtol=1e-8)
    lam = np.diag([2.0, 3.0, 4.0, 0.1, 0.2, 0.3])
    kd = np.diag([300.0, 1000.0, 3000.0, 10.0, 20.0, 30.0])
    D = k.damping_from(np.linalg.inv(lam), np.sqrt(kd), 0.7, 0.0)
    np.testing.assert_allclose(
        np.diag(D), 2 * 0.7 * np.sqrt(np.diag(lam) * np.diag(kd)), rtol=1e-10
    )


def test_log3_matches_pinocchio_including_near_pi() -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        w = rng.normal(size=3)
        w *= rng.uniform(0, np.pi - 1e-3) / np.linalg.norm(w)
        R = pin.exp3(w)
        np.testing.assert_allclose(k.log3(R), pin.log3(R), atol=1e-9)
    for th in (np.pi - 1e-5, np.pi - 1e-7):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = pin.exp3(th * axis)
        np.testing.assert_allclose(np.abs(k.log3(R)), np.abs(pin.log3(R)), atol=1e-5)
        np.testing.assert_allclose(np.linalg.norm(k.log3(R)), th, atol=1e-9)
    np.testing.assert_allclose(k.log3(np.eye(3)), np.zeros(3))


def test_saturate_limits_rate_and_value_and_rejects_nan() -> None:
    prev = np.zeros(7)
    out = np.zeros(7)
    tmax = np.array([87.0] * 4 + [12.0] * 3)
    assert k.saturate(np.full(7, 100.0), prev, tmax, 1.0, out)
    np.testing.assert_allclose(out, np.ones(7))
    prev = np.full(7, 86.5)
    assert k.saturate(np.full(7, 100.0), prev, tmax, 1.0, out)
    np.testing.assert_allclose(out, [87.0] * 4 + [12.0] * 3)
    tau = np.ones(7)
    tau[2] = np.nan
    prev = np.full(7, 0.5)
    assert k.saturate(tau, prev, tmax, 1.0, out)
    np.testing.assert_allclose(out, prev)
    assert not k.saturate(np.full(7, 0.7), np.full(7, 0.5), tmax, 1.0, out)
