"""Device classes (replay, synthetic), BVH and MVNX readers, SESC, the cop CLI."""

from __future__ import annotations

import numpy as np
from mocap_data import BVH, WALK
from scipy.spatial.transform import Rotation

from devices.base import Device
from devices.mocap.bvh_reader import keypoints_from_cmu_bvh, parse_bvh, read_bvh
from devices.mocap.com import SegmentModel, SescEstimator
from devices.mocap.cop_cli import run_cop
from devices.mocap.devices import MocapReplay, MocapSynthetic
from devices.mocap.mvnx_reader import read_mvnx
from devices.mocap.xsens_stream import SEGMENTS
from hitl.commands import BaseWrenchCommand, Mode, ModeCommand


def run_device(dev: Device, rate: float = 100.0, limit: float = 60.0):
    out, t = [], 0.0
    with dev:
        while not dev.finished and t < limit:
            out += dev.poll(t)
            t += 1.0 / rate
    return out


def test_replay_c3d_runs_every_frame_and_emits_base_wrench():
    dev = MocapReplay(WALK, "c3d")
    out = run_device(dev)
    assert dev.finished
    wrenches = [o.command for o in out if o.stream == "base_wrench"]
    assert wrenches and all(isinstance(w, BaseWrenchCommand) for w in wrenches)
    assert all(w.force.shape == (2,) and np.all(np.isfinite(w.force)) for w in wrenches)
    assert set(dev.output_streams) == {"base_wrench", "mode"}
    # walking out of the dead-zone produces torques; lower-body markers: no hand, no mode
    assert max(np.abs(w.force).max() for w in wrenches) > 5.0
    assert not [o for o in out if o.stream == "mode"]


def test_synthetic_device_mode_events_and_hand_displacement():
    dev = MocapSynthetic("arms", seed=1)
    out = run_device(dev, rate=50.0)
    modes = [o.command.mode for o in out if o.stream == "mode"]
    assert all(isinstance(o.command, ModeCommand) for o in out if o.stream == "mode")
    assert modes == [Mode.LOCOMOTION, Mode.MANIPULATION, Mode.LOCOMOTION]
    assert dev.hand_in_shoulder is not None and dev.last_frame is not None


def test_bvh_forward_kinematics_z_up_metres_rigid_bones():
    trial = read_bvh(BVH)
    joints, motion, dt = parse_bvh(BVH.read_text())
    assert abs(1 / dt - trial.rate) < 1e-6 and len(motion) == trial.n_frames
    kp = keypoints_from_cmu_bvh(trial)
    # bone lengths are constant over time and equal the OFFSET norms (FK consistency)
    thigh = np.linalg.norm(kp["l_knee"] - kp["l_hip"], axis=1)
    offset = next(j.offset for j in joints if j.name == "LeftKnee")
    np.testing.assert_allclose(thigh, np.linalg.norm(offset), rtol=1e-9)
    # Z-up, metres: head above pelvis above feet, a human-sized body on a floor at z ~ 0
    assert np.all(kp["head_top"][:, 2] > kp["pelvis"][:, 2])
    assert np.all(kp["pelvis"][:, 2] > kp["l_toe"][:, 2])
    assert -0.05 < kp["l_toe"][:, 2].min() < 0.05
    assert 1.3 < np.median(kp["head_top"][:, 2] - kp["l_toe"][:, 2]) < 2.0
    com = SegmentModel().com(kp)
    assert np.all((com[:, 2] > kp["l_toe"][:, 2]) & (com[:, 2] < kp["head_top"][:, 2]))
    # the whole-body CoM sits near the hip-joint level (≈ S2), a few cm above at most
    assert 0.95 < np.median(com[:, 2] / kp["pelvis"][:, 2]) < 1.15


def test_cop_cli_on_bvh_without_plates(tmp_path):
    res = run_cop(BVH, out=tmp_path / "cop.csv")
    lines = (tmp_path / "cop.csv").read_text().splitlines()
    assert len(lines) == res["frames"] + 1 and "rmse" not in res
    assert "measured_cop_x" not in lines[0]


