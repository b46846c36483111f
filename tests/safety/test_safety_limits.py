"""Output limits in the real MuJoCo robot: joint-limit margin, EE speed per mode,
singularity slow-down/halt, base speed and acceleration, MuJoCo's warning counters."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from hitl.commands import BaseWrenchCommand, Mode, PoseCommand
from robot_side.core import RobotConfig, RobotCore, rot_to_quat
from robot_side.limits import (
    CONTACT_EE_SPEED,
    LimitsConfig,
    _joint_repulsion,
    _speed_barrier,
)

ZERO_WARNINGS = {"BADQPOS": 0, "BADQVEL": 0, "BADQACC": 0, "BADCTRL": 0}


def _limit_contacts(core: RobotCore, joint: str) -> int:
    """Whether MuJoCo's joint-limit constraint of ``joint`` is active now (0/1)."""
    m, d = core.world.model, core.world.data
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)
    n = d.nefc
    hit = (d.efc_type[:n] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT) & (d.efc_id[:n] == jid)
    return int(np.any(hit))


def test_autoreset_is_disabled_in_every_scene():
    for scene in ("empty", "table"):
        core = RobotCore(RobotConfig(scene=scene))
        assert core.world.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET


def test_joint_repulsion_equation():
    """Inside the margin: τ ← τ (1 − e/m) if τ pushes toward the limit, plus k e − d q̇ (damping
    only toward the limit), k = τ_max/m, d = 2ζ√(k M_ii); outside: τ unchanged."""
    lower = np.full(7, -1.0)
    upper = np.full(7, 1.0)
    tau_max = np.array([87.0] * 4 + [12.0] * 3)
    margin, zeta = 0.1, 1.0
    k = tau_max / margin
    M = np.diag(np.r_[np.ones(3), np.linspace(0.5, 2.0, 7)])
    q = np.zeros(10)
    v = np.zeros(10)
    q[3:] = [0.0, 0.95, -0.93, 0.97, -1.0, 0.5, 0.92]
    v[3:] = [0.3, 0.2, -0.4, -0.1, 0.0, 0.0, 0.0]
    tau = np.zeros(10)
    tau[3:] = [5.0, 5.0, -5.0, -5.0, 5.0, 5.0, -2.0]
    out = tau.copy()
    n = _joint_repulsion(q, v, M, lower, upper, margin, k, zeta, out)
    exp = tau.copy()
    for i in range(7):
        qi, vi, ti = q[3 + i], v[3 + i], tau[3 + i]
        d = 2 * zeta * np.sqrt(k[i] * M[3 + i, 3 + i])
        e_lo, e_hi = margin - (qi - lower[i]), margin - (upper[i] - qi)
        if e_hi > 0:
            e = min(e_hi, margin)
            ti = ti * (1 - e / margin) if ti > 0 else ti
            exp[3 + i] = ti - k[i] * e - (d * vi if vi > 0 else 0.0)
        elif e_lo > 0:
            e = min(e_lo, margin)
            ti = ti * (1 - e / margin) if ti < 0 else ti
            exp[3 + i] = ti + k[i] * e - (d * vi if vi < 0 else 0.0)
    np.testing.assert_allclose(out, exp, rtol=1e-12)
    assert n == 5  # joints 2, 3, 4, 5, 7 are inside their margins
    assert out[4] < 0 and out[5] > 0  # pushed back out
    assert out[7] == pytest.approx(5.0 + tau_max[4])  # at the hard limit: the full torque out
    q2 = np.nan * q
    out2 = tau.copy()
    assert _joint_repulsion(q2, v, M, lower, upper, margin, k, zeta, out2) == 0
    np.testing.assert_array_equal(out2, tau)


def test_joint_stays_off_its_hard_limit_that_it_hits_without_the_margin():
    """A rotation target 2.5 rad about the EE axis drives joint 7 toward its limit (2.8973):
    without the margin's repulsion MuJoCo's joint-limit constraint engages; with it, never."""
    result = {}
    for use in (True, False):
        core = RobotCore(RobotConfig(scene="empty", base_locked=True))
        if not use:
            core.ctrl.limits = None
        s0 = core.snapshot()
        core.request_mode(Mode.MANIPULATION)
        core.apply(PoseCommand(s0.ee_pos, rot_to_quat(s0.ee_rot @ pin.exp3(np.r_[0, 0, 2.5]))))
        contacts, qmax = 0, -np.inf
        for _ in range(4000):
            core.tick()
            contacts += _limit_contacts(core, "panda_joint7")
            qmax = max(qmax, core.world.q[9])
        result[use] = (contacts, qmax, core.model.upper[9])
        assert core.world.warnings() == ZERO_WARNINGS
    assert result[False][0] > 0 and result[False][1] > result[False][2]
    assert result[True][0] == 0 and result[True][1] < result[True][2]


