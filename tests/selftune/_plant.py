"""An offline plant for the self-tuning policies: the EE as a point mass under the impedance
law, with the core's stiffness filter and Eq. 3.8 damping, and a prescribed external force.

m ẍ = −K_r (x − x_d) − D_r (ẋ − ẋ_d) + F_ext(t, x, ẋ)

K_r follows the policy's target through the core's first-order filter (τ = 50 ms); D_r is
Eq. 3.8 with Λ = m I, i.e. 2ζ√m K_r^½. Semi-implicit Euler at the policy's rate. The damping
acts on ẋ − ẋ_d (the trajectory's velocity is fed forward), as Eq. 3.27 assumes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robot_side.controllers.expectancy import ExpectancyField
from robot_side.controllers.stiffness import FilteredStiffness, sqrtm_spd
from robot_side.controllers.stiffness_policy import PolicyInputs, StiffnessPolicy

F = NDArray[np.float64]
Force = Callable[[float, F, F], F]


def spd_sqrt(k: F) -> F:
    """K^½ (a diagonal K without an eigendecomposition)."""
    d = np.diagonal(k)
    if np.array_equal(k, np.diag(d)):
        return np.diag(np.sqrt(d))
    return sqrtm_spd(k)


def min_jerk(t: float, t0: float, duration: float, a: F, b: F) -> tuple[F, F]:
    """Position and velocity of a minimum-jerk move from a to b starting at t0."""
    s = min(max((t - t0) / duration, 0.0), 1.0)
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration if 0.0 < s < 1.0 else 0.0
    return a + (b - a) * pos, (b - a) * vel


@dataclass
class Trace:
    t: list[float] = field(default_factory=list)
    x: list[F] = field(default_factory=list)
    xd: list[F] = field(default_factory=list)
    f: list[F] = field(default_factory=list)
    k: list[F] = field(default_factory=list)
    k_st: list[float] = field(default_factory=list)
    dp: list[float] = field(default_factory=list)
    tank: list[float] = field(default_factory=list)
    i_e: list[bool] = field(default_factory=list)

    def arrays(self) -> dict[str, F]:
        return {k: np.array(v) for k, v in self.__dict__.items()}


def run(
    policy: StiffnessPolicy,
    target: Callable[[float], tuple[F, F]],
    force: Force,
    duration: float,
    i_task: Callable[[float], bool] = lambda t: True,
    mass: float = 3.0,
    zeta: float = 0.7,
    dt: float = 1e-3,
    x0: F | None = None,
    pass_rendered: bool = True,
) -> Trace:
    """Simulate ``duration`` s; returns the trace (every tick)."""
    xd, vd = target(0.0)
    x = np.array(xd if x0 is None else x0, dtype=np.float64)
    v = np.zeros(3)
    inp = PolicyInputs()
    k_filt = FilteredStiffness(np.diag([500.0] * 3 + [50.0] * 3), tau=0.05)
    tr = Trace()
    f = np.zeros(3)
    rot = np.eye(3)
    d_r = np.zeros((6, 6))
    n = int(round(duration / dt))
    first = True
    for i in range(n):
        t = i * dt
        xd, vd = target(t)
        inp.update(t, dt, x, rot, xd, rot, np.concatenate([f, np.zeros(3)]), i_task(t))
        if pass_rendered:
            inp.k_rendered = k_filt.current
            inp.d_rendered = d_r
        out = policy.step(inp)
        if first:
            k_filt.reset(out.stiffness)
            first = False
        elif out.changed:
            k_filt.set_target(out.stiffness)
        k_filt.update(dt)
        K = k_filt.current[:3, :3]
        D = 2.0 * zeta * np.sqrt(mass) * spd_sqrt(K)
        d_r[:3, :3] = D
        f = force(t, x, v)
        acc = (-K @ (x - xd) - D @ (v - vd) + f) / mass
        v = v + dt * acc
        x = x + dt * v
        tel = out.telemetry
        tr.t.append(t)
        tr.x.append(x.copy())
        tr.xd.append(np.array(xd))
        tr.f.append(f.copy())
        tr.k.append(out.stiffness[:3, :3].copy())
        tr.k_st.append(tel.k_st)
        tr.dp.append(tel.delta_p)
        tr.tank.append(tel.tank_energy)
        tr.i_e.append(tel.i_e)
    return tr


# --------------------------------------------------------------------- material exploration
STROKE_LENGTH = 0.18
"""m: the thesis' exploration stroke along x (§3.3.2)."""
STROKE_TIME = 8.0
"""s: the nominal stroke's duration (minimum jerk), chosen here: the thesis gives none. Slow
enough that the drag's rise while accelerating (c × a_max, a_max = 5.77 L / T²) stays well
inside the force-slope fault threshold (15 N/s) for every material."""
STROKE_START = 0.5
"""s of rest inside the material before the stroke."""


