"""Co-carry scene (thesis §4.1.1): layout, the case on its table, the handle's F/T
sensor, the human's wrist and the magnetic clamp. Real MuJoCo, simulation time only.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from devices.ft_handle.model import HandleConfig, handle_weight_on_sensor
from sim import SimWorld, build_model
from sim.holds import JointHold
from sim.partner import BREAK_FORCE, CAPTURE_DISTANCE, HANDLE_OFFSET_EE, WristTrajectory

G = 9.81


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model("co_carry")


@pytest.fixture()
def world(model: mujoco.MjModel) -> SimWorld:
    w = SimWorld(model)
    w.reset()
    return w


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.ravel())
    return q


def seat_and_clamp(w: SimWorld, hold: JointHold, duration: float = 1.5) -> None:
    """The scripted human brings the wearable part to the clamp face and clamps."""
    assert w.partner is not None and w.handle is not None and w.clamp is not None
    p0, _ = w.partner.wrist_pose()
    pc, Rc = w.handle.clamp_pose()
    q = _quat(Rc)
    t0 = w.time
    w.partner.play(
        WristTrajectory.from_arrays(
            [t0, t0 + duration, t0 + duration + 0.5], [p0, pc, pc], [q, q, q]
        )
    )
    hold.step(int((duration + 0.5) / w.dt))
    assert w.clamp.engage()


def test_layout_is_the_thesis_setup(world: SimWorld) -> None:
    """MOCA 0.6 m from the human, the case 0.8 m and the goal 2.8 m away (thesis §4.1.1)."""
    w = world
    assert w.partner is not None
    start = w.q[:2]
    wrist, _ = w.partner.wrist_pose()
    case, _ = w.body_pose("case")
    goal = w.site_position("goal")
    assert np.linalg.norm(wrist[:2] - start) == pytest.approx(0.6, abs=1e-6)
    assert np.linalg.norm(case[:2] - start) == pytest.approx(0.8, abs=1e-6)
    assert np.linalg.norm(goal[:2] - start) == pytest.approx(2.8, abs=1e-4)
    m = w.model
    case_id = m.body("case").id
    assert m.body_subtreemass[case_id] == pytest.approx(3.1)
    shell = m.geom("case_shell")
    assert 2 * shell.size == pytest.approx([0.44, 0.34, 0.14])
    assert "case" in w.grasp_welds


def test_case_rests_on_the_table_at_its_height(world: SimWorld) -> None:
    w = world
    hold = JointHold(w)
    top = w.model.geom("table_case_top")
    table_z = w.model.body("table_case").pos[2] + top.pos[2] + top.size[2]
    hold.step(2000)
    bottom = w.site_position("case_bottom")
    p, R = w.body_pose("case")
    assert table_z == pytest.approx(0.70)
    assert bottom[2] == pytest.approx(table_z, abs=1e-4)  # soft contact: under 0.1 mm
    assert p[:2] == pytest.approx([0.8, 0.0], abs=1e-5)
    assert R[:, 2] @ [0, 0, 1] == pytest.approx(1.0, abs=1e-8)
    # at rest: the table carries the case's weight
    wa = w.watch_contacts(w.body_geoms("case"), w.body_geoms("table_case"))
    hold.step(10)
    assert wa.force == pytest.approx([0, 0, 3.1 * G], abs=1e-3)


def test_handle_frame_is_210mm_along_minus_y_of_the_ee(world: SimWorld) -> None:
    w = world
    assert w.handle is not None
    p_ee, R_ee = w.ee_pose()
    p_ft, R_ft = w.handle.pose()
    assert R_ee.T @ (p_ft - p_ee) == pytest.approx(HANDLE_OFFSET_EE, abs=1e-9)
    assert R_ft == pytest.approx(R_ee, abs=1e-9)
    assert w.handle.mass == pytest.approx(0.47)
    # the handle is part of the hand's subtree: the flange F/T compensation includes it
    assert w.hand_mass == pytest.approx(0.70 + 0.47)


@pytest.mark.parametrize(
    "q_arm",
    [
        None,  # home
        np.array([0.4, -0.5, 0.3, -2.0, 0.6, 1.9, -0.7]),
        np.array([-0.8, 0.2, -0.4, -1.6, -1.2, 2.4, 2.0]),
    ],
)
def test_ft_at_rest_reads_the_handle_weight_in_the_sensor_frame(
    world: SimWorld, q_arm: np.ndarray | None
) -> None:
    w = world
    assert w.handle is not None
    hold = JointHold(w, q_arm)
    w.lock_base(True)
    hold.step(3000)
    reading = w.handle.wrench()
    _, R_ft = w.handle.pose()
    f = R_ft.T @ np.array([0.0, 0.0, -0.47 * G])
    expected = np.concatenate([f, np.cross([0.0, -0.06, 0.0], f)])
    assert reading == pytest.approx(expected, abs=2e-4)
    # the device's own weight compensation (its defaults) cancels it on this sensor
    cfg = HandleConfig()
    dev = handle_weight_on_sensor(R_ft, cfg.mass, np.array(cfg.com), cfg.gravity)
    assert reading - dev == pytest.approx(np.zeros(6), abs=2e-4)


def test_wrist_follows_the_intended_pose_through_the_arm_impedance(world: SimWorld) -> None:
    w = world
    assert w.partner is not None
    hp = w.partner
    hold = JointHold(w)
    p0, _ = hp.wrist_pose()
    q0 = hp.wrist_quat()
    target = p0 + np.array([0.10, -0.05, 0.02])
    tr = WristTrajectory.from_arrays([0.0, 1.0, 2.0], [p0, target, target], [q0, q0, q0])
    hp.play(tr)
    hold.step(500)
    p_mid, _ = hp.wrist_pose()
    # on the way: lags the moving intent a little (D v / K = 31.3 x 0.11 / 500 ~ 7 mm)
    intended = p0 + 0.5 * (target - p0)
    assert 0.0 < np.linalg.norm(p_mid - intended) < 0.012
    hold.step(1500)
    p1, _ = hp.wrist_pose()
    assert p1 == pytest.approx(target, abs=1e-4)
    assert hp.arm_force()[:3] == pytest.approx(np.zeros(3), abs=0.05)
    # the arm is a spring: a 10 N load would move the free wrist 10 / K_t
    assert hp.k_t == pytest.approx(500.0)


def test_streamed_targets_give_their_velocity_and_a_pause_stands_still(world: SimWorld) -> None:
    """Targets set every step without a velocity are followed with their finite-difference
    velocity (no lag from the damping); when they stop, the intent stands still."""
    w = world
    assert w.partner is not None
    hp = w.partner
    hold = JointHold(w)
    p0, _ = hp.wrist_pose()
    v = np.array([0.0, 0.0, 0.05])
    for _ in range(1000):
        hp.set_wrist_target(p0 + v * (w.time + w.dt))  # the pose for the step's end
        hold.step()
    p_d, _ = hp.wrist_target()
    # K_t (p_d - p) + D_t (v_d - v) = m a = 0 at steady speed: no lag once v = v_d
    assert hp.wrist_pose()[0] == pytest.approx(p_d, abs=2e-4)
    assert hp.wrist_velocity()[0] == pytest.approx(v, abs=2e-3)
    hold.step(1000)  # no new target: the velocity lapses after one period, the wrist stops
    assert hp.wrist_velocity()[0] == pytest.approx(np.zeros(3), abs=1e-4)
    assert hp.wrist_pose()[0] == pytest.approx(p_d, abs=1e-4)


def test_clamp_catches_only_at_the_clamp_face(world: SimWorld) -> None:
    w = world
    assert w.clamp is not None and w.handle is not None and w.partner is not None
    hold = JointHold(w)
    assert not w.clamp.engage()  # the wrist starts 0.6 m away
    assert not w.clamp.clamped and w.clamp.events == []
    pc, Rc = w.handle.clamp_pose()
    w.partner.set_wrist_target(pc + np.array([0.0, 0.0, 2 * CAPTURE_DISTANCE]), _quat(Rc))
    hold.step(2000)
    assert not w.clamp.engage()
    w.partner.set_wrist_target(pc, _quat(Rc))
    hold.step(1000)
    p_before = w.partner.wrist_pose()[0]
    assert w.clamp.engage() and w.clamp.clamped
    assert w.clamp.events[-1].cause == "engage"
    hold.step(200)
    # nothing jumps when it catches, and nothing pulls while the human holds still
    assert w.partner.wrist_pose()[0] == pytest.approx(p_before, abs=1e-5)
    assert np.linalg.norm(w.clamp.force()) < 0.05
    w.clamp.release()
    assert not w.clamp.clamped and w.clamp.events[-1].cause == "release"


def _pull(
    w: SimWorld, hold: JointHold, speed: float, limit_s: float
) -> list[tuple[float, float, float, float]]:
    """Move the intent straight out of the clamp (-y of Σ_FT) at ``speed``; log every step."""
    assert w.partner is not None and w.handle is not None and w.clamp is not None
    pc, Rc = w.handle.clamp_pose()
    out = Rc @ np.array([0.0, -1.0, 0.0])
    q = _quat(Rc)
    t0 = w.time
    log = []
    while w.clamp.clamped and w.time - t0 < limit_s:
        tt = w.time - t0
        w.partner.set_wrist_target(pc + out * speed * tt, q, velocity=out * speed)
        hold.step()
        ft = w.handle.wrench() - w.handle.weight_wrench()
        log.append(
            (
                w.time,
                float(np.linalg.norm(w.clamp.force())),
                float(np.linalg.norm(ft[:3])),
                float(np.linalg.norm(w.partner.arm_force()[:3])),
            )
        )
    return log


def test_clamp_breaks_near_36_54_N_when_the_wrist_pulls_away_slowly(world: SimWorld) -> None:
    w = world
    assert w.clamp is not None and w.handle is not None and w.partner is not None
    w.lock_base(True)
    hold = JointHold(w)
    seat_and_clamp(w, hold)
    log = _pull(w, hold, speed=0.01, limit_s=30.0)
    assert not w.clamp.clamped, "the clamp never broke"
    ev = w.clamp.events[-1]
    assert ev.cause == "break" and not ev.clamped
    assert abs(ev.force - BREAK_FORCE) <= 0.1 * BREAK_FORCE
    # the handle's F/T (weight removed) saw the same pull at the last clamped step: an
    # independent reading of the detachment force, and the human's arm pulled as much
    _, f_clamp, f_ft, f_arm = log[-1]
    assert abs(f_ft - BREAK_FORCE) <= 0.1 * BREAK_FORCE
    assert f_ft == pytest.approx(f_clamp, rel=0.01)
    assert f_arm == pytest.approx(f_clamp, rel=0.02)
    # a slow pull: the force rose smoothly through 30 N before the break
    forces = np.array([r[1] for r in log])
    assert forces.max() == pytest.approx(ev.force)
    assert np.all(np.diff(forces[-500:]) > 0)
    # after the break the handle carries only its own weight again
    hold.step(1000)
    rest = w.handle.wrench() - w.handle.weight_wrench()
    assert np.linalg.norm(rest[:3]) < 0.05
    assert w.warnings() == {"BADQPOS": 0, "BADQVEL": 0, "BADQACC": 0, "BADCTRL": 0}


def test_clamp_holds_30_N(world: SimWorld) -> None:
    """Below the magnets' force the clamp stays shut (5 s at 30 N)."""
    w = world
    assert w.clamp is not None and w.handle is not None and w.partner is not None
    w.lock_base(True)
    hold = JointHold(w)
    seat_and_clamp(w, hold)
    pc, Rc = w.handle.clamp_pose()
    out = Rc @ np.array([0.0, -1.0, 0.0])
    q = _quat(Rc)
    # the human leans out until their arm pulls 30 N, then holds the intent there
    d = 0.0
    while np.linalg.norm(w.partner.arm_force()[:3]) < 30.0:
        d += 1e-5
        w.partner.set_wrist_target(pc + out * d, q, velocity=out * 0.01)
        hold.step()
    w.partner.set_wrist_target(pc + out * d, q, velocity=np.zeros(3))
    forces = []
    for _ in range(5000):
        hold.step()
        forces.append(np.linalg.norm(w.clamp.force()))
    assert w.clamp.clamped
    assert [e.cause for e in w.clamp.events] == ["engage"]
    assert 29.0 < min(forces[-1000:]) and max(forces) < 32.0
    assert w.clamp.peak_force < BREAK_FORCE


