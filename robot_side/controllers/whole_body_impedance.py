"""Whole-body Cartesian impedance control of a mobile manipulator (thesis §2.3, Eqs. 2.17–2.24).

Joint order: q = (q_v, q_r) with the base's virtual joints q_v = (x, y, yaw) first (world
frame) and the 7 arm joints q_r. The EE task x_w is in the world frame: position (m) and
orientation on SO(3); stiffness K, damping D and every task quantity are world-frame.

Per 1 kHz tick (:meth:`WholeBodyImpedance.compute`):

* decoupled dynamics (2.18): M = blockdiag(M_adm, M_r), velocity-term matrix
  C = blockdiag(D_adm, C_r) (the base's admittance damping takes the place of its Coriolis
  block in 2.18), gravity g = (0, g_r);
* J = J_w = (J_m, W J_r) (2.24), taken directly from the full Pinocchio model (see
  ``robot_side.model``); with the base locked or decoupled, J = J_r and M = M_r;
* Λ = (J M⁻¹ Jᵀ)⁻¹, damped near singularities; J̄ = M⁻¹ Jᵀ Λ (the dynamically consistent
  inverse replacing 2.7–2.8's J⁻¹, J being 6x10); μ = Λ (J M⁻¹ C − J̇) J̄;
* τ_imp = g + Jᵀ (Λ ẍ_d + μ ẋ_d − K Δx − D Δẋ) (2.19), Δx = (p − p_d, log(R R_dᵀ));
* τ_null = N (−D_n q̇ − K_n (q − q_d,0)), N = I − Jᵀ Λ J M⁻¹ (2.20–2.21), acting on the arm
  joints' posture only (τ_0 has zero base entries);
* D from K by factorization (3.8) with ζ = 0.7;
* the arm torques saturated in value (87/12 N m) and rate (1000 N m/s).

The base block of τ is the base's virtual torque τ_v^vir of (2.17); the caller feeds it (in the
base frame) to :class:`~robot_side.controllers.base_admittance.BaseAdmittance`, together with
τ_v^ext = :attr:`WholeBodyImpedance.base_wrench_map` F_ext.

Weighted whole-body inverse dynamics (thesis App. A.1, Eqs. A.1–A.11, and 3.53)
-------------------------------------------------------------------------------
The priority between the arm and the base is the weight matrix H = diag(η_Bx, η_By, η_Byaw,
η_A I₇) (3.53; A.10 with η_Bx = η_By = η_Byaw = η_B), set at run time
(:meth:`WholeBodyImpedance.set_priority`). The torque closest to τ_0 (A.1) in the norm of
W = Hᵀ M⁻¹ H (A.9) that still renders the operational force F (the bracket of 2.19):

    min_τ ½ (τ − τ_0)ᵀ W (τ − τ_0)   subject to   J M⁻¹ τ = J M⁻¹ Jᵀ F        (A.2, A.4)

(the constraint is A.4, J̄τ = F with J̄ = Λ J M⁻¹ (A.3), multiplied by Λ⁻¹ = J M⁻¹ Jᵀ; this
form needs no inverse of the 6x10 J). Stationarity of the Lagrangian (A.5–A.6):
W (τ − τ_0) = M⁻¹ Jᵀ λ, so τ = τ_0 + W⁻¹ M⁻¹ Jᵀ λ. Putting it into the constraint:
J M⁻¹ W⁻¹ M⁻¹ Jᵀ λ = J M⁻¹ Jᵀ F − J M⁻¹ τ_0, so with

    Λ_W = (J M⁻¹ W⁻¹ M⁻¹ Jᵀ)⁻¹        (A.8 for a non-square J: J⁻ᵀ M W M J⁻¹ when J is square)

λ = Λ_W (Λ⁻¹ F − J M⁻¹ τ_0) and

    τ = W⁻¹ M⁻¹ Jᵀ Λ_W Λ⁻¹ F + (I − W⁻¹ M⁻¹ Jᵀ Λ_W J M⁻¹) τ_0        (A.7)

plus g (and the feed-forward terms inside F), as in 2.19. H = I gives W = M⁻¹, Λ_W = Λ and
A.7 becomes 2.19–2.21 (A.11). On the decoupled dynamics (2.18) M is blockdiag(M_adm, M_r)
with M_adm diagonal and the arm has one weight η_A, so P = W⁻¹ M⁻¹ = H⁻¹ M H⁻¹ M⁻¹ = H⁻²:
each joint's share of the task is divided by η², and Λ_W⁻¹ = J M⁻¹ H⁻² Jᵀ. Equivalently the
weighted controller distributes the task as a plain one would on a robot whose joints had
η² times their inertia, and then commands the torque that the real inertia needs.

Numerics: Λ_W is damped like Λ, Λ_W = (A_W² + λ²I)⁻¹ A_W with A_W = Λ_W⁻¹, and Λ_W Λ⁻¹ is
the regularized X = (A_W² + λ²I)⁻¹ (A_W A + λ²I) = I + (A_W² + λ²I)⁻¹ A_W (A − A_W): X → I along
a singular direction (where the weighted solution falls back on the plain one), and X = I
exactly when H = I, so the weighted code path reproduces 2.19 to round-off (tested).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from robot_side.controllers import _kernels as _k
from robot_side.controllers.base_admittance import AdmittanceParams
from robot_side.controllers.stiffness import (
    FilteredStiffness,
    StiffnessBounds,
    clip_stiffness,
)

F = NDArray[np.float64]

PANDA_TAU_MAX = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
"""Panda joint torque limits (N m)."""
PANDA_TAU_RATE_MAX = 1000.0
"""Panda joint torque-rate limit (N m/s)."""
FRANKA_READY = np.array([0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398])
"""Franka's ready posture (rad): the default null-space posture."""


