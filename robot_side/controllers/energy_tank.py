"""Energy tank that keeps a time-varying stiffness passive (thesis §3.3.2, Eqs. 3.27–3.29,
after Ferraguti et al. 2013, the thesis' ref. [58]).

The desired stiffness is split K_d(t) = K_const + K′(t) (translational, world, N/m). The
robot renders K_const as a spring and K′ through the tank, whose state x_t stores
T = ½ x_t² (J):

    ẋ_t = (σ / x_t) ΔẊᵀ D_d ΔẊ − ωᵀ ΔẊ                                   (3.27)
    σ = 1 if T ≤ T̄_u else 0                                              (3.28)
    ω = −K′(t) x̃ / x_t if T ≥ T̄_l else 0                                 (3.29)

with x̃ = X_a − X_d (m) and ΔẊ = dx̃/dt. Multiplying (3.27) by x_t gives the tank's power,
Ṫ = σ ΔẊᵀ D_d ΔẊ + x̃ᵀ K′ ẋ̃: it harvests what the damper dissipates and pays for the work the
varying spring does on the robot. This class integrates T directly (x_t = √(2T) is derived), so
there is no division by x_t. Over a tick the spring term is the exact change of ½ x̃ᵀ K′ x̃ at
constant K′ (the midpoint rule on x̃), so along any motion with constant K′

    S = T − ½ x̃ᵀ K′ x̃

never decreases (it grows by the harvest). A *change* of K′ changes S by −½ x̃ᵀ ΔK′ x̃. The
tank therefore authorises a new K′ only while S stays ≥ T̄_l (:meth:`EnergyTank.gate`): an
increase it cannot pay for is withheld (scaled back to what it can pay), decreases are always
allowed. Then T ≥ T̄_l + ½ x̃ᵀ K′ x̃ ≥ T̄_l at every tick, and (3.29)'s removal of K′ when T
falls below T̄_l is a last resort for an account that does not match (e.g. the caller renders
another stiffness than the one authorised); even then T is never made negative (an
extraction larger than T is cut and counted in :attr:`EnergyTank.overdrawn`).

Defaults: T̄_l = 0.5 J and K_const = 500 N/m (thesis). T̄_u = 2 J: large enough to hold, with
room to spare, the varying spring's energy at the stiffness and lag of the thesis' tasks
(½ (1750 − 500) N/m (3 cm)² = 0.56 J), small enough that the tank can never release more than
T̄_u − T̄_l = 1.5 J into the robot (a 2 kg tool moving at 1.2 m/s). The tank starts full
(T(0) = T̄_u).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class TankParams:
    """t_lower T̄_l (J, 0.5), t_upper T̄_u (J, 2.0), t_initial T(0) (J; None: T̄_u), k_const
    the isotropic K_const (N/m, 500)."""

    t_lower: float = 0.5
    t_upper: float = 2.0
    t_initial: float | None = None
    k_const: float = 500.0

    def __post_init__(self) -> None:
        for n in ("t_lower", "t_upper", "k_const"):
            v = getattr(self, n)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{n} must be a finite number > 0")
        if not self.t_lower < self.t_upper:
            raise ValueError("t_lower must be < t_upper")
        t0 = self.initial
        if not (math.isfinite(t0) and self.t_lower <= t0 <= self.t_upper):
            raise ValueError("t_initial must be within [t_lower, t_upper]")

    @property
    def initial(self) -> float:
        return self.t_upper if self.t_initial is None else float(self.t_initial)


class EnergyTank:
    """The tank's state and the gate on K′ (translational, 3×3, world).

    Per tick: :meth:`account` the interval just elapsed (with the K′ and D that acted during
    it), then :meth:`gate` the next K′. Exposed for publication: :attr:`energy` T (J),
    :attr:`x_t`, :attr:`sigma`, :attr:`extracting` (ω ≠ 0 possible: T ≥ T̄_l), the cumulative
    :attr:`harvested` and :attr:`paid` (J, net work of K′ on the robot), :attr:`withheld`
    (ticks whose proposal was cut), :attr:`overdrawn`.
    """

    def __init__(self, params: TankParams | None = None) -> None:
        self.params = params or TankParams()
        self.k_prime = np.zeros((3, 3))
        """K′ authorised now (N/m), PSD."""
        self._tmp = np.zeros(3)
        self._mid = np.zeros(3)
        self._dk = np.zeros((3, 3))
        self._p_along = np.zeros(3)
        self._k_along = 0.0
        self.reset()

    def reset(self) -> None:
        """Back to T(0), K′ = 0, counters 0."""
        p = self.params
        self.energy = p.initial
        self.release()
        self.sigma = 1.0
        self.harvested = 0.0
        self.paid = 0.0
        self.withheld = 0
        self.overdrawn = 0
        self.last_withheld = False

    def release(self) -> None:
        """K′ = 0 (always affordable: the varying spring is let go)."""
        self.k_prime[:] = 0.0
        self._k_along = 0.0

    @property
    def x_t(self) -> float:
        """The tank state x_t = √(2T)."""
        return math.sqrt(2.0 * self.energy)

    @property
    def extracting(self) -> bool:
        """Whether ω may be non-zero (T ≥ T̄_l, Eq. 3.29)."""
        return self.energy >= self.params.t_lower

    @property
    def budget(self) -> float:
        """J the varying spring may hold: T − T̄_l (≥ 0)."""
        return max(0.0, self.energy - self.params.t_lower)

    def spring_energy(self, x_tilde: F, k_prime: F | None = None) -> float:
        """½ x̃ᵀ K′ x̃ (J) for x̃ (3,) m and K′ (default: the authorised one)."""
        k = self.k_prime if k_prime is None else k_prime
        np.dot(k, x_tilde, out=self._tmp)
        return 0.5 * float(np.dot(x_tilde, self._tmp))

    def account(
        self,
        x_tilde: F,
        x_tilde_prev: F,
        damping: F,
        dt: float,
        k_prime: F | None = None,
        v_damped: F | None = None,
    ) -> None:
        """Integrate (3.27) over one tick of ``dt`` s, during which the robot went from
        x̃_prev to x̃ (m, X_a − X_d, world) under K′ (``k_prime``, default the authorised one)
        and the damping ``damping`` (3, 3) N s/m.

        Harvest: σ ΔẊᵀ D ΔẊ dt with ΔẊ = (x̃ − x̃_prev)/dt, or ``v_damped`` (the velocity the
        controller's damping acts on) when given; σ of (3.28), the harvest cut at T̄_u.
        Payment: −½(x̃ + x̃_prev)ᵀ K′ (x̃ − x̃_prev), only while T ≥ T̄_l (3.29).
        """
        p = self.params
        if not dt > 0:
            return
        a0, a1, a2 = float(x_tilde[0]), float(x_tilde[1]), float(x_tilde[2])
        b0, b1, b2 = float(x_tilde_prev[0]), float(x_tilde_prev[1]), float(x_tilde_prev[2])
        d0, d1, d2 = a0 - b0, a1 - b1, a2 - b2  # x̃ change over the tick
        if v_damped is None:
            inv = 1.0 / dt
            v = (d0 * inv, d1 * inv, d2 * inv)
        else:
            v = (float(v_damped[0]), float(v_damped[1]), float(v_damped[2]))
        harvest = _quadratic(v, damping.tolist(), v) * dt
        self.sigma = 1.0 if self.energy <= p.t_upper else 0.0
        if self.sigma and harvest > 0:
            harvest = min(harvest, max(0.0, p.t_upper - self.energy))
            self.energy += harvest
            self.harvested += harvest
        if not self.extracting:
            return  # ω = 0: the tank neither pays nor stores for K′
        k = self.k_prime if k_prime is None else k_prime
        mid = (0.5 * (a0 + b0), 0.5 * (a1 + b1), 0.5 * (a2 + b2))
        # > 0: the robot works on K′ (stored); < 0: K′ works on the robot (paid)
        flow = _quadratic(mid, k.tolist(), (d0, d1, d2))
        if self.energy + flow < 0.0:
            self.overdrawn += 1
            flow = -self.energy
        self.energy += flow
        self.paid -= flow

    def gate(self, k_prime_proposed: F, x_tilde: F, out: F | None = None) -> F:
        """Authorise K′ for the next tick from a proposal (3, 3), at the displacement x̃ (3,).

        The proposal's negative part is dropped (K′ is PSD: K_d ≥ K_const). If T < T̄_l,
        K′ = 0 (3.29). Else the largest s ∈ [0, 1] with T − E′(K′_old + s (K′_prop − K′_old))
        ≥ T̄_l is taken (E′ = ½ x̃ᵀ K′ x̃ is linear in s), so an unaffordable change is scaled
        back and a change that lowers E′ passes whole. Returns the authorised K′ (also kept in
        :attr:`k_prime`); :attr:`last_withheld` says whether it was cut.
        """
        out = np.empty((3, 3)) if out is None else out
        prop = psd_part(k_prime_proposed, self._dk)
        self.last_withheld = False
        self._k_along = math.nan  # K′ no longer known to be rank one
        if not self.extracting:
            self.k_prime[:] = 0.0
            self.last_withheld = bool(np.any(prop != 0.0))
            self.withheld += int(self.last_withheld)
            np.copyto(out, self.k_prime)
            return out
        room = self.energy - self.params.t_lower
        e_old = self.spring_energy(x_tilde)
        e_new = self.spring_energy(x_tilde, prop)
        if e_new <= room or e_new <= e_old:
            self.k_prime[:] = prop
        else:
            s = max(0.0, min(1.0, (room - e_old) / (e_new - e_old)))
            self.k_prime += s * (prop - self.k_prime)
            self.last_withheld = True
            self.withheld += 1
        np.copyto(out, self.k_prime)
        return out

    def gate_along(self, p_hat: F, k_prime_proposed: float, x_tilde: F) -> float:
        """:meth:`gate` for a rank-one K′ = k′ P̂ P̂ᵀ (the motion-vector law, P̂ unit (3,)):
        returns the authorised k′ = min(k′_prop, 2 (T − T̄_l) / (x̃·P̂)²), or 0 if T < T̄_l,
        and keeps K′ = k′ P̂ P̂ᵀ. Withholding happens only when the proposal is cut."""
        k = max(0.0, float(k_prime_proposed))
        if not self.extracting:
            k_ok = 0.0
        else:
            proj = (
                float(x_tilde[0]) * float(p_hat[0])
                + float(x_tilde[1]) * float(p_hat[1])
                + float(x_tilde[2]) * float(p_hat[2])
            )
            e_unit = 0.5 * proj * proj
            room = self.energy - self.params.t_lower
            k_ok = k if e_unit * k <= room else max(0.0, room / e_unit)
        self.last_withheld = k_ok < k
        self.withheld += int(self.last_withheld)
        if k_ok != self._k_along or not np.array_equal(p_hat, self._p_along):
            np.outer(p_hat, p_hat, out=self.k_prime)
            self.k_prime *= k_ok
            self._k_along = k_ok
            self._p_along[:] = p_hat
        return k_ok


def _quadratic(a: tuple[float, ...], m: list[list[float]], b: tuple[float, ...]) -> float:
    """aᵀ M b for 3-vectors and a 3×3 nested list (plain floats: no array allocation)."""
    r0, r1, r2 = m
    return (
        a[0] * (r0[0] * b[0] + r0[1] * b[1] + r0[2] * b[2])
        + a[1] * (r1[0] * b[0] + r1[1] * b[1] + r1[2] * b[2])
        + a[2] * (r2[0] * b[0] + r2[1] * b[1] + r2[2] * b[2])
    )


def psd_part(a: F, out: F | None = None) -> F:
    """The nearest PSD matrix to the symmetric part of ``a`` (eigenvalues clipped at 0).
    A diagonal matrix is handled without an eigendecomposition."""
    out = np.empty_like(a) if out is None else out
    if not np.any(a - np.diag(np.diagonal(a))):
        np.copyto(out, a)
        d = np.einsum("ii->i", out)
        np.maximum(d, 0.0, out=d)
        return out
    w, u = np.linalg.eigh(0.5 * (a + a.T))
    np.matmul(u * np.maximum(w, 0.0), u.T, out=out)
    return out
