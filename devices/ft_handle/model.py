"""The admittance handle's model (thesis §4.1.1, Eq. 4.1): pure, NumPy and Pinocchio only.

Per F/T sample (sensor frame Σ_FT, N and N m about the sensor's origin):

1. **Handle weight**: the handle's own mass m (0.47 kg with the brace) hangs on the sensor at
   its centre of mass c (Σ_FT); its wrench on the sensor is f_g = R_W,FTᵀ (0, 0, −m g),
   τ_g = c × f_g, with R_W,FT = R_W,EE R_EE,FT from the robot's measured EE orientation.
   F_c = F_s − F_g.
2. **Tare on clamp**: at the clamp, the mean of F_c over the ``tare_window`` before it (the
   wearable part not yet attached) is the sensor's offset, subtracted from then on.
3. **To Σ_EE**: the sensor is 210 mm along −y of Σ_EE (``sensor_offset``, rotation
   ``sensor_quat_xyzw``); the wrench moves into Σ_EE with the dual adjoint,
   F_EE = ᴱᴱX_FT* F_FT: f_EE = R f, τ_EE = R τ + p × R f (``pin.SE3(R, p).act(pin.Force)``).
4. **Into the world** at the EE point (rotation by R_W,EE): Λ_d and D_d are isotropic per block,
   so Eq. 4.1 reads the same in any orientation of the frame.
5. **Dead-band**: ‖f‖ below ``force_deadband`` (N) gives 0, above it f (1 − f_db/‖f‖) (so the
   output is continuous); the same for the torque with ``torque_deadband`` (N m).
6. **Eq. 4.1**, Λ_d ϑ̇_d + D_d ϑ_d = F_m, per axis, discretized exactly for a sample held over
   dt: ϑ ← e^(−dt D/Λ) ϑ + (1 − e^(−dt D/Λ)) F / D. Λ_d = diag(3, 3, 3, 0.1, 0.1, 0.1) kg,
   kg m², D_d = diag(20, 20, 20, 0.5, 0.5, 0.5) N s/m, N m s/rad.
7. **Speed limit**: ‖v‖ ≤ ``max_speed`` (0.25 m/s: the contact-mode EE limit of
   ``robot_side/limits.py``, ISO 10218-1 reduced speed) and ‖ω‖ ≤ ``max_angular_speed``; the
   state itself is limited, so letting go decelerates at once (no wind-up).
8. **Integration** to the EE target: p ← p + v dt, R ← exp(ω dt) R (world frame). The target
   starts at the measured EE pose at the clamp, so nothing jumps, and stays within
   ``max_lead`` m and ``max_lead_angle`` rad of the measured EE (a blocked robot is not
   dragged by a target running away). The twist (v, ω) is the feed-forward.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

F = NDArray[np.float64]

THESIS_INERTIA = (3.0, 3.0, 3.0, 0.1, 0.1, 0.1)
THESIS_DAMPING = (20.0, 20.0, 20.0, 0.5, 0.5, 0.5)
CONTACT_EE_SPEED = 0.25
"""m/s, the same contact-mode limit as ``robot_side.limits.CONTACT_EE_SPEED`` (a test checks
they agree; devices do not import the robot side)."""


def quat_to_matrix(q_xyzw: F) -> F:
    q = np.asarray(q_xyzw, dtype=np.float64)
    return np.asarray(pin.Quaternion(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix())


def matrix_to_quat(r: F) -> F:
    q = pin.Quaternion(np.asarray(r, dtype=np.float64))
    q.normalize()
    return np.array([q.x, q.y, q.z, q.w])


@dataclass(frozen=True, kw_only=True)
class HandleConfig:
    """The handle's geometry, mass and admittance (see the module docstring).

    sensor_offset: m, Σ_FT's origin in Σ_EE (thesis: 210 mm along −y). sensor_quat_xyzw: Σ_FT's
    orientation in Σ_EE. mass: kg (0..5; 0.47 with the brace). com: m, the handle's centre of
    mass in Σ_FT. gravity: m/s². force_deadband: N (>= 0); torque_deadband: N m (>= 0).
    inertia: Λ_d diagonal (> 0; kg, kg m²); damping: D_d diagonal (> 0; N s/m, N m s/rad).
    max_speed: m/s (> 0); max_angular_speed: rad/s (> 0). rotation: False keeps the target's
    orientation at the clamp (translation only). max_lead: m, max_lead_angle: rad (> 0, None:
    unbounded). tare_window: s (> 0). max_dt: s, the longest step one sample integrates (a
    longer gap is cut to it).
    """

    sensor_offset: tuple[float, float, float] = (0.0, -0.21, 0.0)
    sensor_quat_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    mass: float = 0.47
    com: tuple[float, float, float] = (0.0, -0.06, 0.0)
    gravity: float = 9.81
    force_deadband: float = 1.0
    torque_deadband: float = 0.1
    inertia: tuple[float, ...] = THESIS_INERTIA
    damping: tuple[float, ...] = THESIS_DAMPING
    max_speed: float = CONTACT_EE_SPEED
    max_angular_speed: float = 0.5
    rotation: bool = True
    max_lead: float | None = 0.05
    max_lead_angle: float | None = 0.2
    tare_window: float = 0.1
    max_dt: float = 0.02

    def __post_init__(self) -> None:
        vals = [*self.sensor_offset, *self.sensor_quat_xyzw, *self.com, self.mass, self.gravity]
        if not np.all(np.isfinite(vals)):
            raise ValueError("handle geometry and mass must be finite")
        if abs(np.linalg.norm(self.sensor_quat_xyzw) - 1.0) > 1e-6:
            raise ValueError("sensor_quat_xyzw must be a unit quaternion")
        if not 0.0 <= self.mass <= 5.0:
            raise ValueError(f"handle mass {self.mass} kg outside [0, 5]")
        if len(self.inertia) != 6 or len(self.damping) != 6:
            raise ValueError("inertia and damping need 6 diagonal values")
        if min(self.inertia) <= 0 or min(self.damping) <= 0:
            raise ValueError("Eq. 4.1 needs positive definite Λ_d and D_d")
        if self.force_deadband < 0 or self.torque_deadband < 0:
            raise ValueError("dead-bands must be >= 0")
        if not (self.max_speed > 0 and self.max_angular_speed > 0):
            raise ValueError("speed limits must be > 0")
        for lead in (self.max_lead, self.max_lead_angle):
            if lead is not None and not lead > 0:
                raise ValueError("max_lead and max_lead_angle must be > 0 (or None)")
        if not (self.tare_window > 0 and self.max_dt > 0):
            raise ValueError("tare_window and max_dt must be > 0")

    @property
    def ee_to_sensor(self) -> pin.SE3:
        """ᴱᴱM_FT: the sensor frame's pose in Σ_EE."""
        return pin.SE3(
            quat_to_matrix(np.array(self.sensor_quat_xyzw)), np.array(self.sensor_offset)
        )


