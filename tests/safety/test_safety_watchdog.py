"""Command watchdog, liveliness and re-engagement on the robot's clock (in process, real
MuJoCo, real validation; the bus-level behaviour is in test_safety_faults.py)."""

from __future__ import annotations

import numpy as np
from safety_helpers import A_LIN, ACTUATOR_SETTLE, STOPPED, Rig, Teleop

from hitl.commands import HandCommand, Mode, ModeCommand, PoseCommand
from robot_side.core import rot_to_quat

TIMEOUT = 0.1


def _hold_run(rig: Rig, seconds: float) -> list[tuple[float, float, float, np.ndarray]]:
    """Tick for ``seconds`` without commands; per tick (t, |v_base| measured, |v_base|
    commanded, EE in the base frame)."""
    rows = []
    for _ in range(int(round(seconds * 1000))):
        rig.tick()
        s = rig.core.snapshot()
        v_cmd = float(np.hypot(*s.base_velocity_cmd[:2]))
        rows.append((s.t, float(np.hypot(s.v[0], s.v[1])), v_cmd, rig.ee_in_base()))
    return rows


def test_silence_holds_base_ramps_to_zero_arm_holds_pose_in_base_frame():
    """Commands stop: hold at the first tick past t_last + 100 ms; the base command ramps to 0
    at a_max (exactly linear) so the base stops by t_last + 0.1 + v/a_max (+ the actuator's
    settling); then the EE drifts < 5 mm over 5 s in the base frame; the mode event is there."""
    rig = Rig.make()
    op = Teleop(rig, v=0.4)
    op.start()
    op.run(2.5)
    core = rig.core
    t_last = rig.safety.status.last_command_time
    v0 = float(np.hypot(*core.v_base_out[:2]))
    assert v0 > 0.35  # the base is driving
    rows = _hold_run(rig, 6.0)
    t_hold = rig.safety.status.hold_since
    assert TIMEOUT < t_hold - t_last <= TIMEOUT + core.dt + 1e-9
    assert core.mode_events[-1][1] is Mode.HOLD
    assert core.mode_events[-1][2] in ("timeout:pose", "timeout:stiffness", "timeout:base_wrench")
    assert rig.safety.status.state == "hold"
    t = np.array([r[0] for r in rows])
    v_meas = np.array([r[1] for r in rows])
    v_cmd = np.array([r[2] for r in rows])
    # the command ramps down in steps of exactly a_max h (one per admittance step)
    h = core.dt * core.cfg.admittance_every
    ramp = v_cmd[(t >= t_hold) & (v_cmd > 0)]
    steps = -np.diff(ramp)
    steps = steps[steps > 0]
    np.testing.assert_allclose(steps, A_LIN * h, rtol=1e-9)
    v_hold = float(v_cmd[np.searchsorted(t, t_hold)])
    t_zero = float(t[np.argmax((v_cmd == 0.0) & (t > t_hold))])
    assert abs((t_zero - t_hold) - v_hold / A_LIN) <= h + core.dt  # ramp time = v/a_max
    bound = t_last + TIMEOUT + v0 / A_LIN + h + core.dt
    assert np.all(v_cmd[t >= bound] == 0.0)
    assert np.all(v_meas[t >= bound + ACTUATOR_SETTLE] <= STOPPED)
    i = int(np.argmax((v_meas <= STOPPED) & (t > t_hold)))
    j = int(np.searchsorted(t, t[i] + 5.0))
    assert j < len(t)
    P = np.array([r[3] for r in rows])
    drift = np.linalg.norm(P[i:j] - P[i], axis=1)
    assert drift.max() <= 5e-3, drift.max()
    assert core.world.warnings() == dict.fromkeys(core.world.warnings(), 0)


def test_hold_stiffness_is_clipped_into_the_compliant_range():
    """Eigenvalues into [200, 400] N/m and [10, 20] Nm/rad, principal directions kept."""
    rig = Rig.make()
    core = rig.core
    R = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0]
    K = np.zeros((6, 6))
    K[:3, :3] = R @ np.diag([100.0, 300.0, 2000.0]) @ R.T
    K[3:, 3:] = np.diag([5.0, 15.0, 50.0])
    core.ctrl.set_stiffness(K)
    Kh = core.hold_stiffness()
    np.testing.assert_allclose(Kh[:3, :3], R @ np.diag([200.0, 300.0, 400.0]) @ R.T, atol=1e-9)
    np.testing.assert_allclose(Kh[3:, 3:], np.diag([10.0, 15.0, 20.0]), atol=1e-9)


def test_hold_stiffness_is_capped_and_ramps_by_the_first_order_filter():
    rig = Rig.make()
    op = Teleop(rig, v=0.0, k=2000.0)
    op.start()
    op.run(1.0)
    core = rig.core
    k0 = core.ctrl.stiffness.current.copy()
    assert abs(k0[0, 0] - 2000.0) < 1e-5
    while core.mode is not Mode.HOLD:
        rig.tick()
    kt = core.ctrl.stiffness.target
    np.testing.assert_allclose(np.diag(kt), [400, 400, 400, 20, 20, 20], atol=1e-9)
    # K(n) = K_h + (K_0 − K_h)(1 − dt/τ)^n, τ = 50 ms
    a = core.dt / core.ctrl.cfg.stiffness_tau
    n0 = 0
    k_start = core.ctrl.stiffness.current.copy()
    for n in range(1, 40):
        rig.tick()
        expected = kt + (k_start - kt) * (1 - a) ** (n - n0)
        np.testing.assert_allclose(core.ctrl.stiffness.current, expected, rtol=1e-9, atol=1e-9)


