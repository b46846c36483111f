"""Whole-body centre of mass: a de Leva (1996) segment model, and a SESC estimator.

Keypoints (canonical names, see :mod:`devices.mocap.keypoints`) are joint centres and segment
end points in the Z-up ground frame, metres. Segment i, from proximal point P_i to distal D_i,
has mass fraction m_i and CoM at P_i + f_i (D_i − P_i) (de Leva 1996, Table 4, adjusted
Zatsiorsky–Seluyanov values; the numbers are in ``DE_LEVA``). The whole-body CoM is
c = Σ m_i c_i / Σ m_i.

Segments used (first endpoint → second endpoint, de Leva's definitions):
thigh hip→knee, shank knee→ankle, foot heel→toe, upper arm shoulder→elbow, forearm elbow→wrist,
hand wrist→hand point (3rd metacarpal), trunk mid-shoulder→mid-hip ("trunk3"),
head vertex→C7 ("head2").

**Lower body only** (PluginGait lower-body markers: no shoulders): the head, arms and trunk
(HAT, 60.3 % of the mass for males) are lumped at a point above the pelvis centre (mid hip
joint centres): c_HAT = pelvis + h_HAT · u, h_HAT = 0.1855 × stature. h_HAT is the height of
the HAT CoM above the hip joints of de Leva's reference male standing upright with arms at his
sides (segment lengths and CoM fractions of Table 4 stacked from the malleolus up: HAT CoM at
1.249 m, hip joint centres at 0.926 m, stature 1.741 m). u is the world vertical by default
(``hat_axis="vertical"``), or the pelvis' vertical axis rotated by the pelvis' rotation since the
first frame (``hat_axis="pelvis"``, when the ASIS and sacrum/PSIS markers exist), so that a trunk
that moves with the pelvis carries the HAT with it.

**No head marker** but shoulders: the head CoM is placed 0.115 × stature above the mid-shoulder
point along the trunk axis (the same reference posture: head CoM 1.620 m, shoulders 1.42 m).

Stature, when not given, is estimated from the first frame's thigh and shank lengths
(de Leva: thigh 0.2425 H, shank 0.2493 H).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from devices.mocap.trial import FloatArray

# (mass fraction, CoM fraction from the first endpoint), de Leva 1996 Table 4.
DE_LEVA: dict[str, dict[str, tuple[float, float]]] = {
    "male": {
        "head2": (0.0694, 0.5002),
        "trunk3": (0.4346, 0.4310),
        "upper_arm": (0.0271, 0.5772),
        "forearm": (0.0162, 0.4574),
        "hand": (0.0061, 0.7900),
        "thigh": (0.1416, 0.4095),
        "shank": (0.0433, 0.4459),
        "foot": (0.0137, 0.4415),
    },
    "female": {
        "head2": (0.0668, 0.4841),
        "trunk3": (0.4257, 0.3782),
        "upper_arm": (0.0255, 0.5754),
        "forearm": (0.0138, 0.4559),
        "hand": (0.0056, 0.7474),
        "thigh": (0.1478, 0.3612),
        "shank": (0.0481, 0.4416),
        "foot": (0.0129, 0.4014),
    },
}
THIGH_PER_STATURE = 0.4222 / 1.741
SHANK_PER_STATURE = 0.434 / 1.741
HAT_HEIGHT_PER_STATURE = 0.1855
HEAD_ABOVE_SHOULDERS_PER_STATURE = 0.115

LOWER = ("l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle", "l_heel", "r_heel")
UPPER = ("l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist")

Keypoints = Mapping[str, FloatArray]


def _unit(v: FloatArray) -> FloatArray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def estimate_stature(kp: Keypoints) -> float:
    """Stature (m) from thigh and shank lengths of one frame (de Leva proportions)."""
    lengths = []
    for s in ("l", "r"):
        thigh = np.linalg.norm(kp[f"{s}_knee"] - kp[f"{s}_hip"], axis=-1)
        shank = np.linalg.norm(kp[f"{s}_ankle"] - kp[f"{s}_knee"], axis=-1)
        lengths.append((thigh + shank) / (THIGH_PER_STATURE + SHANK_PER_STATURE))
    return float(np.nanmedian(np.asarray(lengths)))


def pelvis_rotation(kp: Keypoints) -> FloatArray | None:
    """Pelvis frame (..., 3, 3) columns x forward, y left, z up, from ASIS and sacrum; or None."""
    if not all(k in kp for k in ("l_asis", "r_asis", "sacrum")):
        return None
    mid = 0.5 * (kp["l_asis"] + kp["r_asis"])
    y = _unit(kp["l_asis"] - kp["r_asis"])
    x = mid - kp["sacrum"]
    x = _unit(x - np.sum(x * y, axis=-1, keepdims=True) * y)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


@dataclass(slots=True)
class SegmentModel:
    """de Leva segment-model CoM (see module doc). Works on one frame or on (T, 3) arrays.

    sex: "male" or "female" table. stature: m (None: estimated at the first call).
    hat_axis: direction of the HAT offset when the trunk is not tracked.
    """

    sex: Literal["male", "female"] = "male"
    stature: float | None = None
    hat_axis: Literal["vertical", "pelvis"] = "vertical"
    _pelvis_ref: FloatArray | None = None
    _cache: dict = field(default_factory=dict)

    def full_body(self, kp: Keypoints) -> bool:
        return all(k in kp for k in UPPER)

    def _weights(self, kp: Keypoints) -> tuple[tuple[str, ...], FloatArray, str]:
        """Linear weights of c = Σ w_k X_k for the keypoints present, and the model variant."""
        full = self.full_body(kp)
        head = full and "head_top" in kp and "neck" in kp
        hands = tuple(s for s in ("l", "r") if full and f"{s}_hand" in kp)
        variant = f"{full}{head}{hands}"
        cached = self._cache.get(variant)
        if cached is not None:
            return cached
        t = DE_LEVA[self.sex]
        w: dict[str, float] = {}

        def add(name: str, a: str, b: str) -> None:
            m, f = t[name]
            w[a] = w.get(a, 0.0) + m * (1.0 - f)
            w[b] = w.get(b, 0.0) + m * f

        for s in ("l", "r"):
            add("thigh", f"{s}_hip", f"{s}_knee")
            add("shank", f"{s}_knee", f"{s}_ankle")
            add("foot", f"{s}_heel", f"{s}_toe")
        if full:
            for s in ("l", "r"):
                add("trunk3", f"{s}_shoulder", f"{s}_hip")  # mid-points: half of each
                add("upper_arm", f"{s}_shoulder", f"{s}_elbow")
                add("forearm", f"{s}_elbow", f"{s}_wrist")
                if s in hands:
                    add("hand", f"{s}_wrist", f"{s}_hand")
                else:
                    w[f"{s}_wrist"] += t["hand"][0]
            # trunk3 was added once per side: halve its contribution (mid-shoulder, mid-hip)
            m3, f3 = t["trunk3"]
            for s in ("l", "r"):
                w[f"{s}_shoulder"] -= 0.5 * m3 * (1.0 - f3)
                w[f"{s}_hip"] -= 0.5 * m3 * f3
            if head:
                add("head2", "head_top", "neck")
        names = tuple(w)
        out = (names, np.array([w[k] for k in names]), variant)
        self._cache[variant] = out
        return out

    def com(self, kp: Keypoints) -> FloatArray:
        """Whole-body CoM (..., 3) m, ground frame."""
        t = DE_LEVA[self.sex]
        if self.stature is None:
            self.stature = estimate_stature(kp)
        h = self.stature
        names, w, _ = self._weights(kp)
        x = np.stack([kp[k] for k in names], axis=-2)
        total = np.einsum("k,...kd->...d", w, x)
        mass = float(w.sum())
        mid_hip = 0.5 * (kp["l_hip"] + kp["r_hip"])
        if self.full_body(kp):
            if not ("head_top" in kp and "neck" in kp):
                m = t["head2"][0]
                mid_sh = 0.5 * (kp["l_shoulder"] + kp["r_shoulder"])
                axis = _unit(mid_sh - mid_hip)
                total = total + m * (mid_sh + HEAD_ABOVE_SHOULDERS_PER_STATURE * h * axis)
                mass += m
        else:
            m_hat = t["head2"][0] + t["trunk3"][0]
            m_hat += 2 * (t["upper_arm"][0] + t["forearm"][0] + t["hand"][0])
            total = total + m_hat * (mid_hip + HAT_HEIGHT_PER_STATURE * h * self._hat_axis(kp))
            mass += m_hat
        return total / mass

    def _hat_axis(self, kp: Keypoints) -> FloatArray:
        up = np.zeros_like(kp["l_hip"])
        up[..., 2] = 1.0
        if self.hat_axis == "vertical":
            return up
        rot = pelvis_rotation(kp)
        if rot is None:
            return up
        if self._pelvis_ref is None:
            self._pelvis_ref = rot if rot.ndim == 2 else rot[0]
        # u = R(t) R(0)^T ẑ : the pelvis' rotation since the reference frame applied to ẑ
        return rot @ (self._pelvis_ref.T @ np.array([0.0, 0.0, 1.0]))


@dataclass(slots=True)
class SescEstimator:
    """Statically equivalent serial chain (Cotton et al. 2009; González et al. 2012; thesis [105]).

    c = p_root + Σ_i R_i d_i, with R_i (3, 3) the orientation of segment i in the ground frame
    and d_i (3,) m its identified SESC vector in the segment frame. The x, y of c is the static
    CoP. ``identify`` finds the d_i by least squares from static poses where the measured CoP
    equals c_xy (the SESC identification procedure); z of c is not observable that way and is
    left as the root height plus the z of Σ R_i d_i.
    """

    segments: tuple[str, ...]
    vectors: FloatArray  # (n, 3) m, segment frames

    def com(self, root: FloatArray, rotations: Mapping[str, FloatArray]) -> FloatArray:
        """CoM (3,) m from the root position (3,) and the segments' rotations (3, 3)."""
        c = np.array(root, dtype=float)
        for name, d in zip(self.segments, self.vectors, strict=True):
            c = c + rotations[name] @ d
        return c

    @classmethod
    def identify(
        cls,
        segments: tuple[str, ...],
        roots: FloatArray,
        rotations: list[Mapping[str, FloatArray]],
        cops: FloatArray,
        ridge: float = 1e-6,
    ) -> SescEstimator:
        """Least-squares SESC vectors from N static poses (roots (N, 3), cops (N, 2) m).

        Each pose gives two equations: cop − root_xy = Σ_i (R_i)_{xy,:} d_i. A small ridge
        term (m²) keeps unobservable components at zero.
        """
        n = len(segments)
        rows, rhs = [], []
        for root, rots, cop in zip(roots, rotations, cops, strict=True):
            a = np.hstack([rots[s][:2, :] for s in segments])  # (2, 3n)
            rows.append(a)
            rhs.append(np.asarray(cop) - np.asarray(root)[:2])
        a = np.vstack(rows)
        b = np.concatenate(rhs)
        x = np.linalg.solve(a.T @ a + ridge * np.eye(3 * n), a.T @ b)
        return cls(segments=tuple(segments), vectors=x.reshape(n, 3))
