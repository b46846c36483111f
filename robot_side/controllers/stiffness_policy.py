"""Where the stiffness target comes from: the operator's command, a constant, or the robot's own
self-tuning unit (thesis ch. 3). A policy is called once per control tick and returns a 6×6
world-frame stiffness target (and, where the thesis designs the damping directly, a damping
hint) that the robot core feeds to the controller exactly like a commanded stiffness: the
same eigenvalue bounds, first-order filter and damping design
(:mod:`robot_side.controllers.stiffness`).

Policies (:data:`POLICY_NAMES`, :func:`make_policy`):

* ``operator``: the commanded stiffness passed through (the behaviour without a policy).
* ``constant``: a fixed SPD stiffness (the thesis' non-adaptive comparison runs, Fig. 3.19).
* ``self_tuning_axis``: Eqs. 3.3–3.7 (§3.2.1, the debris experiments of §3.3.1).
* ``self_tuning_vector``: Eqs. 3.3, 3.9–3.21 and Algorithm 1 (§3.2.2), with the energy tank
  (3.27–3.29) and the two fault detectors (§3.3.2).

Per tick the core fills one reused :class:`PolicyInputs` (``inputs.update(...)``, in place) and
calls ``policy.step(inputs)``; the returned :class:`PolicyOutput` is also reused. No middleware,
no simulator.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robot_side.controllers.energy_tank import EnergyTank, TankParams
from robot_side.controllers.expectancy import ExpectancyField
from robot_side.controllers.fault_detection import (
    FaultEvent,
    FaultKind,
    ForceSlopeDetector,
    SlopeParams,
    stiffness_ceiling,
)
from robot_side.controllers.self_tuning import (
    AxisTuningParams,
    ForceChange,
    VectorTuningParams,
    along_direction,
    axis_update,
    motion_frame,
    vector_update,
)

F = NDArray[np.float64]

POLICY_NAMES: tuple[str, ...] = ("operator", "constant", "self_tuning_axis", "self_tuning_vector")


# -------------------------------------------------------------------------- inputs/outputs
@dataclass(slots=True)
class PolicyInputs:
    """What a policy reads each tick (world frame at the EE; m, s, N).

    ee_pos, ee_rot: the measured EE pose X_a. target_pos, target_rot: the pose the impedance
    pulls toward, X_d (the controller's filtered equilibrium, ``WholeBodyImpedance.p_d``, which
    moves smoothly; the raw 100 Hz command would make P = X_d,t − X_d,t−1 a staircase).
    ee_pos_prev, target_pos_prev: their values one tick earlier (``has_prev`` False on the
    first tick after :meth:`restart`). f_ext: (6,) the external wrench the environment applies
    to the robot at the EE (``state/wrench``). i_task: the task's interaction flag I_task.
    k_commanded: (6, 6) the operator's last accepted stiffness (the ``operator`` policy's
    output). Optional, for the energy tank's bookkeeping: k_rendered and d_rendered, the
    stiffness and damping the controller rendered during the last tick (6, 6), and v_damped,
    the EE velocity its damping acts on (3,); without them the tank accounts for the policy's
    own last output, the damping 2ζ√K (unit mass, i.e. Eq. 3.8 with Λ = I, which is below the
    controller's Λ-scaled damping: the harvest is then underestimated, the safe side) and
    ΔẊ from the pose differences.
    """

    t: float = 0.0
    dt: float = 1e-3
    ee_pos: F = field(default_factory=lambda: np.zeros(3))
    ee_rot: F = field(default_factory=lambda: np.eye(3))
    target_pos: F = field(default_factory=lambda: np.zeros(3))
    target_rot: F = field(default_factory=lambda: np.eye(3))
    ee_pos_prev: F = field(default_factory=lambda: np.zeros(3))
    target_pos_prev: F = field(default_factory=lambda: np.zeros(3))
    f_ext: F = field(default_factory=lambda: np.zeros(6))
    i_task: bool = False
    k_commanded: F = field(default_factory=lambda: np.eye(6))
    k_rendered: F | None = None
    d_rendered: F | None = None
    v_damped: F | None = None
    has_prev: bool = False
    filled: bool = False
    """Whether :meth:`update` ran since the start or the last :meth:`restart`."""

    def update(
        self,
        t: float,
        dt: float,
        ee_pos: ArrayLike,
        ee_rot: ArrayLike,
        target_pos: ArrayLike,
        target_rot: ArrayLike,
        f_ext: ArrayLike,
        i_task: bool,
        k_commanded: F | None = None,
    ) -> None:
        """Shift the current values to ``*_prev`` and copy the new ones in (no allocation).
        ``k_commanded`` is kept by reference (the core replaces it whole on each command)."""
        if self.filled:
            np.copyto(self.ee_pos_prev, self.ee_pos)
            np.copyto(self.target_pos_prev, self.target_pos)
        np.copyto(self.ee_pos, ee_pos)
        np.copyto(self.ee_rot, ee_rot)
        np.copyto(self.target_pos, target_pos)
        np.copyto(self.target_rot, target_rot)
        np.copyto(self.f_ext, f_ext)
        self.has_prev = self.filled
        self.filled = True
        self.t = float(t)
        self.dt = float(dt)
        self.i_task = bool(i_task)
        if k_commanded is not None:
            self.k_commanded = k_commanded

    def restart(self) -> None:
        """Forget the previous values (after the equilibrium was re-seated on the measured
        state, e.g. at a mode switch): the next :meth:`update` has ``has_prev`` False."""
        self.filled = False
        self.has_prev = False


@dataclass(slots=True)
class PolicyTelemetry:
    """The self-tuning unit's state for publication and recording (NaN: not applicable)."""

    i_task: bool = False
    i_field: bool = False
    region: str | None = None
    k_st: float = math.nan
    """k_st (N/m) of the motion-vector law."""
    k_axes: F = field(default_factory=lambda: np.full(3, math.nan))
    """Diagonal of the translational K_c (N/m, world x, y, z)."""
    delta_p: float = math.nan
    """ΔP (m), Eq. 3.18."""
    delta_f: F = field(default_factory=lambda: np.full(3, math.nan))
    """ΔF_ext (N, world) from the moving average; its component along P̂ is ``delta_f_p``."""
    delta_f_p: float = math.nan
    p_hat: F = field(default_factory=lambda: np.full(3, math.nan))
    """P̂ (unit, world) in use; NaN before the first motion."""
    tank_energy: float = math.nan
    """T (J)."""
    tank_withheld: bool = False
    """Whether the tank cut this tick's stiffness increase."""
    force_slope: float = math.nan
    """The last regression slope of F_ext · P̂ (N/s)."""
    faulted: bool = False

    @property
    def i_e(self) -> bool:
        return self.i_task and self.i_field


@dataclass(slots=True)
class PolicyOutput:
    """One tick's result (reused by the policy: copy what you keep).

    stiffness: (6, 6) SPD target, world frame at the EE (N/m, Nm/rad). damping: (6, 6) the
    thesis' own damping design where it gives one (Eqs. 3.14, 3.16: D_c = U Σ_d Uᵀ with
    d = 2ζ√k, which is Eq. 3.8 with Λ = I), else None: the core keeps its Eq. 3.8 design from
    the filtered K either way, and may use the hint for a unit-mass plant. changed: whether
    ``stiffness`` differs from the previous tick's. fault: the fault detected on this tick (at
    most once per fault; see ``StiffnessPolicy.faulted`` for the latch).
    """

    stiffness: F = field(default_factory=lambda: np.eye(6))
    damping: F | None = None
    changed: bool = True
    fault: FaultEvent | None = None
    telemetry: PolicyTelemetry = field(default_factory=PolicyTelemetry)


# ----------------------------------------------------------------------------- interface
class StiffnessPolicy(ABC):
    """The interface the robot core calls once per tick."""

    name: ClassVar[str]

    def __init__(self) -> None:
        self.output = PolicyOutput()
        self._prev = np.full((6, 6), math.nan)

    @abstractmethod
    def step(self, inp: PolicyInputs) -> PolicyOutput:
        """The stiffness target for this tick."""

    def reset(self) -> None:  # noqa: B027 - optional hook, stateless policies need nothing
        """Forget the adaptation state (kept: learned per-region values, the tank's energy)."""

    @property
    def faulted(self) -> bool:
        """Whether a fault is latched (only the self-tuning vector policy detects faults)."""
        return False

    def clear_fault(self) -> None:  # noqa: B027 - optional hook
        """Unlatch a fault (after the caller has brought the robot home)."""

    def _finish(self) -> PolicyOutput:
        """Set ``changed`` by comparing with the previous tick's stiffness."""
        out = self.output
        out.changed = not np.array_equal(out.stiffness, self._prev)
        if out.changed:
            np.copyto(self._prev, out.stiffness)
        return out


def _check_spd(k: ArrayLike, what: str) -> F:
    a = np.array(k, dtype=np.float64)
    if a.shape != (6, 6) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: a finite 6x6 matrix is required")
    if np.max(np.abs(a - a.T)) > 1e-9 * max(1.0, float(np.max(np.abs(a)))):
        raise ValueError(f"{what}: not symmetric")
    if np.linalg.eigvalsh(a)[0] <= 0:
        raise ValueError(f"{what}: not positive definite")
    return a


class OperatorPolicy(StiffnessPolicy):
    """The commanded stiffness, unchanged (``PolicyInputs.k_commanded``)."""

    name = "operator"

    def step(self, inp: PolicyInputs) -> PolicyOutput:
        np.copyto(self.output.stiffness, inp.k_commanded)
        return self._finish()


class ConstantPolicy(StiffnessPolicy):
    """A fixed SPD stiffness (6, 6), world frame."""

    name = "constant"

    def __init__(self, stiffness: ArrayLike) -> None:
        super().__init__()
        self.stiffness = _check_spd(stiffness, "constant stiffness")
        np.copyto(self.output.stiffness, self.stiffness)

    @classmethod
    def isotropic(cls, translational: float, rotational: float) -> ConstantPolicy:
        return cls(np.diag([translational] * 3 + [rotational] * 3))

    def step(self, inp: PolicyInputs) -> PolicyOutput:
        return self._finish()


# ------------------------------------------------------------------------ self-tuning
def _offset(v: ArrayLike) -> F:
    a = np.array(v, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) > 2.0:
        raise ValueError("tool_offset: a finite (3,) offset within 2 m of the EE is required")
    return a


class _SelfTuningBase(StiffnessPolicy):
    """What both self-tuning policies share: I_e from the regions, ΔF_ext, the tank account."""

    def __init__(
        self,
        regions: ExpectancyField,
        tool_offset: ArrayLike,
        force_window: int,
        tank: TankParams | None,
        k_rot: float,
    ) -> None:
        super().__init__()
        if not isinstance(regions, ExpectancyField):
            raise ValueError("regions must be an ExpectancyField")
        self.regions = regions
        self.tool_offset = _offset(tool_offset)
        self.tank = EnergyTank(tank) if tank is not None else None
        self._k_rot = float(k_rot)
        self._force = ForceChange(force_window)
        self._tool = np.zeros(3)
        self._dx = np.zeros(3)  # X_d − X_a
        self._xt = np.zeros(3)  # x̃ = X_a − X_d
        self._xt_prev = np.zeros(3)
        self._kp = np.zeros((3, 3))
        self._harvest_d = np.zeros((3, 3))
        out = self.output
        out.stiffness[3:, 3:] = np.eye(3) * self._k_rot

    def set_regions(self, regions: ExpectancyField) -> None:
        """Replace the expectancy regions (e.g. from a new perception or a command)."""
        if not isinstance(regions, ExpectancyField):
            raise ValueError("regions must be an ExpectancyField")
        self.regions = regions

    def _sense(self, inp: PolicyInputs) -> tuple[bool, str | None]:
        """Tool point, I_field, errors and ΔF_ext for this tick; returns (I_e, region)."""
        np.dot(inp.ee_rot, self.tool_offset, out=self._tool)
        self._tool += inp.ee_pos
        region = self.regions.which(self._tool) if len(self.regions) else None
        tel = self.output.telemetry
        tel.i_task = inp.i_task
        tel.i_field = region is not None
        tel.region = region
        np.subtract(inp.target_pos, inp.ee_pos, out=self._dx)
        np.negative(self._dx, out=self._xt)
        tel.delta_f[:] = self._force.push(inp.f_ext[:3])
        return inp.i_task and region is not None, region

    def _account(self, inp: PolicyInputs, k_const: float) -> None:
        """The tank's bookkeeping for the tick that just elapsed (3.27)."""
        tank = self.tank
        if tank is None:
            return
        if inp.has_prev:
            kp: F | None = None
            if inp.k_rendered is not None:
                np.copyto(self._kp, inp.k_rendered[:3, :3])
                self._kp[0, 0] -= k_const
                self._kp[1, 1] -= k_const
                self._kp[2, 2] -= k_const
                kp = self._kp
            d = inp.d_rendered[:3, :3] if inp.d_rendered is not None else self._harvest_d
            tank.account(self._xt, self._xt_prev, d, inp.dt, k_prime=kp, v_damped=inp.v_damped)
        np.copyto(self._xt_prev, self._xt)
        self.output.telemetry.tank_energy = tank.energy


@dataclass(frozen=True, kw_only=True)
class AxisPolicyConfig:
    """Settings of ``self_tuning_axis``.

    law: Eqs. 3.5–3.7's gains and bounds. regions: the expectancy regions (I_field).
    tool_offset: m, the point tested against the regions, in the EE frame. k_initial: N/m,
    the starting diagonal (None: k_min on each axis). tank: None (default; the thesis used no
    tank with this version: lifting a load by stiffening is work the robot must do, ½ K ΔX² of
    the order of joules, which a passivity tank would refuse) or TankParams (K_const ≤ k_min).
    harvest_zeta: the ζ of the unit-mass damping 2ζ√K the tank assumes when the core passes
    no rendered damping.
    """

    law: AxisTuningParams = field(default_factory=AxisTuningParams)
    regions: ExpectancyField = field(default_factory=ExpectancyField)
    tool_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    k_initial: tuple[float, float, float] | None = None
    tank: TankParams | None = None
    harvest_zeta: float = 0.7

    def __post_init__(self) -> None:
        if self.tank is not None and self.tank.k_const > self.law.k_min:
            raise ValueError("tank.k_const must be <= law.k_min (K′ = K − K_const is PSD)")
        if self.k_initial is not None:
            k = np.array(self.k_initial, dtype=np.float64)
            if k.shape != (3,) or np.any(k < self.law.k_min) or np.any(k > self.law.k_max):
                raise ValueError("k_initial: three values within [k_min, k_max] N/m")


class SelfTuningAxisPolicy(_SelfTuningBase):
    """Self-tuning along the Cartesian axes (§3.2.1).

    Inside I_e the diagonal K_c follows Eqs. 3.5–3.7 (:func:`axis_update`); outside it is kept
    (Fig. 3.7: K_c,z stays at its picked value during "Move away", whatever the disturbance).
    The rotational block is the constant k_rot. Damping: the core's Eq. 3.8 (no hint).
    """

    name = "self_tuning_axis"

    def __init__(self, config: AxisPolicyConfig | None = None) -> None:
        c = config or AxisPolicyConfig()
        super().__init__(c.regions, c.tool_offset, c.law.force_window, c.tank, c.law.k_rot)
        self.cfg = c
        self.k = np.zeros(3)
        self._k_new = np.zeros(3)
        self._kp_prop = np.zeros((3, 3))
        self._kp_out = np.zeros((3, 3))
        self.reset()

    def reset(self) -> None:
        c = self.cfg
        self.k[:] = c.law.k_min if c.k_initial is None else np.array(c.k_initial)
        self._force.reset()
        self._write()

    def _write(self) -> None:
        out = self.output
        s = out.stiffness
        s[:3, :3] = 0.0
        s[0, 0], s[1, 1], s[2, 2] = self.k
        tel = out.telemetry
        tel.k_axes[:] = self.k
        d = self._harvest_d
        d[:] = 0.0
        z2 = 2.0 * self.cfg.harvest_zeta
        d[0, 0], d[1, 1], d[2, 2] = z2 * np.sqrt(self.k)

    def step(self, inp: PolicyInputs) -> PolicyOutput:
        c = self.cfg
        i_e, _ = self._sense(inp)
        tank = self.tank
        if tank is not None:
            self._account(inp, tank.params.k_const)
        tel = self.output.telemetry
        tel.delta_p = math.nan
        if i_e:
            k_new = axis_update(
                self.k,
                self._dx,
                tel.delta_f,
                inp.f_ext[:3],
                c.law.delta_t or inp.dt,
                c.law,
                out=self._k_new,
            )
            if tank is not None:
                kc = tank.params.k_const
                prop = self._kp_prop
                prop[:] = 0.0
                prop[0, 0], prop[1, 1], prop[2, 2] = k_new - kc
                kp = tank.gate(prop, self._xt, out=self._kp_out)
                k_new[:] = np.diagonal(kp) + kc
                tel.tank_withheld = tank.last_withheld
            self.k[:] = k_new
        elif tank is not None:  # K is held: keep authorising the same K′
            tel.tank_withheld = False
        self._write()
        return self._finish()


@dataclass(frozen=True, kw_only=True)
class VectorPolicyConfig:
    """Settings of ``self_tuning_vector``.

    law: Algorithm 1's gains and bounds. regions: the expectancy regions; each region is one
    material. tool_offset: m, EE frame: the point tested against the regions (the tip of the
    thesis' 27 cm stick). tank: the energy tank (K_const = k_min) or None. ceiling_p: p of
    Eq. 3.25 (0.3), applied in a region whose k_st was learned. slope: the force-trend fault
    detector, or None. learn: store the largest k_st of a first visit to a region ("Exploration")
    as that region's k_st,exploration.
    """

    law: VectorTuningParams = field(default_factory=VectorTuningParams)
    regions: ExpectancyField = field(default_factory=ExpectancyField)
    tool_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tank: TankParams | None = field(default_factory=TankParams)
    ceiling_p: float = 0.3
    slope: SlopeParams | None = field(default_factory=SlopeParams)
    learn: bool = True

    def __post_init__(self) -> None:
        if self.tank is not None and self.tank.k_const != self.law.k_min:
            raise ValueError("tank.k_const must equal law.k_min (K′ = (k_st − k_min) P̂P̂ᵀ)")
        stiffness_ceiling(self.law.k_min, self.ceiling_p)  # validates p


class SelfTuningVectorPolicy(_SelfTuningBase):
    """Self-tuning along the motion vector (§3.2.2, Algorithm 1) with the tank and the faults.

    Each tick: P = X_d,t − X_d,t−1 (3.9) gives P̂ (kept from the last tick that moved by more
    than ``min_motion``; none before the first motion). Inside I_e, without a fault and with a
    direction, k_st follows :func:`vector_update` while the target moves (while it rests there
    is no motion vector: K keeps the last direction and k_st is held, so a pause in the
    trajectory changes nothing, and a lag left over from a previous motion, e.g. the dunk
    into a material, is not learned along a stale direction), then the tank may cut an increase
    (:meth:`EnergyTank.gate_along`), and K_c = U Σ_k Uᵀ (3.13, 3.15), D_c = U Σ_d Uᵀ (3.14,
    3.16). Outside I_e (or faulted, or before any motion) K_c = k_min I and k_st = k_min.

    Regions as materials (Table 3.1): entering a region the policy has not learned starts k_st
    at k_min ("Exploration") and, on leaving, stores the largest k_st reached there. Entering a
    learned region starts k_st at the stored value ("Task") and arms the ceiling of Eq. 3.25;
    exceeding it is a fault. While I_task is on, the slope of F_ext · P̂ over the last 0.5 s
    is checked against m_fault (a fault too). A fault latches: the output stays at k_min I
    until :meth:`clear_fault`.
    """

    name = "self_tuning_vector"

    def __init__(self, config: VectorPolicyConfig | None = None) -> None:
        c = config or VectorPolicyConfig()
        super().__init__(c.regions, c.tool_offset, c.law.force_window, c.tank, c.law.k_rot)
        self.cfg = c
        self.memory: dict[str, float] = {}
        """Learned k_st,exploration per region name (N/m); editable (e.g. loaded)."""
        self.k_st = c.law.k_min
        self.p_hat = np.full(3, math.nan)
        self._frame = np.eye(3)
        self.fault: FaultEvent | None = None
        self._slope = ForceSlopeDetector(c.slope) if c.slope is not None else None
        self._kc = np.zeros((3, 3))
        self._dc = np.zeros((3, 3))
        self._p = np.zeros(3)
        self._key: tuple[bool, float, float, float, float] | None = None
        self._key_unset = True
        self.output.damping = np.diag([0.0] * 3 + [2.0 * c.law.zeta * math.sqrt(c.law.k_rot)] * 3)
        self.reset()

    # ---------------------------------------------------------------- state
    def reset(self) -> None:
        law = self.cfg.law
        self.k_st = law.k_min
        self._has_dir = False
        self.p_hat[:] = math.nan
        self._region: str | None = None  # region of the current I_e visit
        self._exploring = False
        self._visit_max = law.k_min
        self._ceiling = math.inf
        self._force.reset()
        if self._slope is not None:
            self._slope.reset()
        if self.tank is not None:
            self.tank.release()
        self._key_unset = True
        self._write(active=False)

    @property
    def frame(self) -> F:
        """U of Eq. 3.13 for the current P̂ (:func:`motion_frame`; identity before the first
        motion). K_c and D_c do not depend on U's 2nd and 3rd columns."""
        if not self._has_dir:
            return np.eye(3)
        return motion_frame(self.p_hat, out=self._frame)

    @property
    def faulted(self) -> bool:
        return self.fault is not None

    def clear_fault(self) -> None:
        self.fault = None
        self.output.telemetry.faulted = False
        if self._slope is not None:
            self._slope.reset()

    def forget(self, region: str) -> None:
        """Drop a learned region (its next visit explores again)."""
        self.memory.pop(region, None)

    # ----------------------------------------------------------------- tick
    def step(self, inp: PolicyInputs) -> PolicyOutput:
        law = self.cfg.law
        out = self.output
        out.fault = None
        tel = out.telemetry
        i_e, region = self._sense(inp)
        if self.tank is not None:
            self._account(inp, law.k_min)
        moving = False
        if inp.has_prev:  # P of Eq. 3.9 and its direction
            p = self._p
            np.subtract(inp.target_pos, inp.target_pos_prev, out=p)
            n = math.sqrt(float(p @ p))
            if n > law.min_motion:
                np.multiply(p, 1.0 / n, out=self.p_hat)
                self._has_dir = True
                moving = True
        self._visit(i_e and not self.faulted, region)
        self._check_slope(inp)
        active = i_e and self._has_dir and not self.faulted
        tel.tank_withheld = False
        if active:
            dp = abs(float(self._dx @ self.p_hat))
            dfp = float(tel.delta_f @ self.p_hat)
            tel.delta_p, tel.delta_f_p = dp, dfp
            k = self.k_st
            if moving:  # no motion, no motion vector: k_st is held while the target rests
                k = vector_update(k, dp, dfp, law.delta_t or inp.dt, law)
            if self.tank is not None:
                k = law.k_min + self.tank.gate_along(self.p_hat, k - law.k_min, self._xt)
                tel.tank_withheld = self.tank.last_withheld
            self.k_st = k
            self._visit_max = max(self._visit_max, k)
            if k > self._ceiling:
                self._raise(inp.t, FaultKind.STIFFNESS_CEILING, k, self._ceiling, self._region)
                active = False
        else:
            tel.delta_p = tel.delta_f_p = math.nan
            if self.tank is not None:
                self.tank.release()  # K′ = 0: a decrease, always affordable
        if not active and (not i_e or self.faulted):
            self.k_st = law.k_min
        self._write(active)
        return out

    def _visit(self, inside: bool, region: str | None) -> None:
        """Start/end a region visit on the edges of I_e (or a change of region)."""
        law, c = self.cfg.law, self.cfg
        current = region if inside else None
        if current == self._region:
            return
        if self._region is not None and self._exploring and c.learn:
            self.memory[self._region] = self._visit_max
        self._region = current
        self._exploring = False
        self._ceiling = math.inf
        self.k_st = law.k_min
        if current is None:
            return
        learned = self.memory.get(current)
        if learned is None:
            self._exploring = True
            self._visit_max = law.k_min
        else:
            self.k_st = min(max(learned, law.k_min), law.k_max)
            self._ceiling = stiffness_ceiling(learned, c.ceiling_p)
            self._visit_max = self.k_st

    def _check_slope(self, inp: PolicyInputs) -> None:
        det = self._slope
        if det is None:
            return
        if not inp.i_task or self.faulted:
            det.reset()
            return
        if not self._has_dir:
            return
        f_along = float(inp.f_ext[:3] @ self.p_hat)
        if det.push(inp.t, f_along):
            self._raise(inp.t, FaultKind.FORCE_SLOPE, det.slope, det.params.m_fault, self._region)
        self.output.telemetry.force_slope = det.slope

    def _raise(
        self, t: float, kind: FaultKind, value: float, threshold: float, region: str | None
    ) -> None:
        if self.fault is not None:
            return
        self.fault = FaultEvent(t=t, kind=kind, value=value, threshold=threshold, region=region)
        self.output.fault = self.fault
        self.output.telemetry.faulted = True
        self._exploring = False  # a faulty visit teaches nothing
        if self.tank is not None:
            self.tank.release()

    def _write(self, active: bool) -> None:
        """Compose K_c, D_c (and the telemetry) unless nothing they depend on changed; sets
        ``output.changed``."""
        law = self.cfg.law
        out = self.output
        tel = out.telemetry
        tel.k_st = self.k_st if active else law.k_min
        ph = self.p_hat
        key = (active, self.k_st, float(ph[0]), float(ph[1]), float(ph[2])) if active else None
        out.changed = key != self._key or self._key_unset
        self._key, self._key_unset = key, False
        if not out.changed:
            return
        kc, dc = self._kc, self._dc
        if active:
            along_direction(ph, self.k_st, law.k_min, kc)
            along_direction(ph, 2.0 * law.zeta * math.sqrt(self.k_st), law.d_min, dc)
        else:
            kc[:] = 0.0
            dc[:] = 0.0
            for i in range(3):
                kc[i, i] = law.k_min
                dc[i, i] = law.d_min
        out.stiffness[:3, :3] = kc
        damping = out.damping
        assert damping is not None
        damping[:3, :3] = dc
        np.copyto(self._harvest_d, dc)
        tel.k_axes[:] = np.diagonal(kc)
        tel.p_hat[:] = ph


# ----------------------------------------------------------------------------- factory
def make_policy(name: str, **settings: Any) -> StiffnessPolicy:
    """A policy by name (:data:`POLICY_NAMES`). Settings: ``constant``: ``stiffness`` (6, 6);
    ``self_tuning_axis``: ``config`` (:class:`AxisPolicyConfig`); ``self_tuning_vector``:
    ``config`` (:class:`VectorPolicyConfig`); ``operator``: none."""
    if name == "operator":
        if settings:
            raise ValueError(f"operator policy takes no settings, got {sorted(settings)}")
        return OperatorPolicy()
    if name == "constant":
        return ConstantPolicy(**settings)
    if name == "self_tuning_axis":
        return SelfTuningAxisPolicy(**settings)
    if name == "self_tuning_vector":
        return SelfTuningVectorPolicy(**settings)
    raise ValueError(f"unknown stiffness policy {name!r} (one of {', '.join(POLICY_NAMES)})")
