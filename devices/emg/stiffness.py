"""Human endpoint stiffness (Eq. 4.4 full model, or simple mode) and its shaping into a
robot StiffnessCommand (world frame, SPD, bounded, rate-limited).

Full model (thesis Eq. 4.4; Ajoudani, Fang, Tsagarakis & Bicchi 2018, Int. J. Robotics Research, "A
reduced-complexity description of arm endpoint stiffness with applications to teleimpedance
control", thesis ref. [3]; CDS + CMS)::

    K_h = J_a^{+T}(q) ( J_musc(q)^T  a_cc K_syn  J_musc(q) ) J_a^{+}(q)        (3x3, N/m)

J_a (3x7) is the hand's translational Jacobian (:class:`~devices.emg.arm_model.HumanArm`),
J_musc (m x 7) the muscle Jacobian (:mod:`devices.emg.muscles`). The 7x3 inverse is the
damped pseudo-inverse J_a^+ = J_a^T (J_a J_a^T + λ² I_3)^{-1}, λ = 1e-3 m (Nakamura &
Hanafusa 1986): it has rank 3 whenever J_a has, and since J_musc^T K_syn J_musc has full rank
7 (20 muscles), K_h is SPD for a_cc > 0. The result is symmetrized ((K + K^T)/2) against
round-off. Frame: Σ_S (shoulder).

Simple mode (no tracked arm kinematics)::

    K_h = K_min + a_cc (K_ref - K_min)                                         (3x3, N/m)

a convex blend of two SPD ellipsoids (requires K_ref - K_min PSD), SPD for a_cc in [0, 1].

Shaping (:class:`StiffnessShaper`), in order:

1. to the world frame: K_w = R_ws K_h R_ws^T, R_ws the rotation world <- shoulder frame
   (default identity: the operator faces the robot's +x, both frames x forward, y left, z up;
   the teleop device keeps it equal to its motion planner's frame, the base's yaw);
2. eigenvalue clipping to [k_min, k_max] (default [10, 3000] N/m): K = V clip(Λ) V^T;
3. rate limit on the matrix: K_k = K_{k-1} + α (K_clip - K_{k-1}), α = min(1, r dt / ||K_clip -
   K_{k-1}||_F), r = ``max_rate`` N/m/s (default 20000). A convex combination of two SPD
   matrices with eigenvalues in [k_min, k_max] stays SPD and in bounds (λ_min concave,
   λ_max convex), so the output is always valid;
4. 6x6 :class:`~hitl.commands.StiffnessCommand`: blockdiag(K, k_rot I_3), k_rot = 10 Nm/rad.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from devices.emg.arm_model import HumanArm
from devices.emg.muscles import MuscleSet, k_syn_default
from hitl.commands import StiffnessCommand

FloatArray = NDArray[np.float64]

K_MIN_DEFAULT = np.diag([100.0, 100.0, 100.0])
"""Simple mode, relaxed arm (N/m, Σ_S)."""
K_REF_DEFAULT = np.diag([1500.0, 400.0, 400.0])
"""Simple mode, full co-contraction (N/m, Σ_S): major axis along x_S, the shoulder-to-hand
direction of a forward-reaching arm (Mussa-Ivaldi, Hogan & Bizzi 1985), ratio ~4 as measured."""


def damped_pinv(J: FloatArray, damping: float = 1e-3) -> FloatArray:
    """J^+ = J^T (J J^T + λ² I)^-1 (n x m for J m x n)."""
    m = J.shape[0]
    return J.T @ np.linalg.inv(J @ J.T + damping**2 * np.eye(m))


class FullStiffnessModel:
    """Eq. 4.4 on a :class:`HumanArm` with a :class:`MuscleSet` and K_syn (N/m)."""

    def __init__(
        self,
        arm: HumanArm | None = None,
        k_syn: FloatArray | None = None,
        damping: float = 1e-3,
    ) -> None:
        self.arm = arm or HumanArm()
        self.muscles = MuscleSet(self.arm)
        self.k_syn = k_syn_default(self.muscles.muscles) if k_syn is None else np.asarray(k_syn)
        self.damping = damping

    def joint_stiffness(self, q: FloatArray, a_cc: float = 1.0) -> FloatArray:
        """K_q = J_musc^T a_cc K_syn J_musc (7x7, Nm/rad)."""
        Jm = self.muscles.jacobian(q)
        return float(a_cc) * (Jm.T @ self.k_syn @ Jm)

    def endpoint_stiffness(self, q: FloatArray, a_cc: float) -> FloatArray:
        """K_h (3x3, N/m, Σ_S), Eq. 4.4."""
        Kq = self.joint_stiffness(q, a_cc)  # also updates the kinematics at q
        Jp = damped_pinv(self.arm.hand_jacobian(), self.damping)
        K = Jp.T @ Kq @ Jp
        return 0.5 * (K + K.T)


def simple_stiffness(
    a_cc: float, k_min: FloatArray = K_MIN_DEFAULT, k_ref: FloatArray = K_REF_DEFAULT
) -> FloatArray:
    """K = K_min + a_cc (K_ref - K_min), a_cc clipped to [0, 1] (3x3, N/m, Σ_S)."""
    a = float(np.clip(np.nan_to_num(a_cc, nan=0.0), 0.0, 1.0))
    return np.asarray(k_min) + a * (np.asarray(k_ref) - np.asarray(k_min))


def calibrate_tele_impedance(
    model: FullStiffnessModel,
    postures: Sequence[FloatArray],
    a_cc: Sequence[float],
    measured: Sequence[FloatArray],
) -> float:
    """Scale K_syn to a user's measured endpoint stiffnesses (``hitl calibrate tele-impedance``).

    Least-squares scale c = argmin Σ_k ||K_meas,k - c K_h(q_k, a_cc,k)||_F^2
    = Σ <K_meas, K_h>_F / Σ <K_h, K_h>_F (c > 0 required). ``model.k_syn`` is multiplied by c
    in place; returns c. measured: 3x3 N/m in Σ_S (e.g. from perturbation experiments).
    """
    num = den = 0.0
    for q, a, Km in zip(postures, a_cc, measured, strict=True):
        Kh = model.endpoint_stiffness(q, a)
        num += float(np.sum(np.asarray(Km) * Kh))
        den += float(np.sum(Kh * Kh))
    if den <= 0 or num <= 0:
        raise ValueError("measurements incompatible with the model (non-positive scale)")
    c = num / den
    model.k_syn = model.k_syn * c
    return c


def rotation_z(yaw: float) -> FloatArray:
    """Rotation about z by yaw (rad)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(kw_only=True)
