"""Stiffness handling: bounds and clipping, first-order target filtering, damping design.

All matrices are 6x6 in the world frame at the EE, ordered (x, y, z, rx, ry, rz).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F = NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class StiffnessBounds:
    """Eigenvalue bounds of the stiffness blocks (libfranka's Cartesian impedance range).

    translational: (min, max) N/m; rotational: (min, max) Nm/rad.
    """

    translational: tuple[float, float] = (10.0, 3000.0)
    rotational: tuple[float, float] = (1.0, 300.0)

    def __post_init__(self) -> None:
        for lo, hi in (self.translational, self.rotational):
            if not (0.0 < lo <= hi and np.isfinite(hi)):
                raise ValueError(f"invalid stiffness bounds ({lo}, {hi})")


def _clip_block(block: F, lo: float, hi: float) -> tuple[F, bool]:
    w, u = np.linalg.eigh(0.5 * (block + block.T))
    wc = np.clip(w, lo, hi)
    changed = bool(np.any(np.abs(wc - w) > 1e-12 * max(1.0, float(np.max(np.abs(w))))))
    return (u * wc) @ u.T, changed


def clip_stiffness(k: F, bounds: StiffnessBounds) -> tuple[F, bool]:
    """Clip the eigenvalues of the translational and rotational blocks into ``bounds``.

    The coupling blocks are kept, scaled down by halves if needed until the whole matrix is
    positive definite again. Returns (clipped K, whether anything was changed).
    """
    out = np.array(k, dtype=np.float64, copy=True)
    kt, ct = _clip_block(out[:3, :3], *bounds.translational)
    kr, cr = _clip_block(out[3:, 3:], *bounds.rotational)
    out[:3, :3], out[3:, 3:] = kt, kr
    coupling = 0.5 * (out[:3, 3:] + out[3:, :3].T)
    changed = ct or cr
    scale = 1.0
    for _ in range(60):
        out[:3, 3:] = scale * coupling
        out[3:, :3] = scale * coupling.T
        if np.linalg.eigvalsh(out)[0] > 0.0:
            break
        scale *= 0.5
        changed = True
    else:
        out[:3, 3:] = 0.0
        out[3:, :3] = 0.0
    return out, changed


def sqrtm_spd(a: F) -> F:
    """Principal square root of a symmetric positive semi-definite matrix."""
    w, u = np.linalg.eigh(a)
    return (u * np.sqrt(np.clip(w, 0.0, None))) @ u.T


def damping_factorization(lam_sqrt: F, k_sqrt: F, zeta: float) -> F:
    """Damping by factorization, thesis Eq. 3.8 with D_diag = zeta I:

    D = Λ* ζ K* + K* ζ Λ*, with Λ*Λ* = Λ and K*K* = K.
    For scalars this is the critical-damping rule d = 2 ζ sqrt(λ k).
    """
    return zeta * (lam_sqrt @ k_sqrt + k_sqrt @ lam_sqrt)


class FilteredStiffness:
    """A stiffness target and its first-order filtered current value (time constant ``tau``).

    ``update(dt)`` moves the current value toward the target: K += (dt/tau)(K_t − K). A convex
    combination of SPD matrices stays SPD. The principal square root of the current value is
    computed on demand (by the damping design) and cached.
    """

    def __init__(self, k0: F, tau: float = 0.05) -> None:
        if not tau > 0:
            raise ValueError("tau must be > 0")
        self.tau = tau
        self.target = np.array(k0, dtype=np.float64)
        self.current = self.target.copy()
        self._sqrt = sqrtm_spd(self.current)
        self._sqrt_dirty = False
        self._settled = True

    @property
    def sqrt(self) -> F:
        """K^{1/2} of the current value (computed on demand, cached)."""
        if self._sqrt_dirty:
            self._sqrt = sqrtm_spd(self.current)
            self._sqrt_dirty = False
        return self._sqrt

    def set_target(self, k: F) -> None:
        self.target = np.array(k, dtype=np.float64)
        self._settled = False

    def reset(self, k: F) -> None:
        self.target = np.array(k, dtype=np.float64)
        self.current = self.target.copy()
        self._sqrt_dirty = True
        self._settled = True

    def update(self, dt: float) -> None:
        if self._settled:
            return
        a = min(1.0, dt / self.tau)
        diff = self.target - self.current
        self.current += a * diff
        if np.max(np.abs(diff)) < 1e-6:
            self.current[:] = self.target
            self._settled = True
        self._sqrt_dirty = True