def explore(
    c: float,
    seed: float | None = None,
    mass: float = 3.0,
    stroke_time: float = STROKE_TIME,
) -> tuple[float, StiffnessPolicy, Trace]:
    """One exploration stroke in a material of drag coefficient c (N s/m): the tool point rests
    inside an expectancy region, then moves STROKE_LENGTH along +x in ``stroke_time``. With
    ``seed``, the region is already learned with that k_st (a "Task" visit). Returns the
    largest k_st, the policy and the trace."""
    from robot_side.controllers.expectancy import BoxRegion, ExpectancyField
    from robot_side.controllers.stiffness_policy import (
        SelfTuningVectorPolicy,
        VectorPolicyConfig,
    )

    regions = ExpectancyField((BoxRegion("material", [0.1, 0, 0], [0.5, 0.5, 0.5]),))
    policy = SelfTuningVectorPolicy(VectorPolicyConfig(regions=regions))
    if seed is not None:
        policy.memory["material"] = seed
    a, b = np.zeros(3), np.array([STROKE_LENGTH, 0.0, 0.0])
    trace = run(
        policy,
        lambda t: min_jerk(t, STROKE_START, stroke_time, a, b),
        lambda t, x, v: -c * v,
        STROKE_START + stroke_time + 1.0,
        mass=mass,
    )
    return float(np.nanmax(trace.k_st)), policy, trace


def calibrate(
    k_target: float, seed: float | None = None, lo: float = 50.0, hi: float = 900.0
) -> float:
    """The drag coefficient (N s/m) whose stroke ends with k_st = k_target (bisection)."""
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if explore(mid, seed)[0] < k_target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


if __name__ == "__main__":  # the calibration table of sim/SCENARIOS.md
    for name, k in (("seeds", 1100.0), ("expanded clay", 1330.0), ("soil", 1650.0)):
        print(f"{name:14s} k_st {k:6.0f} N/m  c = {calibrate(k):6.1f} N s/m")
    # (above about 650 N s/m the exploration stroke itself trips the force-slope fault)
    print(f"{'soil, watered':14s} k_st   1750 N/m  c = {calibrate(1750.0, hi=600.0):6.1f} N s/m")


# --------------------------------------------------------------------------- debris pick
def debris(
    load: float,
    policy: StiffnessPolicy,
    lift: float = 0.25,
    pick_time: float = 4.0,
    place_time: float = 4.0,
    press: float = 0.05,
    mass: float = 3.0,
    dt: float = 1e-3,
) -> dict[str, F]:
    """The debris task of §3.3.1 on a point mass: the hand holds a ``load`` kg object resting
    on a support at z = 0 (a stiff unilateral contact), picks it (I_task on) by raising the
    target ``lift`` m in ``pick_time`` s, holds it 1 s with I_task off ("Move away"), then
    places it down (I_task on), the target ending ``press`` m below the support, and then lets
    go of the task (I_task off, "Ungrasp"). The measured force is the object's
    weight, its inertia and the support's reaction.

    Returns per tick: t, K_z of the target, F_z, z, and the phase (0 pick, 1 move, 2 place,
    3 released)."""
    g = 9.81
    x, v = np.zeros(3), np.zeros(3)
    inp = PolicyInputs()
    rot = np.eye(3)
    k_filt = FilteredStiffness(policy.output.stiffness.copy(), tau=0.05)
    t_pick, t_move = 0.5, 0.5 + pick_time + 0.5
    t_place = t_move + 1.0
    n = int(round((t_place + place_time + 1.5) / dt))
    out = {k: np.zeros(n) for k in ("t", "kz", "fz", "z", "phase")}
    f = np.zeros(3)
    top = np.array([0.0, 0.0, lift])
    for i in range(n):
        t = i * dt
        if t < t_move:
            xd, vd = min_jerk(t, t_pick, pick_time, np.zeros(3), top)
            phase, task = 0, True
        elif t < t_place:
            xd, vd = top, np.zeros(3)
            phase, task = 1, False
        else:
            xd, vd = min_jerk(t, t_place, place_time, top, np.array([0.0, 0.0, -press]))
            phase, task = (2, True) if t < t_place + place_time else (3, False)
        inp.update(t, dt, x, rot, xd, rot, np.concatenate([f, np.zeros(3)]), task)
        res = policy.step(inp)
        if res.changed:
            k_filt.set_target(res.stiffness)
        k_filt.update(dt)
        K = k_filt.current[:3, :3]
        D = 2.0 * 0.7 * np.sqrt(mass + load) * spd_sqrt(K)
        support = max(0.0, -2e5 * x[2] - 2e3 * v[2]) if x[2] < 0.0 else 0.0
        weight_and_support = np.array([0.0, 0.0, support - load * g])
        # hand and object move together; the hand measures what the object does to it
        acc = (-K @ (x - xd) - D @ (v - vd) + weight_and_support) / (mass + load)
        f = weight_and_support - load * acc
        v = v + dt * acc
        x = x + dt * v
        out["t"][i], out["kz"][i], out["fz"][i] = t, res.stiffness[2, 2], f[2]
        out["z"][i], out["phase"][i] = x[2], phase
    return out