@pytest.mark.parametrize("q_arm", [None, np.array([0.3, -0.6, 0.2, -2.2, 0.5, 1.8, 1.2])])
def test_clamp_wrench_agrees_with_the_handle_sensor(
    world: SimWorld, q_arm: np.ndarray | None
) -> None:
    """A twist and a pull of the wrist: the clamp's force and torque are what the handle's F/T
    reads (weight removed), moved from the clamp face to the sensor."""
    w = world
    assert w.clamp is not None and w.handle is not None and w.partner is not None
    w.lock_base(True)
    hold = JointHold(w, q_arm)
    hold.step(2000)
    seat_and_clamp(w, hold)
    pc, Rc = w.handle.clamp_pose()
    twist = np.array([np.cos(0.05), 0.0, 0.0, np.sin(0.05)])  # 0.1 rad about world z
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, twist, _quat(Rc))
    w.partner.set_wrist_target(pc + np.array([0.01, 0.0, 0.0]), q, velocity=np.zeros(3))
    hold.step(3000)
    p_ft, R_ft = w.handle.pose()
    ft = w.handle.wrench() - w.handle.weight_wrench()
    f_ft = R_ft.T @ w.clamp.force()
    r = R_ft.T @ (w.partner.wrist_pose()[0] - p_ft)  # the weld's anchor, in Σ_FT
    assert ft[:3] == pytest.approx(f_ft, abs=0.02)
    assert ft[3:] == pytest.approx(w.clamp.torque() + np.cross(r, f_ft), abs=0.01)
    assert np.linalg.norm(w.clamp.torque()) > 0.5  # the twist is transmitted
    # and the human's arm wrench is what the clamp carries, at rest
    arm = w.partner.arm_force()
    assert arm[:3] == pytest.approx(w.clamp.force(), abs=0.02)
    assert np.linalg.norm(arm[3:]) == pytest.approx(np.linalg.norm(w.clamp.torque()), rel=0.02)


