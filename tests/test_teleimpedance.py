"""Manipulation by tele-impedance on the robot (thesis §4.2.1, Eq. 4.4, Fig. 4.18): the
operator's hand displacement (motion planner) and co-contraction (EMG) become the EE target
and the Cartesian stiffness of the whole-body impedance controller."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from devices.emg.device import EmgSynthetic
from devices.mocap.devices import MocapSynthetic
from devices.mocap.synthetic import Phase
from devices.teleop import TeleopOperator
from hitl.commands import BaseWrenchCommand, Mode, PoseCommand, StiffnessCommand
from robot_side.core import RobotConfig, RobotCore, rot_to_quat


@pytest.fixture(scope="module")
def manipulation_run():
    """Stand, raise the right arm (→ manipulation), hold it raised while the synthetic EMG
    script runs its co-contraction phases."""
    script = [Phase(1.5, 0.5, name="stand"), Phase(10.0, 1.0, r_arm=1.0, name="right up")]
    dev = TeleopOperator(MocapSynthetic(script), EmgSynthetic())
    core = RobotCore(RobotConfig(scene="empty"))
    dev.connect()
    log = []
    for k in range(10000):  # the synthetic EMG script lasts 10 s
        if k % 10 == 0:
            s = core.snapshot()
            dev.observe(s.ee_pos, rot_to_quat(s.ee_rot))
            sent = dev.poll(core.time)
            for out in sent:
                core.apply(out.command)
            k_cmd = [o.command.stiffness for o in sent if isinstance(o.command, StiffnessCommand)]
            poses = [o.command for o in sent if isinstance(o.command, PoseCommand)]
            log.append(
                (
                    core.time,
                    core.mode,
                    k_cmd[-1] if k_cmd else None,
                    poses[-1] if poses else None,
                    s,
                    dev.emg.last_a_cc,
                )
            )
        core.tick()
    return log, core


def test_switches_to_manipulation_and_streams_pose_and_stiffness(manipulation_run):
    log, core = manipulation_run
    assert [m.value for _, m, _ in core.mode_events] == ["locomotion", "manipulation"]
    manip = [r for r in log if r[1] is Mode.MANIPULATION]
    assert len(manip) > 500
    assert all(r[2] is not None and r[3] is not None for r in manip[1:])


def test_robot_renders_the_tele_impedance_stiffness(manipulation_run):
    """The controller's commanded stiffness is the operator's (within clipping bounds, which
    the shaper already applies), and the rendered one follows it through the 50 ms filter."""
    log, core = manipulation_run
    manip = [r for r in log if r[1] is Mode.MANIPULATION and r[2] is not None]
    for prev, cur in zip(manip[:-1], manip[1:], strict=True):
        np.testing.assert_allclose(cur[4].k_commanded, prev[2], atol=1e-9)  # last one sent
    k_diag = np.array([np.diag(r[2])[:3] for r in manip])
    assert np.ptp(k_diag[:, 0]) > 100.0  # the co-contraction phases change the stiffness
    # once the command has been steady for 250 ms (5 filter time constants: e^-5 < 1 %), the
    # rendered stiffness equals it
    steady = [
        i
        for i in range(25, len(manip))
        if all(np.array_equal(manip[j][2], manip[i][2]) for j in range(i - 25, i))
    ]
    assert steady
    for i in steady:
        np.testing.assert_allclose(manip[i][4].k_rendered, manip[i][2], rtol=0.02, atol=1.0)


def test_stiffness_grows_with_co_contraction(manipulation_run):
    log, _ = manipulation_run
    manip = [r for r in log if r[1] is Mode.MANIPULATION and r[2] is not None]
    a = np.array([r[5] for r in manip])
    vol = np.array([np.prod(np.linalg.eigvalsh(r[2][:3, :3])) for r in manip])
    lo, hi = a < 0.1 * a.max(), a > 0.5 * a.max()
    assert lo.sum() > 10 and hi.sum() > 10  # both relaxed and co-contracted phases are seen
    assert vol[hi].mean() > 2.0 * vol[lo].mean()


def test_ee_tracks_the_motion_planner_target(manipulation_run):
    log, _ = manipulation_run
    manip = [r for r in log if r[1] is Mode.MANIPULATION and r[3] is not None]
    p0 = manip[0][3].position
    s0 = manip[0][4].ee_pos
    assert np.linalg.norm(p0 - s0) < 0.02  # no jump at the start of the mode
    final_target = manip[-1][3].position
    final_ee = manip[-1][4].ee_pos
    assert np.linalg.norm(final_target - p0) > 0.05  # the hand did move the target
    assert np.linalg.norm(final_ee - final_target) < 0.02


def test_operator_rerun_recording_has_the_interface_entities(spawn, endpoint, tmp_path):
    """`hitl operator --save` writes the operator's view: skeleton, CoP, support polygon,
    dead-zone, ΔC_P, τ_v, EMG, a_cc and the human stiffness ellipsoid."""
    rrd = tmp_path / "operator.rrd"
    robot = spawn(
        "robot",
        "--listen",
        endpoint,
        "--lockstep",
        "--duration",
        "4",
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
        "synthetic",
        "--script",
        "arms",
        "--emg-source",
        "synthetic",
        "--save",
        str(rrd),
    )
    rc, out = robot.wait(180)
    assert rc == 0, out
    orc, oout = op.wait(60)
    assert orc == 0, oout
    rerun = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    v = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert v.returncode == 0, v.stderr
    stats = subprocess.run([rerun, "rrd", "stats", str(rrd)], capture_output=True, text=True)
    text = stats.stdout + stats.stderr
    for entity in (
        "/operator/skeleton",
        "/operator/com",
        "/operator/cop_estimate",
        "/operator/cop_measured",
        "/operator/support_polygon",
        "/operator/dead_zone",
        "/operator/delta_cop",
        "/plots/operator/tau_v/x",
        "/plots/emg/raw/biceps",
        "/plots/emg/envelope/triceps",
        "/plots/emg/a_cc",
        "/operator/arm/human_stiffness",
    ):
        assert entity in text, entity


def _major_axis_deg(k3: np.ndarray, direction: np.ndarray) -> float:
    """Angle (deg) between the stiffness ellipsoid's major axis and a world direction."""
    w, v = np.linalg.eigh(0.5 * (k3 + k3.T))
    return float(np.degrees(np.arccos(min(1.0, abs(float(v[:, -1] @ direction))))))