def _write_mvnx(path, n=40):
    seg = "".join(
        f'<segment label="{s}" id="{i + 1}"><points/></segment>' for i, s in enumerate(SEGMENTS)
    )
    origins = (
        np.array(
            [
                (6, 0, 93),
                (6, 0, 104),
                (6, 0, 113),
                (6, 0, 122),
                (6, 0, 131),
                (6, 0, 146),
                (6, 0, 155),
                (6, -3, 140),
                (6, -19, 143),
                (6, -20, 114),
                (6, -20, 88),
                (6, 3, 140),
                (6, 19, 143),
                (6, 20, 114),
                (6, 20, 88),
                (6, -10, 93),
                (3, -10, 50),
                (0, -10, 8.5),
                (15, -10, 1.5),
                (6, 10, 93),
                (3, 10, 50),
                (0, 10, 8.5),
                (15, 10, 1.5),
            ]
        )
        / 100.0
    )
    quat = " ".join(["1 0 0 0"] * 23)
    frames = [
        '<frame time="0" index="" tc="" ms="" type="tpose">'
        f"<orientation>{quat}</orientation>"
        f"<position>{' '.join(map(str, origins.ravel()))}</position></frame>"
    ]
    for k in range(n):
        frames.append(
            f'<frame time="{k * 1000 // 60}" index="{k}" tc="" ms="" type="normal">'
            f"<orientation>{quat}</orientation>"
            f"<position>{' '.join(map(str, origins.ravel()))}</position>"
            "<centerOfMass>0.05 0 0.95</centerOfMass><footContacts>1 1 1 1</footContacts>"
            "</frame>"
        )
    path.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>'
        '<mvnx xmlns="http://www.xsens.com/mvn/mvnx" version="4"><mvn version="2019" build="x"/>'
        '<comment></comment><subject label="s" torsoColor="#000" frameRate="60" '
        'segmentCount="23" recDate="" originalFilename="" configuration="FullBody" '
        f'userScenario="">'
        f"<comment></comment><segments>{seg}</segments>"
        f'<frames segmentCount="23">{"".join(frames)}</frames></subject>'
        '<securityCode code="x"/></mvnx>'
    )


def test_mvnx_reader_and_replay(tmp_path):
    path = tmp_path / "still.mvnx"
    _write_mvnx(path)
    trial = read_mvnx(path)
    assert trial.n_frames == 40 and trial.rate == 60.0  # the tpose frame is skipped
    np.testing.assert_allclose(trial.points["RightHand"][0], [0.06, -0.20, 0.88])
    np.testing.assert_allclose(trial.com[0], [0.05, 0.0, 0.95])
    assert trial.foot_contacts.all()
    out = run_device(MocapReplay(path, "mvnx"))
    wrenches = [o.command.force for o in out if o.stream == "base_wrench"]
    assert wrenches and all(np.all(w == 0) for w in wrenches)  # still: dead-zone
    assert [o.command.mode for o in out if o.stream == "mode"] == [Mode.LOCOMOTION]


def test_sesc_identification_recovers_the_chain():
    """c = p_root + Σ R_i d_i: identify d_i from static poses (CoP = c_xy), predict new ones."""
    rng = np.random.default_rng(0)
    names = ("shank", "thigh", "trunk")
    d_true = np.array([[0.01, 0.0, 0.12], [0.02, 0.01, 0.2], [-0.01, 0.0, 0.35]])
    truth = SescEstimator(names, d_true)

    def pose():
        rots = {n: Rotation.from_rotvec(rng.normal(0, 0.3, 3)).as_matrix() for n in names}
        return rng.normal(0, 0.1, 3), rots

    poses = [pose() for _ in range(30)]
    cops = np.array([truth.com(r, q)[:2] for r, q in poses])
    est = SescEstimator.identify(
        names, np.array([p[0] for p in poses]), [p[1] for p in poses], cops, ridge=1e-12
    )
    for r, q in (pose() for _ in range(10)):
        np.testing.assert_allclose(est.com(r, q)[:2], truth.com(r, q)[:2], atol=1e-6)
