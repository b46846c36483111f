"""The stiffness policies (operator, constant, self-tuning along the axes and along the motion
vector with the tank and the faults), tick by tick and on offline plants of the thesis'
experiments (a point mass under the impedance law, tests/selftune/_plant.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _plant import debris
from hypothesis import given, settings
from hypothesis import strategies as st

from robot_side.controllers.energy_tank import TankParams
from robot_side.controllers.expectancy import BoxRegion, ExpectancyField
from robot_side.controllers.fault_detection import FaultKind
from robot_side.controllers.self_tuning import AxisTuningParams
from robot_side.controllers.stiffness_policy import (
    POLICY_NAMES,
    AxisPolicyConfig,
    ConstantPolicy,
    OperatorPolicy,
    PolicyInputs,
    SelfTuningAxisPolicy,
    SelfTuningVectorPolicy,
    VectorPolicyConfig,
    make_policy,
)

R = np.eye(3)
AREA = ExpectancyField((BoxRegion("material", [0.5, 0.0, 0.0], [0.3, 0.3, 0.3]),))
DT = 1e-3


def feed(policy, inp: PolicyInputs, t: float, x_a, x_d, f=(0, 0, 0), i_task=True):
    inp.update(
        t,
        DT,
        np.asarray(x_a, float),
        R,
        np.asarray(x_d, float),
        R,
        np.r_[np.asarray(f, float), 0, 0, 0],
        i_task,
    )
    return policy.step(inp)


def test_inputs_shift_their_previous_values() -> None:
    inp = PolicyInputs()
    inp.update(0.0, DT, [1, 2, 3], R, [4, 5, 6], R, np.zeros(6), True)
    assert not inp.has_prev
    inp.update(0.001, DT, [1.5, 2, 3], R, [4.5, 5, 6], R, np.zeros(6), False)
    assert inp.has_prev and inp.ee_pos_prev.tolist() == [1, 2, 3]
    assert inp.target_pos_prev.tolist() == [4, 5, 6] and inp.target_pos[0] == 4.5
    assert inp.i_task is False
    inp.restart()
    inp.update(0.002, DT, [0, 0, 0], R, [0, 0, 0], R, np.zeros(6), True)
    assert not inp.has_prev


def test_operator_and_constant_policies() -> None:
    inp = PolicyInputs()
    op = make_policy("operator")
    assert isinstance(op, OperatorPolicy)
    k1 = np.diag([800.0, 800, 800, 40, 40, 40])
    inp.update(0, DT, np.zeros(3), R, np.zeros(3), R, np.zeros(6), False, k_commanded=k1)
    assert np.array_equal(op.step(inp).stiffness, k1) and op.output.changed
    assert not op.step(inp).changed
    inp.k_commanded = np.diag([300.0, 300, 300, 20, 20, 20])
    assert op.step(inp).changed and op.output.stiffness[0, 0] == 300.0
    c = ConstantPolicy.isotropic(1100.0, 50.0)
    assert np.array_equal(c.step(inp).stiffness, np.diag([1100.0] * 3 + [50.0] * 3))
    assert c.output.changed and not c.step(inp).changed and not c.faulted
    for bad in (
        np.eye(5),
        -np.eye(6),
        np.triu(np.ones((6, 6))) + np.eye(6),
        np.full((6, 6), np.nan),
    ):
        with pytest.raises(ValueError):
            ConstantPolicy(bad)
    assert set(POLICY_NAMES) == {"operator", "constant", "self_tuning_axis", "self_tuning_vector"}
    assert isinstance(make_policy("self_tuning_vector"), SelfTuningVectorPolicy)
    with pytest.raises(ValueError, match="unknown stiffness policy"):
        make_policy("adaptive")
    with pytest.raises(ValueError):
        make_policy("operator", stiffness=np.eye(6))


def test_vector_policy_is_compliant_outside_i_e() -> None:
    pol = SelfTuningVectorPolicy(VectorPolicyConfig(regions=AREA))
    inp = PolicyInputs()
    compliant = np.diag([500.0] * 3 + [50.0] * 3)
    for i in range(300):  # moving with a 3 cm lag, but outside the area
        x_d = np.array([-0.5 + 1e-4 * i, 0, 0])
        out = feed(pol, inp, i * DT, x_d - [0.03, 0, 0], x_d)
        assert np.array_equal(out.stiffness, compliant)
    assert out.telemetry.k_st == 500.0 and not out.telemetry.i_field
    for i in range(300, 600):  # inside, but the task expects nothing (I_task False)
        x_d = np.array([0.5 + 1e-4 * i, 0, 0])
        out = feed(pol, inp, i * DT, x_d - [0.03, 0, 0], x_d, i_task=False)
        assert np.array_equal(out.stiffness, compliant)
        assert out.telemetry.i_field and not out.telemetry.i_e
    d_min = 2 * 0.7 * math.sqrt(500.0)
    assert np.allclose(np.diagonal(out.damping)[:3], d_min)


def test_vector_policy_tunes_along_the_motion_only() -> None:
    pol = SelfTuningVectorPolicy(VectorPolicyConfig(regions=AREA))
    inp = PolicyInputs()
    direction = np.array([0.6, 0.8, 0.0])
    k_expected = 500.0
    n = 800
    for i in range(n):
        x_d = np.array([0.4, 0.0, 0.0]) + 5e-5 * i * direction  # 5 cm/s along (0.6, 0.8, 0)
        x_a = x_d - 0.02 * direction + [0, 0, 0.005]  # 2 cm behind, 5 mm off the motion
        out = feed(pol, inp, i * DT, x_a, x_d)
        if i > 0:  # P needs a previous target; then k_st += α ΔP ΔT (3.17), ΔP = 2 cm
            k_expected += 20000 * 0.02 * DT
    tel = out.telemetry
    assert tel.i_e and tel.delta_p == pytest.approx(0.02)
    assert tel.k_st == pytest.approx(k_expected) and k_expected == pytest.approx(
        500 + 0.4 * (n - 1)
    )
    assert np.allclose(tel.p_hat, direction)
    U = np.column_stack([direction, [-0.8, 0.6, 0.0], [0, 0, 1.0]])
    K = U @ np.diag([k_expected, 500.0, 500.0]) @ U.T
    assert np.allclose(out.stiffness[:3, :3], K)
    Up = pol.frame  # the policy's own U (3.13): first column P̂, same K
    assert np.allclose(Up[:, 0], direction)
    assert np.allclose(Up @ np.diag([k_expected, 500.0, 500.0]) @ Up.T, K)
    assert np.allclose(out.stiffness[3:, 3:], 50 * np.eye(3)) and not out.stiffness[:3, 3:].any()
    d = out.damping
    assert np.allclose(d[:3, :3] @ direction, 2 * 0.7 * math.sqrt(k_expected) * direction)
    assert tel.tank_energy <= 2.0 and not tel.tank_withheld


def test_direction_is_kept_while_the_target_stops_and_none_before_it_moves() -> None:
    pol = SelfTuningVectorPolicy(VectorPolicyConfig(regions=AREA))
    pol.memory["material"] = 1100.0  # a learned region: k_st starts at 1100
    inp = PolicyInputs()
    x = np.array([0.5, 0.0, 0.0])
    for i in range(5):  # no motion yet: no direction, so K = k_min I
        out = feed(pol, inp, i * DT, x, x)
        assert np.array_equal(out.stiffness[:3, :3], 500 * np.eye(3))
    for i in range(5, 50):  # moves along y
        x = x + [0, 1e-4, 0]
        out = feed(pol, inp, i * DT, x, x)
    assert out.telemetry.k_st == 1100.0 and np.allclose(out.telemetry.p_hat, [0, 1, 0])
    for i in range(50, 100):  # stops (‖P‖ = 0): the last direction stays
        out = feed(pol, inp, i * DT, x, x)
        assert np.allclose(out.stiffness[:3, :3], np.diag([500.0, 1100.0, 500.0]))
        assert not out.changed


def explore_visit(pol, inp, t0: int, lag: float, n: int = 600, y: float = 0.0):
    """Enter the area, move along x with the given lag, leave; returns the last output."""
    out = None
    for i in range(n):
        x_d = np.array([0.25 + 1e-4 * i, y, 0.0])
        out = feed(pol, inp, (t0 + i) * DT, x_d - [lag, 0, 0], x_d)
    for i in range(n, n + 10):  # leave along z
        x_d = np.array([0.25 + 1e-4 * n, y, 0.5 + 0.01 * i])
        out = feed(pol, inp, (t0 + i) * DT, x_d, x_d)
    return out


def test_exploration_is_learned_and_the_task_visit_is_capped_by_eq_3_25() -> None:
    pol = SelfTuningVectorPolicy(VectorPolicyConfig(regions=AREA, slope=None))
    inp = PolicyInputs()
    out = explore_visit(pol, inp, 0, lag=0.015)
    learned = pol.memory["material"]
    assert learned == pytest.approx(500 + 20000 * 0.015 * DT * 599, rel=1e-6)
    assert out.telemetry.k_st == 500.0 and not out.telemetry.i_e  # outside: k_min again
    # task visit: starts at the learned value, a small lag does not raise it
    out = explore_visit(pol, inp, 1000, lag=0.005, n=100)
    assert pol.memory["material"] == learned and not pol.faulted
    # a lag that drives k_st beyond learned · 1.3 is a fault
    events = []
    for i in range(3000):
        x_d = np.array([0.25 + 1e-4 * i, 0, 0])
        out = feed(pol, inp, (2000 + i) * DT, x_d - [0.05, 0, 0], x_d)
        if out.fault is not None:
            events.append(out.fault)
    assert len(events) == 1 and pol.faulted
    ev = events[0]
    assert ev.kind is FaultKind.STIFFNESS_CEILING and ev.region == "material"
    assert ev.threshold == pytest.approx(1.3 * learned) and ev.value > ev.threshold
    assert ev.value - ev.threshold < 20000 * 0.05 * DT + 1e-9  # caught on the tick it crossed
    assert np.array_equal(out.stiffness[:3, :3], 500 * np.eye(3))  # compliant while faulted
    assert pol.memory["material"] == learned  # the faulty visit taught nothing
    pol.clear_fault()
    assert not pol.faulted


def test_a_wall_is_a_force_slope_fault_within_half_a_second() -> None:
    pol = SelfTuningVectorPolicy(VectorPolicyConfig(regions=AREA))
    inp = PolicyInputs()
    t_contact, fault = 1.2, None
    for i in range(3000):
        t = i * DT
        x_d = np.array([0.3 + 1e-4 * i, 0, 0])  # 10 cm/s along +x
        f = -2.0 - 600.0 * 0.1 * max(0.0, t - t_contact)  # a 600 N/m wall, pushed at 10 cm/s
        out = feed(pol, inp, t, x_d - [0.005, 0, 0], x_d, f=(f, 0, 0))
        if out.fault is not None:
            fault = out.fault
            break
    assert fault is not None and fault.kind is FaultKind.FORCE_SLOPE
    assert t_contact < fault.t < t_contact + 0.5 and fault.value < -15.0
    assert pol.memory == {}  # the exploration was not stored


def test_the_tank_withholds_an_increase_it_cannot_pay_for() -> None:
    tank = TankParams(t_initial=0.52)  # 20 mJ above T̄_l
    pol = SelfTuningVectorPolicy(VectorPolicyConfig(regions=AREA, tank=tank, slope=None))
    inp = PolicyInputs()
    k_afford = 500 + 2 * 0.02 / 0.03**2  # ½ (k − 500) (3 cm)² = 20 mJ
    withheld = False
    for i in range(3000):
        x_d = np.array([0.3 + 1e-4 * i, 0, 0])
        out = feed(pol, inp, i * DT, x_d - [0.03, 0, 0], x_d)
        withheld |= out.telemetry.tank_withheld
        assert out.telemetry.k_st <= k_afford + 1e-6
        assert out.telemetry.tank_energy >= 0.5
    assert withheld and out.telemetry.k_st == pytest.approx(k_afford, rel=1e-3)
    assert pol.tank is not None and pol.tank.withheld > 0
    free = SelfTuningVectorPolicy(VectorPolicyConfig(regions=AREA, tank=None, slope=None))
    explore_visit(free, PolicyInputs(), 0, lag=0.03, n=3000)
    assert free.memory["material"] > 2000  # without the tank the same lag goes much higher


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.lists(st.floats(-0.002, 0.002), min_size=3, max_size=3),  # target step
            st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3),  # lag
            st.lists(st.floats(-40, 40), min_size=3, max_size=3),  # force
            st.booleans(),  # I_task
        ),
        min_size=1,
        max_size=400,
    )
)
def test_vector_policy_output_is_always_spd_and_the_tank_never_empties(ticks) -> None:
    pol = SelfTuningVectorPolicy(VectorPolicyConfig(regions=AREA))
    inp = PolicyInputs()
    x_d = np.array([0.4, 0.0, 0.0])
    for i, (step, lag, f, task) in enumerate(ticks):
        x_d = np.clip(x_d + step, 0.1, 0.9)
        inp.k_rendered = pol.output.stiffness  # the core renders what the policy asked
        out = feed(pol, inp, i * DT, x_d - lag, x_d, f=f, i_task=task)
        k = out.stiffness
        assert np.array_equal(k, k.T)
        w = np.linalg.eigvalsh(k[:3, :3])
        assert w[0] >= 500.0 - 1e-9 and w[-1] <= 3000.0 + 1e-9
        assert out.telemetry.tank_energy >= 0.5
        assert np.linalg.eigvalsh(out.damping)[0] > 0


def test_vector_config_is_validated() -> None:
    with pytest.raises(ValueError, match="k_const"):
        VectorPolicyConfig(tank=TankParams(k_const=400.0))
    with pytest.raises(ValueError, match="p must"):
        VectorPolicyConfig(ceiling_p=0.6)
    with pytest.raises(ValueError, match="tool_offset"):
        SelfTuningVectorPolicy(VectorPolicyConfig(tool_offset=(0.0, 0.0, math.nan)))
    with pytest.raises(ValueError, match="k_const"):
        AxisPolicyConfig(tank=TankParams(k_const=500.0))


def test_tool_offset_moves_the_point_tested_against_the_regions() -> None:
    cfg = VectorPolicyConfig(regions=AREA, tool_offset=(0.0, 0.0, 0.27))
    pol = SelfTuningVectorPolicy(cfg)
    inp = PolicyInputs()
    down = np.diag([1.0, -1.0, -1.0])  # hand pointing down: the stick's tip 27 cm below
    ee = np.array([0.5, 0.0, 0.5])  # the EE outside the area, the tip inside
    inp.update(0.0, DT, ee, down, ee, down, np.zeros(6), True)
    assert pol.step(inp).telemetry.i_field and pol.output.telemetry.region == "material"


# ------------------------------------------------------------------------------ axes
def test_axis_policy_tunes_in_i_e_and_holds_outside() -> None:
    law = AxisTuningParams(force_window=1, epsilon=0.01)  # ΔF_ext of Eq. 3.4 as written
    pol = SelfTuningAxisPolicy(AxisPolicyConfig(regions=AREA, law=law))
    inp = PolicyInputs()
    assert np.array_equal(pol.output.stiffness, np.diag([100.0] * 3 + [20.0] * 3))
    for i in range(500):  # a load building up on z, sagging 5 cm: K_z grows, x and y do not
        x_d = np.array([0.5, 0, 0.1])
        out = feed(pol, inp, i * DT, x_d - [0, 0, 0.05], x_d, f=(0, 0, -0.05 * i))
    kz = out.stiffness[2, 2]
    assert kz == pytest.approx(100 + 5000 * 0.05 * DT * 499, rel=1e-6)  # ΔF from the 2nd tick
    assert out.stiffness[0, 0] == out.stiffness[1, 1] == 100.0
    for i in range(500, 600):  # beyond f_max (40 N) it stops stiffening
        out = feed(pol, inp, i * DT, x_d - [0, 0, 0.05], x_d, f=(0, 0, -40.0 - 0.05 * i))
    assert out.stiffness[2, 2] == kz
    for i in range(500, 1500):  # outside I_e: held, whatever the force does (Fig. 3.7, 20-30 s)
        out = feed(
            pol,
            inp,
            i * DT,
            [0.1, 0.2, 0.3],
            [0.0, 0.0, 0.0],
            f=(np.sin(i), np.cos(i), 30 * np.sin(0.1 * i)),
            i_task=False,
        )
        assert out.stiffness[2, 2] == kz and out.stiffness[0, 0] == 100.0


def test_debris_pick_orders_the_loads_and_place_down_softens() -> None:
    """§3.3.1 on the offline plant: 2 kg raises K_z above 0.7 kg's (Figs. 3.7–3.8), K_z is
    kept while moving away, and placing down brings it back to K_c,min = 100 N/m. The law as
    written (3.6: stiffen while ΔF_ext < 0) with a 1 s ΔF_ext window."""
    area = ExpectancyField((BoxRegion("debris", [0, 0, 0.2], [0.5, 0.5, 0.6]),))
    law = AxisTuningParams(force_window=1000)
    runs = {}
    for load in (2.0, 0.7):
        pol = SelfTuningAxisPolicy(AxisPolicyConfig(regions=area, law=law))
        runs[load] = debris(load, pol)
    peak = {load: r["kz"][r["phase"] == 0].max() for load, r in runs.items()}
    assert peak[2.0] > 1.5 * peak[0.7] > 1.5 * 100.0
    for load, r in runs.items():
        move = r["kz"][r["phase"] == 1]
        assert np.all(move == move[0]) and move[0] == pytest.approx(peak[load], rel=0.02)
        released = r["kz"][r["phase"] == 3]
        assert np.all(released == 100.0)  # placed: back to K_c,min, and kept
