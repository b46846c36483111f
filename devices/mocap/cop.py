"""Online CoP pipeline: body keypoints → CoM → CoP → ΔC_P → virtual torques (thesis Eq. 4.3).

``CopPipeline.update(t, frame)`` is causal and cheap (pure NumPy; ~60–100 µs per frame, see
``benchmarks/bench_cop.py``). Per frame:

1. CoM c (m, ground frame) from the de Leva segment model (:class:`~devices.mocap.com.SegmentModel`)
   or, when given, a SESC estimator callable.
2. CoP estimate p: static, p = c_xy (the CoM's ground projection, as with the thesis' SESC);
   optionally (``dynamic=True``) the linear-inverted-pendulum correction
   p = c_xy − (c_z / g) c̈_xy, with c̈ from a causal filtered second derivative
   (:class:`~devices.mocap.filters.CausalSecondDerivative`, 2nd-order Butterworth at
   ``accel_cutoff_hz``).
3. Support polygon of the feet in contact and dead-zone: the polygon shrunk about its area
   centroid to ``dead_zone_area`` = 50 % of its area (thesis §4.2.1: "a specific percentage of
   the support polygon (by default the 50%)"), i.e. a linear scale of √0.5 ≈ 0.707; or, with
   ``dead_zone_linear_scale``, by a given linear factor (area × factor²). ΔC_P
   (:mod:`devices.mocap.support`).
4. τ_v^vir = K_S ΔC_P + K_D dΔC_P/dt (Eq. 4.3), K_S = k_s I₂ (300 N/m), K_D = 2ζ√k_s I₂
   (ζ = 1: 34.64 N s/m), dΔC_P/dt from a causal first-order filtered derivative with cutoff
   ``derivative_cutoff_hz`` (5 Hz: above the 0.1–2 Hz of voluntary leaning, below the mocap
   jitter; a pure difference would multiply 1 mm of jitter at 80 Hz by 2.8 N).
5. Operator frame → robot base frame. The operator's heading ψ (the direction the operator
   faces) is the mean heel→toe direction of the two feet when both are in contact (held while
   a foot is lifted), else the pelvis' forward axis (left hip → right hip rotated by +90°).
   Vectors map to the base frame (x forward, y left) by R(−ψ): leaning forward gives +x.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from devices.mocap.com import SegmentModel
from devices.mocap.filters import CausalSecondDerivative, FilteredDerivative
from devices.mocap.support import (
    ContactDetector,
    convex_hull,
    cop_displacement,
    foot_footprint,
    polygon_area_centroid,
    scale_polygon,
)
from devices.mocap.trial import FloatArray

G = 9.81
K_S_THESIS = 300.0
"""Virtual stiffness K_S of Eq. 4.3, N/m (thesis §4.2.1)."""
DEAD_ZONE_AREA = 0.5
"""The dead-zone's default share of the support polygon's area (thesis §4.2.1: 50 %)."""


@dataclass(frozen=True, kw_only=True)
class CopConfig:
    """Parameters of :class:`CopPipeline` (validated on construction).

    k_s: N/m, virtual stiffness (> 0). zeta: damping ratio of K_D = 2ζ√k_s (≥ 0).
    dead_zone_area: the dead-zone's area as a fraction of the support polygon's, (0, 1] (default
    0.5, the thesis' 50 %). dead_zone_linear_scale: a linear scale of the polygon, (0, 1], used
    instead of ``dead_zone_area`` when given (area fraction = scale²); giving both with
    different meanings is refused. derivative_cutoff_hz: Hz (> 0).
    dynamic: add −(c_z/g) c̈_xy. rate: Hz, nominal frame rate (for the c̈ filter).
    accel_cutoff_hz: Hz. foot_half_width, toe_extension, heel_extension: m (footprint).
    contact_height, contact_speed: m, m/s (contact criterion). sex/stature/hat_axis: CoM model.
    """

    k_s: float = K_S_THESIS
    zeta: float = 1.0
    dead_zone_area: float = DEAD_ZONE_AREA
    dead_zone_linear_scale: float | None = None
    derivative_cutoff_hz: float = 5.0
    dynamic: bool = False
    rate: float = 80.0
    accel_cutoff_hz: float = 8.0
    foot_half_width: float = 0.045
    toe_extension: float = 0.04
    heel_extension: float = 0.0
    contact_height: float = 0.03
    contact_speed: float = 0.5
    sex: Literal["male", "female"] = "male"
    stature: float | None = None
    hat_axis: Literal["vertical", "pelvis"] = "vertical"

    def __post_init__(self) -> None:
        if not self.k_s > 0:
            raise ValueError("k_s must be > 0 N/m")
        if self.zeta < 0:
            raise ValueError("zeta must be >= 0")
        if not 0 < self.dead_zone_area <= 1:
            raise ValueError(f"dead_zone_area must be in (0, 1], got {self.dead_zone_area}")
        lin = self.dead_zone_linear_scale
        if lin is not None:
            if not 0 < lin <= 1:
                raise ValueError(f"dead_zone_linear_scale must be in (0, 1], got {lin}")
            if self.dead_zone_area != DEAD_ZONE_AREA and not math.isclose(
                lin * lin, self.dead_zone_area
            ):
                raise ValueError(
                    "give dead_zone_area (a fraction of the polygon's area) or "
                    "dead_zone_linear_scale (a linear scale), not both"
                )
        if not self.derivative_cutoff_hz > 0 or not self.rate > 0:
            raise ValueError("cutoffs and rate must be > 0 Hz")

    @property
    def dead_zone_factor(self) -> float:
        """The linear factor the support polygon is scaled by about its centroid: the linear
        scale when given, else √dead_zone_area (area scales with the square)."""
        if self.dead_zone_linear_scale is not None:
            return self.dead_zone_linear_scale
        return math.sqrt(self.dead_zone_area)

    @property
    def k_d(self) -> float:
        """K_D = 2ζ√K_S, N s/m."""
        return 2.0 * self.zeta * math.sqrt(self.k_s)


@dataclass(slots=True)
class CopResult:
    """One frame of the pipeline. Ground-frame quantities unless named ``*_base``.

    com (3,) m; cop (2,) m; polygon (M, 2) m support polygon; dead_zone (M, 2) m; area m²;
    delta (2,) m ΔC_P; tau (2,) N τ_v^vir; heading rad (operator's facing direction, from +x);
    delta_base, tau_base: the same in the robot base frame (x forward, y left);
    contact: (left, right) feet in contact; valid: False when the frame lacked keypoints (the
    previous values are repeated).
    """

    t: float
    com: FloatArray
    cop: FloatArray
    polygon: FloatArray
    dead_zone: FloatArray
    area: float
    delta: FloatArray
    tau: FloatArray
    heading: float
    delta_base: FloatArray
    tau_base: FloatArray
    contact: tuple[bool, bool]
    valid: bool = True


def rotate2(v: FloatArray, angle: float) -> FloatArray:
    """Rotate a 2-vector by ``angle`` rad (counter-clockwise)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


REQUIRED: tuple[str, ...] = ("l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle")
REQUIRED += ("l_heel", "r_heel", "l_toe", "r_toe")


@dataclass
class CopPipeline:
    """Causal CoP → virtual-torque pipeline (module doc). ``update`` once per mocap frame."""

    config: CopConfig = field(default_factory=CopConfig)
    com_estimator: Callable[[Mapping[str, FloatArray]], FloatArray] | None = None

    def __post_init__(self) -> None:
        cfg = self.config
        self.model = SegmentModel(sex=cfg.sex, stature=cfg.stature, hat_axis=cfg.hat_axis)
        self.contacts = ContactDetector(cfg.contact_height, cfg.contact_speed)
        self._ddot = CausalSecondDerivative(cfg.rate, cfg.accel_cutoff_hz)
        self._deriv = FilteredDerivative(cfg.derivative_cutoff_hz)
        self._heading: float | None = None
        self._polygon: FloatArray | None = None
        self._last: CopResult | None = None
        self._feet_key: list[tuple[str, FloatArray, FloatArray]] = []
        self._dead = np.zeros((0, 2))
        self._area = 0.0

    def _same_feet(self, key: list[tuple[str, FloatArray, FloatArray]], tol: float = 5e-4) -> bool:
        """Whether the feet in contact are the same and moved < tol (m) since the last hull."""
        old = self._feet_key
        if len(old) != len(key):
            return False
        for (s0, h0, t0), (s1, h1, t1) in zip(old, key, strict=True):
            if s0 != s1 or np.abs(h0 - h1).max() > tol or np.abs(t0 - t1).max() > tol:
                return False
        return True

    def _heading_from(self, frame: Mapping[str, FloatArray], both: bool) -> float:
        if both:
            v = np.zeros(2)
            for s in ("l", "r"):
                d = frame[f"{s}_toe"][:2] - frame[f"{s}_heel"][:2]
                v += d / max(float(np.hypot(*d)), 1e-9)
            return math.atan2(v[1], v[0])
        left = frame["l_hip"][:2] - frame["r_hip"][:2]
        return math.atan2(-left[0], left[1])  # forward = left rotated by −90°

    def update(
        self, t: float, frame: Mapping[str, FloatArray], cop: FloatArray | None = None
    ) -> CopResult:
        """Process one frame (canonical keypoints, (3,) m, ground frame) at time t (s).

        ``cop`` (2,) m overrides the CoP estimate (e.g. an offline, zero-phase dynamic
        estimate in :func:`devices.mocap.cop_cli.run_cop`); the CoM is still computed.
        """
        cfg = self.config
        try:
            ok = bool(np.isfinite(np.array([frame[k] for k in REQUIRED])).all())
        except KeyError:
            ok = False
        if not ok:
            if self._last is None:
                raise ValueError("first frame lacks the lower-body keypoints")
            return replace(self._last, t=t, valid=False)
        est = self.com_estimator or self.model.com
        com = np.asarray(est(frame), dtype=float)
        if cop is not None:
            cop = np.asarray(cop, dtype=float)[:2]
        else:
            cop = com[:2].copy()
            if cfg.dynamic:
                acc = self._ddot.update(com)
                cop = cop - (com[2] / G) * acc[:2]
        contact = []
        key = []
        for s in ("l", "r"):
            heel, toe = frame[f"{s}_heel"], frame[f"{s}_toe"]
            c = self.contacts.in_contact(t, s, [heel, toe])
            contact.append(c)
            if c:
                key.append((s, heel[:2], toe[:2]))
        if key and not self._same_feet(key):
            feet = [
                foot_footprint(h, to, cfg.foot_half_width, cfg.toe_extension, cfg.heel_extension)
                for _, h, to in key
            ]
            self._polygon = convex_hull(np.vstack(feet))
            self._area, centroid = polygon_area_centroid(self._polygon)
            self._dead = scale_polygon(self._polygon, cfg.dead_zone_factor, centroid)
            self._feet_key = key
        both = contact[0] and contact[1]
        if self._heading is None or both:
            self._heading = self._heading_from(frame, both)
        if self._polygon is None:
            polygon = dead = np.zeros((0, 2))
            area = 0.0
            delta = np.zeros(2)
        else:
            polygon, dead, area = self._polygon, self._dead, self._area
            delta = cop_displacement(dead, cop) if len(dead) >= 3 else np.zeros(2)
        d_delta = self._deriv.update(t, delta)
        tau = cfg.k_s * delta + cfg.k_d * d_delta
        result = CopResult(
            t=t,
            com=com,
            cop=cop,
            polygon=polygon,
            dead_zone=dead,
            area=area,
            delta=delta,
            tau=tau,
            heading=self._heading,
            delta_base=rotate2(delta, -self._heading),
            tau_base=rotate2(tau, -self._heading),
            contact=(contact[0], contact[1]),
        )
        self._last = result
        return result
