"""Support polygon, dead-zone and the CoP displacement ΔC_P (thesis §4.2.1, Locomotion mode).

All 2-D, metres, ground frame (x, y of the Z-up frame). Pure NumPy, small point sets (≤ 16
points): a monotone-chain hull is cheaper here than ``scipy.spatial.ConvexHull`` (qhull set-up
dominates for 8 points) and gives the same polygon (tested against it).

- **Foot footprint**: the heel→toe segment of a foot, extended ``toe_extension`` beyond the toe
  point (a PluginGait toe marker sits on the 2nd metatarsal head, ~4 cm short of the tip) and
  ``heel_extension`` behind the heel, and widened ± ``half_width`` perpendicular to it: 4
  corners.
- **Contact criterion** (:class:`ContactDetector`): a foot is in contact when its lowest point
  (heel or toe) is within ``height_threshold`` (3 cm) of that point's lowest height seen so far
  (a causal running minimum: marker heights above the floor differ per marker) and that point's
  horizontal speed is below ``speed_threshold`` (0.5 m/s).
- **Support polygon**: convex hull of the footprints of the feet in contact.
- **Dead-zone**: the support polygon scaled about its area centroid so that its area is a given
  fraction of the polygon's (thesis §4.2.1: 50 % by default), i.e. linearly by √fraction
  (:func:`scale_polygon` with :attr:`~devices.mocap.cop.CopConfig.dead_zone_factor`, which
  also takes a plain linear scale).
- **ΔC_P**: 0 when the CoP is inside the dead-zone; otherwise p − q, q the closest point of the
  dead-zone's boundary to p. (p − Π(p), Π the projection on a convex set, is 1-Lipschitz in p:
  ΔC_P is continuous as the CoP crosses the edge.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from devices.mocap.trial import FloatArray


def convex_hull(points: FloatArray) -> FloatArray:
    """Convex hull (M, 2), counter-clockwise, no repeated end point (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.asarray(points, dtype=float)[:, :2].tolist())))
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2:
                (ax, ay), (bx, by) = out[-2], out[-1]
                if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) > 1e-15:
                    break
                out.pop()
            out.append(p)
        return out

    lower = half(pts)
    upper = half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def _next(poly: FloatArray) -> FloatArray:
    return np.concatenate((poly[1:], poly[:1]))


def polygon_area_centroid(poly: FloatArray) -> tuple[float, FloatArray]:
    """Area (m²) and area centroid (2,) of a CCW polygon (degenerate: 0 and the point mean)."""
    if len(poly) < 3:
        return 0.0, poly.mean(axis=0)
    x, y = poly[:, 0], poly[:, 1]
    nxt = _next(poly)
    xn, yn = nxt[:, 0], nxt[:, 1]
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    if abs(area) < 1e-12:
        return 0.0, poly.mean(axis=0)
    cx = ((x + xn) * cross).sum() / (6 * area)
    cy = ((y + yn) * cross).sum() / (6 * area)
    return float(abs(area)), np.array([cx, cy])


def scale_polygon(
    poly: FloatArray, factor: float, centroid: FloatArray | None = None
) -> FloatArray:
    """The polygon scaled linearly by ``factor`` about its area centroid (or ``centroid``)."""
    c = polygon_area_centroid(poly)[1] if centroid is None else centroid
    return c + factor * (poly - c)


def closest_point_on_boundary(poly: FloatArray, p: FloatArray) -> FloatArray:
    """Closest point (2,) to p on the boundary of polygon ``poly`` (M, 2) (M ≥ 1)."""
    pts = poly.tolist()
    if len(pts) == 1:
        return np.array(pts[0])
    px, py = float(p[0]), float(p[1])
    best, bq = math.inf, (0.0, 0.0)
    for i, (ax, ay) in enumerate(pts):
        bx, by = pts[(i + 1) % len(pts)]
        ex, ey = bx - ax, by - ay
        den = ex * ex + ey * ey
        u = 0.0 if den <= 0 else min(1.0, max(0.0, ((px - ax) * ex + (py - ay) * ey) / den))
        qx, qy = ax + u * ex, ay + u * ey
        d = (qx - px) ** 2 + (qy - py) ** 2
        if d < best:
            best, bq = d, (qx, qy)
    return np.array(bq)


def inside_convex(poly: FloatArray, p: FloatArray) -> bool:
    """Whether p lies inside (or on) the CCW convex polygon ``poly``."""
    pts = poly.tolist()
    if len(pts) < 3:
        return False
    px, py = float(p[0]), float(p[1])
    for i, (ax, ay) in enumerate(pts):
        bx, by = pts[(i + 1) % len(pts)]
        if (bx - ax) * (py - ay) - (by - ay) * (px - ax) < -1e-12:
            return False
    return True


def cop_displacement(dead_zone: FloatArray, p: FloatArray) -> FloatArray:
    """ΔC_P (2,) m: 0 inside the dead-zone, else p − (closest boundary point)."""
    if inside_convex(dead_zone, p):
        return np.zeros(2)
    return np.asarray(p, dtype=float)[:2] - closest_point_on_boundary(dead_zone, p)


def foot_footprint(
    heel: FloatArray,
    toe: FloatArray,
    half_width: float = 0.045,
    toe_extension: float = 0.04,
    heel_extension: float = 0.0,
) -> FloatArray:
    """Four footprint corners (4, 2) m from a foot's heel and toe points (x, y used)."""
    h = np.asarray(heel[:2], dtype=float)
    t = np.asarray(toe[:2], dtype=float)
    axis = t - h
    n = np.hypot(axis[0], axis[1])
    axis = axis / n if n > 1e-9 else np.array([1.0, 0.0])
    side = np.array([-axis[1], axis[0]]) * half_width
    back = h - heel_extension * axis
    front = t + toe_extension * axis
    return np.array([back - side, front - side, front + side, back + side])


@dataclass(slots=True)
class ContactDetector:
    """Causal foot-contact criterion (module doc). Thresholds in m and m/s."""

    height_threshold: float = 0.03
    speed_threshold: float = 0.5
    floor_relax: float = 0.02
    """m/s: the floor estimate (a running minimum) rises at most this fast, so one glitch
    below the floor (a marker dip) does not make every later stance look airborne."""
    _min_z: dict[str, float] = field(default_factory=dict)
    _last: dict[str, tuple[float, float, float]] = field(default_factory=dict)

    def in_contact(self, t: float, name: str, points: list[FloatArray]) -> bool:
        """Update with the foot's points (each (3,)) at time t (s); True when in contact."""
        best = False
        for i, q in enumerate(points):
            x, y, z = float(q[0]), float(q[1]), float(q[2])
            key = f"{name}{i}"
            last = self._last.get(key)
            prev = self._min_z.get(key, z)
            if last is not None and t > last[0]:
                prev += self.floor_relax * (t - last[0])
            z0 = min(prev, z)
            self._min_z[key] = z0
            speed = 0.0
            if last is not None and t > last[0]:
                speed = math.hypot(x - last[1], y - last[2]) / (t - last[0])
            if z - z0 < self.height_threshold and speed < self.speed_threshold:
                best = True
            self._last[key] = (t, x, y)
        return best