class StiffnessShaper:
    """Frame change, eigenvalue bounds and rate limit; see the module docstring.

    R_ws: world <- shoulder rotation. k_bounds: (min, max) eigenvalues, N/m. max_rate:
    Frobenius-norm rate limit, N/m/s. k_rot: rotational stiffness, Nm/rad.
    """

    R_ws: FloatArray = field(default_factory=lambda: np.eye(3))
    k_bounds: tuple[float, float] = (10.0, 3000.0)
    max_rate: float = 20000.0
    k_rot: float = 10.0
    _K: FloatArray | None = None
    _t: float | None = None
    rejected: int = 0

    def clip(self, K: FloatArray) -> FloatArray:
        """Symmetrize and clip eigenvalues to k_bounds."""
        K = 0.5 * (K + K.T)
        w, V = np.linalg.eigh(K)
        w = np.clip(w, *self.k_bounds)
        return (V * w) @ V.T

    def reset(self, K: FloatArray | None = None) -> None:
        """Forget the rate-limiter state (next output jumps to the target), or set it to K."""
        self._K = None if K is None else self.clip(np.asarray(K, float))
        self._t = None

    def __call__(self, K_s: FloatArray, t: float) -> FloatArray:
        """Shaped 3x3 world-frame stiffness (N/m) for a Σ_S target K_s at time t (s).

        A non-finite K_s is rejected (counted) and the previous output is held (or k_min I)."""
        K_s = np.asarray(K_s, dtype=float)
        if not np.all(np.isfinite(K_s)):
            self.rejected += 1
            target = self._K if self._K is not None else self.k_bounds[0] * np.eye(3)
        else:
            target = self.clip(self.R_ws @ K_s @ self.R_ws.T)
        if self._K is None or self._t is None:
            out = target
        else:
            dt = max(0.0, t - self._t)
            d = target - self._K
            n = float(np.linalg.norm(d))
            alpha = 1.0 if n <= self.max_rate * dt else self.max_rate * dt / n
            out = self._K + alpha * d
        out = 0.5 * (out + out.T)
        self._K, self._t = out, t
        return out

    def command(self, K_world: FloatArray, stamp: float) -> StiffnessCommand:
        """6x6 StiffnessCommand: blockdiag(K_world, k_rot I_3), world frame."""
        K6 = np.zeros((6, 6))
        K6[:3, :3] = K_world
        K6[3:, 3:] = self.k_rot * np.eye(3)
        return StiffnessCommand(stiffness=K6, stamp=stamp)
