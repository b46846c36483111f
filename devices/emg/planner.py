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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hitl.commands import PoseCommand

FloatArray = NDArray[np.float64]


@dataclass(kw_only=True)
class HandMotionPlanner:
    """Hand displacement (Σ_S) -> robot EE target (world).

    scale: s (default 1.0). max_displacement: d_max, m (default 0.6). R_ws: world <- Σ_S.
    """

    scale: float = 1.0
    max_displacement: float = 0.6
    R_ws: FloatArray = field(default_factory=lambda: np.eye(3))
    rejected: int = 0
    _h0: FloatArray | None = None
    _p0: FloatArray | None = None
    _q0: FloatArray | None = None
    _last: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.scale <= 0 or self.max_displacement <= 0:
            raise ValueError("scale and max_displacement must be > 0")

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

    def stop(self) -> None:
        """Leave manipulation: the next :meth:`start` records new references."""
        self._h0 = self._p0 = self._q0 = self._last = None

    def target(self, hand_s: FloatArray, stamp: float = 0.0) -> PoseCommand:
        """PoseCommand for the current hand position (m, Σ_S)."""
        if self._h0 is None or self._p0 is None or self._q0 is None or self._last is None:
            raise RuntimeError("start() the planner at the switch to manipulation first")
        h = np.asarray(hand_s, float)
        if not np.all(np.isfinite(h)):
            self.rejected += 1
            return PoseCommand(self._last.copy(), self._q0.copy(), stamp)
        d = self.scale * (h - self._h0)
        n = float(np.linalg.norm(d))
        if n > self.max_displacement:
            d *= self.max_displacement / n
        p = self._p0 + self.R_ws @ d
        self._last = p
        return PoseCommand(p.copy(), self._q0.copy(), stamp)