# ------------------------------------------------------------------------------ obstacle
def bump_force(
    c: float,
    height: float = 0.025,
    width: float = 0.06,
    x_c: float = 0.09,
    k_wall: float = 2e4,
    d_wall: float = 200.0,
) -> Force:
    """The material's drag plus a rigid, smooth obstacle under the stroke: the tool point at
    z = 0 meets a cosine bump of ``height`` and ``width`` (m) centred at x = ``x_c``, a stiff
    frictionless contact along the bump's normal."""

    def force(t: float, x: F, v: F) -> F:
        f = -c * v
        u = (x[0] - x_c) / width
        if abs(u) < 0.5:
            top = height * 0.5 * (1.0 + np.cos(2.0 * np.pi * u))
            slope = -height * np.pi / width * np.sin(2.0 * np.pi * u)
            pen = top - x[2]
            if pen > 0.0:
                n = np.array([-slope, 0.0, 1.0]) / np.hypot(slope, 1.0)
                fn = max(0.0, k_wall * pen - d_wall * float(v @ n))
                f = f + fn * n
        return f

    return force


def obstacle_stroke(policy: StiffnessPolicy, c: float = 250.0) -> Trace:
    """The seeds stroke (STROKE_LENGTH along +x in STROKE_TIME) over a bump (Fig. 3.19)."""
    a, b = np.zeros(3), np.array([STROKE_LENGTH, 0.0, 0.0])
    return run(
        policy,
        lambda t: min_jerk(t, STROKE_START, STROKE_TIME, a, b),
        bump_force(c),
        STROKE_START + STROKE_TIME + 1.0,
    )


# -------------------------------------------------------------- the whole exploration state
SETTLE = 2.0
"""s the tool rests in a material after the dunk before the stroke."""
MATERIAL_SPACING = 0.3
"""m between the materials' centres along y in :func:`explore_all`."""


def explore_all(coefficients: dict[str, float], policy: StiffnessPolicy) -> Trace:
    """The "Exploration" state of §3.3.2 with one policy: for each material in turn (one box
    region each, MATERIAL_SPACING apart along y), rest SETTLE s with the tool in it, stroke
    STROKE_LENGTH along +x in STROKE_TIME, lift out 0.2 m in 1 s, move over the next material
    in 1 s and go down into it in 2 s. I_task is on while resting and stroking in a material,
    off while moving between them (pulling the tool out at 1 m/s² raises the drag along the
    motion at c·a, hundreds of N/s: the force-slope detector would call it a fault).
    I_field follows the regions."""
    names = list(coefficients)
    legs: list[tuple[float, F, F, bool]] = []  # (duration, from, to, I_task)
    here = np.zeros(3)
    for i in range(len(names)):
        start = np.array([0.0, i * MATERIAL_SPACING, 0.0])
        if i:
            up, above = here + [0.0, 0.0, 0.2], start + [0.0, 0.0, 0.2]
            legs += [(1.0, here, up, False), (1.0, up, above, False), (2.0, above, start, False)]
        end = start + [STROKE_LENGTH, 0.0, 0.0]
        legs += [(SETTLE, start, start, True), (STROKE_TIME, start, end, True)]
        here = end
    legs.append((1.0, here, here + [0.0, 0.0, 0.2], False))
    t_edges = np.cumsum([0.0] + [leg[0] for leg in legs])

    def leg(t: float) -> int:
        return min(int(np.searchsorted(t_edges, t, side="right")) - 1, len(legs) - 1)

    def target(t: float) -> tuple[F, F]:
        k = leg(t)
        d, a, b, _ = legs[k]
        return min_jerk(t, t_edges[k], d, a, b)

    def force(t: float, x: F, v: F) -> F:
        i = int(round(x[1] / MATERIAL_SPACING))
        inside = 0 <= i < len(names) and x[2] <= 0.05 and -0.05 <= x[0] <= STROKE_LENGTH + 0.05
        return -coefficients[names[i]] * v if inside else np.zeros(3)

    return run(policy, target, force, float(t_edges[-1]), i_task=lambda t: legs[leg(t)][3])


def material_regions(names: list[str]) -> ExpectancyField:
    """The box regions :func:`explore_all` uses (the tool point inside a material)."""
    from robot_side.controllers.expectancy import BoxRegion, ExpectancyField

    return ExpectancyField(
        tuple(
            BoxRegion(
                n,
                [STROKE_LENGTH / 2, i * MATERIAL_SPACING, -0.05],
                [STROKE_LENGTH / 2 + 0.05, 0.1, 0.1],
            )
            for i, n in enumerate(names)
        )
    )
