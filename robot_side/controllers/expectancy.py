"""Interaction expectancy I_e = I_task ∧ I_field (thesis §3.2.1, Eq. 3.3).

I_task is a flag from the task (a command, or the task machine's phase). I_field is True when
the tool point is inside one of the *expectancy regions*: the places in the world where the
perception predicts a contact (the debris' cylinder of Fig. 3.4, the materials' polygons of
Table 3.1). The regions are fixed in the world once perceived, so I_field is computed from the
robot's forward kinematics (§3.3.2: the tool is occluded once dunked).

Regions are frozen, validated values (world frame, metres) with a JSON-able dict form
(:meth:`ExpectancyField.to_dict` / :meth:`ExpectancyField.from_dict`) that a command stream or a
session config can carry. Invalid input raises :class:`ValueError` with the reason.

Shapes:

* :class:`BoxRegion`: an oriented box (centre, half sizes, rotation of the box frame in the
  world).
* :class:`PrismRegion`: a vertical prism: a simple polygon in the world's xy plane (any
  winding, convex or not) between two heights. Table 3.1's "convex hull polygon" of each
  material, with the z range of its points.
* :class:`CylinderRegion`: a finite cylinder around a segment (the debris' interaction field,
  radius the hand's finger size).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

F = NDArray[np.float64]

_SANE = 1e3
"""Bound (m) on region coordinates: beyond it a region is refused as absurd."""


def _vec(value: ArrayLike, shape: tuple[int, ...], what: str) -> F:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what}: not numbers ({exc})") from None
    if a.shape != shape:
        raise ValueError(f"{what}: shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: not finite")
    if np.any(np.abs(a) > _SANE):
        raise ValueError(f"{what}: beyond {_SANE} m")
    a.setflags(write=False)
    return a


def _name(name: object) -> str:
    if not isinstance(name, str) or not name or len(name) > 64 or not name.isprintable():
        raise ValueError(f"region name {name!r}: a printable string of 1..64 characters")
    return name


def _segments_cross(a: F, b: F, c: F, d: F) -> bool:
    """Whether the closed segments ab and cd (2D) intersect."""

    def orient(p: F, q: F, r: F) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    def on(p: F, q: F, r: F) -> bool:  # r on segment pq, given collinear
        return bool(min(p[0], q[0]) <= r[0] <= max(p[0], q[0])) and bool(
            min(p[1], q[1]) <= r[1] <= max(p[1], q[1])
        )

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return (
        (o1 == 0 and on(a, b, c))
        or (o2 == 0 and on(a, b, d))
        or (o3 == 0 and on(c, d, a))
        or (o4 == 0 and on(c, d, b))
    )


class _ByValue:
    """Equality by the dict form (the fields hold arrays, which do not compare as bools)."""

    __slots__ = ()

    def to_dict(self) -> dict[str, Any]:
        raise NotImplementedError

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self.to_dict() == other.to_dict()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))


@dataclass(frozen=True, slots=True, eq=False)
class BoxRegion(_ByValue):
    """Oriented box: ``center`` (3,) m world, ``half_size`` (3,) m > 0 along the box axes,
    ``rotation`` (3, 3): the box axes in the world (columns; orthonormal, det +1)."""

    name: str
    center: F
    half_size: F
    rotation: F = field(default_factory=lambda: np.eye(3))
    _fast: Any = field(init=False, repr=False, default=None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _name(self.name))
        object.__setattr__(self, "center", _vec(self.center, (3,), f"{self.name}: center"))
        h = _vec(self.half_size, (3,), f"{self.name}: half_size")
        if np.any(h <= 0):
            raise ValueError(f"{self.name}: half_size must be > 0")
        object.__setattr__(self, "half_size", h)
        r = _vec(self.rotation, (3, 3), f"{self.name}: rotation")
        if np.max(np.abs(r.T @ r - np.eye(3))) > 1e-6 or np.linalg.det(r) < 0:
            raise ValueError(f"{self.name}: rotation is not a rotation matrix")
        object.__setattr__(self, "rotation", r)
        object.__setattr__(self, "_fast", (self.center.tolist(), h.tolist(), r.tolist()))

    def contains(self, p: F) -> bool:
        """Whether the world point ``p`` (3,) is inside (boundary included)."""
        c, h, r = self._fast
        dx, dy, dz = float(p[0]) - c[0], float(p[1]) - c[1], float(p[2]) - c[2]
        for i in range(3):  # local_i = (column i of R) · (p − c)
            if abs(r[0][i] * dx + r[1][i] * dy + r[2][i] * dz) > h[i]:
                return False
        return True

    def contains_many(self, points: F) -> NDArray[np.bool_]:
        """Vectorised :meth:`contains` for points (n, 3)."""
        local = (np.asarray(points, dtype=np.float64) - self.center) @ self.rotation
        return np.all(np.abs(local) <= self.half_size, axis=1)

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "box",
            "name": self.name,
            "center": self.center.tolist(),
            "half_size": self.half_size.tolist(),
            "rotation": self.rotation.tolist(),
        }


@dataclass(frozen=True, slots=True, eq=False)
class PrismRegion(_ByValue):
    """Vertical prism: a simple polygon ``vertices`` (n, 2), n ≥ 3, in the world's xy plane
    (m, either winding, non-self-intersecting, area > 1 cm²), extruded from ``z_min`` to
    ``z_max`` (m, world)."""

    name: str
    vertices: F
    z_min: float
    z_max: float
    _fast: Any = field(init=False, repr=False, default=None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _name(self.name))
        try:
            v = np.array(self.vertices, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{self.name}: vertices are not numbers") from None
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
            raise ValueError(f"{self.name}: vertices must be (n >= 3, 2), got {v.shape}")
        v = _vec(v, v.shape, f"{self.name}: vertices")
        object.__setattr__(self, "vertices", v)
        for attr in ("z_min", "z_max"):
            z = getattr(self, attr)
            if not isinstance(z, int | float) or not math.isfinite(z) or abs(z) > _SANE:
                raise ValueError(f"{self.name}: {attr} must be a finite number")
            object.__setattr__(self, attr, float(z))
        if not self.z_min < self.z_max:
            raise ValueError(f"{self.name}: z_min must be < z_max")
        x, y = v[:, 0], v[:, 1]
        area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
        if area < 1e-4:
            raise ValueError(f"{self.name}: polygon area {area:.2e} m² is degenerate")
        object.__setattr__(self, "_fast", [tuple(q) for q in v.tolist()])
        n = len(v)
        for i in range(n):
            for j in range(i + 1, n):
                if j == i + 1 or (i == 0 and j == n - 1):
                    continue  # adjacent edges share a vertex
                if _segments_cross(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]):
                    raise ValueError(f"{self.name}: polygon edges {i} and {j} intersect")

    def contains_many(self, points: F) -> NDArray[np.bool_]:
        """Vectorised even-odd (crossing-number) test for points (n, 3)."""
        p = np.asarray(points, dtype=np.float64)
        px, py, pz = p[:, 0:1], p[:, 1:2], p[:, 2]
        a = self.vertices
        b = np.roll(a, -1, axis=0)
        ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
        straddle = (ay > py) != (by > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = ax + (py - ay) * (bx - ax) / (by - ay)
        inside = np.count_nonzero(straddle & (px < x_cross), axis=1) % 2 == 1
        return inside & (pz >= self.z_min) & (pz <= self.z_max)

    def contains(self, p: F) -> bool:
        """Whether the world point ``p`` (3,) is inside (the even-odd rule, as
        :meth:`contains_many`)."""
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        if not self.z_min <= z <= self.z_max:
            return False
        inside = False
        verts = self._fast
        ax, ay = verts[-1]
        for bx, by in verts:
            if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / (by - ay):
                inside = not inside
            ax, ay = bx, by
        return inside

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "prism",
            "name": self.name,
            "vertices": self.vertices.tolist(),
            "z_min": self.z_min,
            "z_max": self.z_max,
        }


@dataclass(frozen=True, slots=True, eq=False)
class CylinderRegion(_ByValue):
    """Finite cylinder of ``radius`` (m > 0) around the segment ``p0``–``p1`` (world, m;
    length > 1 mm), flat ends."""

    name: str
    p0: F
    p1: F
    radius: float
    _fast: Any = field(init=False, repr=False, default=None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _name(self.name))
        object.__setattr__(self, "p0", _vec(self.p0, (3,), f"{self.name}: p0"))
        object.__setattr__(self, "p1", _vec(self.p1, (3,), f"{self.name}: p1"))
        r = self.radius
        if not isinstance(r, int | float) or not math.isfinite(r) or not 0 < r <= _SANE:
            raise ValueError(f"{self.name}: radius must be a finite number > 0")
        object.__setattr__(self, "radius", float(r))
        if float(np.linalg.norm(self.p1 - self.p0)) < 1e-3:
            raise ValueError(f"{self.name}: axis shorter than 1 mm")
        axis = self.p1 - self.p0
        object.__setattr__(self, "_fast", (self.p0.tolist(), axis.tolist(), float(axis @ axis)))

    def contains_many(self, points: F) -> NDArray[np.bool_]:
        p = np.asarray(points, dtype=np.float64) - self.p0
        axis = self.p1 - self.p0
        length2 = float(axis @ axis)
        s = p @ axis / length2
        radial = p - np.outer(s, axis)
        r2 = np.einsum("ij,ij->i", radial, radial)
        return (s >= 0.0) & (s <= 1.0) & (r2 <= self.radius**2)

    def contains(self, p: F) -> bool:
        """Whether the world point ``p`` (3,) is inside."""
        (ox, oy, oz), (ax, ay, az), l2 = self._fast
        dx, dy, dz = float(p[0]) - ox, float(p[1]) - oy, float(p[2]) - oz
        s = (dx * ax + dy * ay + dz * az) / l2
        if not 0.0 <= s <= 1.0:
            return False
        rx, ry, rz = dx - s * ax, dy - s * ay, dz - s * az
        return rx * rx + ry * ry + rz * rz <= self.radius**2

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "cylinder",
            "name": self.name,
            "p0": self.p0.tolist(),
            "p1": self.p1.tolist(),
            "radius": self.radius,
        }


Region = BoxRegion | PrismRegion | CylinderRegion

_KEYS = {
    "box": ({"name", "center", "half_size"}, {"rotation"}),
    "prism": ({"name", "vertices", "z_min", "z_max"}, set()),
    "cylinder": ({"name", "p0", "p1", "radius"}, set()),
}


def region_from_dict(d: Mapping[str, Any]) -> Region:
    """A region from its :meth:`to_dict` form; unknown types or keys raise ValueError."""
    if not isinstance(d, Mapping):
        raise ValueError(f"region: expected a mapping, got {type(d).__name__}")
    kind = d.get("type")
    if kind not in _KEYS:
        raise ValueError(f"region type {kind!r}: expected one of {sorted(_KEYS)}")
    required, optional = _KEYS[kind]
    keys = set(d) - {"type"}
    if missing := required - keys:
        raise ValueError(f"{kind} region: missing {sorted(missing)}")
    if extra := keys - required - optional:
        raise ValueError(f"{kind} region: unknown keys {sorted(extra)}")
    args = {k: d[k] for k in keys}
    if kind == "box":
        return BoxRegion(**args)
    if kind == "prism":
        return PrismRegion(**args)
    return CylinderRegion(**args)


@dataclass(frozen=True, slots=True)
class ExpectancyField:
    """The expectancy regions (unique names). I_field(p) = p is inside any of them."""

    regions: tuple[Region, ...] = ()

    def __post_init__(self) -> None:
        regions = tuple(self.regions)
        for r in regions:
            if not isinstance(r, BoxRegion | PrismRegion | CylinderRegion):
                raise ValueError(f"not a region: {r!r}")
        names = [r.name for r in regions]
        if len(set(names)) != len(names):
            raise ValueError(f"region names must be unique: {names}")
        object.__setattr__(self, "regions", regions)

    def __iter__(self) -> Iterator[Region]:
        return iter(self.regions)

    def __len__(self) -> int:
        return len(self.regions)

    def which(self, p: F) -> str | None:
        """Name of the first region containing the world point ``p`` (3,), or None."""
        for r in self.regions:
            if r.contains(p):
                return r.name
        return None

    def contains(self, p: F) -> bool:
        """I_field at the world point ``p``."""
        return self.which(p) is not None

    def to_dict(self) -> dict[str, Any]:
        return {"regions": [r.to_dict() for r in self.regions]}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ExpectancyField:
        if not isinstance(d, Mapping) or set(d) != {"regions"}:
            raise ValueError("expectancy field: expected a mapping with the one key 'regions'")
        regions = d["regions"]
        if not isinstance(regions, Sequence) or isinstance(regions, str):
            raise ValueError("expectancy field: 'regions' must be a list")
        return cls(tuple(region_from_dict(r) for r in regions))


@dataclass(frozen=True, slots=True)
class Expectancy:
    """The interaction expectancy at one instant (Eq. 3.3)."""

    i_task: bool
    i_field: bool
    region: str | None
    """The region the tool point is in (None outside every region)."""

    @property
    def i_e(self) -> bool:
        """I_e = I_task ∧ I_field."""
        return self.i_task and self.i_field


def interaction_expectancy(regions: ExpectancyField, point: F, i_task: bool) -> Expectancy:
    """Eq. 3.3 at the world point ``point`` (the tool point) with the task flag ``i_task``."""
    region = regions.which(point)
    return Expectancy(i_task=bool(i_task), i_field=region is not None, region=region)
