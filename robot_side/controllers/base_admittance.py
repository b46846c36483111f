"""Base admittance, thesis Eq. 2.17: M_adm q̈_v + D_adm q̇_v = τ_v^vir + τ_v^ext.

Runs in the base frame (x forward, y left, yaw about z) at about 300 Hz and turns the base's
virtual torques (N, N, N m) into the velocity command (m/s, m/s, rad/s) of the base's velocity
interface. Discretized exactly for a constant input over the step (zero-order hold):
v_{k+1} = a v_k + (1 − a) τ / D, a = exp(−D h / M); so the steady state is v = τ / D and the
time constant M / D, for any step h.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F = NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class AdmittanceParams:
    """M_adm = diag(mass) in kg, kg, kg m²; D_adm = diag(damping) in N s/m, N s/m, N m s/rad.

    Defaults: the thesis' values (§4.2.1): M = diag(32.5, 32.5, 6.5), D = diag(104, 104, 20.8).
    """

    mass: tuple[float, float, float] = (32.5, 32.5, 6.5)
    damping: tuple[float, float, float] = (104.0, 104.0, 20.8)

    def __post_init__(self) -> None:
        if min(self.mass) <= 0 or min(self.damping) <= 0:
            raise ValueError("admittance mass and damping must be > 0")


class BaseAdmittance:
    """The 3-DoF base admittance (2.17), integrated exactly per step."""

    def __init__(self, params: AdmittanceParams | None = None) -> None:
        self.params = params or AdmittanceParams()
        self.m = np.array(self.params.mass)
        self.d = np.array(self.params.damping)
        self.v = np.zeros(3)
        self._h = -1.0
        self._a = np.zeros(3)

    def reset(self, v: F | None = None) -> None:
        self.v = np.zeros(3) if v is None else np.array(v, dtype=np.float64)

    def step(self, tau: F, h: float) -> F:
        """Advance by ``h`` seconds with virtual torque ``tau`` (base frame); returns v (base)."""
        if h != self._h:
            self._h = h
            self._a = np.exp(-self.d * h / self.m)
        self.v = self._a * self.v + (1.0 - self._a) * (np.asarray(tau) / self.d)
        return self.v

    @property
    def time_constant(self) -> F:
        """M_adm / D_adm (s), per axis."""
        return self.m / self.d
