"""Compiled (numba) kernels of the 1 kHz control law.

The equations are those of :mod:`robot_side.controllers.whole_body_impedance` (thesis Eqs.
2.18–2.21, 3.8); this module only evaluates them without Python's per-call overhead. Every
kernel has a NumPy twin in the tests (``tests/test_controller_kernels.py``) that checks it.
Compiled functions are cached on disk (``cache=True``), so only the first process compiles.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_CACHE = True


@njit(cache=_CACHE)
def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of ``a`` is finite (no NaN, no Inf)."""
    for x in a.flat:
        if not math.isfinite(x):
            return False
    return True


@njit(cache=_CACHE)
def is_rotation(R: np.ndarray, tol: float) -> bool:
    """Whether the 3x3 R is finite, orthonormal (|RRᵀ − I| ≤ tol entrywise) and det R > 0."""
    for i in range(3):
        for j in range(3):
            if not math.isfinite(R[i, j]):
                return False
            s = 0.0
            for k in range(3):
                s += R[i, k] * R[j, k]
            if abs(s - (1.0 if i == j else 0.0)) > tol:
                return False
    det = (
        R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
        - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
        + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
    )
    return det > 0.0


@njit(cache=_CACHE, fastmath=False)
def log3(R: np.ndarray) -> np.ndarray:
    """SO(3) logarithm: the rotation vector w (rad) with exp([w]x) = R. Robust near 0 and π."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    c = 0.5 * (tr - 1.0)
    c = min(1.0, max(-1.0, c))
    theta = math.acos(c)
    w = np.empty(3)
    vx = R[2, 1] - R[1, 2]
    vy = R[0, 2] - R[2, 0]
    vz = R[1, 0] - R[0, 1]
    if theta < 1e-6:
        f = 0.5 * (1.0 + theta * theta / 6.0)
        w[0], w[1], w[2] = f * vx, f * vy, f * vz
        return w
    if theta < math.pi - 1e-4:
        f = theta / (2.0 * math.sin(theta))
        w[0], w[1], w[2] = f * vx, f * vy, f * vz
        return w
    # near π: axis from the symmetric part, sign from the skew part
    B = (R + R.T) * 0.5 - c * np.eye(3)
    k = 0
    if B[1, 1] > B[k, k]:
        k = 1
    if B[2, 2] > B[k, k]:
        k = 2
    axis = B[:, k] / math.sqrt(max(B[k, k], 1e-300))
    s = axis[0] * vx + axis[1] * vy + axis[2] * vz
    if s < 0.0:
        axis = -axis
    n = math.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    for i in range(3):
        w[i] = theta * axis[i] / n
    return w


@njit(cache=_CACHE)
def whole_body_torque(
    mobile: bool,
    M: np.ndarray,
    C: np.ndarray,
    g: np.ndarray,
    J: np.ndarray,
    dJ: np.ndarray,
    ee_pos: np.ndarray,
    ee_rot: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    p_d: np.ndarray,
    R_d: np.ndarray,
    v_d: np.ndarray,
    a_d: np.ndarray,
    has_ff: bool,
    K: np.ndarray,
    D: np.ndarray,
    q_null: np.ndarray,
    k_null: float,
    m_adm: np.ndarray,
    d_adm: np.ndarray,
    lam2: float,
    weighted: bool,
    h_inv: np.ndarray,
    out_tau: np.ndarray,
    out_F: np.ndarray,
    out_A: np.ndarray,
    out_Tb: np.ndarray,
) -> None:
    """τ = g + Jᵀ(Λẍ_d + μẋ_d − KΔx − DΔẋ) + N τ_0 (2.19–2.21) on the decoupled dynamics (2.18),
    or, when ``weighted`` (and mobile), the weighted whole-body inverse dynamics (A.7–A.10).

    mobile: J = J_w (6x10), M = blockdiag(M_adm, M_r), C = blockdiag(D_adm, C_r); else J = J_r
    (6x7), M = M_r (a scalar arm weight changes nothing there: no weighting). ``h_inv``: the
    10 inverse weights 1/η of H = diag(η_Bx, η_By, η_Byaw, η_A I₇).

    Unweighted, writes out_tau (10,) = (τ_base (world x, y, yaw) or 0, τ_arm incl. gravity),
    out_F (6,) the multiplier λ = F − Λ J M⁻¹ τ_0 (τ = g + Jᵀ λ + τ_0, so the base block is
    exactly J_mᵀ λ), out_A (6x6) = J M⁻¹ Jᵀ and out_Tb (3x6) = J_mᵀ (zeros if not mobile).

    Weighted: P = W⁻¹M⁻¹ = H⁻¹ M H⁻¹ M⁻¹ (W = H M⁻¹ H), which is H⁻² on the decoupled M
    (its base block is diagonal and the arm's weight one scalar), A_W = J M⁻¹ P Jᵀ = Λ_W⁻¹,
    Λ_W = (A_W² + λ²I)⁻¹ A_W (damped like Λ), X = (A_W² + λ²I)⁻¹ (A_W A + λ²I) (the
    regularized Λ_W Λ⁻¹: exactly I when H = I, and → I along a singular direction),
    λ = X F − Λ_W J M⁻¹ τ_0 and τ = g + P Jᵀ λ + τ_0 (A.7). out_F = λ and out_Tb = the base rows
    of P Jᵀ (the map of a task-space multiplier to the base's virtual torque).
    """
    Mr_inv = np.linalg.inv(M[3:, 3:].copy())
    n = 10 if mobile else 7
    off = 3 if mobile else 0
    Minv = np.zeros((n, n))
    Jm = np.empty((6, n))
    vv = np.empty(n)
    Minv[off:, off:] = Mr_inv
    Jm[:, :] = J[:, 3 - off :]
    vv[:] = v[3 - off :]
    if mobile:
        for i in range(3):
            Minv[i, i] = 1.0 / m_adm[i]
    JMinv = Jm @ Minv
    A = JMinv @ Jm.T
    for i in range(6):
        for j in range(6):
            out_A[i, j] = 0.5 * (A[i, j] + A[j, i])
    # damped inverse Λ = (A² + λ² I)⁻¹ A
    B = out_A @ out_A
    for i in range(6):
        B[i, i] += lam2
    Lam = np.linalg.solve(B, out_A)

    dx = np.empty(6)
    for i in range(3):
        dx[i] = ee_pos[i] - p_d[i]
    dx[3:] = log3(ee_rot @ R_d.T)
    xdot = Jm @ vv
    if has_ff:
        xdot = xdot - v_d
    F = -(K @ dx) - D @ xdot
    if has_ff:
        jbar_vd = Minv @ (Jm.T @ (Lam @ v_d))
        cj = np.empty(n)
        Cr = np.ascontiguousarray(C[3:, 3:])
        jr = np.ascontiguousarray(jbar_vd[off:])
        for i in range(3):
            if mobile:
                cj[i] = d_adm[i] * jbar_vd[i]
        cj[off:] = Cr @ jr
        dJm = np.empty((6, n))
        dJm[:, :] = dJ[:, 3 - off :]
        F = F + Lam @ (a_d + JMinv @ cj - dJm @ jbar_vd)
    tau0 = np.zeros(n)
    for i in range(7):
        kn = k_null
        dn = 2.0 * math.sqrt(kn * M[3 + i, 3 + i])
        tau0[off + i] = -dn * v[3 + i] - kn * (q[3 + i] - q_null[i])
    if mobile and weighted:
        # P = W⁻¹M⁻¹ = H⁻¹ M H⁻¹ M⁻¹ = H⁻² on the decoupled M of 2.18 (diagonal base block,
        # one scalar weight on the arm block): the rows of Jᵀ scaled by 1/η²
        PJt = np.empty((n, 6))
        IP = np.empty(n)
        for i in range(n):
            h2 = h_inv[i] * h_inv[i]
            IP[i] = 1.0 - h2
            for r in range(6):
                PJt[i, r] = h2 * Jm[r, i]
        # A − A_W = J M⁻¹ (I − P) Jᵀ, formed directly (exactly 0 at H = I)
        dA = JMinv @ (IP.reshape(n, 1) * Jm.T)
        Aws = np.empty((6, 6))
        dAs = np.empty((6, 6))
        for i in range(6):
            for j in range(6):
                dAs[i, j] = 0.5 * (dA[i, j] + dA[j, i])
                Aws[i, j] = out_A[i, j] - dAs[i, j]
        Bw = Aws @ Aws
        for i in range(6):
            Bw[i, i] += lam2
        # X = Bw⁻¹(A_W A + λ²I) = I + Bw⁻¹ A_W (A − A_W)
        X = np.linalg.solve(Bw, Aws @ dAs)
        for i in range(6):
            X[i, i] += 1.0
        LamW = np.linalg.solve(Bw, Aws)
        lam = X @ F - LamW @ (JMinv @ tau0)
        out_F[:] = lam
        tau = PJt @ lam + tau0
        out_Tb[:, :] = PJt[:3, :]
    else:
        proj = Lam @ (JMinv @ tau0)
        out_F[:] = F - proj
        tau = Jm.T @ out_F + tau0
        if mobile:
            out_Tb[:, :] = Jm[:, :3].T
        else:
            out_Tb[:, :] = 0.0
    if mobile:
        for i in range(3):
            out_tau[i] = tau[i]
        for i in range(7):
            out_tau[3 + i] = tau[3 + i] + g[3 + i]
    else:
        for i in range(3):
            out_tau[i] = 0.0
        for i in range(7):
            out_tau[3 + i] = tau[i] + g[3 + i]


@njit(cache=_CACHE)
def damping_from(A: np.ndarray, k_sqrt: np.ndarray, zeta: float, lam2: float) -> np.ndarray:
    """D = ζ (Λ* K* + K* Λ*) (Eq. 3.8), Λ* = U diag(√(s/(s²+λ²))) Uᵀ from A = J M⁻¹ Jᵀ."""
    s, U = np.linalg.eigh(A)
    d = np.empty(6)
    for i in range(6):
        si = max(s[i], 0.0)
        d[i] = math.sqrt(si / (si * si + lam2))
    lam_sqrt = (U * d) @ U.T
    return zeta * (lam_sqrt @ k_sqrt + k_sqrt @ lam_sqrt)


@njit(cache=_CACHE)
def saturate(
    tau: np.ndarray, tau_prev: np.ndarray, tau_max: np.ndarray, step: float, out: np.ndarray
) -> bool:
    """Torque-rate then torque saturation: |τ − τ_prev| ≤ step, |τ| ≤ τ_max.

    A non-finite τ is replaced by τ_prev (holding the last torque). Returns whether anything
    was limited. ``out`` may alias ``tau_prev``.
    """
    n = tau.shape[0]
    finite = True
    for i in range(n):
        if not math.isfinite(tau[i]):
            finite = False
    limited = not finite
    for i in range(n):
        x = tau[i] if finite else tau_prev[i]
        lo = tau_prev[i] - step
        hi = tau_prev[i] + step
        y = min(max(x, lo), hi)
        y = min(max(y, -tau_max[i]), tau_max[i])
        if y != x:
            limited = True
        out[i] = y
    return limited


@njit(cache=_CACHE)
def exp3(w: np.ndarray) -> np.ndarray:
    """SO(3) exponential (Rodrigues)."""
    th = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    R = np.eye(3)
    if th < 1e-12:
        return R
    k = w / th
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return R + math.sin(th) * K + (1.0 - math.cos(th)) * (K @ K)


@njit(cache=_CACHE)
def advance_equilibrium(
    p_d: np.ndarray,
    R_d: np.ndarray,
    p_t: np.ndarray,
    R_t: np.ndarray,
    a: float,
    vmax: float,
    wmax: float,
    ff: np.ndarray,
    has_ff: bool,
) -> None:
    """Move (p_d, R_d) toward (p_t, R_t) in place: a first-order step of gain ``a`` whose
    length is bounded by vmax (m) and wmax (rad) per tick.

    With ``has_ff``, ``ff`` (6,) is the feed-forward step ẋ_d dt (m, rad; world): the target
    moves with it (it is extrapolated between pose commands, p_t += ẋ_d dt, R_t ← exp(ω dt)
    R_t) and the equilibrium's step adds it, so the equilibrium follows a target moving at
    ẋ_d without the first-order filter's lag (still within the bounds)."""
    if has_ff:
        for i in range(3):
            p_t[i] += ff[i]
        Rt = exp3(ff[3:]) @ R_t
        R_t[:, :] = Rt
    dp = (p_t - p_d) * a
    if has_ff:
        dp += ff[:3]
    n = math.sqrt(dp[0] ** 2 + dp[1] ** 2 + dp[2] ** 2)
    if n > vmax:
        dp *= vmax / n
    for i in range(3):
        p_d[i] += dp[i]
    w = log3(R_t @ R_d.T) * a
    if has_ff:
        w += ff[3:]
    n = math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2)
    if n > 1e-15:
        if n > wmax:
            w *= wmax / n
        R = exp3(w) @ R_d
        R_d[:, :] = R