def test_speed_barrier_equation():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(6, 10))
    v = rng.normal(size=10)
    for mobile in (True, False):
        j0 = 0 if mobile else 3
        lin = J[:3, j0:] @ v[j0:]
        speed = float(np.linalg.norm(lin))
        for v_lim in (0.5 * speed, 2 * speed):
            tau = np.zeros(10)
            wrench = np.zeros(6)
            got = _speed_barrier(J, v, mobile, v_lim, 200.0, tau, wrench)
            assert got == pytest.approx(speed, rel=1e-12)
            F = -200.0 * max(0.0, speed - v_lim) * lin / speed
            exp = np.zeros(10)
            exp[j0:] = J[:3, j0:].T @ F
            np.testing.assert_allclose(tau, exp, atol=1e-12)
            np.testing.assert_allclose(wrench[:3], F, atol=1e-12)


def test_ee_speed_table_defaults_contact_modes_to_iso_reduced_speed():
    cfg = LimitsConfig()
    assert CONTACT_EE_SPEED == 0.25
    for mode in ("hold", "hand_guiding", "conjoined", "any_future_contact_mode"):
        assert cfg.ee_speed_for(mode) == 0.25
    assert cfg.ee_speed_for("idle") == 0.5 and cfg.ee_speed_for("locomotion") == 0.5
    assert cfg.ee_speed_for("manipulation") is None  # the controller's max_target_speed
    core = RobotCore(RobotConfig(scene="empty"))
    core.request_mode(Mode.MANIPULATION)
    assert core.limits.ee_speed_limit == core.ctrl.cfg.max_target_speed[0] == 1.0
    core.request_mode(Mode.HOLD)
    assert core.limits.ee_speed_limit == 0.25


def test_equilibrium_moves_at_most_at_the_mode_speed_limit():
    """Manipulation limited to 0.25 m/s: a 0.41 m step target; the equilibrium advances ≤
    0.25 m/s · dt per tick, the EE reaches the target, the measured EE speed stays ≤ 0.25."""
    cfg = LimitsConfig()
    cfg.ee_speed["manipulation"] = 0.25
    core = RobotCore(RobotConfig(scene="empty", limits=cfg))
    s0 = core.snapshot()
    core.request_mode(Mode.MANIPULATION)
    goal = s0.ee_pos + np.array([0.3, 0.2, -0.2])
    core.apply(PoseCommand(goal, rot_to_quat(s0.ee_rot)))
    p_prev = core.ctrl.p_d.copy()
    steps, speeds = [], []
    for _ in range(4000):
        core.tick()
        steps.append(np.linalg.norm(core.ctrl.p_d - p_prev))
        p_prev = core.ctrl.p_d.copy()
        speeds.append(np.linalg.norm((core.model.J @ core.world.v)[:3]))
    assert max(steps) <= 0.25 * core.dt * (1 + 1e-9)
    assert max(steps) >= 0.25 * core.dt * (1 - 1e-9)  # and it does move at the limit
    assert max(speeds) <= 0.25
    assert np.linalg.norm(core.snapshot().ee_pos - goal) < 2e-3
    assert core.world.warnings() == ZERO_WARNINGS


def test_speed_barrier_slows_a_pushed_arm_in_hold():
    """A 60 N step push on the EE in hold (limit 0.25 m/s). Along the push, at the peak speed
    Λa = 0 = F − Kx − Dv − c(v − v_lim), so v_peak ≤ v_lim + F/c (Kx, Dv ≥ 0): 0.55 m/s with
    c = 200 N s/m. Without the barrier the arm is faster than that."""
    peaks = {}
    for c in (200.0, 0.0):
        core = RobotCore(RobotConfig(scene="empty", base_locked=True))
        core.limits.cfg.barrier_damping = c
        core.request_mode(Mode.HOLD)
        core.run(0.3)
        core.world.apply_ee_wrench(np.array([60.0, 0.0, 0.0]))
        peak = 0.0
        for _ in range(1500):
            core.tick()
            peak = max(peak, float(np.linalg.norm((core.model.J[:, 3:] @ core.world.v[3:])[:3])))
        peaks[c] = peak
        assert core.world.warnings() == ZERO_WARNINGS
    assert peaks[200.0] <= 0.25 + 60.0 / 200.0 < peaks[0.0]


