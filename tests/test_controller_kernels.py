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


def reference(model: MocaModel, q, v, p_d, R_d, v_d, K, D, q_null, k_null, mobile, lam=LAM):
    M = block_diag(np.diag(M_ADM), model.M[3:, 3:]) if mobile else model.M[3:, 3:]
    C = block_diag(np.diag(D_ADM), model.C[3:, 3:]) if mobile else model.C[3:, 3:]
    J = model.J if mobile else model.J[:, 3:]
    dJ = model.dJ if mobile else model.dJ[:, 3:]
    vv = v if mobile else v[3:]
    Minv = np.linalg.inv(M)
    A = J @ Minv @ J.T
    s, U = np.linalg.eigh(A)
    Lam = U @ np.diag(s / (s**2 + lam**2)) @ U.T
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


def reference_weighted(model: MocaModel, q, v, p_d, R_d, v_d, K, D, q_null, k_null, eta, lam):
    """A.7–A.10 transcribed with generic NumPy: W = Hᵀ M⁻¹ H and its inverse by
    ``np.linalg.inv``, Λ_W = (J M⁻¹ W⁻¹ M⁻¹ Jᵀ)⁻¹ and X = Λ_W Λ⁻¹, both damped by ``lam`` as
    the controller does (``lam`` = 0: the exact inverses). Returns τ (10,: base block, arm with
    gravity) and the multiplier λ."""
    M = block_diag(np.diag(M_ADM), model.M[3:, 3:])
    C = block_diag(np.diag(D_ADM), model.C[3:, 3:])
    J, dJ = model.J, model.dJ
    H = np.diag(np.concatenate([eta[:3], np.full(7, eta[3])]))
    Minv = np.linalg.inv(M)
    W = H.T @ Minv @ H  # (A.9)
    Winv = np.linalg.inv(W)
    A = J @ Minv @ J.T
    Aw = J @ Minv @ Winv @ Minv @ J.T
    I6 = np.eye(6)
    Lam = np.linalg.solve(A @ A + lam**2 * I6, A)
    LamW = np.linalg.solve(Aw @ Aw + lam**2 * I6, Aw)
    X = np.linalg.solve(Aw @ Aw + lam**2 * I6, Aw @ A + lam**2 * I6)  # Λ_W Λ⁻¹
    Jbar = Minv @ J.T @ Lam
    mu = Lam @ (J @ Minv @ C - dJ) @ Jbar
    dx = np.concatenate([model.ee_pos - p_d, pin.log3(model.ee_rot @ R_d.T)])
    F = mu @ v_d - K @ dx - D @ (J @ v - v_d)  # the bracket of 2.19, ẍ_d = 0
    tau0 = np.zeros(10)
    dn = 2 * np.sqrt(k_null * np.diag(model.M)[3:])
    tau0[3:] = -dn * v[3:] - k_null * (q[3:] - q_null)  # (A.1)
    T = Winv @ Minv @ J.T
    tau = T @ X @ F + (np.eye(10) - T @ LamW @ J @ Minv) @ tau0  # (A.7)
    tau[3:] += model.g[3:]
    return tau, X @ F - LamW @ J @ Minv @ tau0


def _random_state(model: MocaModel, rng: np.random.Generator, with_ff: bool = False):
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
    D = np.diag([50.0] * 3 + [5.0] * 3)
    q_null = rng.uniform(-0.5, 0.5, 7)
    return q, v, p_d, R_d, v_d, K, D, q_null


def _kernel(model, state, mobile=True, k_null=10.0, eta=None, weighted=None):
    """The compiled kernel at ``state``; ``eta`` (4,) the weights (None: unweighted);
    ``weighted`` forces the weighted code path on or off. Returns (τ, λ, A, T_b)."""
    q, v, p_d, R_d, v_d, K, D, q_null = state
    e = np.ones(4) if eta is None else np.asarray(eta, float)
    h_inv = 1.0 / np.concatenate([e[:3], np.full(7, e[3])])
    w = bool(np.any(e != 1.0)) if weighted is None else weighted
    tau, F, A, Tb = np.zeros(10), np.zeros(6), np.zeros((6, 6)), np.zeros((3, 6))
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
        bool(np.any(v_d != 0.0)),
        K,
        D,
        q_null,
        k_null,
        M_ADM,
        D_ADM,
        LAM**2,
        w,
        h_inv,
        tau,
        F,
        A,
        Tb,
    )
    return tau, F, A, Tb