def handle_weight_on_sensor(r_w_ft: F, mass: float, com: F, g: float = 9.81) -> F:
    """(6,) the wrench the handle's weight exerts on the sensor, in Σ_FT about its origin."""
    f = np.asarray(r_w_ft).T @ np.array([0.0, 0.0, -mass * g])
    return np.concatenate([f, np.cross(np.asarray(com, dtype=np.float64), f)])


def wrench_to_ee(wrench_ft: F, ee_m_ft: pin.SE3) -> F:
    """(6,) wrench in Σ_FT about its origin -> Σ_EE about its origin (dual adjoint)."""
    w = np.asarray(wrench_ft, dtype=np.float64)
    return np.asarray(ee_m_ft.act(pin.Force(w[:3], w[3:])).vector)


def deadband(wrench: F, force_db: float, torque_db: float) -> F:
    """Norm dead-band on the force and the torque (continuous at the band's edge)."""
    out = np.array(wrench, dtype=np.float64)
    for sl, db in ((slice(0, 3), force_db), (slice(3, 6), torque_db)):
        n = float(np.linalg.norm(out[sl]))
        out[sl] = 0.0 if n <= db else out[sl] * (1.0 - db / n)
    return out


def admittance_step(v: F, wrench: F, dt: float, inertia: F, damping: F) -> F:
    """One exact (zero-order-hold) step of Eq. 4.1, Λ ϑ̇ + D ϑ = F, per axis."""
    a = np.exp(-dt * np.asarray(damping) / np.asarray(inertia))
    return a * np.asarray(v) + (1.0 - a) * np.asarray(wrench) / np.asarray(damping)


def limit_twist(v: F, max_speed: float, max_angular_speed: float) -> F:
    out = np.array(v, dtype=np.float64)
    for sl, lim in ((slice(0, 3), max_speed), (slice(3, 6), max_angular_speed)):
        n = float(np.linalg.norm(out[sl]))
        if n > lim:
            out[sl] *= lim / n
    return out


@dataclass(frozen=True, slots=True)
class HandleOutput:
    """t: s; position (3,) m and quaternion (4,) xyzw: the EE target, world; linear (3,) m/s,
    angular (3,) rad/s: its twist (feed-forward), world; wrench (6,): the dead-banded human
    wrench F_m that drove it, world axes at the EE (N, N m)."""

    t: float
    position: F
    quaternion: F
    linear: F
    angular: F
    wrench: F


