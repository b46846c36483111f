"""Self-tuning impedance laws (thesis §3.2): along the Cartesian axes (Eqs. 3.4–3.7) and along
the motion vector (Eqs. 3.9–3.21, Algorithm 1).

Everything here is translational and in the world frame at the EE (m, N, N/m, s). Signs:
ΔX = X_d − X_a (Eq. 3.19: desired minus actual position); F_ext is the force the environment
applies to the robot (``SimWorld.ft_wrench_world``'s convention: a load hanging from the hand
gives F_z < 0).

These are the laws only: which region the tool is in, the energy tank and the fault checks are
composed around them by :mod:`robot_side.controllers.stiffness_policy`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F = NDArray[np.float64]


# --------------------------------------------------------------------- ΔF_ext estimation
class ForceChange:
    """ΔF_ext,t of Eqs. 3.4 / 3.21 from a moving average (§3.3.2: "to avoid unnecessary changes
    caused by negligible force sensing difference").

    With F̄_t the mean of the last ``window`` force samples (3,), ΔF_t = F̄_t − F̄_{t−window}: the
    change of the window's mean over one window length. ``window = 1`` is the thesis' literal
    per-tick difference F_t − F_{t−1}. The result is 0 until 2·window samples have arrived.
    O(1) per sample (two running sums over a ring of 2·window samples, re-summed from the ring
    once per turn so rounding cannot drift).
    """

    def __init__(self, window: int) -> None:
        if not isinstance(window, int) or window < 1:
            raise ValueError("force window must be an integer >= 1 (samples)")
        self.window = window
        self._ring = np.zeros((2 * window, 3))
        self._i = 0
        self._n = 0
        self._recent = np.zeros(3)  # sum of the last `window` samples
        self._older = np.zeros(3)  # sum of the `window` samples before those
        self.delta = np.zeros(3)
        """ΔF_t (3,) N, world; updated by :meth:`push`."""

    def reset(self) -> None:
        self._ring[:] = 0.0
        self._i = self._n = 0
        self._recent[:] = 0.0
        self._older[:] = 0.0
        self.delta[:] = 0.0

    def push(self, f: F) -> F:
        """Add the force sample f (3,) N; returns ΔF_t (the array :attr:`delta`, reused)."""
        w, ring, i = self.window, self._ring, self._i
        size = 2 * w
        mid = (i - w) % size  # the sample leaving `recent` for `older`
        if self._n >= w:
            self._recent -= ring[mid]
            self._older += ring[mid]
        if self._n >= size:
            self._older -= ring[i]  # the oldest sample, overwritten now
        ring[i] = f
        self._recent += ring[i]
        self._n = min(self._n + 1, size)
        self._i = (i + 1) % size
        if self._i == 0 and self._n == size:  # re-sum once per turn
            last = (np.arange(w) + self._i - w) % size
            self._recent[:] = ring[last].sum(axis=0)
            self._older[:] = ring.sum(axis=0) - self._recent
        if self._n == size:
            np.subtract(self._recent, self._older, out=self.delta)
            self.delta *= 1.0 / w
        else:
            self.delta[:] = 0.0
        return self.delta


# ------------------------------------------------------------------------ axis version
@dataclass(frozen=True, kw_only=True)
class AxisTuningParams:
    """Gains and bounds of the per-axis law (Eqs. 3.5–3.7), thesis §3.3.1 values where given.

    alpha: N/(m² s), the increase rate per metre of error (5000). beta: 1/(m s), the decrease
    rate per newton of force change (50). k_min, k_max: N/m, bounds of each diagonal entry
    (K_c,min = 100, the default compliant value; K_c,max not given: 3000, the controller's
    translational bound). f_max: N, stiffening stops while |F_ext| on that axis ≥ f_max (not
    given: 40 N, twice the 2 kg debris' weight). dx_max: m, softening only while |ΔX| < dx_max
    on that axis (not given: 5 cm). force_window: samples of the ΔF_ext moving average
    (:class:`ForceChange`; 1 is Eq. 3.4 literally). epsilon: N, |ΔF_ext| below it counts as no
    change. k_rot: Nm/rad, the constant rotational stiffness (20).

    increase_on: the condition of the increase (3.6). ``"force_drop"`` (default) is the
    equation as written: ΔF_i < −ε, so K_i grows while the load is *building up* and stops once
    it is steady. ``"load"`` reads the text's intent ("the external forces ... are going
    against the robot movement"): F_i < −ε (a load pulls against +i) and the force is not
    turning in favour (ΔF_i ≤ ε), so K_i grows as long as the load is carried in I_e.
    delta_t: ΔT of Eqs. 3.6–3.7 in s; None: the tick's dt. The thesis calls ΔT "the control loop
    sample time (here used as a constant parameter)"; a larger constant scales both rates.
    """

    alpha: float = 5000.0
    beta: float = 50.0
    k_min: float = 100.0
    k_max: float = 3000.0
    f_max: float = 40.0
    dx_max: float = 0.05
    force_window: int = 50
    epsilon: float = 0.2
    k_rot: float = 20.0
    increase_on: str = "force_drop"
    delta_t: float | None = None

    def __post_init__(self) -> None:
        _positive(self, "alpha", "beta", "k_min", "k_max", "f_max", "dx_max", "k_rot")
        if self.increase_on not in ("force_drop", "load"):
            raise ValueError("increase_on must be 'force_drop' or 'load'")
        if self.delta_t is not None:
            _positive(self, "delta_t")
        if not self.k_min <= self.k_max:
            raise ValueError("k_min must be <= k_max")
        if not (math.isfinite(self.epsilon) and self.epsilon >= 0):
            raise ValueError("epsilon must be >= 0")


def axis_update(
    k: F, dx: F, df: F, f: F, dt: float, p: AxisTuningParams, out: F | None = None
) -> F:
    """One step of Eqs. 3.5–3.7 on the diagonal K_c (3,) N/m; returns the new diagonal.

    Per axis i, with ΔX_i = |X_d − X_a|_i (3.5), ΔF_i the force change (3.4) and F_i the force:

    * ΔF_i < −ε (the force grows against +i, e.g. a load being lifted) and |F_i| < f_max:
      K_i += α ΔX_i ΔT (3.6) (with ``increase_on="load"``: F_i < −ε and ΔF_i ≤ ε instead of
      ΔF_i < −ε);
    * ΔF_i > ε (the force turns in favour, e.g. an object set down on a support) and
      ΔX_i < δx_max: K_i −= β ΔF_i ΔT (3.7);
    * otherwise K_i is kept;

    then K_i is bounded to [k_min, k_max]. ``dx`` is X_d − X_a (signed; its magnitude is used).
    """
    out = np.empty(3) if out is None else out
    adx = np.abs(dx)
    if p.increase_on == "load":
        up = (f < -p.epsilon) & (df <= p.epsilon) & (np.abs(f) < p.f_max)
    else:
        up = (df < -p.epsilon) & (np.abs(f) < p.f_max)
    down = (df > p.epsilon) & (adx < p.dx_max)
    np.copyto(out, k)
    out += np.where(up, p.alpha * adx * dt, 0.0)
    out -= np.where(down, p.beta * df * dt, 0.0)
    np.clip(out, p.k_min, p.k_max, out=out)
    return out


# ---------------------------------------------------------------- motion-vector version
@dataclass(frozen=True, kw_only=True)
class VectorTuningParams:
    """Gains and bounds of the motion-vector law (Eqs. 3.15–3.21), thesis §3.3.2 values.

    alpha: N/(m² s) (20000, the mean of Table 3.2, Eq. 3.26). beta: 1/(m s); None: 10⁻² α
    (§3.2.2). k_min: N/m, the compliant value on the other axes and outside I_e (500).
    k_max: N/m, upper bound of k_st (not given: 3000, the controller's bound). dp_threshold:
    ΔP_t in m (1 cm). zeta: the damping factor of d = 2ζ√k (0.7). force_window, epsilon: the
    ΔF_ext moving average (samples) and its threshold ε (N). delta_t: ΔT of Eqs. 3.17 and 3.20
    in s (None: the tick's dt; see :class:`AxisTuningParams`). k_rot: Nm/rad, the constant
    rotational stiffness (not given for this version: 50, the controller's default, which holds
    a 27 cm tool within 5° under a 16 N drag at its tip). min_motion: m, ‖P‖ per tick below
    which the motion direction is kept from the last tick that moved (1 µm, i.e. 1 mm/s at 1 kHz).
    """

    alpha: float = 20000.0
    beta: float | None = None
    k_min: float = 500.0
    k_max: float = 3000.0
    dp_threshold: float = 0.01
    zeta: float = 0.7
    force_window: int = 50
    epsilon: float = 0.2
    delta_t: float | None = None
    k_rot: float = 50.0
    min_motion: float = 1e-6

    def __post_init__(self) -> None:
        _positive(self, "alpha", "k_min", "k_max", "dp_threshold", "zeta", "k_rot", "min_motion")
        if self.beta is not None:
            _positive(self, "beta")
        if self.delta_t is not None:
            _positive(self, "delta_t")
        if not self.k_min <= self.k_max:
            raise ValueError("k_min must be <= k_max")
        if not (math.isfinite(self.epsilon) and self.epsilon >= 0):
            raise ValueError("epsilon must be >= 0")

    @property
    def beta_value(self) -> float:
        """β in use: the given one, else 10⁻² α."""
        return 1e-2 * self.alpha if self.beta is None else self.beta

    @property
    def d_min(self) -> float:
        """d_min = 2ζ√k_min (N s/m for a unit mass, §3.2.2)."""
        return 2.0 * self.zeta * math.sqrt(self.k_min)


def vector_update(k_st: float, dp: float, df: float, dt: float, p: VectorTuningParams) -> float:
    """One step of Algorithm 1's adaptation, inside I_e and without a fault.

    ΔP = |ΔX · P̂| (3.18) and ΔF = ΔF_ext · P̂ (3.21): if ΔP ≥ ΔP_t, k_st += α ΔP ΔT (3.17);
    else if ΔF ≥ ε, k_st −= β ΔF ΔT (3.20); then k_st is bounded to [k_min, k_max].
    """
    if dp >= p.dp_threshold:
        k_st += p.alpha * dp * dt
    elif df >= p.epsilon:
        k_st -= p.beta_value * df * dt
    return min(max(k_st, p.k_min), p.k_max)


def motion_frame(p_hat: F, out: F | None = None) -> F:
    """U (3, 3) of Eqs. 3.13–3.14: first column the unit motion direction P̂, the other two
    completing a right-handed orthonormal basis (getOrthonormalBasis of Algorithm 1).

    The second column is P̂ × e normalised, e the world axis least aligned with P̂ (so the cross
    product is never short), the third P̂ × second. Σ_k and Σ_d repeat k_min, d_min on the
    second and third axes, so K_c and D_c do not depend on this choice, nor on P̂'s sign.
    """
    u = np.empty((3, 3)) if out is None else out
    x, y, z = float(p_hat[0]), float(p_hat[1]), float(p_hat[2])
    ax, ay, az = abs(x), abs(y), abs(z)
    # e = the least-aligned world axis; b = P̂ × e
    if ax <= ay and ax <= az:  # e = x̂
        bx, by, bz = 0.0, z, -y
    elif ay <= az:  # e = ŷ
        bx, by, bz = -z, 0.0, x
    else:  # e = ẑ
        bx, by, bz = y, -x, 0.0
    nb = math.sqrt(bx * bx + by * by + bz * bz)
    bx, by, bz = bx / nb, by / nb, bz / nb
    u[0, 0], u[1, 0], u[2, 0] = x, y, z
    u[0, 1], u[1, 1], u[2, 1] = bx, by, bz
    u[0, 2], u[1, 2], u[2, 2] = y * bz - z * by, z * bx - x * bz, x * by - y * bx
    return u


def along_direction(p_hat: F, value: float, other: float, out: F) -> F:
    """U diag(value, other, other) Uᵀ = other I + (value − other) P̂ P̂ᵀ into ``out`` (3, 3):
    K_c (3.13, 3.15) with (k_st, k_min), D_c (3.14, 3.16) with (d_st, d_min)."""
    x, y, z = float(p_hat[0]), float(p_hat[1]), float(p_hat[2])
    g = value - other
    gx, gy, gz = g * x, g * y, g * z
    xy, xz, yz = gx * y, gx * z, gy * z
    out[:] = [[other + gx * x, xy, xz], [xy, other + gy * y, yz], [xz, yz, other + gz * z]]
    return out


def _positive(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ValueError(f"{n} must be a finite number > 0, got {v!r}")
