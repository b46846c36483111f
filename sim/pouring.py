"""Glove-box pouring (thesis §4.1.2, Figs. 4.13–4.15): a flow model of the beakers' contents
and the scale that weighs what is poured. MuJoCo and NumPy only.

**The flow model** (per beaker, every step, right after ``mj_step2``; ``sim/SCENARIOS.md``):

- A beaker is a cylinder of inner radius R and depth H with a start content (custom numeric
  ``<beaker>_pour`` = R m, H m, content kg) whose mouth is the site ``<beaker>_mouth`` (z axis
  out of the mouth). Its content of density ρ (numeric ``pour_density``, kg/m³) is the child
  body ``<beaker>_content`` (frame at the inner bottom): a rigid point of the beaker whose mass,
  centre of mass (on the axis at half the upright fill height) and inertia (a solid cylinder of
  that fill) are rewritten in the model whenever the content changes, so the physics carries it
  (the hand feels it, the scale's sensor weighs it).
- Tilt θ = angle between the beaker's axis and world up. The free surface stays horizontal;
  the beaker holds at most V_max(θ), the volume below the horizontal plane through the lowest
  rim point (the lip): V_max = (H − R tan θ) S0 − tan θ S1 with S0, S1 the chord integrals over
  y ∈ [−R, y*], y* = min(R, H/tan θ − R) (:func:`retained_volume`); the *fill angle* is the θ
  where V_max = V.
- Above it, the surface stands h above the lip, where the beaker extended past its rim would
  hold V below that plane (:func:`head_above_lip`; h ≈ (V − V_max)/A_s for small excesses,
  A_s = S0 / cos θ the free surface's area), and the content flows over the rim as over a
  sharp-crested weir whose crest is the rim:
  Q = (2/3) C_d √(2g) ∫ max(0, h − Δ(φ))^{3/2} R dφ, Δ(φ) = R (1 − cos φ) sin θ the rim's
  height above the lip at angle φ from it (C_d = 0.6, numeric ``pour_discharge``). It is
  Torricelli's √(2 g h) integrated over the wetted rim: Q ∝ h² near the lip (√(2R/sin θ)), and
  (2/3) C_d √(2g) 2πR h^{3/2} for a level rim. Explicit Euler over the 1 ms step, never taking
  the content below V_max(θ). Beyond 89.5° nothing is held and the rim flows as at 89.5°.
- The outflow leaves the lip with the lip's velocity (the beaker's rigid motion) plus the
  critical-flow speed √(2 g h / 3) outwards and falls ballistically. If its path crosses the
  mouth disc of another upright beaker (axis within 25° of vertical) it is added to that
  beaker's content after the fall time, and the stream's momentum flux (the arriving mass times
  its velocity at the content's surface, per step) is applied to that content as a force
  (``xfrc_applied``) for one step; otherwise it is spilled (counted). Mass is conserved exactly:
  Σ contents + in flight + spilled = the total.

**The scale**: a static body ``scale_pan`` on the static ``scale`` body, with a MuJoCo force
sensor ``scale_force`` on its site ``scale_site``: the force the scale's base exerts on the pan,
i.e. the pan's weight plus every contact on it (the beaker standing on it, which carries its
content and the stream's impact). :meth:`Scale.reading` = (f_z / g) − m_pan − tare.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

BEAKERS_TEXT = "pour_beakers"
DENSITY_NUMERIC = "pour_density"
DISCHARGE_NUMERIC = "pour_discharge"
#: Water, kg/m³.
DEFAULT_DENSITY = 1000.0
#: Sharp-crested weir discharge coefficient.
DEFAULT_DISCHARGE = 0.6
#: A beaker receives a stream only if its axis is within this angle of vertical [rad].
RECEIVER_MAX_TILT = np.deg2rad(25.0)
#: Tilt beyond which the beaker holds nothing and the weir is evaluated at this angle [rad].
MAX_WEIR_TILT = np.deg2rad(89.5)
SCALE_SENSOR = "scale_force"
SCALE_PAN = "scale_pan"

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(24)


# ------------------------------------------------------------------ geometry (pure)
def _chords(R: float, y: float) -> tuple[float, float]:
    """S0 = ∫_{-R}^{y} 2√(R²−s²) ds and S1 = ∫_{-R}^{y} s 2√(R²−s²) ds."""
    y = min(max(y, -R), R)
    r = math.sqrt(max(R * R - y * y, 0.0))
    s0 = y * r + R * R * math.asin(y / R) + R * R * math.pi / 2.0
    s1 = -(2.0 / 3.0) * r**3
    return s0, s1


def retained_volume(R: float, H: float, theta: float) -> float:
    """Largest volume [m³] a cylinder (inner radius R, depth H) tilted by ``theta`` from
    vertical holds without spilling: the part below the horizontal plane through the lip."""
    if theta <= 0.0:
        return math.pi * R * R * H
    if theta >= math.pi / 2:
        return 0.0
    t = math.tan(theta)
    s0, s1 = _chords(R, H / t - R)
    return max((H - R * t) * s0 - t * s1, 0.0)


def surface_area(R: float, H: float, theta: float) -> float:
    """Area [m²] of the free surface through the lip at tilt ``theta`` (< π/2)."""
    if theta <= 0.0:
        return math.pi * R * R
    t = math.tan(theta)
    s0, _ = _chords(R, H / t - R)
    return s0 / math.cos(theta)


def fill_angle(R: float, H: float, volume: float) -> float:
    """The tilt [rad] at which a content of ``volume`` m³ reaches the lip (bisection)."""
    if volume <= 0.0:
        return math.pi / 2
    if volume >= retained_volume(R, H, 0.0):
        return 0.0
    lo, hi = 0.0, math.pi / 2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if retained_volume(R, H, mid) > volume:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def head_above_lip(R: float, H: float, theta: float, volume: float) -> float:
    """Height [m] of the free surface above the lip when ``volume`` m³ exceeds what the tilted
    beaker holds: the plane whose volume below it, in the beaker extended past its rim, is
    ``volume`` (Newton on retained_volume(R, H + h / cos θ, θ) = volume; its derivative is that
    plane's area). 0 if nothing exceeds. ``theta`` < π/2."""
    c = math.cos(theta)
    v0 = retained_volume(R, H, theta)
    if volume <= v0:
        return 0.0
    h = (volume - v0) / surface_area(R, H, theta)
    for _ in range(12):
        Hh = H + h / c
        f = retained_volume(R, Hh, theta) - volume
        step = f / surface_area(R, Hh, theta)
        h = max(h - step, 0.5 * h)
        if abs(step) <= 1e-12 + 1e-9 * h:
            break
    return h


def weir_flow(R: float, theta: float, head: float, cd: float, g: float) -> float:
    """Outflow [m³/s] over the rim of radius R tilted by ``theta`` with the surface ``head`` m
    above the lip: (2/3) cd √(2g) ∫ max(0, head − R (1 − cos φ) sin θ)^{3/2} R dφ."""
    if head <= 0.0:
        return 0.0
    k = (2.0 / 3.0) * cd * np.sqrt(2.0 * g) * R
    s = R * float(np.sin(max(theta, 0.0)))
    # the wetted arc: |φ| <= φ_max with R (1 − cos φ_max) sin θ = head
    phi_max = np.pi if s <= head / 2.0 else float(np.arccos(1.0 - head / s))
    phi = phi_max * _GAUSS_X
    depth = np.maximum(head - s * (1.0 - np.cos(phi)), 0.0)
    return float(k * phi_max * (_GAUSS_W @ depth**1.5))


# ------------------------------------------------------------------------ model
@dataclass
class _Beaker:
    name: str
    body: int
    content: int
    mouth: int
    geom: int  # the content's visual geom, or -1
    R: float
    H: float
    mass: float  # kg of content now
    mass0: float
    rate: float = 0.0  # kg/s out over the last step


@dataclass(order=True)
class _Packet:
    arrival: float
    seq: int  # emission order: ties in arrival keep it
    target: int = field(compare=False)
    mass: float = field(compare=False)
    velocity: np.ndarray = field(compare=False)  # at the receiving content's surface, world


class PourModel:
    """The beakers' contents and the flow between them (see the module docstring).

    Readings: :meth:`content` (kg), :meth:`tilt`, :meth:`fill_angle` (rad), :meth:`flow_rate`
    (kg/s out of a beaker in the last step), :meth:`in_flight`, :meth:`spilled`, :meth:`total`
    (kg). Setup: :meth:`set_content`.
    """

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData, names: tuple[str, ...]) -> None:
        self.model, self.data = m, d
        rho = _numeric(m, DENSITY_NUMERIC)
        cd = _numeric(m, DISCHARGE_NUMERIC)
        #: kg/m³
        self.density = DEFAULT_DENSITY if rho is None else float(rho[0])
        #: weir discharge coefficient
        self.discharge = DEFAULT_DISCHARGE if cd is None else float(cd[0])
        if not (self.density > 0 and 0 < self.discharge <= 1):
            raise ValueError("pour_density must be > 0 and pour_discharge in (0, 1]")
        self.g = float(-m.opt.gravity[2])
        self.beakers: list[_Beaker] = []
        for n in names:
            geo = _numeric(m, f"{n}_pour")
            if geo is None or geo.size != 3 or not (np.all(geo[:2] > 0) and geo[2] >= 0):
                raise ValueError(
                    f"custom numeric {n}_pour (inner radius m, depth m > 0, content kg >= 0) needed"
                )
            ids = (
                mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n),
                mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{n}_content"),
                mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{n}_mouth"),
            )
            if min(ids) < 0:
                raise KeyError(f"beaker {n!r} needs bodies {n}, {n}_content and site {n}_mouth")
            body, content, mouth = (int(i) for i in ids)
            if int(m.body_parentid[content]) != body:
                raise ValueError(f"{n}_content must be a child of {n}")
            geom = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{n}_content"))
            # the start content from the numeric, not from body_mass: the model's masses are
            # rewritten while pouring and the model may be shared by later worlds
            R, H, m0 = (float(x) for x in geo)
            if m0 / self.density > np.pi * R * R * H * (1 + 1e-9):
                raise ValueError(f"{n}: initial content exceeds the beaker's volume")
            self.beakers.append(_Beaker(n, body, content, mouth, geom, R, H, m0, m0))
        self._index = {b.name: i for i, b in enumerate(self.beakers)}
        self._queue: list[_Packet] = []  # a heap on arrival time
        self._seq = 0
        self._spilled = 0.0
        self._total = sum(b.mass for b in self.beakers)
        self._impact = np.zeros((len(self.beakers), 3))
        self._impact_on = np.zeros(len(self.beakers), dtype=bool)
        self._dirty = np.zeros(len(self.beakers), dtype=bool)
        self._hits = np.zeros(len(self.beakers), dtype=bool)
        for i in range(len(self.beakers)):
            self._write(i)

    @classmethod
    def from_model(cls, m: mujoco.MjModel, d: mujoco.MjData) -> PourModel | None:
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXT, BEAKERS_TEXT)
        if i < 0:
            return None
        adr, size = int(m.text_adr[i]), int(m.text_size[i])
        raw = bytes(m.text_data[adr : adr + size]).split(b"\0")[0].decode()
        names = tuple(raw.split())
        if not names:
            return None
        return cls(m, d, names)

    # ------------------------------------------------------------ hooks
    def reset(self) -> None:
        for i, b in enumerate(self.beakers):
            b.mass = b.mass0
            b.rate = 0.0
            self._write(i)
        self._queue.clear()
        self._seq = 0
        self._spilled = 0.0
        self._total = sum(b.mass for b in self.beakers)
        self._impact[:] = 0.0
        self._impact_on[:] = False
        for b in self.beakers:
            self.data.xfrc_applied[b.content] = 0.0

    def before_step(self) -> None:
        return None

    def after_step2(self) -> None:
        """Flow over the step just taken (its start kinematics), arrivals, the stream's force."""
        m, d = self.model, self.data
        dt = float(m.opt.timestep)
        t_end = float(d.time)  # mj_step2 has advanced the clock
        self._dirty[:] = False
        for i, b in enumerate(self.beakers):
            b.rate = 0.0
            if b.mass <= 0.0:
                continue
            theta = self._tilt(b)
            V = b.mass / self.density
            # beyond 89.5 deg (mouth sideways or down) nothing is held and the rim flow is
            # that of 89.5 deg
            th = min(theta, MAX_WEIR_TILT)
            Vmax = 0.0 if theta >= MAX_WEIR_TILT else retained_volume(b.R, b.H, theta)
            if V <= Vmax:
                continue
            head = head_above_lip(b.R, b.H, th, V)
            dV = min(weir_flow(b.R, th, head, self.discharge, self.g) * dt, V - Vmax)
            dm = min(dV * self.density, b.mass)
            if dm <= 0.0:
                continue
            b.mass -= dm
            b.rate = dm / dt
            self._dirty[i] = True
            self._emit(i, b, theta, head, dm, t_end)
        # arrivals
        self._impact[:] = 0.0
        hits = self._hits
        hits[:] = False
        q = self._queue
        while q and q[0].arrival <= t_end + 1e-12:
            pk = heapq.heappop(q)
            self.beakers[pk.target].mass += pk.mass
            self._dirty[pk.target] = True
            self._impact[pk.target] += pk.mass * pk.velocity / dt
            hits[pk.target] = True
        for i, b in enumerate(self.beakers):
            if self._dirty[i]:
                self._write(i)
            hit = bool(hits[i])
            if hit or self._impact_on[i]:
                d.xfrc_applied[b.content, :3] = self._impact[i]
                d.xfrc_applied[b.content, 3:] = 0.0
                self._impact_on[i] = hit

    # --------------------------------------------------------- internals
    def _axis(self, b: _Beaker) -> np.ndarray:
        return self.data.site_xmat[b.mouth].reshape(3, 3)[:, 2]

    def _tilt(self, b: _Beaker) -> float:
        return math.acos(max(-1.0, min(1.0, float(self._axis(b)[2]))))

    def _emit(self, i: int, b: _Beaker, theta: float, head: float, dm: float, t: float) -> None:
        """Send ``dm`` kg from beaker i's lip: into the first beaker its path crosses, or spill."""
        m, d = self.model, self.data
        a = self._axis(b)
        down = np.array([0.0, 0.0, -1.0]) - a * (-a[2])  # world down projected on the rim plane
        n = float(np.linalg.norm(down))
        if n < 1e-9:  # upright and overfull: any rim point; take the body's x axis
            down = d.site_xmat[b.mouth].reshape(3, 3)[:, 0].copy()
        else:
            down /= n
        lip = d.site_xpos[b.mouth] + b.R * down
        vel = np.empty(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b.body, vel, 0)
        w_cross_r = np.empty(3)
        mujoco.mju_cross(w_cross_r, vel[:3], lip - d.xpos[b.body])
        v = vel[3:] + w_cross_r
        out = np.array([down[0], down[1], 0.0])
        no = float(np.linalg.norm(out))
        if no > 1e-9:
            v = v + np.sqrt(2.0 * self.g * head / 3.0) * out / no
        best: tuple[float, int, np.ndarray] | None = None
        for k, r in enumerate(self.beakers):
            if k == i or self._tilt(r) > RECEIVER_MAX_TILT:
                continue
            c = d.site_xpos[r.mouth]
            drop = lip[2] - c[2]
            disc = v[2] * v[2] + 2.0 * self.g * drop
            if disc < 0.0:
                continue  # the stream never comes down to that mouth
            tf = (v[2] + np.sqrt(disc)) / self.g
            if tf <= 0.0:
                continue
            xy = lip[:2] + v[:2] * tf
            if float(np.hypot(*(xy - c[:2]))) > r.R:
                continue
            if best is None or c[2] > d.site_xpos[self.beakers[best[1]].mouth][2]:
                # velocity at the content's surface (fill level, upright approximation)
                level = c[2] - r.H + min(r.mass / self.density / (np.pi * r.R**2), r.H)
                vz_mouth = v[2] - self.g * tf
                vz = -np.sqrt(vz_mouth * vz_mouth + 2.0 * self.g * max(c[2] - level, 0.0))
                best = (tf, k, np.array([v[0], v[1], vz]))
        if best is None:
            self._spilled += dm
            return
        self._seq += 1
        heapq.heappush(self._queue, _Packet(t + best[0], self._seq, best[1], dm, best[2]))

    def _write(self, i: int) -> None:
        """Content i's mass, CoM, inertia and visual fill into the model."""
        m = self.model
        b = self.beakers[i]
        fill = min(b.mass / self.density / (np.pi * b.R * b.R), b.H)
        m.body_mass[b.content] = b.mass
        m.body_ipos[b.content] = (0.0, 0.0, fill / 2.0)
        ixx = b.mass * (3.0 * b.R * b.R + fill * fill) / 12.0
        m.body_inertia[b.content] = (ixx, ixx, b.mass * b.R * b.R / 2.0)
        if b.geom >= 0:
            m.geom_size[b.geom, 1] = max(fill / 2.0, 1e-5)
            m.geom_pos[b.geom, 2] = max(fill / 2.0, 1e-5)

    # ---------------------------------------------------------- readings
    def _b(self, name: str) -> _Beaker:
        if name not in self._index:
            raise KeyError(f"{name!r} is not a beaker of this scene ({sorted(self._index)})")
        return self.beakers[self._index[name]]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.beakers)

    def content(self, name: str) -> float:
        """Mass [kg] in beaker ``name`` now."""
        return self._b(name).mass

    def set_content(self, name: str, kg: float) -> None:
        """Put ``kg`` in beaker ``name`` (setup; the total changes by the difference)."""
        b = self._b(name)
        if not (np.isfinite(kg) and kg >= 0.0):
            raise ValueError("content must be a finite mass >= 0 kg")
        if kg / self.density > np.pi * b.R * b.R * b.H * (1 + 1e-9):
            raise ValueError(f"{kg} kg does not fit in {name}")
        self._total += kg - b.mass
        b.mass = float(kg)
        self._write(self._index[name])

    def tilt(self, name: str) -> float:
        """Angle [rad] between beaker ``name``'s axis and world up."""
        return self._tilt(self._b(name))

    def fill_angle(self, name: str) -> float:
        """The tilt [rad] at which beaker ``name`` starts to pour with its content now."""
        b = self._b(name)
        return fill_angle(b.R, b.H, b.mass / self.density)

    def flow_rate(self, name: str) -> float:
        """Mass flow [kg/s] out of beaker ``name`` in the last step."""
        return self._b(name).rate

    def in_flight(self) -> float:
        """Mass [kg] that has left a lip and not yet reached a beaker."""
        return float(sum(p.mass for p in self._queue))

    def spilled(self) -> float:
        """Mass [kg] poured past every beaker since the reset."""
        return self._spilled

    def total(self) -> float:
        """The conserved total [kg]: Σ contents + in flight + spilled."""
        return self._total


