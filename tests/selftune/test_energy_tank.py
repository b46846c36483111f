"""The energy tank (thesis Eqs. 3.27–3.29): against the thesis' ODE, its bounds, the gate on
K′, and passivity of a stiffness schedule that would pump energy into the robot."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from robot_side.controllers.energy_tank import EnergyTank, TankParams, psd_part

A = np.array([0.02, -0.015, 0.01])  # m, amplitude of x̃
W = np.array([3.0, 4.0, 5.0])  # rad/s
D = np.diag([40.0, 50.0, 60.0])  # N s/m


def x_tilde(t: float) -> np.ndarray:
    return A * np.sin(W * t)


def x_tilde_dot(t: float) -> np.ndarray:
    return A * W * np.cos(W * t)


def k_prime(t: float) -> np.ndarray:
    return np.diag([600 + 300 * np.sin(2 * t), 800 + 200 * np.cos(3 * t), 400.0])


def thesis_tank(t_end: float, x0: float, t_l: float, t_u: float) -> float:
    """x_t of Eqs. 3.27–3.29 integrated as written (σ, ω, the division by x_t)."""

    def rhs(t: float, s: np.ndarray) -> list[float]:
        xt = s[0]
        T = 0.5 * xt**2
        sigma = 1.0 if T <= t_u else 0.0  # (3.28)
        omega = -k_prime(t) @ x_tilde(t) / xt if T >= t_l else np.zeros(3)  # (3.29)
        dx = x_tilde_dot(t)
        return [sigma / xt * (dx @ D @ dx) - omega @ dx]  # (3.27)

    sol = solve_ivp(rhs, (0.0, t_end), [x0], rtol=1e-11, atol=1e-12)
    return float(0.5 * sol.y[0, -1] ** 2)


def discrete_tank(t_end: float, dt: float, t0: float) -> EnergyTank:
    tank = EnergyTank(TankParams(t_lower=0.5, t_upper=5.0, t_initial=t0))
    n = int(round(t_end / dt))
    for i in range(1, n + 1):
        t1, t2 = (i - 1) * dt, i * dt
        tank.account(x_tilde(t2), x_tilde(t1), D, dt, k_prime=k_prime(0.5 * (t1 + t2)))
    return tank


def test_the_tank_integrates_eq_3_27_to_second_order() -> None:
    t_end, t0 = 4.0, 1.0
    exact = thesis_tank(t_end, math.sqrt(2 * t0), 0.5, 5.0)
    errors = [abs(discrete_tank(t_end, dt, t0).energy - exact) for dt in (2e-3, 1e-3)]
    assert exact > t0 + 0.1  # the run harvests: the comparison is not trivially 0
    assert errors[1] < 2e-5  # J
    assert errors[0] / errors[1] > 3.0  # halving ΔT divides the error by about 4
    tank = discrete_tank(t_end, 1e-3, t0)
    assert tank.x_t == pytest.approx(math.sqrt(2 * tank.energy))
    assert tank.energy == pytest.approx(t0 + tank.harvested - tank.paid, abs=1e-12)


def test_sigma_stops_harvesting_at_the_upper_bound() -> None:
    tank = EnergyTank(TankParams(t_lower=0.5, t_upper=1.0, t_initial=0.99))
    for i in range(1, 2000):
        tank.account(x_tilde(i * 1e-3), x_tilde((i - 1) * 1e-3), 10 * D, 1e-3)
        assert tank.energy <= 1.0 + 1e-15
    assert tank.energy == pytest.approx(1.0) and tank.sigma == 1.0
    over = EnergyTank(TankParams(t_lower=0.5, t_upper=1.0, t_initial=1.0))
    over.energy = 1.2  # above T̄_u (e.g. stored by K′): σ = 0
    over.account(np.array([0.01, 0, 0]), np.zeros(3), D, 1e-3)
    assert over.sigma == 0.0 and over.energy == 1.2


def test_omega_is_zero_below_the_lower_bound() -> None:
    tank = EnergyTank(TankParams(t_lower=0.5, t_upper=2.0, t_initial=0.6))
    big = np.diag([1000.0, 0, 0])
    # an account that does not match the authorised K′ (the caller rendered `big`) drains it
    tank.account(np.zeros(3), np.array([0.02, 0, 0]), np.zeros((3, 3)), 1e-3, k_prime=big)
    assert tank.energy == pytest.approx(0.6 - 0.5 * 1000 * 0.02**2)
    assert tank.energy < 0.5 and not tank.extracting
    e = tank.energy
    # now ω = 0: no payment, no storage, and K′ is removed whatever is proposed
    tank.account(np.array([0.05, 0, 0]), np.zeros(3), np.zeros((3, 3)), 1e-3, k_prime=big)
    assert tank.energy == e
    assert np.all(tank.gate(big, np.zeros(3)) == 0) and tank.last_withheld
    assert tank.gate_along(np.array([1.0, 0, 0]), 100.0, np.zeros(3)) == 0.0
    # an extraction larger than T is cut at T = 0 and counted
    t2 = EnergyTank(TankParams(t_initial=0.6))
    t2.account(np.zeros(3), np.array([0.1, 0, 0]), np.zeros((3, 3)), 1e-3, k_prime=big)
    assert t2.energy == 0.0 and t2.overdrawn == 1


def test_gate_withholds_what_the_tank_cannot_pay_and_passes_decreases() -> None:
    tank = EnergyTank(TankParams(t_lower=0.5, t_upper=2.0, t_initial=1.0))
    x = np.array([0.03, 0.0, 0.0])
    # ½ · 2000 · 0.03² = 0.9 J > T − T̄_l = 0.5 J: cut to 0.5 J, i.e. k′ = 1111 N/m
    k = tank.gate(np.diag([2000.0, 2000.0, 0.0]), x)
    assert tank.last_withheld and tank.withheld == 1
    assert 0.5 * x @ k @ x == pytest.approx(0.5)
    assert k[0, 0] == pytest.approx(2 * 0.5 / 0.03**2) and k[1, 1] == pytest.approx(k[0, 0])
    # a smaller proposal passes whole, even while the old one is unaffordable
    small = np.diag([300.0, 0.0, 0.0])
    assert np.array_equal(tank.gate(small, x), small) and not tank.last_withheld
    # the rank-one form
    kk = tank.gate_along(np.array([1.0, 0, 0]), 5000.0, x)
    assert kk == pytest.approx(2 * 0.5 / 0.03**2) and tank.last_withheld
    assert tank.gate_along(np.array([0.0, 1.0, 0]), 5000.0, x) == 5000.0  # x̃ ⟂ P̂: free


def test_psd_part_drops_negative_eigenvalues() -> None:
    rng = np.random.default_rng(4)
    for _ in range(50):
        a = rng.normal(0, 100, (3, 3))
        a = a + a.T
        p = psd_part(a)
        w, u = np.linalg.eigh(a)
        assert np.allclose(p, (u * np.maximum(w, 0)) @ u.T)
        assert np.linalg.eigvalsh(p)[0] >= -1e-9
    assert np.array_equal(psd_part(np.diag([3.0, -1.0, 0.0])), np.diag([3.0, 0.0, 0.0]))


symmetric = st.lists(st.floats(-4000, 4000), min_size=6, max_size=6).map(
    lambda v: np.array([[v[0], v[1], v[2]], [v[1], v[3], v[4]], [v[2], v[4], v[5]]])
)
steps = st.lists(
    st.tuples(symmetric, st.lists(st.floats(-0.01, 0.01), min_size=3, max_size=3)),
    min_size=1,
    max_size=120,
)


@settings(max_examples=200, deadline=None)
@given(schedule=steps, t0=st.floats(0.5, 2.0))
def test_random_schedules_never_empty_the_tank_nor_lose_spd(schedule, t0) -> None:
    """Random stiffness proposals (any symmetric matrix) and random motions: the tank keeps
    T ≥ T̄_l > 0 and K_const I + K′ SPD at every tick, and never overdraws."""
    p = TankParams(t_initial=t0)
    tank = EnergyTank(p)
    x_prev = np.zeros(3)
    x = np.zeros(3)
    for proposal, step in schedule:
        x = x_prev + np.array(step)
        tank.account(x, x_prev, np.eye(3) * 30.0, 1e-3)
        assert tank.energy >= p.t_lower - 1e-12
        k = p.k_const * np.eye(3) + tank.gate(proposal, x)
        assert np.linalg.eigvalsh(k)[0] >= p.k_const - 1e-6 > 0
        assert tank.energy - 0.5 * x @ tank.k_prime @ x >= p.t_lower - 1e-9
        x_prev = x
    assert tank.overdrawn == 0


@settings(max_examples=200, deadline=None)
@given(
    schedule=st.lists(
        st.tuples(symmetric, st.lists(st.floats(-0.02, 0.02), min_size=3, max_size=3), symmetric),
        min_size=1,
        max_size=120,
    )
)
def test_a_mismatched_account_never_makes_t_negative(schedule) -> None:
    """Even when the caller accounts for another stiffness than the authorised one, T ≥ 0."""
    tank = EnergyTank()
    x_prev = np.zeros(3)
    for proposal, step, k_r in schedule:
        x = x_prev + np.array(step)
        tank.account(x, x_prev, np.zeros((3, 3)), 1e-3, k_prime=psd_part(k_r))
        assert tank.energy >= 0.0
        tank.gate(proposal, x)
        x_prev = x


def oscillate(
    pump: bool, use_tank: bool, force: np.ndarray | None = None, seconds: float = 6.0
) -> dict[str, np.ndarray]:
    """A 2 kg mass on K = K_const + K′ and D = 2ζ√(m K) (ζ = 0.1), its equilibrium fixed at 0,
    integrated exactly over each 1 ms tick (matrix exponential, K and D constant within it).
    The pump proposes K′ = 2500 N/m while the mass moves back toward 0 and 0 while it moves
    out: parametric pumping. Returns per tick: mechanical energy ½mv² + ½Kx², the tank's
    storage function H = ½mv² + ½K_const x² + T, and the external work."""
    m, zeta, dt = 2.0, 0.1, 1e-3
    p = TankParams(t_lower=0.5, t_upper=2.0, k_const=500.0)
    tank = EnergyTank(p)
    x, v = 0.05, 0.0
    kp = 0.0
    n = int(seconds / dt)
    out = {k: np.zeros(n) for k in ("mech", "H", "work", "T")}
    work = 0.0
    e = np.array([1.0, 0.0, 0.0])
    for i in range(n):
        proposal = 2500.0 if (pump and x * v < 0) else 0.0
        if use_tank:
            kp = tank.gate_along(e, proposal, np.array([x, 0.0, 0.0]))
        else:
            kp = proposal
        K = p.k_const + kp
        Dd = 2 * zeta * math.sqrt(m * K)
        f = 0.0 if force is None else float(force[i])
        a = np.array([[0.0, 1.0, 0.0], [-K / m, -Dd / m, f / m], [0.0, 0.0, 0.0]])
        x1, v1, _ = expm(a * dt) @ np.array([x, v, 1.0])
        work += f * (x1 - x)
        if use_tank:
            tank.account(np.array([x1, 0, 0]), np.array([x, 0, 0]), np.diag([Dd, 0, 0]), dt)
        x, v = x1, v1
        out["mech"][i] = 0.5 * m * v**2 + 0.5 * K * x**2
        out["H"][i] = 0.5 * m * v**2 + 0.5 * p.k_const * x**2 + tank.energy
        out["work"][i] = work
        out["T"][i] = tank.energy
    out["h0"] = np.array([0.5 * p.k_const * 0.05**2 + p.initial])
    return out


def test_fast_stiffening_cycles_are_stopped_by_the_tank() -> None:
    free = oscillate(pump=True, use_tank=False)
    tanked = oscillate(pump=True, use_tank=True)
    e0 = 0.5 * 500.0 * 0.05**2
    # without the tank the schedule pumps the robot far beyond what the tank could ever give
    assert free["mech"].max() > 10 * (e0 + 1.5)
    # with it: H never increases (passive), T ≥ T̄_l, mechanical energy ≤ E0 + T(0) − T̄_l
    h = np.r_[tanked["h0"], tanked["H"]]
    assert np.all(np.diff(h) <= 1e-12)
    assert tanked["T"].min() >= 0.5
    assert tanked["mech"].max() <= e0 + 2.0 - 0.5 + 1e-12


def test_passivity_balance_energy_in_covers_energy_stored() -> None:
    """With an external force doing work, H(t) − H(0) ≤ ∫ F v dt at every tick."""
    rng = np.random.default_rng(5)
    force = np.repeat(rng.normal(0.0, 15.0, 60), 100)
    run = oscillate(pump=True, use_tank=True, force=force)
    assert np.all(run["H"] - run["h0"][0] <= run["work"] + 1e-12)
    assert run["work"].max() > 0.1  # the force did put energy in
