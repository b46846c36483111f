"""Motion profiles shared by the scripted operators (devices, scenarios, recorded sessions)."""

from __future__ import annotations


def min_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk profile on s in [0, 1] (clamped): position 10 s³ − 15 s⁴ + 6 s⁵ and its
    derivative 30 s² (1 − s)² (per unit duration: divide by the duration for a velocity)."""
    s = min(1.0, max(0.0, s))
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s)), 30.0 * s * s * (1.0 - s) * (1.0 - s)