class ModelView(Protocol):
    """What the controller reads from the dynamics model after ``update(q, v)``.

    M (10x10), C (10x10 Coriolis matrix, C(q, q̇) q̇ = Coriolis/centrifugal torques), g (10,),
    J and dJ (6x10, LOCAL_WORLD_ALIGNED: EE origin's linear velocity and angular velocity in
    world), ee_pos (3,), ee_rot (3x3), all for the joint order (x, y, yaw, arm 1..7).
    """

    M: F
    C: F
    g: F
    J: F
    dJ: F
    ee_pos: F
    ee_rot: F


class OutputLimitsHook(Protocol):
    """Safety hooks (``robot_side.limits.OutputLimits``): the equilibrium's speed bound and the
    limits added to the whole-body torque before saturation."""

    def equilibrium_speed(
        self, model: ModelView, q: F, v: F, mobile: bool, p_d: F, p_t: F, R_d: F, R_t: F
    ) -> tuple[float, float]: ...

    def apply_torque(
        self, model: ModelView, q: F, v: F, tau: F, wrench: F, mobile: bool
    ) -> None: ...


def default_stiffness(translational: float = 1000.0, rotational: float = 50.0) -> F:
    return np.diag([translational] * 3 + [rotational] * 3)


@dataclass(kw_only=True)
class ImpedanceConfig:
    """Gains and limits of the whole-body impedance controller.

    k_default: initial Cartesian stiffness (6x6, N/m and Nm/rad, world frame).
    zeta: damping factor of Eq. 3.8 (dimensionless, default 0.7).
    stiffness_tau: time constant (s) of the first-order filter from the stiffness target to the
      rendered stiffness.
    pose_tau: time constant (s) of the filter from the commanded pose to the equilibrium.
    max_target_speed: bound (m/s, rad/s) on the equilibrium's motion toward the target.
    k_null: null-space posture stiffness (N m/rad per arm joint); the damping is
      2 sqrt(k_null m_jj) per joint (m_jj: the arm inertia's diagonal).
    q_null: the null-space posture of the arm (rad).
    singular_damping: λ (in the units of J M⁻¹ Jᵀ's eigenvalues) of the damped inverse
      Λ = U diag(s / (s² + λ²)) Uᵀ.
    admittance: the base admittance's M_adm and D_adm (they enter the decoupled dynamics 2.18).
    damping_every: redesign D from Λ and K every N ticks (Λ varies slowly with q).
    priority_transition: s over which a new priority (the weights η of A.10/3.53) is reached
      from the current one (log-linear, smoothstep profile), so a switch does not step the
      torque.
    """

    k_default: F = field(default_factory=default_stiffness)
    bounds: StiffnessBounds = field(default_factory=StiffnessBounds)
    zeta: float = 0.7
    stiffness_tau: float = 0.05
    pose_tau: float = 0.02
    max_target_speed: tuple[float, float] = (1.0, 2.0)
    k_null: float = 10.0
    q_null: F = field(default_factory=lambda: FRANKA_READY.copy())
    singular_damping: float = 1e-3
    tau_max: F = field(default_factory=lambda: PANDA_TAU_MAX.copy())
    tau_rate_max: float = PANDA_TAU_RATE_MAX
    admittance: AdmittanceParams = field(default_factory=AdmittanceParams)
    damping_every: int = 5
    priority_transition: float = 0.5

    def __post_init__(self) -> None:
        if not 0.0 < self.zeta < 10.0:
            raise ValueError("zeta must be in (0, 10)")
        for name in (
            "stiffness_tau",
            "pose_tau",
            "k_null",
            "singular_damping",
            "tau_rate_max",
            "priority_transition",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0")


@dataclass(slots=True)
class ControlOutput:
    """τ for one tick. tau_arm: (7,) N m to the arm's motors. tau_base: (3,) the base block of
    the whole-body torque (world frame: N, N, N m) for the admittance."""

    tau_arm: F
    tau_base: F
    wrench: F
    """(6,) world: the task-space multiplier λ of the torque, τ = g + P Jᵀ λ + τ_0. With H = I
    (P = I) it is the Cartesian wrench the torque applies through Jᵀ (impedance wrench of 2.19
    minus the null-space task's dynamically consistent part), so tau_base = J_mᵀ wrench."""
    saturated: bool


class WholeBodyImpedance:
    """The controller. ``set_goal`` at command rate, ``compute`` every 1 kHz tick."""

    def __init__(self, config: ImpedanceConfig | None = None) -> None:
        self.cfg = config or ImpedanceConfig()
        c = self.cfg
        k0, _ = clip_stiffness(c.k_default, c.bounds)
        self.stiffness = FilteredStiffness(k0, c.stiffness_tau)
        self.clipped_count = 0
        self.p_d = np.zeros(3)
        self.R_d = np.eye(3)
        self.p_target = np.zeros(3)
        self.R_target = np.eye(3)
        self.v_d = np.zeros(6)
        self.a_d = np.zeros(6)
        self._v_eff = np.zeros(6)  # ẋ_d, ẍ_d scaled to the equilibrium's speed bound
        self._a_eff = np.zeros(6)
        self._ff_step = np.zeros(6)
        self.q_null = np.array(c.q_null, dtype=np.float64)
        self.tau_prev = np.zeros(7)
        self.mobile = True
        self._m_adm = np.array(c.admittance.mass)
        self._d_adm = np.array(c.admittance.damping)
        self._initialized = False
        self._inv_m_adm = 1.0 / self._m_adm
        self._lam2 = float(c.singular_damping**2)
        self._tau = np.zeros(10)
        self._F = np.zeros(6)
        self._A = np.eye(6)
        self._Tb = np.zeros((3, 6))
        self._wmap = np.zeros((3, 6))
        # priority (A.10, 3.53): weights η = (η_Bx, η_By, η_Byaw, η_A) now, and the transition
        self.eta = np.ones(4)
        self._eta_from = np.ones(4)
        self._eta_to = np.ones(4)
        self._eta_s = 1.0  # progress of the transition, 0..1
        self._h_inv = np.ones(10)
        self._weighted = False
        self.priority = "balanced"
        """Name of the priority last set (a preset, or ``custom``)."""
        self._tau_max = np.asarray(c.tau_max, dtype=np.float64)
        self._zero3 = np.zeros(3)
        self._D: F | None = None
        self._tick = 0
        self._has_ff = False
        self.damping_every = c.damping_every
        self.zeta = c.zeta
        """Damping factor of Eq. 3.8 in use (the robot core raises it in hold)."""
        self.limits: OutputLimitsHook | None = None
        self.tau_feedforward = np.zeros(7)
        """(7,) N m added to the arm torque before the limits and saturation (e.g. the
        base-motion coupling the robot core feeds forward in hold); zeros by default."""
        """Safety hooks (set by the robot core); None: only the torque saturation."""
        self.rejected_inputs = 0
        """Non-finite goals refused and ticks whose torque was held (non-finite state, failed
        factorization)."""

    # ---------------------------------------------------------------- goals
    def reset(self, model: ModelView, q: F, tau_arm: F | None = None) -> None:
        """Set the equilibrium to the measured EE pose and the posture to q, so nothing jumps."""
        self.p_d = model.ee_pos.copy()
        self.R_d = model.ee_rot.copy()
        self.p_target = self.p_d.copy()
        self.R_target = self.R_d.copy()
        self.v_d[:] = 0.0
        self.a_d[:] = 0.0
        self._v_eff[:] = 0.0
        self._a_eff[:] = 0.0
        self._has_ff = False
        self._tick = 0
        self.tau_prev = (
            model.g[3:].copy() if tau_arm is None else np.array(tau_arm, dtype=np.float64)
        )
        self._initialized = True

    def set_pose_target(self, p: F, R: F) -> None:
        """Commanded EE pose (world): the equilibrium follows it through a filter. A non-finite
        goal is refused (the target stays) and counted in ``rejected_inputs``."""
        p = np.array(p, dtype=np.float64)
        R = np.array(R, dtype=np.float64)
        if p.shape != (3,) or R.shape != (3, 3) or not (np.all(np.abs(p) <= _SANE) and _is_rot(R)):
            self.rejected_inputs += 1
            return
        self.p_target = p
        self.R_target = R

    def snap_equilibrium(self) -> None:
        """Put the equilibrium on the target at once (no filter): for a target that moves with
        a frame, e.g. fixed in the base frame."""
        self.p_d[:] = self.p_target
        self.R_d[:, :] = self.R_target

    def set_velocity_feedforward(self, v_d: F, a_d: F | None = None) -> None:
        """Desired EE twist ẋ_d (world, m/s and rad/s, linear then angular) and optionally
        acceleration ẍ_d (m/s², rad/s²), used in Λ ẍ_d + μ ẋ_d and Δẋ = ẋ − ẋ_d (2.19).

        The target moves with ẋ_d between pose commands and the equilibrium follows it
        without the filter's lag (:func:`~robot_side.controllers._kernels.advance_equilibrium`).
        When the equilibrium's speed is bounded below ‖ẋ_d‖ (the EE speed limit, the
        singularity slow-down), ẋ_d and ẍ_d are scaled down by the same factor, so the feed-
        forward never drives the EE past what the limits allow. A non-finite or absurd input
        is refused: the feed-forward becomes zero (counted in ``rejected_inputs``)."""
        v = np.array(v_d, dtype=np.float64)
        a = np.zeros(6) if a_d is None else np.array(a_d, dtype=np.float64)
        ok = v.shape == (6,) and a.shape == (6,)
        if not (ok and np.all(np.abs(v) <= _SANE_SPEED) and np.all(np.abs(a) <= _SANE_ACCEL)):
            self.rejected_inputs += 1
            v, a = np.zeros(6), np.zeros(6)
        self.v_d = v
        self.a_d = a
        self._has_ff = bool(np.any(self.v_d != 0.0) or np.any(self.a_d != 0.0))

    def set_stiffness(self, k: F) -> bool:
        """New stiffness target (6x6, SPD, already validated). Eigenvalues beyond the bounds are
        clipped; returns whether clipping happened (counted in ``clipped_count``). A
        non-finite K is refused (the target stays; counted in ``rejected_inputs``)."""
        k = np.asarray(k, dtype=np.float64)
        if k.shape != (6, 6) or not np.all(np.abs(k) <= _SANE):
            self.rejected_inputs += 1
            return False
        try:
            kc, changed = clip_stiffness(k, self.cfg.bounds)
        except np.linalg.LinAlgError:
            self.rejected_inputs += 1
            return False
        if changed:
            self.clipped_count += 1
        self.stiffness.set_target(kc)
        self._tick = 0  # redesign the damping on the next tick
        return changed

    def set_null_posture(self, q_arm: F) -> None:
        self.q_null = np.array(q_arm, dtype=np.float64)

    def set_priority(self, eta: F, name: str = "custom") -> None:
        """New arm/base priority: the weights η = (η_Bx, η_By, η_Byaw, η_A) of
        H = diag(η_Bx, η_By, η_Byaw, η_A I₇) (Eqs. A.10, 3.53), validated upstream (finite,
        > 0). A large η discourages that joint group's torques (W = Hᵀ M⁻¹ H weighs them by
        η²); all ones is the plain controller. The weights move from their current value to
        ``eta`` over ``priority_transition`` s, log-linearly on a smoothstep profile. A η that
        is not finite or outside [1e-3, 1e3] is refused (counted in ``rejected_inputs``)."""
        e = np.array(eta, dtype=np.float64)
        if e.shape != (4,) or not np.all((e >= _ETA_SANE[0]) & (e <= _ETA_SANE[1])):
            self.rejected_inputs += 1
            return
        self._eta_from = self.eta.copy()
        self._eta_to = e
        self._eta_s = 0.0
        self.priority = name

    def _advance_priority(self, dt: float) -> None:
        if self._eta_s >= 1.0:
            return
        self._eta_s = min(1.0, self._eta_s + dt / self.cfg.priority_transition)
        s = self._eta_s
        a = s * s * (3.0 - 2.0 * s)
        lo, hi = np.log(self._eta_from), np.log(self._eta_to)
        self.eta = np.exp(lo + a * (hi - lo)) if s < 1.0 else self._eta_to.copy()
        self._h_inv[:3] = 1.0 / self.eta[:3]
        self._h_inv[3:] = 1.0 / self.eta[3]
        self._weighted = bool(np.any(self.eta != 1.0))

    # ----------------------------------------------------------------- tick
    def _advance_equilibrium(self, dt: float, v_lin: float, w_ang: float) -> None:
        """Move the equilibrium (p_d, R_d) toward the target: first-order, speed-bounded
        (``v_lin`` m/s, ``w_ang`` rad/s), with the feed-forward scaled to those bounds."""
        c = self.cfg
        if self._has_ff:
            vl = float(np.linalg.norm(self.v_d[:3]))
            wl = float(np.linalg.norm(self.v_d[3:]))
            s = min(1.0, v_lin / vl if vl > 0.0 else 1.0, w_ang / wl if wl > 0.0 else 1.0)
            np.multiply(self.v_d, s, out=self._v_eff)
            np.multiply(self.a_d, s, out=self._a_eff)
            np.multiply(self._v_eff, dt, out=self._ff_step)
        _k.advance_equilibrium(
            self.p_d,
            self.R_d,
            self.p_target,
            self.R_target,
            min(1.0, dt / c.pose_tau),
            v_lin * dt,
            w_ang * dt,
            self._ff_step,
            self._has_ff,
        )

    def _held(self) -> ControlOutput:
        """The last torque again (a tick whose state or factorization is not usable)."""
        self.rejected_inputs += 1
        return ControlOutput(
            tau_arm=self.tau_prev.copy(), tau_base=np.zeros(3), wrench=np.zeros(6), saturated=True
        )

    def compute(self, model: ModelView, q: F, v: F, dt: float) -> ControlOutput:
        """Torques for one tick of length ``dt`` (s) at state (q, v) (10-vectors).

        Never raises on bad numbers: a non-finite state, or a dynamics model whose
        factorization fails (singular or indefinite inertia), holds the last torque."""
        if not (_k.all_finite(q) and _k.all_finite(v)):
            return self._held()
        if not self._initialized:
            self.reset(model, q)
        try:
            return self._compute(model, q, v, dt)
        except (np.linalg.LinAlgError, ZeroDivisionError, ValueError, FloatingPointError):
            self._D = None
            return self._held()

    def _compute(self, model: ModelView, q: F, v: F, dt: float) -> ControlOutput:
        c = self.cfg
        self.stiffness.update(dt)
        self._advance_priority(dt)
        v_lin, w_ang = c.max_target_speed
        lim = self.limits
        if lim is not None:
            lv, lw = lim.equilibrium_speed(
                model, q, v, self.mobile, self.p_d, self.p_target, self.R_d, self.R_target
            )
            v_lin, w_ang = min(v_lin, lv), min(w_ang, lw)
        self._advance_equilibrium(dt, v_lin, w_ang)
        first = self._D is None
        if first:
            self._D = np.zeros((6, 6))
        elif self._tick % self.damping_every == 0:
            # D from Λ (of the previous tick's J M⁻¹ Jᵀ) and K, Eq. 3.8 (kept if not finite)
            D = _k.damping_from(self._A, self.stiffness.sqrt, self.zeta, self._lam2)
            if _k.all_finite(D):
                self._D = D
        for _ in range(2 if first else 1):
            assert self._D is not None  # set above on the first tick
            _k.whole_body_torque(
                self.mobile,
                model.M,
                model.C,
                model.g,
                model.J,
                model.dJ,
                model.ee_pos,
                model.ee_rot,
                q,
                v,
                self.p_d,
                self.R_d,
                self._v_eff,
                self._a_eff,
                self._has_ff,
                self.stiffness.current,
                self._D,
                self.q_null,
                c.k_null,
                self._m_adm,
                self._d_adm,
                self._lam2,
                self._weighted,
                self._h_inv,
                self._tau,
                self._F,
                self._A,
                self._Tb,
            )
            if first:
                self._D = _k.damping_from(self._A, self.stiffness.sqrt, self.zeta, self._lam2)
                first = False
        self._tick += 1
        if not _k.all_finite(self._tau):  # overflow from absurd (finite) inputs
            self._D = None
            return self._held()
        self._tau[3:] += self.tau_feedforward
        if lim is not None:
            lim.apply_torque(model, q, v, self._tau, self._F, self.mobile)
        out = np.empty(7)
        sat = _k.saturate(self._tau[3:], self.tau_prev, self._tau_max, c.tau_rate_max * dt, out)
        self.tau_prev[:] = out
        return ControlOutput(
            tau_arm=out, tau_base=self._tau[:3].copy(), wrench=self._F.copy(), saturated=sat
        )

    @property
    def base_wrench_map(self) -> F:
        """(3x6) The map from a wrench at the EE (world frame, moment about the EE) to the
        base's virtual torque (world x, y, yaw), as of the last tick: τ_v^ext of Eq. 2.17 is
        this times the measured F_ext.

        With H = I it is J_mᵀ, the base columns of the world-frame Jacobian (2.24). Weighted,
        it is η_A² [P Jᵀ]_base (P = W⁻¹M⁻¹; on the decoupled dynamics diag(η_A/η_B)² J_mᵀ):
        at the arm's static equilibrium the arm's torque η_A⁻² J_rᵀ λ balances J_rᵀ F_ext,
        so λ = −η_A² F_ext, and the controller's base torque [P Jᵀ λ]_base is then cancelled
        exactly by this map's τ_v^ext: the base rests when the arm balances the environment,
        as it does unweighted. Zeros when the base is not part of the task."""
        np.multiply(self._Tb, self.eta[3] * self.eta[3], out=self._wmap)
        return self._wmap

    @property
    def tau_raw(self) -> F:
        """(7,) N m: the arm torque of the last tick before the torque and rate saturation
        (after the output limits), a view."""
        return self._tau[3:]

    @property
    def tau_base_raw(self) -> F:
        """(3,) the base block (world x, y, yaw) of the last tick's torque, a view."""
        return self._tau[:3]

    @property
    def damping(self) -> F:
        """The Cartesian damping D (6x6, world) in use."""
        return self._D if self._D is not None else np.zeros((6, 6))


_SANE = 1e9
"""Bound on goal entries (m, N/m): beyond it a goal is refused, as absurd (NaN fails too)."""
_SANE_SPEED = 1e3
"""Bound on feed-forward entries (m/s, rad/s)."""
_SANE_ACCEL = 1e4
"""Bound on acceleration feed-forward entries (m/s², rad/s²)."""
_ETA_SANE = (1e-3, 1e3)
"""Bounds on a priority weight η (the bus allows [0.1, 10]); beyond, refused as absurd."""


def _is_rot(R: F) -> bool:
    """Finite and orthonormal with det +1 (to 1e-6)."""
    return bool(_k.is_rotation(R, 1e-6))
