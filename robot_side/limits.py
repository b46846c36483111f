"""Limits applied to the controller's output, every 1 kHz tick (issue 6, §3).

What :class:`OutputLimits` enforces, on top of the controller's own torque and torque-rate
saturation (87/12 N m, 1000 N m/s, in :mod:`robot_side.controllers.whole_body_impedance`):

* **Joint-limit margin with repulsion** (MoveIt Servo's ``joint_limit_margin`` = 0.1 rad):
  inside the margin of an arm joint's range, the rest of the torque that pushes toward the
  limit is faded out, τ_i ← τ_i (1 − e_i/margin), and a spring-damper pushes the joint back,
  τ_i += k_i e_i − d_i q̇_i (the damping only against motion toward the limit), with e_i the
  depth into the margin, k_i = τ_max,i / margin and d_i = 2 ζ √(k_i M_ii). At the hard limit
  the push is gone and the repulsion is the joint's full torque: the joint turns back before
  it reaches its range's end.
* **EE speed limit per mode** (:data:`EE_SPEED_LIMITS`; 0.25 m/s, ISO 10218-1's reduced speed
  for hand guiding, for every mode not listed — the modes in which a person is in contact with
  the robot; ``None``: the controller's own ``max_target_speed``, 1 m/s). Two parts: the
  equilibrium (the controller's reference) moves no faster than the limit, and a damping
  barrier acts on the measured EE speed above it, F = −c (‖v‖ − v_lim) v/‖v‖ through the task
  Jacobian (linear part, world frame).
* **Singularity handling** (MoveIt Servo's thresholds): the condition number κ = σ_max/σ_min of
  the task Jacobian (J_w when the base takes part, J_r otherwise) is computed every
  ``check_every`` ticks. Moving toward the singularity, the equilibrium's speed is scaled by
  s = (κ_halt − κ)/(κ_halt − κ_slow) between κ_slow = 17 and κ_halt = 30 and stopped beyond;
  moving away is not slowed. "Toward" is decided as MoveIt does: the left singular vector of
  σ_min, signed by the change of κ along the matching right singular vector in joint space.
* **Base velocity and acceleration limits**: the base command (base frame) has its linear
  part's norm bounded by ``base_speed`` and its change per admittance step by ``base_accel``
  (m/s, m/s², and the same for yaw in rad/s, rad/s²). In ``hold`` the command ramps to 0 at the
  acceleration limit, so the base stops within v/a_max of the hold.

Everything here is NumPy in, NumPy out, and never raises on non-finite input (a non-finite
state contributes no repulsion or barrier; the controller then holds its last torque).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numba import njit
from numpy.typing import NDArray

from robot_side.controllers._kernels import all_finite as _k_all_finite

F = NDArray[np.float64]

CONTACT_EE_SPEED = 0.25
"""m/s: ISO 10218-1's reduced speed for hand guiding; the default for every mode not in
:data:`EE_SPEED_LIMITS` (hand-guiding and conjoined modes that later issues add, and hold)."""

EE_SPEED_LIMITS: dict[str, float | None] = {
    "idle": 0.5,
    "manipulation": None,
    "locomotion": 0.5,
    "hold": CONTACT_EE_SPEED,
}
"""EE linear speed limit (m/s, world frame) per mode (by ``Mode.value``). Teleoperation without
contact (manipulation): ``None``, the controller's ``ImpedanceConfig.max_target_speed``
(1 m/s); idle and locomotion (nobody guides the arm) 0.5 m/s; every other mode, including
those a later issue adds with a person in contact, :data:`CONTACT_EE_SPEED`. In locomotion and
hold the EE speed is the arm's motion relative to the base (the task's joints)."""


@dataclass(kw_only=True)
class LimitsConfig:
    """Output limits (SI units; frames in the names).

    joint_margin: rad inside each arm joint's range where the repulsion acts.
    joint_zeta: damping ratio of the repulsion spring.
    ee_speed: per-mode EE speed limits (m/s), ``ee_speed_default`` for modes not listed.
    barrier_damping: N s/m of the speed barrier on the EE speed above the limit.
    angular_speed: rad/s bound on the equilibrium's rotation (all modes).
    cond_slow / cond_halt: condition numbers where the slow-down starts / the motion halts.
    check_every: ticks between singularity checks (Λ and κ vary slowly with q).
    lookahead: s; the scale uses the larger of κ now and κ at q + lookahead · q̇.
    pull_tau: s; moving toward a singularity, the equilibrium is also pulled toward the
      measured EE pose at the rate (1 − s)/pull_tau (its lead over the EE, which drives the
      motion, shrinks with the speed scale s; at s = 0 the EE halts where it is).
    base_speed: (m/s, rad/s) bound on the base's linear speed (norm of vx, vy) and yaw rate.
    base_accel: (m/s², rad/s²) bound on the change of the base command.
    """

    joint_margin: float = 0.1
    joint_zeta: float = 1.0
    ee_speed: dict[str, float | None] = field(default_factory=lambda: dict(EE_SPEED_LIMITS))
    ee_speed_default: float = CONTACT_EE_SPEED
    barrier_damping: float = 200.0
    angular_speed: float = 2.0
    cond_slow: float = 17.0
    cond_halt: float = 30.0
    check_every: int = 10
    lookahead: float = 0.1
    pull_tau: float = 0.05
    base_speed: tuple[float, float] = (1.0, 1.5)
    base_accel: tuple[float, float] = (1.0, 2.0)

    def __post_init__(self) -> None:
        if not 0.0 < self.joint_margin < 0.5:
            raise ValueError("joint_margin must be in (0, 0.5) rad")
        if not 1.0 <= self.cond_slow < self.cond_halt:
            raise ValueError("need 1 <= cond_slow < cond_halt")
        if min(self.base_speed) <= 0 or min(self.base_accel) <= 0:
            raise ValueError("base speed and acceleration limits must be > 0")
        if self.barrier_damping < 0 or self.check_every < 1:
            raise ValueError("barrier_damping >= 0 and check_every >= 1 required")
        speeds = [v for v in self.ee_speed.values() if v is not None]
        if any(not v > 0 for v in speeds) or not self.ee_speed_default > 0:
            raise ValueError("EE speed limits must be > 0")

    def ee_speed_for(self, mode: str) -> float | None:
        """The mode's EE speed limit (m/s); None: the controller's ``max_target_speed``."""
        v = self.ee_speed.get(mode, self.ee_speed_default)
        return None if v is None else float(v)


# ------------------------------------------------------------------ compiled kernels
@njit(cache=True)
def _joint_repulsion(
    q: np.ndarray,
    v: np.ndarray,
    M: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    margin: float,
    k: np.ndarray,
    zeta: float,
    tau: np.ndarray,
) -> int:
    """Add the joint-limit repulsion to tau[3:10] (arm joints); returns how many act."""
    n = 0
    for i in range(7):
        qi, vi = q[3 + i], v[3 + i]
        e_lo = margin - (qi - lower[i])
        e_hi = margin - (upper[i] - qi)
        if not (e_lo > 0.0 or e_hi > 0.0):
            continue  # also skips NaN
        d = 2.0 * zeta * math.sqrt(k[i] * max(M[3 + i, 3 + i], 0.0))
        t = 0.0
        ti = tau[3 + i]
        if e_lo > 0.0:
            e = min(e_lo, margin)
            if ti < 0.0:  # the rest of the torque pushes into the limit: fade it out
                ti *= 1.0 - e / margin
            t += k[i] * e
            if vi < 0.0:
                t -= d * vi
        if e_hi > 0.0:
            e = min(e_hi, margin)
            if ti > 0.0:
                ti *= 1.0 - e / margin
            t -= k[i] * e
            if vi > 0.0:
                t -= d * vi
        if math.isfinite(t):
            tau[3 + i] = ti + t
            n += 1
    return n


@njit(cache=True)
def _speed_barrier(
    J: np.ndarray,
    v: np.ndarray,
    mobile: bool,
    v_lim: float,
    c: float,
    tau: np.ndarray,
    wrench: np.ndarray,
) -> float:
    """Add Jᵀ F, F = −c (‖v_ee‖ − v_lim) v̂_ee (linear, world), when ‖v_ee‖ > v_lim; v_ee from
    the task's joints (all 10 when mobile, the arm's 7 otherwise). F is also added to the
    controller's Cartesian ``wrench`` (so τ_base = J_mᵀ wrench still holds). Returns ‖v_ee‖
    (m/s)."""
    j0 = 0 if mobile else 3
    lin = np.zeros(3)
    for r in range(3):
        s = 0.0
        for j in range(j0, 10):
            s += J[r, j] * v[j]
        lin[r] = s
    speed = math.sqrt(lin[0] ** 2 + lin[1] ** 2 + lin[2] ** 2)
    if not math.isfinite(speed):
        return speed
    if speed > v_lim and speed > 0.0:
        g = -c * (speed - v_lim) / speed
        for r in range(3):
            wrench[r] += g * lin[r]
        for j in range(j0, 10):
            tau[j] += g * (J[0, j] * lin[0] + J[1, j] * lin[1] + J[2, j] * lin[2])
    return speed


@njit(cache=True)
def _output_limits(
    q: np.ndarray,
    v: np.ndarray,
    M: np.ndarray,
    J: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    margin: float,
    k: np.ndarray,
    zeta: float,
    mobile: bool,
    v_lim: float,
    c: float,
    tau: np.ndarray,
    wrench: np.ndarray,
) -> tuple[int, float]:
    """Both torque limits in one call: (joints inside their margin, EE speed)."""
    n = _joint_repulsion(q, v, M, lower, upper, margin, k, zeta, tau)
    return n, _speed_barrier(J, v, mobile, v_lim, c, tau, wrench)


@njit(cache=True)
def _cond(J: np.ndarray, j0: int) -> float:
    """κ = σ_max/σ_min of J[:, j0:] (6xn), as √(λ_max/λ_min) of J Jᵀ; inf if not finite."""
    A = np.zeros((6, 6))
    for r in range(6):
        for c in range(r, 6):
            s = 0.0
            for j in range(j0, J.shape[1]):
                s += J[r, j] * J[c, j]
            A[r, c] = s
            A[c, r] = s
    for x in A.flat:
        if not math.isfinite(x):
            return np.inf
    w = np.linalg.eigvalsh(A)
    if w[0] <= 0.0:
        return np.inf
    return math.sqrt(w[5] / w[0])


@njit(cache=True)
def _limit_base(
    v_cmd: np.ndarray,
    vb: np.ndarray,
    hold: bool,
    v_lin: float,
    v_ang: float,
    a_lin: float,
    a_ang: float,
) -> bool:
    """vb (the base command, in place) → v_cmd (0 in hold or if not finite), its linear norm
    bounded by v_lin and |wz| by v_ang, its change by a_lin and a_ang (per step). Returns
    whether anything was limited."""
    tx, ty, tz = v_cmd[0], v_cmd[1], v_cmd[2]
    if hold or not (math.isfinite(tx) and math.isfinite(ty) and math.isfinite(tz)):
        tx = ty = tz = 0.0
    limited = False
    n = math.sqrt(tx * tx + ty * ty)
    if n > v_lin:
        tx, ty = tx * v_lin / n, ty * v_lin / n
        limited = True
    if abs(tz) > v_ang:
        tz = v_ang if tz > 0.0 else -v_ang
        limited = True
    dx, dy, dz = tx - vb[0], ty - vb[1], tz - vb[2]
    n = math.sqrt(dx * dx + dy * dy)
    if n > a_lin:
        dx, dy = dx * a_lin / n, dy * a_lin / n
        limited = True
    if abs(dz) > a_ang:
        dz = a_ang if dz > 0.0 else -a_ang
        limited = True
    vb[0] += dx
    vb[1] += dy
    vb[2] += dz
    return limited


@njit(cache=True)
def _svd_extremes(Jt: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(κ = σ_max/σ_min, left singular vector of σ_min (6,), right one (n,)) of a 6xn Jt."""
    U, s, Vt = np.linalg.svd(Jt)
    smin = s[5]
    kappa = s[0] / smin if smin > 0.0 else np.inf
    return kappa, U[:, 5].copy(), Vt[5, :].copy()


