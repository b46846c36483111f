"""Mode switch from arm gestures (thesis §4.2.1, Control architecture).

Mode-switch area: a vertical **cylinder** whose axis passes through the pelvis centre (mid hip
joint centres; it moves with the operator), radius ``radius`` = 0.30 m, spanning from the floor
to ``top_above_pelvis`` = 0.15 m above the pelvis centre. With the arms at the sides the hands
(wrist/3rd metacarpal) sit 0.15–0.25 m from the axis and 0.05–0.2 m below the pelvis: inside.
Raising an arm forward or sideways (towards a manipulation pose) takes the hand out of it,
radially or through the top.

Hysteresis (no chatter on the boundary): a hand *leaves* the area only when it is beyond the
outer boundary (radius + margin or top + margin, ``margin`` = 0.03 m) and *re-enters* only
when it is inside the inner one (radius − margin and top − margin); in between it keeps its
previous state. A state change must also persist for ``dwell`` = 0.1 s (8 frames at 80 Hz).

Sequence (events only on changes):
- LOCOMOTION, right hand leaves → MANIPULATION.
- MANIPULATION: lowering the right hand alone changes nothing. Raising the left hand too (both
  outside) arms the return; then both hands back inside, the two re-entries within
  ``both_down_window`` = 1.0 s of each other → LOCOMOTION. If one arm stays up longer than
  that, the return is disarmed (still MANIPULATION; raise both again to retry).
- The first valid frame emits the initial mode (LOCOMOTION when the right hand is inside),
  the change from the robot's IDLE.

Also computed each frame: the right hand's position in the right-shoulder frame Σ_S (origin at
the right shoulder joint centre, axes of the operator's heading: x forward, y left, z up), m —
the input of the manipulation-mode motion planner.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from devices.mocap.trial import FloatArray
from hitl.commands import Mode, ModeCommand


@dataclass(frozen=True, kw_only=True)
class ModeSwitchConfig:
    """radius, top_above_pelvis, margin: m (> 0; margin < radius). dwell, both_down_window: s."""

    radius: float = 0.30
    top_above_pelvis: float = 0.15
    margin: float = 0.03
    dwell: float = 0.1
    both_down_window: float = 1.0

    def __post_init__(self) -> None:
        if not 0 < self.margin < self.radius:
            raise ValueError("need 0 < margin < radius (m)")
        if self.dwell < 0 or self.both_down_window <= 0:
            raise ValueError("dwell >= 0 s and both_down_window > 0 s")


class _Hand:
    """Hysteresis + dwell state of one hand (True = outside the area)."""

    def __init__(self) -> None:
        self.outside = False
        self._pending: tuple[bool, float] | None = None
        self.changed_at = -math.inf

    def update(self, t: float, r: float, dz: float, cfg: ModeSwitchConfig) -> bool:
        out_far = r > cfg.radius + cfg.margin or dz > cfg.top_above_pelvis + cfg.margin
        in_near = r < cfg.radius - cfg.margin and dz < cfg.top_above_pelvis - cfg.margin
        raw = True if out_far else False if in_near else self.outside
        if raw == self.outside:
            self._pending = None
        elif self._pending is None or self._pending[0] != raw:
            self._pending = (raw, t)
        if self._pending is not None and t - self._pending[1] >= cfg.dwell:
            self.outside = raw
            self.changed_at = self._pending[1]
            self._pending = None
        return self.outside


def _hand(frame: Mapping[str, FloatArray], side: str) -> FloatArray | None:
    for k in (f"{side}_hand", f"{side}_wrist"):
        if k in frame and np.all(np.isfinite(frame[k])):
            return frame[k]
    return None


class ModeSwitchDetector:
    """Arm-gesture mode switch (module doc). ``update`` returns ModeCommand events (0 or 1)."""

    def __init__(self, config: ModeSwitchConfig | None = None) -> None:
        self.config = config or ModeSwitchConfig()
        self.mode: Mode | None = None
        self.right = _Hand()
        self.left = _Hand()
        self._armed = False
        self.hand_in_shoulder: FloatArray | None = None
        """Right hand relative to the right shoulder, Σ_S (x fwd, y left, z up), m."""

    def update(
        self, t: float, frame: Mapping[str, FloatArray], heading: float | None = None
    ) -> list[ModeCommand]:
        """Process one frame at time t (s); ``heading`` (rad) orients Σ_S (default: pelvis)."""
        cfg = self.config
        rh, lh = _hand(frame, "r"), _hand(frame, "l")
        pelvis = frame.get("pelvis")
        if rh is None or lh is None or pelvis is None or not np.all(np.isfinite(pelvis)):
            return []
        if heading is None and "l_hip" in frame and "r_hip" in frame:
            left = frame["l_hip"][:2] - frame["r_hip"][:2]
            heading = math.atan2(-left[0], left[1])
        if "r_shoulder" in frame and heading is not None:
            d = rh - frame["r_shoulder"]
            c, s = math.cos(heading), math.sin(heading)
            self.hand_in_shoulder = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
        r_out = self.right.update(
            t, math.hypot(*(rh[:2] - pelvis[:2])), float(rh[2] - pelvis[2]), cfg
        )
        l_out = self.left.update(
            t, math.hypot(*(lh[:2] - pelvis[:2])), float(lh[2] - pelvis[2]), cfg
        )
        events: list[ModeCommand] = []
        if self.mode is None:
            self.mode = Mode.MANIPULATION if r_out else Mode.LOCOMOTION
            return [ModeCommand(self.mode, "initial pose", t)]
        if self.mode == Mode.LOCOMOTION:
            if r_out:
                self.mode = Mode.MANIPULATION
                self._armed = l_out
                events.append(ModeCommand(self.mode, "right hand left the mode-switch area", t))
        elif self.mode == Mode.MANIPULATION:
            if r_out and l_out:
                self._armed = True
            elif self._armed and not r_out and not l_out:
                gap = abs(self.right.changed_at - self.left.changed_at)
                if gap <= cfg.both_down_window:
                    self.mode = Mode.LOCOMOTION
                    self._armed = False
                    events.append(ModeCommand(self.mode, "both arms lowered", t))
                else:
                    self._armed = False
            elif self._armed:
                down = self.right if not r_out else self.left
                if t - down.changed_at > cfg.both_down_window:
                    self._armed = False
        return events
