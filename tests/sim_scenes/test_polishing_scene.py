"""Polishing scene (thesis §4.1.2): the held polisher, the worker's push and the
pad's contact force on the board. Real MuJoCo, simulation time only.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim import SimWorld, build_model
from sim.holds import CartesianHold, JointHold

G = 9.81
# the robot's stand-in: compliant along x (no stiffness: at rest it exerts no x force), stiff
# along y and z and in rotation (it carries the polisher's weight), base locked
K6 = np.array([0.0, 2000.0, 2000.0, 100.0, 100.0, 100.0])
D6 = np.array([40.0, 120.0, 120.0, 8.0, 8.0, 8.0])


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model("polishing")


@pytest.fixture()
def world(model: mujoco.MjModel) -> SimWorld:
    w = SimWorld(model)
    w.reset()
    return w


def test_polisher_is_graspable_at_the_home_ee_pose(world: SimWorld) -> None:
    w = world
    p_ee, _ = w.ee_pose()
    p_tool, R_tool = w.body_pose("polisher")
    assert p_tool == pytest.approx(p_ee, abs=1e-6)
    assert R_tool == pytest.approx(np.eye(3))
    assert w.graspable_near(p_ee, 0.01) == "polisher"
    w.grasp("polisher")
    hold = JointHold(w)
    hold.step(1000)
    # the weld carries the polisher's weight (1.0 kg) and it stays in the hand
    assert w.model.body_subtreemass[w.model.body("polisher").id] == pytest.approx(1.0)
    assert w.grasp_force() == pytest.approx([0.0, 0.0, -1.0 * G], abs=1e-3)
    assert np.linalg.norm(w.body_pose("polisher")[0] - w.ee_pose()[0]) < 1e-4


def test_surface_faces_the_tool_along_x(world: SimWorld) -> None:
    w = world
    assert w.worker is not None
    assert w.worker.normal() == pytest.approx([-1.0, 0.0, 0.0])
    assert w.worker.gap() == pytest.approx(0.70 - 0.647, abs=1e-3)
    assert w.worker.normal_force() == 0.0


@pytest.mark.parametrize("push", [5.0, 10.0, 20.0])
def test_contact_force_equals_the_worker_force_at_equilibrium(world: SimWorld, push: float) -> None:
    w = world
    assert w.worker is not None
    w.grasp("polisher")
    hold = CartesianHold(w, K6, D6)
    hold.step(500)
    assert w.worker.normal_force() == 0.0  # 53 mm away
    w.worker.push(push)
    assert w.worker.applied_force() == pytest.approx([push, 0.0, 0.0])
    hold.step(4000)
    normal = []
    for _ in range(500):
        hold.step()
        normal.append(w.worker.normal_force())
    assert abs(w.worker.gap()) < 1e-3  # on the board
    assert np.mean(normal) == pytest.approx(push, rel=1e-3)
    assert np.std(normal) < 1e-3 * push
    f = w.worker.contact_force()
    assert f[0] == pytest.approx(push, rel=1e-3)
    # the robot, compliant along x, carries none of the push: its grasp sees no x force
    assert abs(w.grasp_force()[0]) < 1e-3 * push
    assert w.warnings() == {"BADQPOS": 0, "BADQVEL": 0, "BADQACC": 0, "BADCTRL": 0}


def test_worker_force_changes_are_followed(world: SimWorld) -> None:
    """Per-step commands: a step from 10 N to 6 N settles at 6 N; letting go leaves the pad."""
    w = world
    assert w.worker is not None
    w.grasp("polisher")
    hold = CartesianHold(w, K6, D6)
    w.worker.push(10.0)
    hold.step(4000)
    assert w.worker.normal_force() == pytest.approx(10.0, rel=1e-3)
    w.worker.push(6.0)
    hold.step(3000)
    assert w.worker.normal_force() == pytest.approx(6.0, rel=1e-3)
    w.worker.push(-2.0)  # the worker pulls back: the compliant robot follows, off the board
    hold.step(2000)
    assert w.worker.normal_force() == 0.0
    assert w.worker.gap() > 0.01


def test_bad_worker_forces_are_refused(world: SimWorld) -> None:
    w = world
    assert w.worker is not None
    w.worker.push(3.0)
    with pytest.raises(ValueError, match="finite"):
        w.worker.set_force(np.array([np.inf, 0.0, 0.0]))
    with pytest.raises(ValueError, match="finite"):
        w.worker.push(float("nan"))
    assert w.worker.applied_force() == pytest.approx([3.0, 0.0, 0.0])
    w.reset()
    assert w.worker.applied_force() == pytest.approx(np.zeros(3))
