"""Locomotion mode on the robot (thesis §4.2.1): the operator's CoP drives the base through the
admittance (2.17) while the arm is held by a decoupled soft impedance; the arm gestures switch
modes without a jump."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from devices.mocap.devices import MocapSynthetic
from devices.mocap.synthetic import Phase, arm_script
from devices.teleop import TeleopOperator
from hitl.commands import Mode
from robot_side.core import RobotConfig, RobotCore, rot_to_quat

DATA = Path(__file__).parent / "data" / "mocap"
K_S, M_ADM, D_ADM = 300.0, 32.5, 104.0  # thesis §4.2.1: K_S, M_adm and D_adm along x


def _drive(device, core: RobotCore, seconds: float, on_tick=None) -> None:
    """Poll the device at 100 Hz of robot time and apply its commands (as the bus would)."""
    device.connect()
    for k in range(int(seconds * 1000)):
        if k % 10 == 0:
            s = core.snapshot() if hasattr(device, "observe") else None
            if s is not None:
                device.observe(s.ee_pos, rot_to_quat(s.ee_rot))
            for out in device.poll(core.time):
                core.apply(out.command)
        core.tick()
        if on_tick is not None:
            on_tick(k)


@pytest.fixture(scope="module")
def lean_run():
    """Stand 2 s, then lean forward 0.12 rad (1.5 s ramp) and hold 6.5 s: the CoP leaves the
    dead-zone (50 % of the support polygon's area) by about 1.5 cm."""
    dev = MocapSynthetic([Phase(2.0, 0.5, name="stand"), Phase(8.0, 1.5, lean=0.12, name="fwd")])
    core = RobotCore(RobotConfig(scene="empty"))
    core.request_mode(Mode.LOCOMOTION)
    log = []

    def rec(k: int) -> None:
        if k % 10 == 0 and dev.last_result is not None:
            s = core.snapshot()
            log.append(
                (
                    core.time,
                    core.world.v[:3].copy(),
                    dev.last_result.delta_base.copy(),
                    s.base_pose.copy(),
                    s.ee_pos.copy(),
                    dev.last_result.tau_base.copy(),
                )
            )

    _drive(dev, core, 10.0, rec)
    return log, core


def test_still_operator_moves_the_base_not_at_all(lean_run):
    log, _ = lean_run
    still = [r for r in log if r[0] < 2.0]
    assert all(np.all(r[2] == 0.0) for r in still)  # inside the dead-zone
    assert max(np.linalg.norm(r[3][:2]) for r in still) < 1e-6


def test_forward_lean_gives_steady_base_velocity_300_d_over_104(lean_run):
    """Eq. 2.17 in locomotion: M_adm v̇ + D_adm v = τ_v^vir, with τ_v^vir = K_S ΔC_P + K_D ΔĊ_P
    (Eq. 4.3) the device's output alone (the arm is decoupled). In the hold the base velocity
    is 300·d/104 m/s on average (d = ΔC_P along x), and at every 10 ms sample it follows the
    device's τ through the admittance's first-order lag M/D = 0.31 s within 5 %: the
    operator's sway moves d by a few mm around its ~1.5 cm."""
    log, _ = lean_run
    t = np.array([r[0] for r in log])
    tau = np.array([r[5][0] for r in log])
    lag = np.exp(-D_ADM * 0.01 / M_ADM)  # exact ZOH of the lag over one 10 ms poll period
    model = np.zeros(len(log))
    for k in range(1, len(log)):
        model[k] = lag * model[k - 1] + (1.0 - lag) * tau[k - 1] / D_ADM
    steady = t > 8.0
    d = np.array([r[2] for r in log])[steady]
    v = np.array([r[1] for r in log])[steady]
    assert np.all(d[:, 0] > 0.005)  # the lean is beyond the dead-zone
    assert v[:, 0].mean() == pytest.approx(K_S * d[:, 0].mean() / D_ADM, rel=0.05)
    np.testing.assert_allclose(v[:, 0], model[steady], rtol=0.05)
    assert np.all(np.abs(v[:, 1]) < 0.05 * np.abs(v[:, 0]) + 1e-4)


def test_arm_is_held_in_the_base_frame_while_the_base_moves(lean_run):
    log, _ = lean_run
    rel = np.array([r[4][:2] - r[3][:2] for r in log])
    travel = log[-1][3][0] - log[0][3][0]
    assert travel > 0.15  # the base did move, 0.19 m (precondition of the check below)
    assert np.max(np.linalg.norm(rel - rel[0], axis=1)) < 0.02


def test_mode_switch_sequence_on_the_robot_without_a_jump():
    """right arm up → manipulation; right down alone → no change; left up, both down → loco.
    At every switch the equilibrium is re-seated on the measured state: the EE velocity is
    continuous across the switch tick and the task wrench does not grow."""
    core = RobotCore(RobotConfig(scene="empty"))
    dev = TeleopOperator(MocapSynthetic(arm_script()))
    rows: list[tuple[int, float, float]] = []

    def rec(k: int) -> None:
        s = core.snapshot()
        rows.append(
            (
                len(core.mode_events),
                float(np.linalg.norm(s.ee_twist[:3])),
                float(np.linalg.norm(core.last_output.wrench[:3])),
            )
        )

    _drive(dev, core, 12.0, rec)
    modes = [m.value for _, m, _ in core.mode_events]
    assert modes == ["locomotion", "manipulation", "locomotion"]
    n_events = np.array([r[0] for r in rows])
    speed = np.array([r[1] for r in rows])
    wrench = np.array([r[2] for r in rows])
    switches = np.flatnonzero(np.diff(n_events)) + 1
    assert len(switches) == 2  # the two switches after the initial one
    for k in switches:
        assert abs(speed[k] - speed[k - 1]) < 0.05, (k, speed[k - 3 : k + 3])
        assert wrench[k] <= wrench[k - 1] + 5.0, (k, wrench[k - 3 : k + 3])


def test_two_processes_recorded_walk_drives_the_base_forward(spawn, endpoint):
    """A recorded walking trial (real Vicon C3D) replayed by `hitl operator` drives the
    simulated base of `hitl robot` (two processes over Zenoh, lockstep) in the walking
    direction: forward (+x), little sideways."""
    robot = spawn(
        "robot",
        "--listen",
        endpoint,
        "--lockstep",
        "--duration",
        "3.5",
        "--scene",
        "empty",
        "--headless",
    )
    op = spawn(
        "operator",
        "--connect",
        endpoint,
        "--lockstep",
        "--device",
        "teleop",
        "--source",
        "replay",
        "--file",
        str(DATA / "kineticstoolkit_walk" / "walk.c3d"),
    )
    rc, out = robot.wait(180)
    assert rc == 0, out
    summary = json.loads(out[out.index("{") :])
    dx, dy, _ = summary["base_displacement_m"]
    assert dx > 0.05 and abs(dy) < 0.3 * dx
    assert summary["active_mode"] == "locomotion"  # (a safe hold may follow the replay's end)
    assert summary["messages_rejected"] == {}
    orc, oout = op.wait(60)
    assert orc == 0, oout
