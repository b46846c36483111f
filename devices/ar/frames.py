"""Frame registration between the headset's world H and the robot's world W, and named targets.

The registration is one rigid transform T_W_H (Pinocchio ``SE3``): the pose of H in W, so a
point maps as p_W = R_W_H p_H + t_W_H and a direction as d_W = R_W_H d_H. Gaze rays and the head
pose come in H and go to the robot in W; hologram poses come from the robot in W and go to the
headset in H (T_H_W = T_W_H⁻¹). It is fixed from a config (:meth:`Registration.from_file`) or set
by the headset's ``register`` message, when the bridge allows it.

H is right-handed with y up (PROTOCOL.md: a Unity app negates z); W is the robot's world, z up.
The default registration, :data:`Y_UP_TO_Z_UP`, puts H's origin on W's with H's up (+y) on W's
+z and H's forward (−z) on W's +x, which is what a headset started at the robot's world origin,
facing along the robot's x, would report.

Named targets (:class:`TargetSet`) are spheres in W: the beakers, the scale, the home marker.
A gaze ray names the nearest target it hits.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from hitl.commands import TARGET_RE

F = NDArray[np.float64]

_R_Y_UP = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Columns: H's x, y, z axes in W (H x → W −y, H y → W z, H z → W −x)."""


class Registration:
    """T_W_H, the pose of the headset's world frame H in the robot's world W (immutable)."""

    __slots__ = ("T_W_H", "T_H_W")

    def __init__(self, T_W_H: pin.SE3) -> None:
        R = np.asarray(T_W_H.rotation)
        if not (
            np.all(np.isfinite(R))
            and np.all(np.isfinite(T_W_H.translation))
            and np.allclose(R @ R.T, np.eye(3), atol=1e-6)
            and np.linalg.det(R) > 0
        ):
            raise ValueError("registration: not a rigid transform (finite rotation, det +1)")
        self.T_W_H = pin.SE3(T_W_H)
        self.T_H_W = self.T_W_H.inverse()

    @classmethod
    def from_pose(cls, position: object, quat_xyzw: object) -> Registration:
        """From H's origin in W (m) and H's orientation in W (unit quaternion x, y, z, w)."""
        p = np.asarray(position, dtype=np.float64).reshape(3)
        q = np.asarray(quat_xyzw, dtype=np.float64).reshape(4)
        n = float(np.linalg.norm(q))
        if not (np.all(np.isfinite(p)) and np.isfinite(n) and abs(n - 1.0) < 1e-3):
            raise ValueError("registration: finite position and a unit quaternion (x, y, z, w)")
        return cls(pin.XYZQUATToSE3(np.concatenate([p, q / n])))

    @classmethod
    def from_file(cls, path: str | Path) -> Registration:
        """JSON ``{"position": [x, y, z], "orientation": [qx, qy, qz, qw]}`` (T_W_H)."""
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"registration file not found: {p}")
        try:
            d = json.loads(p.read_text())
            return cls.from_pose(d["position"], d["orientation"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(
                f"registration file {p}: {exc} (expected position [3] and orientation [4])"
            ) from None

    def to_json(self) -> dict[str, list[float]]:
        xyzq = pin.SE3ToXYZQUAT(self.T_W_H)
        return {"position": xyzq[:3].tolist(), "orientation": xyzq[3:].tolist()}

    # ----------------------------------------------------------- H -> W
    def point_to_world(self, p_h: object) -> F:
        return np.asarray(self.T_W_H.act(np.asarray(p_h, dtype=np.float64)))

    def dir_to_world(self, d_h: object) -> F:
        return np.asarray(self.T_W_H.rotation @ np.asarray(d_h, dtype=np.float64))

    def pose_to_world(self, p_h: object, q_h_xyzw: object) -> tuple[F, F]:
        """A pose in H (position, quaternion x, y, z, w) as a pose in W."""
        T = self.T_W_H * pin.XYZQUATToSE3(np.concatenate([np.asarray(p_h), np.asarray(q_h_xyzw)]))
        xyzq = pin.SE3ToXYZQUAT(T)
        return xyzq[:3].copy(), xyzq[3:].copy()

    # ----------------------------------------------------------- W -> H
    def point_to_headset(self, p_w: object) -> F:
        return np.asarray(self.T_H_W.act(np.asarray(p_w, dtype=np.float64)))

    def dir_to_headset(self, v_w: object) -> F:
        return np.asarray(self.T_H_W.rotation @ np.asarray(v_w, dtype=np.float64))

    def pose_to_headset(self, p_w: object, q_w_xyzw: object) -> tuple[F, F]:
        T = self.T_H_W * pin.XYZQUATToSE3(np.concatenate([np.asarray(p_w), np.asarray(q_w_xyzw)]))
        xyzq = pin.SE3ToXYZQUAT(T)
        return xyzq[:3].copy(), xyzq[3:].copy()


Y_UP_TO_Z_UP = Registration(pin.SE3(_R_Y_UP, np.zeros(3)))
"""The default registration (module docstring)."""


@dataclass(frozen=True, slots=True)
class Target:
    """A named target: a sphere of ``radius`` m at ``position`` (W, m), shown as a marker."""

    name: str
    position: tuple[float, float, float]
    radius: float = 0.05
    label: str = ""

    def __post_init__(self) -> None:
        if not TARGET_RE.match(self.name):
            raise ValueError(f"target name {self.name!r}: use 1-64 of A-Z a-z 0-9 _ . -")
        if len(self.position) != 3:
            raise ValueError(f"target {self.name!r}: position needs 3 coordinates")
        if not all(math.isfinite(c) for c in self.position) or not (
            math.isfinite(self.radius) and 0.0 < self.radius <= 10.0
        ):
            raise ValueError(f"target {self.name!r}: finite position and 0 < radius <= 10 m")


class TargetSet:
    """The named targets a gaze can land on (replaced whole; reading it is thread-safe)."""

    def __init__(self, targets: tuple[Target, ...] = ()) -> None:
        self._targets: dict[str, Target] = {t.name: t for t in targets}

    def replace(self, targets: tuple[Target, ...]) -> None:
        self._targets = {t.name: t for t in targets}

    @property
    def targets(self) -> tuple[Target, ...]:
        return tuple(self._targets.values())

    def __contains__(self, name: object) -> bool:
        return name in self._targets

    def get(self, name: str) -> Target | None:
        return self._targets.get(name)

    def resolve(self, origin_w: F, direction_w: F, max_range: float = 20.0) -> str | None:
        """The nearest target the ray (W; unit direction) hits within ``max_range`` m, or None.

        Ray–sphere: with m = o − c, the hit is at s = −m·d − √((m·d)² − (m·m − r²)), s ≥ 0 (or
        s = 0 when the origin is inside the sphere)."""
        best: tuple[float, str] | None = None
        for t in self._targets.values():
            m = origin_w - np.asarray(t.position)
            b = float(m @ direction_w)
            c = float(m @ m) - t.radius**2
            disc = b * b - c
            if disc < 0.0:
                continue
            s = -b - math.sqrt(disc)
            if c <= 0.0:
                s = 0.0
            elif s < 0.0:
                continue
            if s <= max_range and (best is None or s < best[0]):
                best = (s, t.name)
        return None if best is None else best[1]


def targets_from_file(path: str | Path) -> tuple[Target, ...]:
    """JSON ``[{"name", "position": [x, y, z] (W, m), "radius" (m), "label"}, ...]``."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"targets file not found: {p}")
    try:
        items = json.loads(p.read_text())
        return tuple(
            Target(
                str(d["name"]),
                tuple(float(c) for c in d["position"]),  # type: ignore[arg-type]
                float(d.get("radius", 0.05)),
                str(d.get("label", "")),
            )
            for d in items
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"targets file {p}: {exc} (expected a list of name, position)") from None


class Frames:
    """What the intake and the feedback share: the registration (replaced whole by a
    ``register`` message, so a reader in another thread sees the old or the new one, never a
    mix) and the named targets."""

    def __init__(
        self, registration: Registration = Y_UP_TO_Z_UP, targets: tuple[Target, ...] = ()
    ) -> None:
        self.registration = registration
        self.targets = TargetSet(targets)