# ------------------------------------------------------------------------- limits
class OutputLimits:
    """The limits of §3 for one robot; the core calls it every tick (see module doc).

    ``model`` is the :class:`~robot_side.model.MocaModel` (joint ranges, and a Pinocchio model for
    the singularity direction test); ``impedance`` the controller's
    :class:`~robot_side.controllers.whole_body_impedance.ImpedanceConfig` (arm torque limits,
    and ``max_target_speed`` for modes whose EE speed limit is None, read live); ``dt`` the
    control period (s).
    """

    def __init__(
        self,
        model: object,
        impedance: object,
        config: LimitsConfig | None = None,
        dt: float = 1e-3,
    ) -> None:
        self.cfg = config or LimitsConfig()
        c = self.cfg
        self._pin_model = model.model  # type: ignore[attr-defined]
        self._pin_data = self._pin_model.createData()
        self._fid = int(model.ee_frame_id)  # type: ignore[attr-defined]
        self.lower = np.asarray(model.lower, dtype=np.float64)[3:10].copy()  # type: ignore[attr-defined]
        self.upper = np.asarray(model.upper, dtype=np.float64)[3:10].copy()  # type: ignore[attr-defined]
        self._imp = impedance
        tau_max = impedance.tau_max  # type: ignore[attr-defined]
        self.k_joint = np.asarray(tau_max, dtype=np.float64) / c.joint_margin
        self.mode = "idle"
        self.condition_number = 1.0
        self.predicted_condition_number = 1.0
        self.singularity_scale = 1.0
        self.toward_singularity = np.zeros(6)
        self.joint_limits_active = 0
        self.ee_speed = 0.0
        self.base_limited = 0
        """Admittance steps whose base command was limited (speed or acceleration)."""
        self._tick = 0
        self._v_lim = 0.0
        self._dt = float(dt)  # s per tick
        self._v_base = np.zeros(3)
        self._dir = np.zeros(6)

    # ---------------------------------------------------------------- per mode
    def set_mode(self, mode: str) -> None:
        self.mode = mode
        self._refresh()

    def _refresh(self) -> None:
        v = self.cfg.ee_speed.get(self.mode, self.cfg.ee_speed_default)
        self._v_lim = float(self._imp.max_target_speed[0]) if v is None else float(v)  # type: ignore[attr-defined]

    @property
    def ee_speed_limit(self) -> float:
        """The EE speed limit (m/s) in force now (the configuration is re-read every
        ``check_every`` ticks and at every mode switch)."""
        return self._v_lim

    # ------------------------------------------------------------ equilibrium
    def equilibrium_speed(
        self, model: object, q: F, v: F, mobile: bool, p_d: F, p_t: F, R_d: F, R_t: F
    ) -> tuple[float, float]:
        """The equilibrium's speed bounds for this tick, (m/s, rad/s): the mode's EE speed limit
        and ``angular_speed``, times the singularity scale (1 unless moving toward a
        singularity)."""
        if self._tick % self.cfg.check_every == 0:
            self._refresh()
            self._check_singularity(model, q, v, mobile, p_d, p_t, R_d, R_t)
        self._tick += 1
        s = self.singularity_scale
        p_ee = model.ee_pos  # type: ignore[attr-defined]
        if s < 1.0 and _k_all_finite(p_ee) and _k_all_finite(model.ee_rot):  # type: ignore[attr-defined]
            # the equilibrium leads the EE; scale the lead too (it is what drives the motion):
            # pulled toward the measured pose at rate (1 − s)/pull_tau
            a = min(1.0, (1.0 - s) * self._dt / self.cfg.pull_tau)
            p_d += a * (p_ee - p_d)
            w = pin.log3(model.ee_rot @ R_d.T)  # type: ignore[attr-defined]
            R_d[:, :] = pin.exp3(a * w) @ R_d
        return self._v_lim * s, self.cfg.angular_speed * s

    def _check_singularity(
        self, model: object, q: F, v: F, mobile: bool, p_d: F, p_t: F, R_d: F, R_t: F
    ) -> None:
        c = self.cfg
        J = model.J  # type: ignore[attr-defined]
        try:
            kappa = _cond(J, 0 if mobile else 3)
        except Exception:  # noqa: BLE001 - LAPACK failure: treat as singular
            kappa = math.inf
        self.condition_number = float(kappa)
        if not (math.isfinite(kappa) and _k_all_finite(v)):
            self.predicted_condition_number = math.inf
            self.singularity_scale = 0.0
            return
        k_eff = kappa
        if kappa > 0.5 * c.cond_slow and c.lookahead > 0.0:
            # where the joints' motion takes the robot within the look-ahead (the EE lags the
            # equilibrium: slowing down must start before the measured κ gets there)
            k_eff = max(kappa, self._kappa_at(q + c.lookahead * v, mobile))
        self.predicted_condition_number = float(k_eff)
        if k_eff <= c.cond_slow:
            self.singularity_scale = 1.0
            return
        # which sign of u points toward the singularity: κ after a small joint step along vr
        try:
            _, u, vr = _svd_extremes(np.ascontiguousarray(J if mobile else J[:, 3:]))
        except Exception:  # noqa: BLE001
            self.singularity_scale = 0.0
            return
        dq = np.zeros(10)
        if mobile:
            dq[:] = vr
        else:
            dq[3:] = vr
        kappa2 = self._kappa_at(q + 1e-3 * dq, mobile)
        toward = u if kappa2 > kappa else -u
        self.toward_singularity[:] = toward
        d = self._dir
        d[:3] = p_t - p_d
        d[3:] = pin.log3(R_t @ R_d.T)
        if float(d @ toward) <= 0.0:
            self.singularity_scale = 1.0  # moving away (or not at all): no slow-down
            return
        s = (c.cond_halt - k_eff) / (c.cond_halt - c.cond_slow)
        self.singularity_scale = float(min(1.0, max(0.0, s)))

    def _kappa_at(self, q: F, mobile: bool) -> float:
        J = pin.computeFrameJacobian(
            self._pin_model, self._pin_data, q, self._fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        try:
            return float(_cond(np.ascontiguousarray(J), 0 if mobile else 3))
        except Exception:  # noqa: BLE001
            return math.inf

    # ------------------------------------------------------------ torque output
    def apply_torque(self, model: object, q: F, v: F, tau: F, wrench: F, mobile: bool) -> None:
        """Add the joint-limit repulsion and the EE speed barrier to the whole-body torque
        ``tau`` (10,: base block world frame, arm joints) in place, before saturation; the
        barrier's force is added to the Cartesian ``wrench`` (6,, world) too."""
        c = self.cfg
        self.joint_limits_active, self.ee_speed = _output_limits(
            q,
            v,
            model.M,  # type: ignore[attr-defined]
            model.J,  # type: ignore[attr-defined]
            self.lower,
            self.upper,
            c.joint_margin,
            self.k_joint,
            c.joint_zeta,
            mobile,
            self._v_lim,
            c.barrier_damping,
            tau,
            wrench,
        )

    # --------------------------------------------------------------------- base
    def limit_base(self, v_cmd: F, h: float, hold: bool) -> F:
        """The base command (vx, vy, wz; base frame) after the speed and acceleration limits,
        from the admittance's ``v_cmd`` (or 0 in hold); ``h`` is the step (s). Returns the
        internal buffer (copy it to keep it)."""
        c = self.cfg
        vb = self._v_base
        limited = _limit_base(
            v_cmd,
            vb,
            hold,
            c.base_speed[0],
            c.base_speed[1],
            c.base_accel[0] * h,
            c.base_accel[1] * h,
        )
        if limited and not hold:
            self.base_limited += 1
        return vb

    def stop_time(self, v_base: F) -> float:
        """s the hold ramp needs to bring the base from ``v_base`` (base frame) to rest."""
        c = self.cfg
        return max(
            math.hypot(v_base[0], v_base[1]) / c.base_accel[0], abs(v_base[2]) / c.base_accel[1]
        )