class HandleModel:
    """The stateful handle (see the module docstring). ``update`` takes every sample, clamped
    or not (the tare needs the samples before the clamp); it returns the target only while
    clamped."""

    def __init__(self, config: HandleConfig | None = None) -> None:
        self.cfg = config or HandleConfig()
        self._ee_m_ft = self.cfg.ee_to_sensor
        self._inertia = np.array(self.cfg.inertia)
        self._damping = np.array(self.cfg.damping)
        self._recent: deque[tuple[float, F]] = deque()
        self.clamped = False
        self.tare = np.zeros(6)
        self.twist = np.zeros(6)
        self.position = np.zeros(3)
        self.rotation = np.eye(3)
        self._t_last: float | None = None

    # ---------------------------------------------------------------- pieces
    def compensated(self, wrench_ft: F, r_w_ee: F) -> F:
        """F_s − F_g (step 1), Σ_FT."""
        r_w_ft = np.asarray(r_w_ee) @ self._ee_m_ft.rotation
        g = handle_weight_on_sensor(r_w_ft, self.cfg.mass, np.array(self.cfg.com), self.cfg.gravity)
        return np.asarray(wrench_ft, dtype=np.float64) - g

    def human_wrench_world(self, wrench_ft: F, r_w_ee: F) -> F:
        """Steps 1–5: the human's wrench F_m, world axes at the EE, dead-banded."""
        w_ee = wrench_to_ee(self.compensated(wrench_ft, r_w_ee) - self.tare, self._ee_m_ft)
        r = np.asarray(r_w_ee)
        w = np.concatenate([r @ w_ee[:3], r @ w_ee[3:]])
        return deadband(w, self.cfg.force_deadband, self.cfg.torque_deadband)

    # ------------------------------------------------------------ lifecycle
    def clamp(self, t: float, ee_pos: F, r_w_ee: F) -> None:
        """The switch closed at ``t``: tare from the samples of the last ``tare_window``
        (or none: zero), target = the measured EE pose, ϑ = 0."""
        window = [w for ts, w in self._recent if t - self.cfg.tare_window <= ts <= t]
        self.tare = np.mean(window, axis=0) if window else np.zeros(6)
        self.position = np.array(ee_pos, dtype=np.float64)
        self.rotation = np.array(r_w_ee, dtype=np.float64)
        self.twist = np.zeros(6)
        self.clamped = True
        self._t_last = t

    def release(self) -> None:
        self.clamped = False
        self.twist = np.zeros(6)

    def update(self, t: float, wrench_ft: F, ee_pos: F, r_w_ee: F) -> HandleOutput | None:
        """One F/T sample at ``t`` with the measured EE pose (world)."""
        if not self.clamped:
            self._recent.append((t, self.compensated(wrench_ft, r_w_ee)))
            while self._recent and self._recent[0][0] < t - self.cfg.tare_window:
                self._recent.popleft()
            return None
        dt = 0.0 if self._t_last is None else min(max(t - self._t_last, 0.0), self.cfg.max_dt)
        self._t_last = t
        fm = self.human_wrench_world(wrench_ft, r_w_ee)
        if not self.cfg.rotation:
            fm[3:] = 0.0
        v = admittance_step(self.twist, fm, dt, self._inertia, self._damping)
        self.twist = limit_twist(v, self.cfg.max_speed, self.cfg.max_angular_speed)
        self.position = self.position + self.twist[:3] * dt
        self.rotation = pin.exp3(self.twist[3:] * dt) @ self.rotation
        self._bound_lead(np.asarray(ee_pos, dtype=np.float64), np.asarray(r_w_ee))
        return HandleOutput(
            t,
            self.position.copy(),
            matrix_to_quat(self.rotation),
            self.twist[:3].copy(),
            self.twist[3:].copy(),
            fm,
        )

    def _bound_lead(self, ee_pos: F, r_w_ee: F) -> None:
        lead = self.position - ee_pos
        n = float(np.linalg.norm(lead))
        if self.cfg.max_lead is not None and n > self.cfg.max_lead:
            self.position = ee_pos + lead * (self.cfg.max_lead / n)
        if self.cfg.max_lead_angle is not None:
            err = pin.log3(self.rotation @ r_w_ee.T)
            a = float(np.linalg.norm(err))
            if a > self.cfg.max_lead_angle:
                self.rotation = pin.exp3(err * (self.cfg.max_lead_angle / a)) @ r_w_ee
