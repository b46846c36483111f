"""Mode switch from arm gestures (§4.2.1): sequence and hysteresis."""

from __future__ import annotations

import numpy as np

from devices.mocap.mode_switch import ModeSwitchConfig, ModeSwitchDetector
from hitl.commands import Mode


def test_sequence_on_the_mujoco_operator(arm_frames):
    """Right up → MANIPULATION; right down alone → no change; right up, left up, both down →
    LOCOMOTION. Events only on changes (plus the initial mode)."""
    det = ModeSwitchDetector()
    events = []
    for f in arm_frames:
        for e in det.update(f.t, f.keypoints):
            events.append((f.phase, e.mode))
    assert events == [
        ("stand", Mode.LOCOMOTION),
        ("right up", Mode.MANIPULATION),
        ("both down", Mode.LOCOMOTION),
    ]
    assert det.hand_in_shoulder is not None


def test_hand_in_shoulder_frame_of_a_raised_arm(arm_frames):
    det = ModeSwitchDetector()
    for f in arm_frames:
        det.update(f.t, f.keypoints)
        if f.phase == "right up" and f.t > 3.2:
            break
    x, y, z = det.hand_in_shoulder
    assert 0.5 < x < 0.7 and abs(y) < 0.1 and abs(z) < 0.2  # arm forward, ~0.63 m long


def _frame(hand_r: np.ndarray, hand_l=(0.0, 0.22, 0.8)) -> dict[str, np.ndarray]:
    return {
        "pelvis": np.array([0.0, 0.0, 0.93]),
        "r_hand": np.asarray(hand_r, float),
        "l_hand": np.asarray(hand_l, float),
        "l_hip": np.array([0.0, 0.1, 0.93]),
        "r_hip": np.array([0.0, -0.1, 0.93]),
        "r_shoulder": np.array([0.0, -0.19, 1.43]),
    }


def test_no_chatter_with_hand_on_the_boundary():
    """A right hand hovering on the radius (±2 cm noise) changes its inside/outside state at
    most once and the mode at most once; without the hysteresis band and the dwell the hand
    state flips tens of times."""
    cfg = ModeSwitchConfig()

    def run(det: ModeSwitchDetector, seed: int) -> tuple[int, int]:
        rng = np.random.default_rng(seed)
        flips, events, last = 0, 0, False
        for i in range(800):  # 10 s at 80 Hz
            r = cfg.radius + rng.uniform(-0.02, 0.02)
            events += len(det.update(i / 80, _frame((r, 0.0, 0.8))))
            flips += det.right.outside != last
            last = det.right.outside
        return flips, events

    flips, events = run(ModeSwitchDetector(cfg), 3)
    assert flips <= 1 and events <= 2  # initial mode + at most one switch
    flips_raw, _ = run(ModeSwitchDetector(ModeSwitchConfig(margin=1e-4, dwell=0.0)), 3)
    assert flips_raw > 20


def test_top_of_the_cylinder_and_return_requires_both_down():
    det = ModeSwitchDetector()
    t = 0.0
    seq = []

    def step(r_hand, l_hand, n=20):
        nonlocal t
        for _ in range(n):
            t += 1 / 80
            seq.extend(e.mode for e in det.update(t, _frame(r_hand, l_hand)))

    down_r, down_l = (0.0, -0.22, 0.8), (0.0, 0.22, 0.8)
    step(down_r, down_l)
    step((0.0, -0.15, 1.2), down_l)  # close to the axis but above the top: outside
    step(down_r, down_l)  # right down alone: no change
    step((0.5, -0.2, 1.3), (0.5, 0.2, 1.3))  # both up: armed
    step((0.5, -0.2, 1.3), down_l, n=120)  # left down, right stays up > 1 s: disarmed
    step(down_r, down_l)
    assert seq == [Mode.LOCOMOTION, Mode.MANIPULATION]
    step((0.5, -0.2, 1.3), (0.5, 0.2, 1.3))
    step(down_r, down_l)  # both down together → locomotion
    assert seq == [Mode.LOCOMOTION, Mode.MANIPULATION, Mode.LOCOMOTION]
