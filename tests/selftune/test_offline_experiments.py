"""The self-tuning policy on offline plants of the thesis' §3.3.2 experiments (the EE as a
point mass under the impedance law with the core's stiffness filter and Eq. 3.8 damping,
tests/selftune/_plant.py), with the drag coefficients of sim/scenes/materials.xml: the
calibration those coefficients were chosen by, Table 3.1's values, the tank over the whole
exploration (Fig. 3.21), "watering" (Fig. 3.14) and the obstacle comparison (Fig. 3.19)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from _plant import (
    STROKE_START,
    STROKE_TIME,
    explore,
    explore_all,
    material_regions,
    obstacle_stroke,
)

from robot_side.controllers.expectancy import BoxRegion, ExpectancyField
from robot_side.controllers.stiffness_policy import (
    ConstantPolicy,
    SelfTuningVectorPolicy,
    VectorPolicyConfig,
)
from sim import build_model
from sim.drag import DragField

TABLE_3_1 = {"seeds": 1100.0, "clay": 1330.0, "soil": 1650.0}  # N/m
WATERED = 1750.0  # N/m, soil after watering (§3.3.2)


@pytest.fixture(scope="module")
def scene() -> tuple[dict[str, float], float]:
    m = build_model("materials")
    field = DragField.from_model(m)
    assert field is not None
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "water_soil")
    return {n: field.coefficient(n) for n in TABLE_3_1}, float(m.numeric_data[m.numeric_adr[i]])


def test_exploration_learns_table_3_1_and_the_tank_stays_above_its_bound(scene) -> None:
    coefficients, _ = scene
    policy = SelfTuningVectorPolicy(VectorPolicyConfig(regions=material_regions(list(TABLE_3_1))))
    trace = explore_all(coefficients, policy).arrays()
    assert policy.fault is None
    assert set(policy.memory) == set(TABLE_3_1)
    for name, k in TABLE_3_1.items():
        assert policy.memory[name] == pytest.approx(k, rel=0.01)
    assert policy.memory["seeds"] < policy.memory["clay"] < policy.memory["soil"]
    # Fig. 3.21: T above T̄_l = 0.5 J for the whole exploration; its account balances
    tank = policy.tank
    assert tank is not None and np.nanmin(trace["tank"]) >= 0.5 and tank.withheld == 0
    assert tank.energy == pytest.approx(2.0 + tank.harvested - tank.paid, abs=1e-9)
    # outside the materials k_st is k_min
    assert np.all(trace["k_st"][~trace["i_e"]] == 500.0)


def test_k_st_converges_within_the_stroke(scene) -> None:
    coefficients, _ = scene
    for name, c in coefficients.items():
        k_max, _, tr = explore(c)
        t, k = np.array(tr.t), np.array(tr.k_st)
        t_conv = t[np.argmax(k >= 0.95 * k_max)] - STROKE_START
        # the adaptation settles before the stroke ends (it is driven by the lag at speed)
        assert 0.3 * STROKE_TIME < t_conv < 0.8 * STROKE_TIME, name


def test_watering_the_soil_raises_its_k_st(scene) -> None:
    coefficients, watered = scene
    assert watered > coefficients["soil"]
    k_wet, policy, _ = explore(watered)
    assert k_wet == pytest.approx(WATERED, rel=0.01) and policy.fault is None


def test_obstacle_self_tuning_keeps_force_low_and_the_lag_small(scene) -> None:
    """Fig. 3.19 on the plant: a rigid bump (2.5 cm) under the seeds stroke. Constant 1100 N/m
    pushes hardest on it; constant 500 N/m gives way but lags along the motion; self-tuning
    (its learned 1100 N/m along the motion only, 500 N/m across) gives way like 500 and lags
    less than either."""
    c = scene[0]["seeds"]
    runs = {}
    self_policy = None
    for name in ("stiff", "soft", "self"):
        if name == "self":
            area = ExpectancyField((BoxRegion("seeds", [0.1, 0, 0], [0.5, 0.5, 0.5]),))
            # p = 0.5 (Eq. 3.25's largest): with p = 0.3 the bump lifts k_st past 1430 N/m,
            # which is the ceiling fault (Fig. 3.18) rather than this comparison
            cfg = VectorPolicyConfig(regions=area, slope=None, ceiling_p=0.5)
            policy = SelfTuningVectorPolicy(cfg)
            policy.memory["seeds"] = 1100.0
            self_policy = policy
        else:
            policy = ConstantPolicy.isotropic(1100.0 if name == "stiff" else 500.0, 50.0)
        tr = obstacle_stroke(policy, c).arrays()
        lag = np.abs(tr["xd"][:, 0] - tr["x"][:, 0])
        runs[name] = (tr["f"][:, 2].max(), lag.max())
    (f_stiff, lag_stiff), (f_soft, lag_soft), (f_self, lag_self) = (
        runs["stiff"],
        runs["soft"],
        runs["self"],
    )
    assert self_policy is not None and self_policy.fault is None
    assert f_stiff > 1.5 * f_soft
    assert f_self < 1.1 * f_soft
    assert lag_self < 0.6 * lag_soft and lag_self < lag_stiff