def test_singularity_slow_down_and_halt_and_free_motion_away():
    """A target 0.8 m straight up (beyond reach: the elbow stretches toward a singularity),
    at 0.25 m/s: κ = σ_max/σ_min of J_r (numpy's) passes 17, the equilibrium slows and halts,
    κ never exceeds 30 and the EE stops short of the target. Commanded back, nothing slows it
    (moving away) and it returns to the start."""
    cfg = LimitsConfig()
    cfg.ee_speed["manipulation"] = 0.25
    core = RobotCore(RobotConfig(scene="empty", base_locked=True, limits=cfg))
    s0 = core.snapshot()
    core.request_mode(Mode.MANIPULATION)
    goal = s0.ee_pos + np.array([0.0, 0.0, 0.8])
    core.apply(PoseCommand(goal, rot_to_quat(s0.ee_rot)))
    kappas, scales = [], []
    for k in range(6000):
        core.tick()
        if k % core.limits.cfg.check_every == 0:
            kappa_np = np.linalg.cond(core.model.J[:, 3:])
            assert core.limits.condition_number == pytest.approx(kappa_np, rel=1e-9)
        kappas.append(core.limits.condition_number)
        scales.append(core.limits.singularity_scale)
    kappas = np.array(kappas)
    scales = np.array(scales)
    assert kappas.max() > 17.0 and kappas.max() <= 30.0
    assert 0.0 < scales[scales < 1].max() < 1.0  # slowed down before it halted
    assert scales[-500:].max() <= 0.05  # halted
    assert np.linalg.norm(core.snapshot().ee_pos - goal) > 0.3
    core.apply(PoseCommand(s0.ee_pos, rot_to_quat(s0.ee_rot)))
    away = []
    for _ in range(3000):
        core.tick()
        away.append(core.limits.singularity_scale)
    assert min(away) == 1.0
    assert np.linalg.norm(core.snapshot().ee_pos - s0.ee_pos) < 1e-3
    assert core.world.warnings() == ZERO_WARNINGS


def test_base_speed_and_acceleration_limits():
    """Locomotion with the largest valid base command (1000 N, 300 N m): the admittance asks for
    9.6 m/s and 14 rad/s; the base command stays ≤ 1.0 m/s and 1.5 rad/s and changes by at most
    a_max h per admittance step (1 m/s², 2 rad/s²), and the real base follows."""
    core = RobotCore(RobotConfig(scene="empty"))
    core.request_mode(Mode.LOCOMOTION)
    h = core.dt * core.cfg.admittance_every
    prev = np.zeros(3)
    lin, ang, dlin, dang = [], [], [], []
    for k in range(3000):
        if k % 10 == 0:
            core.apply(BaseWrenchCommand(np.array([800.0, 600.0]), 300.0, core.time))
        core.tick()
        if k % core.cfg.admittance_every == 0:
            v = core.v_base_out.copy()
            lin.append(np.hypot(v[0], v[1]))
            ang.append(abs(v[2]))
            dlin.append(np.hypot(*(v[:2] - prev[:2])))
            dang.append(abs(v[2] - prev[2]))
            prev = v
    assert max(core.v_base_cmd[:2]) > 5.0  # the admittance alone would go much faster
    assert max(lin) <= 1.0 + 1e-12 and max(ang) <= 1.5 + 1e-12
    assert lin[-1] == pytest.approx(1.0) and ang[-1] == pytest.approx(1.5)
    assert max(dlin) <= 1.0 * h + 1e-12 and max(dang) <= 2.0 * h + 1e-12
    assert np.hypot(*core.world.v[:2]) == pytest.approx(1.0, rel=1e-2)
    assert core.limits.base_limited > 0
    assert core.world.warnings() == ZERO_WARNINGS
