"""Motion planner of the manipulation mode (thesis §4.2.1, "Motion Planner").

At the switch to manipulation (:meth:`HandMotionPlanner.start`) it records the human hand
position h_0 (Σ_S, shoulder frame) and the robot EE pose (p_0, quaternion Q_0; world Σ_W).
Afterwards::

    Δ = s · (h - h_0)                       (Σ_S, m; s = ``scale``, dimensionless)
    Δ ← Δ · min(1, d_max / |Δ|)             (ball bound, d_max = ``max_displacement`` m)
    p_target = p_0 + R_ws Δ                 (world, m; R_ws world <- shoulder rotation)

and the orientation is held at Q_0 (the thesis maps hand translation; orientation mapping is
left to the pose device). At start h = h_0 so p_target = p_0 exactly: nothing jumps. Poses
with a non-finite hand position are rejected (counted) and the last target is repeated.

The target's velocity (:meth:`HandMotionPlanner.twist`, the feed-forward ẋ_d of Eq. 2.19) is
the finite difference of consecutive targets over their stamps, low-passed (first order,
``twist_tau`` s) against the steps of a hand signal sampled at a different rate (80 Hz
mocap polled at 100 Hz repeats samples); a rejected sample holds the target, so its
velocity is zero. Angular velocity is zero (the orientation is held).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hitl.commands import PoseCommand, TwistCommand

FloatArray = NDArray[np.float64]


@dataclass(kw_only=True)
class HandMotionPlanner:
    """Hand displacement (Σ_S) -> robot EE target (world).

    scale: s (default 1.0). max_displacement: d_max, m (default 0.6). R_ws: world <- Σ_S.
    twist_tau: time constant (s, > 0) of the low-pass on the target's velocity.
    """

    scale: float = 1.0
    max_displacement: float = 0.6
    R_ws: FloatArray = field(default_factory=lambda: np.eye(3))
    twist_tau: float = 0.05
    rejected: int = 0
    _v: FloatArray = field(default_factory=lambda: np.zeros(3))
    _t: float | None = None
    _h0: FloatArray | None = None
    _p0: FloatArray | None = None
    _q0: FloatArray | None = None
    _last: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.scale <= 0 or self.max_displacement <= 0 or self.twist_tau <= 0:
            raise ValueError("scale, max_displacement and twist_tau must be > 0")

    @property
    def active(self) -> bool:
        return self._h0 is not None

    def start(self, hand_s: FloatArray, ee_position_w: FloatArray, ee_quat_w: FloatArray) -> None:
        """Record h_0 (m, Σ_S) and the EE pose (m, world; quaternion x, y, z, w)."""
        h = np.asarray(hand_s, float)
        if not np.all(np.isfinite(h)):
            raise ValueError("hand position at start must be finite")
        q = np.asarray(ee_quat_w, float)
        self._h0, self._p0 = h.copy(), np.asarray(ee_position_w, float).copy()
        self._q0 = q / np.linalg.norm(q)
        self._last = self._p0.copy()
        self._v = np.zeros(3)
        self._t = None

    def stop(self) -> None:
        """Leave manipulation: the next :meth:`start` records new references."""
        self._h0 = self._p0 = self._q0 = self._last = None
        self._v = np.zeros(3)
        self._t = None

    def target(self, hand_s: FloatArray, stamp: float = 0.0) -> PoseCommand:
        """PoseCommand for the current hand position (m, Σ_S)."""
        if self._h0 is None or self._p0 is None or self._q0 is None or self._last is None:
            raise RuntimeError("start() the planner at the switch to manipulation first")
        h = np.asarray(hand_s, float)
        if not np.all(np.isfinite(h)):
            self.rejected += 1
            self._v = np.zeros(3)
            return PoseCommand(self._last.copy(), self._q0.copy(), stamp)
        d = self.scale * (h - self._h0)
        n = float(np.linalg.norm(d))
        if n > self.max_displacement:
            d *= self.max_displacement / n
        p = self._p0 + self.R_ws @ d
        if self._t is not None and stamp > self._t:
            dt = stamp - self._t
            raw = (p - self._last) / dt
            self._v = self._v + (dt / (self.twist_tau + dt)) * (raw - self._v)
        self._t = stamp
        self._last = p
        return PoseCommand(p.copy(), self._q0.copy(), stamp)

    def twist(self, stamp: float = 0.0) -> TwistCommand:
        """The target's velocity (world, m/s; angular 0), as of the last :meth:`target`."""
        return TwistCommand(self._v.copy(), np.zeros(3), stamp)
