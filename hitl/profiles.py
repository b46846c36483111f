"""Motion profiles shared by the scripted operators (devices, scenarios, recorded sessions)."""

from __future__ import annotations

import math


def min_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk profile on s in [0, 1] (clamped): position 10 s³ − 15 s⁴ + 6 s⁵ and its
    derivative 30 s² (1 − s)² (per unit duration: divide by the duration for a velocity)."""
    s = min(1.0, max(0.0, s))
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s)), 30.0 * s * s * (1.0 - s) * (1.0 - s)


def lead_limited(planned: float, measured: float, lead: float) -> float:
    """A pull along the negative axis that never leads the measured position by more than
    ``lead`` (m): the plan's lead a = measured − planned (when positive) is compressed smoothly
    to lead · tanh(a / lead) (≈ a while a ≪ lead, never more than lead). An impedance turns the
    lead into force, so this caps the pull at K · lead, as a person who watches what they pull
    does not yank it."""
    ahead = measured - planned
    if ahead <= 0.0 or lead <= 0.0:
        return planned
    return measured - lead * math.tanh(ahead / lead)


class StallWatch:
    """Whether a motion has stopped: once :meth:`arm` has been called (the motion started),
    :meth:`update` returns True from the first time the watched speed has stayed below
    ``threshold`` for ``hold`` s (and stays True)."""

    def __init__(self, threshold: float, hold: float) -> None:
        self.threshold = threshold
        self.hold = hold
        self.armed = False
        self.stopped_at: float | None = None
        self._slow_since: float | None = None

    def arm(self) -> None:
        self.armed = True

    def update(self, t: float, speed: float) -> bool:
        if self.stopped_at is not None:
            return True
        if not self.armed:
            return False
        if abs(speed) < self.threshold:
            self._slow_since = t if self._slow_since is None else self._slow_since
            if t - self._slow_since >= self.hold:
                self.stopped_at = t
                return True
        else:
            self._slow_since = None
        return False