def test_switch_state_and_events_reset(world: SimWorld) -> None:
    w = world
    assert w.clamp is not None
    hold = JointHold(w)
    seat_and_clamp(w, hold)
    assert w.clamp.clamped
    w.reset()
    assert not w.clamp.clamped and w.clamp.events == []
    assert w.data.eq_active[w.clamp.eq] == 0
    assert w.partner is not None
    assert w.partner.wrist_pose()[0] == pytest.approx([0.0, 0.6, 0.95])


def test_bad_wrist_targets_are_refused_and_change_nothing(world: SimWorld) -> None:
    w = world
    assert w.partner is not None
    before = w.partner.wrist_target()
    with pytest.raises(ValueError, match="finite"):
        w.partner.set_wrist_target(np.array([np.nan, 0.0, 1.0]))
    with pytest.raises(ValueError, match="unit"):
        w.partner.set_wrist_target(np.zeros(3), np.array([1.0, 1.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match="increase"):
        WristTrajectory.from_arrays([0.0, 0.0], np.zeros((2, 3)))
    after = w.partner.wrist_target()
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))


def test_other_scenes_have_no_handle_nor_partner() -> None:
    w = SimWorld(scene="table")
    assert w.handle is None and w.partner is None and w.clamp is None
    assert w.hand_mass == pytest.approx(0.70)
