"""The two "Fault Detection" sub-units of the self-tuning unit (thesis §3.3.2, Figs. 3.17–3.18).

* A ceiling on k_st in the "Task" state (Eq. 3.25): k_st,max,m = k_st,exploration,m (1 + p),
  0 ≤ p ≤ 0.5; k_st beyond it means the material changed more than allowed, or a collision.
* The trend of the external force along the motion, F_ext · P̂ (N): the slope m (N/s) of a
  least-squares line through its last 500 samples (0.5 s at 1 kHz); a fault when m < m_fault
  = −15 N/s (the force along the motion dropping fast: something rigid pushes back, e.g. the
  container's wall).

A fault is a :class:`FaultEvent`; the caller stops the motion and returns home compliantly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

F = NDArray[np.float64]


class FaultKind(StrEnum):
    FORCE_SLOPE = "force_slope"
    """The regression slope of F_ext · P̂ fell below m_fault (Fig. 3.17)."""
    STIFFNESS_CEILING = "stiffness_ceiling"
    """k_st exceeded k_st,max of Eq. 3.25 (Fig. 3.18)."""


@dataclass(frozen=True, slots=True)
class FaultEvent:
    """A detected fault: at time ``t`` (s, the caller's clock), ``value`` beyond ``threshold``
    (N/s for a slope, N/m for a stiffness), while the tool was in ``region`` (or None)."""

    t: float
    kind: FaultKind
    value: float
    threshold: float
    region: str | None = None


def stiffness_ceiling(k_exploration: float, p: float) -> float:
    """k_st,max = k_st,exploration (1 + p), Eq. 3.25; p must be within [0, 0.5]."""
    if not (math.isfinite(p) and 0.0 <= p <= 0.5):
        raise ValueError(f"p must be within [0, 0.5] (Eq. 3.25), got {p}")
    if not (math.isfinite(k_exploration) and k_exploration > 0):
        raise ValueError("k_exploration must be a finite stiffness > 0")
    return k_exploration * (1.0 + p)


@dataclass(frozen=True, kw_only=True)
class SlopeParams:
    """window: samples in the regression (500); every: samples between two regressions;
    m_fault: N/s (−15).

    The thesis ran the regression every 500 samples. Here it runs on the last 500 samples every
    50 (default): a contact is then seen within about 50 ms of the slope over the last 0.5 s
    crossing m_fault, where non-overlapping windows would add up to 0.5 s more.
    """

    window: int = 500
    every: int = 50
    m_fault: float = -15.0

    def __post_init__(self) -> None:
        if not (isinstance(self.window, int) and self.window >= 3):
            raise ValueError("window must be an integer >= 3 samples")
        if not (isinstance(self.every, int) and 1 <= self.every):
            raise ValueError("every must be an integer >= 1")
        if not (math.isfinite(self.m_fault) and self.m_fault < 0):
            raise ValueError("m_fault must be a negative slope (N/s)")


class ForceSlopeDetector:
    """Least-squares slope of a force signal (N) against time (s) over a sliding window."""

    def __init__(self, params: SlopeParams | None = None) -> None:
        self.params = params or SlopeParams()
        n = self.params.window
        self._t = np.zeros(n)
        self._f = np.zeros(n)
        self._a = np.ones((n, 2))
        self.reset()

    def reset(self) -> None:
        """Forget the samples (e.g. when the task phase ends)."""
        self._i = 0
        self._n = 0
        self._since = 0
        self.slope = math.nan
        """The last slope computed (N/s); NaN until the window is full."""

    def push(self, t: float, f: float) -> bool:
        """Add the sample f (N) at time t (s). Returns True when a regression run on this
        sample gives a slope below m_fault."""
        p = self.params
        n = p.window
        self._t[self._i] = t
        self._f[self._i] = f
        self._i = (self._i + 1) % n
        self._n = min(self._n + 1, n)
        self._since += 1
        if self._n < n or self._since < p.every:
            return False
        self._since = 0
        self.slope = self._fit()
        return self.slope < p.m_fault

    def _fit(self) -> float:
        """Slope of the least-squares line f = m t + c through the window (numpy lstsq)."""
        a = self._a
        np.subtract(self._t, self._t[self._i - 1], out=a[:, 0])  # times relative to the latest
        sol = np.linalg.lstsq(a, self._f, rcond=None)[0]
        return float(sol[0])