@pytest.mark.parametrize("mobile", [True, False])
@pytest.mark.parametrize("with_ff", [False, True])
def test_kernel_matches_numpy_reference(mobile: bool, with_ff: bool) -> None:
    model = MocaModel.from_mjcf()
    rng = np.random.default_rng(7)
    for _ in range(10):
        state = _random_state(model, rng, with_ff)
        q, v, p_d, R_d, v_d, K, D, q_null = state
        tau, _, A, Tb = _kernel(model, state, mobile)
        ref_arm, ref_base, ref_A = reference(model, q, v, p_d, R_d, v_d, K, D, q_null, 10.0, mobile)
        np.testing.assert_allclose(A, ref_A, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(tau[3:], ref_arm, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(tau[:3], ref_base, rtol=1e-6, atol=1e-7)
        np.testing.assert_array_equal(Tb, model.J[:, :3].T if mobile else np.zeros((3, 6)))


@pytest.mark.parametrize("with_ff", [False, True])
def test_weighted_kernel_matches_numpy_transcription_of_a7(with_ff: bool) -> None:
    """The weighted kernel (H⁻² on the decoupled dynamics) against A.7–A.10 with a generic W,
    W⁻¹ and the damped inverses, for random weights in [0.3, 5]."""
    model = MocaModel.from_mjcf()
    rng = np.random.default_rng(11)
    for _ in range(10):
        state = _random_state(model, rng, with_ff)
        q, v, p_d, R_d, v_d, K, D, q_null = state
        eta = rng.uniform(0.3, 5.0, 4)
        tau, lam, _, Tb = _kernel(model, state, eta=eta)
        ref, ref_lam = reference_weighted(model, q, v, p_d, R_d, v_d, K, D, q_null, 10.0, eta, LAM)
        np.testing.assert_allclose(tau, ref, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(lam, ref_lam, rtol=1e-6, atol=1e-6)
        # the base map: the base rows of W⁻¹M⁻¹Jᵀ = diag(1/η_B²) J_mᵀ
        np.testing.assert_allclose(Tb, model.J[:, :3].T / eta[:3, None] ** 2, rtol=1e-12)


def test_weighted_with_h_identity_reproduces_the_plain_torque() -> None:
    """H = I through the weighted code path gives today's torque (2.19–2.21) to 1e-9."""
    model = MocaModel.from_mjcf()
    rng = np.random.default_rng(5)
    for _ in range(50):
        state = _random_state(model, rng, with_ff=bool(rng.integers(2)))
        plain, lam_p, _, Tb_p = _kernel(model, state, weighted=False)
        weighted, lam_w, _, Tb_w = _kernel(model, state, weighted=True)
        np.testing.assert_allclose(weighted, plain, rtol=0.0, atol=1e-9)
        np.testing.assert_allclose(lam_w, lam_p, rtol=0.0, atol=1e-9)
        np.testing.assert_allclose(Tb_w, Tb_p, rtol=0.0, atol=1e-12)


def test_a7_with_h_identity_is_eq_2_19() -> None:
    """A.11: with H = I (W = M⁻¹, Λ_W = Λ) the solution of A.2 is τ = JᵀF + N τ_0, the
    whole-body impedance law 2.19–2.21: the generic transcription of A.7 (exact inverses)
    equals the 2.19 reference to 1e-9 (relative to the torque)."""
    model = MocaModel.from_mjcf()
    rng = np.random.default_rng(9)
    for _ in range(20):
        state = _random_state(model, rng, with_ff=True)
        q, v, p_d, R_d, v_d, K, D, q_null = state
        a7, _ = reference_weighted(model, q, v, p_d, R_d, v_d, K, D, q_null, 10.0, np.ones(4), 0.0)
        arm, base, _ = reference(model, q, v, p_d, R_d, v_d, K, D, q_null, 10.0, True, lam=0.0)
        scale = np.abs(a7).max()
        np.testing.assert_allclose(a7, np.concatenate([base, arm]), rtol=0.0, atol=1e-9 * scale)


def test_weighted_controller_renders_the_same_force_with_less_yaw_torque() -> None:
    """The pallet-jack weights (η_Byaw = √20, others 1; thesis 3.53): the weighted torque
    renders the same operational force as the plain one, J̄τ = F within 1 % (A.4), while the
    base's yaw virtual torque shrinks by the factor the weights imply. That factor is the
    optimum of A.2 itself: solved here independently as the KKT system
    [W  −M⁻¹Jᵀ; J M⁻¹  0] [τ; λ] = [0; J M⁻¹ Jᵀ F], τ_yaw = η_yaw⁻² J_yawᵀ λ, about
    1/η_yaw² = 1/20 of the plain J_yawᵀ F (a little more: the other joints must make up for
    the yaw's share of the task, so λ grows along the directions the yaw helped)."""
    model = MocaModel.from_mjcf()
    rng = np.random.default_rng(13)
    eta = np.array([1.0, 1.0, np.sqrt(20.0), 1.0])
    for _ in range(10):
        state = _random_state(model, rng)
        plain, _, A, _ = _kernel(model, state, k_null=0.0)
        weighted, _, _, _ = _kernel(model, state, k_null=0.0, eta=eta)
        M = block_diag(np.diag(M_ADM), model.M[3:, 3:])
        Minv = np.linalg.inv(M)
        J = model.J
        g = np.concatenate([np.zeros(3), model.g[3:]])
        Lam = np.linalg.inv(J @ Minv @ J.T)
        Jbar = Lam @ J @ Minv  # (A.3)
        F = Jbar @ (plain - g)  # the plain controller's rendered force = its F (τ = g + JᵀF)
        F_w = Jbar @ (weighted - g)
        assert np.linalg.norm(F_w - F) <= 0.01 * np.linalg.norm(F), (F_w, F)
        # A.2 solved independently: KKT system with the exact W
        H = np.diag(np.concatenate([eta[:3], np.full(7, eta[3])]))
        W = H @ Minv @ H
        kkt = np.block([[W, -Minv @ J.T], [J @ Minv, np.zeros((6, 6))]])
        sol = np.linalg.solve(kkt, np.concatenate([np.zeros(10), J @ Minv @ J.T @ F]))
        tau_opt, lam = sol[:10], sol[10:]
        assert weighted[2] == pytest.approx(tau_opt[2], rel=1e-3, abs=1e-6)
        assert tau_opt[2] == pytest.approx(J[:, 2] @ lam / 20.0, rel=1e-9)
        ratio = weighted[2] / plain[2]
        assert 1.0 / 20.0 <= ratio <= 2.0 / 20.0, ratio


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