def test_resume_needs_fresh_commands_and_starts_from_the_measured_state():
    rig = Rig.make()
    op = Teleop(rig, v=0.25)
    op.start()
    op.run(1.5)
    core = rig.core
    t_before = core.time
    while core.mode is not Mode.HOLD:
        rig.tick()
    rig.tick(500)
    # stale commands (stamped before the hold, older than the timeout) are rejected
    for c in op.commands(t_before):
        assert not rig.send(c)
    assert rig.intake.rejected.counts["stale"] == 3
    rig.tick(50)
    assert core.mode is Mode.HOLD
    # fresh ones: the robot resumes after 3 of each stream that was armed
    n_fresh = 0
    op.t0 = core.time  # the operator restarts its path from where it sees the EE
    op.p0 = core.snapshot().ee_pos + np.array([0.05, 0.0, 0.0])  # 5 cm off: must not jump
    while core.mode is Mode.HOLD:
        for c in op.commands(core.time):
            rig.send(c)
        n_fresh += 1
        assert n_fresh <= 3
        p_ee = core.snapshot().ee_pos
        rig.tick(10)
    assert n_fresh == 3
    assert core.mode is Mode.MANIPULATION
    assert core.mode_events[-1][2].startswith("resume")
    assert rig.safety.status.state == "ok" and rig.safety.status.resumes == 1
    # the equilibrium started at the measured EE and moves toward the target at ≤ 1 m/s
    assert np.linalg.norm(core.ctrl.p_d - p_ee) <= 0.01 * 1.0 + 2e-3
    p_prev = core.ctrl.p_d.copy()
    for _ in range(80):  # (within the timeout: no new commands come)
        rig.tick()
        step = np.linalg.norm(core.ctrl.p_d - p_prev)
        assert step <= 1.0 * core.dt + 1e-12
        p_prev = core.ctrl.p_d.copy()


def test_explicit_mode_request_reengages_and_requested_hold_does_not_auto_resume():
    rig = Rig.make()
    op = Teleop(rig, v=0.0)
    op.start()
    op.run(0.5)
    core = rig.core
    rig.send(ModeCommand(Mode.HOLD, "pause", core.time))
    assert core.mode is Mode.HOLD and rig.safety.status.state == "requested"
    op.run(0.5)  # fresh setpoints do not resume a requested hold
    assert core.mode is Mode.HOLD
    rig.send(ModeCommand(Mode.MANIPULATION, "go on", core.time))
    assert core.mode is Mode.MANIPULATION and rig.safety.status.state == "ok"


def test_liveliness_loss_of_a_commanding_node_holds_a_watcher_does_not():
    rig = Rig.make()
    op = Teleop(rig, v=0.0)
    op.start()
    op.run(0.3)
    core = rig.core
    rig.safety.on_liveliness("recorder", False)  # never sent a setpoint
    rig.tick()
    assert core.mode is Mode.MANIPULATION
    rig.safety.on_liveliness("operator", False)
    t = core.time
    rig.tick()
    assert core.mode is Mode.HOLD
    st = rig.safety.status
    assert st.state == "no_operator" and st.reason == "operator_lost:operator"
    assert st.hold_since == t
    # the same node comes back (new session, sequence from 1): accepted, and it resumes
    rig.safety.on_liveliness("operator", True)
    rig.tick()
    rig.seq.clear()
    for _ in range(3):
        for c in op.commands(core.time):
            assert rig.send(c)
        rig.tick(10)
    assert core.mode is Mode.MANIPULATION


def test_hand_is_not_watched_and_follows_in_hold():
    rig = Rig.make()
    core = rig.core
    rig.send(HandCommand(0.5, core.time))
    rig.tick(300)
    assert core.mode is Mode.IDLE  # a hand command alone arms nothing
    op = Teleop(rig, v=0.0)
    op.start()
    op.run(0.2)
    rig.tick(150)
    assert core.mode is Mode.HOLD
    rig.send(HandCommand(1.0, core.time))
    assert core.world.data.ctrl[core.world._hand_act] == 1.0


def test_pose_commands_in_hold_move_nothing():
    rig = Rig.make()
    op = Teleop(rig, v=0.0)
    op.start()
    op.run(0.3)
    core = rig.core
    rig.tick(150)
    assert core.mode is Mode.HOLD
    p_d = core.ctrl.p_d.copy()
    s = core.snapshot()
    rig.send(PoseCommand(s.ee_pos + 0.1, rot_to_quat(s.ee_rot), core.time))
    rig.tick(100)
    assert core.mode is Mode.HOLD  # one stream alone does not resume (3 were armed)
    np.testing.assert_allclose(core.ctrl.p_target, core.ctrl.p_d)
    assert np.linalg.norm(core.ctrl.p_d - p_d) < 1e-6
