"""Grasping by hand command (robot_side/core.py, RobotConfig.grasp_closure): what an operator
does over the bus. A closure at or above the threshold welds the hand to the graspable body
nearest the EE, if its grip point is within grasp_radius; a closure below it releases.
Real MuJoCo and Pinocchio, simulation time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hitl.commands import HandCommand, Mode
from robot_side.core import RobotConfig, RobotCore
from robot_side.scenarios import DRILL_HAND_ROTATION, _place_arm


def _drill_core(offset: np.ndarray) -> RobotCore:
    """The drill scene, base locked, the EE placed ``offset`` m from the drill's grasp point."""
    core = RobotCore(RobotConfig(scene="drill", base_locked=True))
    w = core.world
    seeds = []
    for j7 in (0.785 - math.pi / 2, 0.785 + math.pi / 2):
        s = w.q.copy()
        s[9] = j7
        seeds.append(s)
    _place_arm(core, w.site_position("drill_grasp") + offset, DRILL_HAND_ROTATION, seeds)
    core.request_mode(Mode.MANIPULATION, "test")
    core.snapshot()  # the model's kinematics at the placed state
    return core


def test_closing_the_hand_grasps_the_drill_and_opening_drops_it() -> None:
    core = _drill_core(np.zeros(3))
    w = core.world
    z0 = w.site_position("drill_grasp")[2]
    core.apply(HandCommand(0.3))  # closing, below the threshold: fingers only
    assert w.grasped is None and core.grasp_events == []
    core.apply(HandCommand(0.8))
    assert w.grasped == "drill"
    assert core.grasp_events == [(core.time, "drill")]
    core.apply(HandCommand(0.9))  # still closed: no second grasp
    assert len(core.grasp_events) == 1
    core.run(1.0)
    # held: the 2 kg drill hangs from the hand, the weld carries its weight, and the impedance
    # (which does not know the tool) sags by the static deflection m g / K_z
    k_z = core.ctrl.stiffness.current[2, 2]
    assert w.grasp_force()[2] == pytest.approx(-2.0 * 9.81, rel=0.02)
    assert z0 - w.site_position("drill_grasp")[2] == pytest.approx(2.0 * 9.81 / k_z, rel=0.1)
    t_open = core.time
    core.apply(HandCommand(0.2))
    assert w.grasped is None and core.grasp_events[-1] == (t_open, None)
    z1 = w.site_position("drill_grasp")[2]
    core.run(0.1)  # free fall for 0.1 s: 1/2 g t^2 = 4.9 cm (the table is below)
    assert z1 - w.site_position("drill_grasp")[2] == pytest.approx(0.5 * 9.81 * 0.1**2, rel=0.05)
    assert core.world.warnings() == dict.fromkeys(core.world.warnings(), 0)


@pytest.mark.parametrize(("offset", "grasped"), [(0.03, "drill"), (0.08, None)])
def test_grasp_needs_the_grip_point_within_the_radius(offset: float, grasped: str | None) -> None:
    """5 cm radius: 3 cm from the grip point grasps, 8 cm closes on air."""
    core = _drill_core(np.array([0.0, 0.0, offset]))
    dist = np.linalg.norm(core.model.ee_pos - core.world.site_position("drill_grasp"))
    assert dist == pytest.approx(offset, abs=1e-6)
    core.apply(HandCommand(1.0))
    assert core.world.grasped == grasped


def test_grasping_off_leaves_the_hand_to_the_caller() -> None:
    core = RobotCore(RobotConfig(scene="drill", base_locked=True, grasp_closure=None))
    core.snapshot()
    core.world.grasp("drill")  # the scenarios grasp explicitly
    core.apply(HandCommand(0.0))
    assert core.world.grasped == "drill" and core.grasp_events == []