def test_stiffness_frame_follows_the_base_yaw_door_locomotion_drill() -> None:
    """The thesis' sequence (Fig. 4.20a then b): manipulation with the co-contracted arm's
    major stiffness axis along the operator's forward (the door pull), locomotion in which
    the base turns 90° (left), manipulation again (the drill push). The operator's forward
    is the robot's forward each time, so the rendered ellipsoid's major axis must be world x
    in the first phase and world y in the last, within 5° (with the stiffness frame left at
    the world it would be 90° off)."""
    from devices.emg.sources import Phase as EmgPhase
    from devices.emg.sources import SyntheticEmgSource

    script = [
        Phase(1.5, 0.5, name="stand"),
        Phase(4.0, 0.8, r_arm=1.4, name="right up: door"),
        Phase(2.0, 0.8, r_arm=1.4, l_arm=1.4, name="left up too"),
        Phase(7.0, 0.8, name="both down: locomotion, turn"),
        Phase(4.0, 0.8, r_arm=1.4, name="right up: drill"),
    ]
    emg_script = (
        EmgPhase(duration=1.0, biceps=0.0, triceps=0.0, label="rest"),
        EmgPhase(duration=1.0, biceps=1.0, triceps=0.05, label="mvc_biceps"),
        EmgPhase(duration=1.0, biceps=0.05, triceps=1.0, label="mvc_triceps"),
        EmgPhase(duration=17.0, biceps=0.6, triceps=0.6, label="cocontraction"),
    )
    dev = TeleopOperator(MocapSynthetic(script), EmgSynthetic(SyntheticEmgSource(emg_script)))
    core = RobotCore(RobotConfig(scene="empty"))
    dev.connect()
    turn = (9.0, 13.5)  # s: the operator turns the robot (a direct base yaw torque)
    axes: dict[str, list[float]] = {"door": [], "drill": []}
    for k in range(18500):
        if k % 10 == 0:
            s = core.snapshot()
            dev.observe(s.ee_pos, rot_to_quat(s.ee_rot))
            dev.observe_base(*s.base_pose)
            for out in dev.poll(core.time):
                cmd = out.command
                if out.stream == "base_wrench" and turn[0] <= core.time <= turn[1]:
                    err = np.pi / 2 - s.base_pose[2]  # yaw rate 2·err, at most 0.6 rad/s
                    cmd = BaseWrenchCommand(cmd.force, 20.8 * float(np.clip(2 * err, -0.6, 0.6)))
                core.apply(cmd)
            if core.mode is Mode.MANIPULATION and core.time > 2.0:
                k3 = s.k_rendered[:3, :3]
                w = np.linalg.eigvalsh(k3)
                if w[-1] > 1.5 * w[-2]:  # an ellipsoid with a major axis
                    phase = "door" if core.time < turn[0] else "drill"
                    axes[phase].append(_major_axis_deg(k3, np.eye(3)[0 if phase == "door" else 1]))
        core.tick()
    modes = [m.value for _, m, _ in core.mode_events]
    assert modes == ["locomotion", "manipulation", "locomotion", "manipulation"], modes
    drill_start = [t for t, m, _ in core.mode_events if m is Mode.MANIPULATION][-1]
    assert drill_start > turn[1]
    assert abs(core.world.q[2] - np.pi / 2) < 0.05  # the base did turn 90°
    assert len(axes["door"]) > 100 and len(axes["drill"]) > 100, {
        k: len(v) for k, v in axes.items()
    }
    assert max(axes["door"]) < 5.0 and max(axes["drill"]) < 5.0, {
        k: max(v) for k, v in axes.items()
    }
