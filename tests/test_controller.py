"""Whole-body impedance controller in the real MuJoCo world with real Pinocchio dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from hitl.commands import (
    PRIORITY_PRESETS,
    BaseWrenchCommand,
    Mode,
    PoseCommand,
    PriorityCommand,
    StiffnessCommand,
    TwistCommand,
)
from robot_side.controllers.base_admittance import AdmittanceParams, BaseAdmittance
from robot_side.controllers.stiffness import StiffnessBounds, clip_stiffness
from robot_side.controllers.whole_body_impedance import (
    PANDA_TAU_RATE_MAX,
    ImpedanceConfig,
    WholeBodyImpedance,
)
from robot_side.core import RobotConfig, RobotCore, rot_to_quat
from robot_side.probe import probe_stiffness


@pytest.mark.parametrize(
    "k3",
    [
        np.diag([300.0] * 3),
        np.diag([1000.0] * 3),
        np.diag([3000.0] * 3),
        np.array([[1500.0, 300.0, 0.0], [300.0, 800.0, 100.0], [0.0, 100.0, 500.0]]),
    ],
    ids=["iso300", "iso1000", "iso3000", "anisotropic"],
)
def test_rendered_static_stiffness_equals_commanded(k3: np.ndarray) -> None:
    """Static probes at the EE (base locked): ‖K_meas − K_cmd‖_F/‖K_cmd‖_F ≤ 5 %."""
    r = probe_stiffness(k3)
    assert r.relative_error <= 0.05, (r.measured, r.relative_error)


def test_equilibrium_at_start_nothing_jumps() -> None:
    """At start the equilibrium is the measured pose: the arm holds still (gravity only)."""
    core = RobotCore(RobotConfig(scene="empty"))
    s0 = core.snapshot()
    core.run(1.0)
    s1 = core.snapshot()
    assert np.linalg.norm(s1.ee_pos - s0.ee_pos) < 1e-4
    assert np.max(np.abs(s1.q - s0.q)) < 1e-3


def test_null_space_posture_torque_does_not_move_ee() -> None:
    """Changing the null-space posture moves the joints (2.20–2.21) but not the EE."""
    core = RobotCore(RobotConfig(scene="empty", base_locked=True))
    core.run(0.2)
    s0 = core.snapshot()
    q_null = s0.q[3:].copy()
    q_null[0] += 0.4  # joint 1: swings the elbow around the EE
    q_null[2] -= 0.4
    core.ctrl.cfg.k_null = 30.0
    core.ctrl.set_null_posture(q_null)
    core.run(4.0)
    s1 = core.snapshot()
    assert np.max(np.abs(s1.q[3:] - s0.q[3:])) > 0.1  # the posture did change
    assert np.linalg.norm(s1.ee_pos - s0.ee_pos) < 2e-3


def test_target_beyond_reach_moves_base_by_the_admittance_of_the_whole_body_torque() -> None:
    """A target 1.5 m ahead (beyond the arm's reach) moves the base; each base velocity
    command is exactly the admittance's (2.17) response to the base block J_mᵀF of the
    whole-body torque, rotated into the base frame, plus the external part τ_v^ext (checked
    on its own in the next test; here, in free space, only the hand's inertia)."""
    core = RobotCore(RobotConfig(scene="empty"))
    s0 = core.snapshot()
    core.request_mode(Mode.MANIPULATION)
    core.apply(PoseCommand(s0.ee_pos + np.array([1.5, 0.0, 0.0]), rot_to_quat(s0.ee_rot)))
    replica = BaseAdmittance(AdmittanceParams())
    h = core.dt * core.cfg.admittance_every
    max_dev = 0.0
    for k in range(8000):
        yaw = core.world.q[2]
        out = core.tick()
        J = core.model.J  # J at the state the tick used (model updated before compute)
        np.testing.assert_allclose(out.tau_base, J[:, :3].T @ out.wrench, atol=1e-9)
        if k % core.cfg.admittance_every == 0:
            c, s = np.cos(yaw), np.sin(yaw)
            tb = out.tau_base
            tau_v = np.array([c * tb[0] + s * tb[1], -s * tb[0] + c * tb[1], tb[2]])
            v = replica.step(tau_v + core.tau_ext, h)
            max_dev = max(max_dev, float(np.max(np.abs(v - core.v_base_cmd))))
    s1 = core.snapshot()
    assert max_dev < 1e-12
    assert s1.base_pose[0] - s0.base_pose[0] > 0.5
    assert np.linalg.norm(s1.ee_pos - (s0.ee_pos + [1.5, 0, 0])) < 0.05


def _push_at_ee(
    external: bool, seconds: float, preset: str = "balanced"
) -> tuple[RobotCore, list[float], list[float]]:
    """Idle (whole-body) robot in the empty scene under the priority ``preset``, a constant
    30 N (+x), 10 N (+y), 2 N m (about z) wrench applied at the EE from t = 0. Returns the
    core, the largest deviation (N, N m) of τ_v^ext from diag(η_A/η_B)² R_zᵀ J_mᵀ F_applied at
    each admittance tick after 0.5 s (J_mᵀ F for ``balanced``), and the base speed (m/s) at
    every tick."""
    core = RobotCore(RobotConfig(scene="empty", base_feels_external=external))
    eta = np.array(PRIORITY_PRESETS[preset])
    core.apply(PriorityCommand(eta, preset))
    scale = (eta[3] / eta[:3]) ** 2
    f, m = np.array([30.0, 10.0, 0.0]), np.array([0.0, 0.0, 2.0])
    core.world.apply_ee_wrench(f, m)
    dev, speed = [], []
    for k in range(int(seconds * 1000)):
        yaw = core.world.q[2]
        core.tick()
        if k % core.cfg.admittance_every == 0 and core.time > 0.5:
            c, s = np.cos(yaw), np.sin(yaw)
            Rt = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
            expected = Rt @ (scale * (core.model.J[:, :3].T @ np.concatenate([f, m])))
            dev.append(float(np.max(np.abs(core.tau_ext - expected))))
        speed.append(float(np.linalg.norm(core.world.v[:2])))
    return core, dev, speed


def test_base_feels_the_external_wrench_at_the_ee() -> None:
    """τ_v^ext = J_mᵀ F_ext (Eq. 2.17): a wrench pushed on the hand reaches the base
    admittance through the base columns of the world-frame Jacobian, rotated into the base
    frame (within 0.5 N: the F/T reading is quasi-static, the hand's inertia is not removed).

    Physically: the arm's impedance balances the push (F_imp → −F_ext), so the base torque
    J_mᵀ(F_imp + F_ext) vanishes: the base yields a little in the direction of the push (x
    forward, yaw by the push's moment about the base) and comes to rest. Without τ_v^ext the
    base sees only J_mᵀF_imp, which points against the push: it backs away and turns against
    the applied moment (measured: 0.13 m back, −0.55 rad after 6 s, still moving)."""
    core, dev, speed = _push_at_ee(True, 4.0)
    q = core.world.q
    assert max(dev) < 0.5, max(dev)
    assert max(speed[-300:]) < 3e-3, max(speed[-300:])  # (nearly) at rest, and slowing
    assert max(speed[-300:]) < 0.5 * max(speed[1000:1300])
    assert 0.0 < q[0] < 0.1 and 0.0 < q[2] < 0.1, q[:3]  # yields along the push
    core_off, _, _ = _push_at_ee(False, 4.0)
    q_off = core_off.world.q
    assert q_off[0] < -0.05 and q_off[2] < -0.3, q_off[:3]  # against the push


def test_weighted_base_feels_the_external_wrench_as_its_weights_say() -> None:
    """Weighted (pallet jack, η_Byaw = √20), the external wrench reaches the base scaled like
    the controller's own base torque, diag(η_A/η_B)² J_mᵀ F_ext: the arm's balance of the push
    still cancels it, so the base comes to rest; it turns less than unweighted while the arm
    catches the push (measured 0.014 vs 0.023 rad: the posture task, which the weights do
    not scale, still turns it)."""
    core, dev, speed = _push_at_ee(True, 4.0, "pallet_jack")
    assert max(dev) < 0.5, max(dev)
    assert max(speed[-300:]) < 3e-3, max(speed[-300:])
    plain, _, _ = _push_at_ee(True, 4.0)
    assert 0.0 < core.world.q[2] < 0.75 * plain.world.q[2], (core.world.q[2], plain.world.q[2])


def _priority_switch(transition: float) -> tuple[float, float, int, np.ndarray]:
    """Manipulation mode, a steady 40 N lateral push held by the arm; then the priority goes
    from ``balanced`` to ``pallet_jack``. Returns the largest per-tick change of the arm torque
    before saturation (N m), of the base's virtual torque (N, N m), the saturated ticks, and
    the weights at the end."""
    cfg = RobotConfig(scene="empty", impedance=ImpedanceConfig(priority_transition=transition))
    core = RobotCore(cfg)
    core.request_mode(Mode.MANIPULATION)
    core.world.apply_ee_wrench(np.array([0.0, 40.0, 0.0]))
    core.run(3.0)
    prev, prev_b = core.ctrl.tau_raw.copy(), core.ctrl.tau_base_raw.copy()
    core.apply(PriorityCommand(np.array(PRIORITY_PRESETS["pallet_jack"]), "pallet_jack"))
    step = step_b = 0.0
    saturated = 0
    for _ in range(1000):
        saturated += core.tick().saturated
        step = max(step, float(np.abs(core.ctrl.tau_raw - prev).max()))
        step_b = max(step_b, float(np.abs(core.ctrl.tau_base_raw - prev_b).max()))
        prev[:], prev_b[:] = core.ctrl.tau_raw, core.ctrl.tau_base_raw
    return step, step_b, saturated, core.ctrl.eta.copy()


def test_priority_switch_is_smooth() -> None:
    """Switching the priority (A.10/3.53) moves the weights over ``priority_transition``
    (0.5 s): no arm torque step before saturation exceeds the rate limit (1000 N m/s x 1 ms)
    and nothing saturates. Switching within one tick would step the torques past it."""
    step, step_b, saturated, eta = _priority_switch(0.5)
    np.testing.assert_allclose(eta, PRIORITY_PRESETS["pallet_jack"])
    assert step <= PANDA_TAU_RATE_MAX * 1e-3, step
    assert saturated == 0
    step_fast, step_b_fast, _, _ = _priority_switch(1e-3)
    assert step_fast > PANDA_TAU_RATE_MAX * 1e-3, step_fast
    assert step_b < 0.05 * step_b_fast, (step_b, step_b_fast)


def _track_circle(feed_forward: bool, radius: float = 0.15, speed: float = 0.2) -> float:
    """Manipulation mode (whole-body), K = 1000 N/m: the operator's target runs a horizontal
    circle at ``speed`` m/s (the angular speed ramped in over 1 s), pose commands at 100 Hz and,
    with ``feed_forward``, the target's twist with each. Returns the RMS distance (m) between
    the EE and the reference circle at the tick's time, over 1.5 turns after the ramp."""
    core = RobotCore(RobotConfig(scene="empty"))
    core.request_mode(Mode.MANIPULATION)
    core.apply(StiffnessCommand(np.diag([1000.0] * 3 + [50.0] * 3)))
    s0 = core.snapshot()
    centre, quat = s0.ee_pos - np.array([radius, 0.0, 0.0]), rot_to_quat(s0.ee_rot)
    w = speed / radius

    def phase(t: float) -> tuple[float, float]:
        return (w * t * t / 2.0, w * t) if t < 1.0 else (w * (t - 0.5), w)

    t_start, t_end = 1.5, 1.5 + 1.5 * 2.0 * np.pi / w
    errors = []
    for i in range(int(t_end * 100)):
        phi, om = phase(i / 100.0)
        u = np.array([np.cos(phi), np.sin(phi), 0.0])
        core.apply(PoseCommand(centre + radius * u, quat))
        if feed_forward:
            core.apply(TwistCommand(radius * om * np.array([-u[1], u[0], 0.0]), np.zeros(3)))
        for j in range(10):
            core.tick()
            t = i / 100.0 + (j + 1) * 1e-3
            if t >= t_start:
                ph, _ = phase(t)
                ref = centre + radius * np.array([np.cos(ph), np.sin(ph), 0.0])
                errors.append(float(np.linalg.norm(core.model.ee_pos - ref)))
    return float(np.sqrt(np.mean(np.square(errors))))


def test_velocity_feed_forward_halves_the_tracking_error_on_a_moving_target() -> None:
    """ẋ_d in 2.19 (μ ẋ_d, and D damping ẋ − ẋ_d rather than the absolute EE velocity), and
    the equilibrium following the target at ẋ_d: on a 0.2 m/s circle the RMS error with the
    twist is at most half of that without (measured 2.0 mm vs 27.8 mm: without it D·v/K and
    the equilibrium filter's lag make the EE trail the target)."""
    rms_ff = _track_circle(True)
    rms = _track_circle(False)
    assert rms_ff <= 0.5 * rms, (rms_ff, rms)


def test_feed_forward_is_scaled_down_to_the_equilibrium_speed_bound() -> None:
    """A twist faster than the equilibrium may move (here bounded at 0.05 m/s) is scaled to
    it: the feed-forward never drives the EE past the limits (EE speed ≤ 0.06 m/s)."""
    core = RobotCore(RobotConfig(scene="empty"))
    core.request_mode(Mode.MANIPULATION)
    core.ctrl.cfg.max_target_speed = (0.05, 2.0)
    s0 = core.snapshot()
    quat = rot_to_quat(s0.ee_rot)
    top = 0.0
    for i in range(150):
        core.apply(PoseCommand(s0.ee_pos + np.array([0.0, 0.002 * i, 0.0]), quat))
        core.apply(TwistCommand(np.array([0.0, 0.2, 0.0]), np.zeros(3)))
        for _ in range(10):
            core.tick()
            top = max(top, float(np.linalg.norm(core.snapshot().ee_twist[:3])))
    assert 0.03 < top <= 0.06, top


def test_base_admittance_steady_state_and_time_constant() -> None:
    """M q̈ + D q̇ = τ: v → τ/D with time constant M/D (exact discretization)."""
    adm = BaseAdmittance()
    tau = np.array([52.0, -26.0, 2.08])
    h = 1.0 / 300.0
    tc = adm.time_constant
    n = int(round(tc[0] / h))
    for _ in range(n):
        v = adm.step(tau, h)
    expected = tau / adm.d * (1 - np.exp(-n * h / tc))
    np.testing.assert_allclose(v, expected, rtol=1e-12)
    for _ in range(3000):
        v = adm.step(tau, h)
    np.testing.assert_allclose(v, tau / adm.d, rtol=1e-9)


def test_base_velocity_in_mujoco_reaches_tau_over_d() -> None:
    """In the MuJoCo robot (locomotion mode), a constant base torque τ drives the real base
    at τ/D_adm in steady state, reached with the time constant M_adm/D_adm."""
    core = RobotCore(RobotConfig(scene="empty"))
    core.request_mode(Mode.LOCOMOTION)
    tau = np.array([31.2, 0.0])
    D, M = 104.0, 32.5
    vs, ts = [], []
    for k in range(3000):
        if k % 10 == 0:
            core.apply(BaseWrenchCommand(tau))
        core.tick()
        vs.append(core.world.v[0])
        ts.append(core.time)
    v = np.array(vs)
    t = np.array(ts)
    assert v[-1] == pytest.approx(tau[0] / D, rel=0.02)
    t63 = t[np.argmax(v >= 0.632 * tau[0] / D)]
    assert t63 == pytest.approx(M / D, rel=0.05)


def test_stiffness_clipping_is_counted() -> None:
    k = np.diag([5000.0, 5.0, 1000.0, 500.0, 0.5, 50.0])
    kc, changed = clip_stiffness(k, StiffnessBounds())
    assert changed
    np.testing.assert_allclose(np.diag(kc), [3000, 10, 1000, 300, 1, 50], atol=1e-9)
    ctrl = WholeBodyImpedance(ImpedanceConfig())
    assert ctrl.set_stiffness(k) and ctrl.clipped_count == 1
    assert not ctrl.set_stiffness(np.diag([500.0] * 3 + [20.0] * 3))
    assert ctrl.clipped_count == 1


def test_torque_rate_and_value_saturation() -> None:
    """A 2 m target step: |Δτ| ≤ 1000 N m/s · dt per tick and |τ| ≤ 87/12 N m."""
    core = RobotCore(RobotConfig(scene="empty"))
    s0 = core.snapshot()
    core.request_mode(Mode.MANIPULATION)
    core.ctrl.cfg.max_target_speed = (1e3, 1e3)
    core.ctrl.cfg.pose_tau = 1e-3
    core.apply(PoseCommand(s0.ee_pos + np.array([0.0, 0.0, -0.6]), rot_to_quat(s0.ee_rot)))
    prev = core.ctrl.tau_prev.copy()
    limits = np.array([87.0] * 4 + [12.0] * 3)
    saturated = False
    for _ in range(300):
        out = core.tick()
        assert np.all(np.abs(out.tau_arm - prev) <= 1.0 + 1e-9)
        assert np.all(np.abs(out.tau_arm) <= limits + 1e-9)
        saturated |= out.saturated
        prev = out.tau_arm
    assert saturated


def test_singular_configuration_gives_finite_torque() -> None:
    """Arm straight up (q_arm = 0, a singular configuration): Λ is damped, τ is finite."""
    core = RobotCore(RobotConfig(scene="empty", base_locked=True))
    core.world.set_state(np.zeros(10))
    core.reset_equilibrium()
    for _ in range(200):
        out = core.tick()
        assert np.all(np.isfinite(out.tau_arm)) and np.all(np.isfinite(out.tau_base))


def test_non_finite_state_holds_last_torque() -> None:
    core = RobotCore(RobotConfig(scene="empty"))
    core.run(0.05)
    ctrl, model = core.ctrl, core.model
    q, v = core.world.q, core.world.v
    model.update(q, v)
    good = ctrl.compute(model, q, v, core.dt).tau_arm
    v_bad = v.copy()
    v_bad[4] = np.nan
    model.update(q, v_bad)
    out = ctrl.compute(model, q, v_bad, core.dt)
    assert np.all(np.isfinite(out.tau_arm)) and out.saturated
    np.testing.assert_allclose(out.tau_arm, good)