def _numeric(m: mujoco.MjModel, name: str) -> np.ndarray | None:
    i = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, name))
    if i < 0:
        return None
    adr, n = int(m.numeric_adr[i]), int(m.numeric_size[i])
    vals = np.array(m.numeric_data[adr : adr + n], dtype=float)
    if not np.all(np.isfinite(vals)):
        raise ValueError(f"custom numeric {name!r} is not finite")
    return vals


class Scale:
    """The scale: a force sensor between the scale's base and its pan (see the module).

    :meth:`gross` is the mass [kg] on the pan, f_z / g − m_pan (the pan's own mass is the
    factory zero); :meth:`reading` subtracts the tare (:meth:`tare`: zero it with what stands on
    it now, e.g. the empty beaker, as the thesis' user does). Raw, unfiltered, 1 kHz: contact
    transients and the stream's impact show, as on a real load cell.
    """

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        self.model, self.data = m, d
        s = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, SCALE_SENSOR))
        pan = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, SCALE_PAN))
        if s < 0 or pan < 0:
            raise KeyError("scale needs body scale_pan and force sensor scale_force")
        if int(m.sensor_type[s]) != mujoco.mjtSensor.mjSENS_FORCE:
            raise ValueError("scale_force must be a force sensor")
        if int(m.body_weldid[pan]) != 0:
            raise ValueError("scale_pan must be static (welded to the world)")
        self._fz = int(m.sensor_adr[s]) + 2
        self.site = int(m.sensor_objid[s])
        #: kg, the pan's own mass (the factory zero)
        self.pan_mass = float(m.body_subtreemass[pan])
        self.g = float(-m.opt.gravity[2])
        self._tare = 0.0

    @classmethod
    def from_model(cls, m: mujoco.MjModel, d: mujoco.MjData) -> Scale | None:
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, SCALE_SENSOR) < 0:
            return None
        return cls(m, d)

    def reset(self) -> None:
        self._tare = 0.0

    def gross(self) -> float:
        """Mass [kg] standing on the pan (the last step's sensor value)."""
        return float(self.data.sensordata[self._fz]) / self.g - self.pan_mass

    def tare(self) -> None:
        """Zero the reading with the load on the pan now."""
        self._tare = self.gross()

    def reading(self) -> float:
        """Net mass [kg]: gross minus the tare."""
        return self.gross() - self._tare

    @property
    def tare_mass(self) -> float:
        return self._tare
