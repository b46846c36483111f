"""Every new scene steps 10 s of simulation time with the robot idle and MuJoCo stays quiet.

Idle: base velocity command zero, arm held at `home` by gravity compensation and a joint PD
(``sim.holds.JointHold``), hand open; in `polishing` the hand holds the polisher (the scene's
start), in `co_carry` the human stands still, in `pouring` the beakers stand.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim import SimWorld
from sim.holds import JointHold

QUIET = {"BADQPOS": 0, "BADQVEL": 0, "BADQACC": 0, "BADCTRL": 0}


@pytest.mark.parametrize("scene", ["co_carry", "polishing", "pouring"])
def test_ten_seconds_idle_without_warnings(scene: str) -> None:
    w = SimWorld(scene=scene)
    if scene == "polishing":
        w.grasp("polisher")
    hold = JointHold(w)
    bodies = {
        n: w.body_pose(n)[0]
        for n in ("case", "polisher", "beaker_a", "beaker_scale")
        if _has_body(w, n)
    }
    hold.step(10_000)
    assert w.time == pytest.approx(10.0)
    assert w.warnings() == QUIET
    assert np.all(np.isfinite(w.data.qpos)) and np.all(np.isfinite(w.data.qvel))
    # nothing wandered off while the robot stood idle
    assert np.linalg.norm(w.ee_pose()[0] - np.array([0.507, 0.0, 0.887])) < 0.01
    for name, p0 in bodies.items():
        assert np.linalg.norm(w.body_pose(name)[0] - p0) < 0.01, name
    if w.pour is not None:
        assert w.pour.spilled() == 0.0 and w.pour.in_flight() == 0.0
        assert w.pour.content("beaker_a") == pytest.approx(0.10)
    if w.clamp is not None:
        assert not w.clamp.clamped and w.clamp.events == []


def _has_body(w: SimWorld, name: str) -> bool:
    try:
        w.body_pose(name)
    except KeyError:
        return False
    return True
