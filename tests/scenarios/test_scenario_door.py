"""Scenario (a), door opening (issue 4 §6, thesis §4.2.1, Fig. 4.20a).

The same synthetic operator (pull the hand back along world -x, at most 0.5 m in 5 s, never
leading the hand by more than 150 N over K_x, stopping when the door stops; 7 s in all) under
three stiffnesses with whole-body control, and the directional one with the base locked. Real
MuJoCo door (8 kg, 20 N m hinge friction, 1 N m s/rad, 2 N m/rad spring), real controller;
each run is shared by the tests below (module-scoped)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robot_side.scenarios import (
    DOOR_GEOMETRIC_CONTACT_DEG,
    DOOR_MAX_PULL_FORCE,
    DOOR_PULL_TIME,
    ScenarioRun,
    simulate_door,
)


@pytest.fixture(scope="module")
def rrd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("door") / "door_directional.rrd"


@pytest.fixture(scope="module")
def directional(rrd: Path) -> ScenarioRun:
    return simulate_door("directional", whole_body=True, save=str(rrd))


@pytest.fixture(scope="module")
def stiff() -> ScenarioRun:
    return simulate_door("stiff", whole_body=True)


@pytest.fixture(scope="module")
def soft() -> ScenarioRun:
    return simulate_door("soft", whole_body=True)


@pytest.fixture(scope="module")
def arm_only() -> ScenarioRun:
    return simulate_door("directional", whole_body=False)


def pull_time(run: ScenarioRun) -> np.ndarray:
    """Sample times (s) from the grasp, i.e. from the start of the pull."""
    t = np.asarray(run.samples.t)
    return t - t[0]


def test_directional_stiffness_opens_the_door_at_least_45_deg(directional: ScenarioRun) -> None:
    s = directional.summary
    assert s["angle_max_deg"] >= 45.0, s
    assert s["settle_drift_m"] < 1e-4  # the hand really started at the handle


def test_the_operator_stops_when_the_door_stops_and_nothing_saturates(
    directional: ScenarioRun, stiff: ScenarioRun, soft: ScenarioRun, arm_only: ScenarioRun
) -> None:
    """Honest figures (issue 10 §6): the operator pulls as far as the door follows and stops
    when it stops, so the Panda is torque-saturated on fewer than 5 % of the ticks (measured
    0 %), the pull force stays near the operator's bound during the opening, and once the
    operator has stopped nothing is left pulling (the door's static band only)."""
    for run in (directional, stiff, soft, arm_only):
        s = run.summary
        assert s["torque_saturated_fraction"] < 0.05, s
        assert s["opening_end_s"] is not None and s["opening_end_s"] < DOOR_PULL_TIME + 1.0, s
        assert s["fx_peak_opening_N"] <= 1.1 * DOOR_MAX_PULL_FORCE, s
        assert s["f_final_N"] < 5.0, s
        # the angle at the stop is the largest: the door does not swing on after it
        assert s["opening_end_deg"] == pytest.approx(s["angle_max_deg"], abs=0.5)
    assert directional.summary["base_drift_after_stop_m"] < 0.1


def test_hand_torque_on_the_hinge_follows_the_door_dynamics(directional: ScenarioRun) -> None:
    """While the door swings, the torque the hand applies about the hinge (weld force x lever)
    is friction + spring + damping + inertia: 20 sign(w) + 2 theta + 1 w + I alpha [N m]. At
    rest after the pull, what is left of it stays inside the static friction band."""
    smp = directional.samples
    t = pull_time(directional)
    th, om = smp.array("angle"), smp.array("angle_rate")
    tau = smp.array("hinge_torque")
    alpha = np.gradient(om, t)
    inertia = directional.summary["door_inertia_kg_m2"]
    assert inertia == pytest.approx(8.0 * 0.5**2 / 3, rel=0.05)  # about a slab's edge
    predicted = 20.0 * np.sign(om) + 2.0 * th + 1.0 * om + inertia * alpha
    moving = om > 0.1  # rad/s: friction fully developed
    assert moving.sum() > 100
    assert np.abs(tau[moving] - predicted[moving]).max() < 0.5  # N m
    rest = (t > DOOR_PULL_TIME + 1.0) & (np.abs(om) < 0.01)
    assert rest.sum() > 50
    assert np.all(np.abs(tau[rest] - 2.0 * th[rest]) <= 20.0 + 0.5)


def test_directional_lateral_force_peak_is_at_most_half_of_the_isotropic_stiff_one(
    directional: ScenarioRun, stiff: ScenarioRun
) -> None:
    """Compliant in y, the hand follows the handle's arc; stiff in y it fights it."""
    fy_dir = directional.summary["fy_peak_N"]
    fy_stiff = stiff.summary["fy_peak_N"]
    assert fy_dir <= 0.5 * fy_stiff, (fy_dir, fy_stiff)
    assert not stiff.summary["door_arm_contact"] and not stiff.summary["door_base_contact"]


def test_isotropic_soft_opens_at_most_70_percent_of_the_directional_angle(
    directional: ScenarioRun, soft: ScenarioRun
) -> None:
    a_dir = directional.summary["angle_max_deg"]
    a_soft = soft.summary["angle_max_deg"]
    assert a_soft <= 0.7 * a_dir, (a_soft, a_dir)


def test_whole_body_base_moves_back_while_pulling_by_the_admittance(
    directional: ScenarioRun,
) -> None:
    """The interaction force (F_ext,x > 0: the door holds the hand back) drives the base
    admittance backwards: the base's commanded velocity is negative along world x whenever the
    hand pulls (until the operator stops with the door), and the base ends at least 5 cm
    back."""
    smp = directional.samples
    t = pull_time(directional)
    wrench = np.asarray(smp.wrench)
    base = np.asarray(smp.base)
    v = np.asarray(smp.base_velocity_cmd)  # base frame, from the admittance
    vx_world = np.cos(base[:, 2]) * v[:, 0] - np.sin(base[:, 2]) * v[:, 1]
    # while the operator pulls (until it stops with the door)
    pulling = (wrench[:, 0] > 20.0) & (t <= directional.summary["opening_end_s"])
    assert pulling.sum() > 100
    assert np.all(vx_world[pulling] < 0.0)
    assert directional.summary["base_dx_final_m"] <= -0.05
    assert directional.summary["base_dx_min_m"] <= -0.05


def test_whole_body_door_never_touches_the_base(directional: ScenarioRun) -> None:
    s = directional.summary
    assert not s["door_base_contact"]  # watched at every physics step
    assert s["door_base_min_distance_m"] > 0.0
    assert not s["door_arm_contact"]


def test_arm_only_the_door_crashes_into_the_base(arm_only: ScenarioRun) -> None:
    """Base locked: only the arm moves back and the leaf's free edge reaches the base's front
    where the geometry says, asin(0.34 m / 0.5 m) = 42.8 deg (thesis §4.2.1, Discussion)."""
    s = arm_only.summary
    assert s["base_dx_final_m"] == pytest.approx(0.0, abs=1e-3)
    assert s["door_base_contact"]
    assert s["door_base_first_contact_deg"] == pytest.approx(DOOR_GEOMETRIC_CONTACT_DEG, abs=1.0)
    assert s["door_base_min_distance_m"] <= 0.0
    assert s["angle_max_deg"] < 45.0  # the base blocks the door
    assert s["door_base_contact_peak_N"] > 100.0


def test_runs_are_clean(
    directional: ScenarioRun, stiff: ScenarioRun, soft: ScenarioRun, arm_only: ScenarioRun
) -> None:
    for run in (directional, stiff, soft, arm_only):
        s = run.summary
        assert s["mujoco_warnings"] == {"BADQPOS": 0, "BADQVEL": 0, "BADQACC": 0, "BADCTRL": 0}
        assert not s["door_arm_contact"]
        assert np.all(np.isfinite(np.asarray(run.samples.wrench)))
        # the weld's force on the hand and F_ext from the F/T sensor agree (hand inertia aside)
        f_weld = np.asarray(run.samples.grasp_force)
        f_ft = np.asarray(run.samples.wrench)[:, :3]
        assert np.median(np.linalg.norm(f_weld - f_ft, axis=1)) < 1.0


def test_recording_has_the_door_angle_and_interaction_forces(
    directional: ScenarioRun, rrd: Path
) -> None:
    assert rrd.exists()
    rerun = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    v = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert v.returncode == 0, v.stderr
    stats = subprocess.run([rerun, "rrd", "stats", str(rrd)], capture_output=True, text=True)
    text = stats.stdout + stats.stderr
    for entity in (
        "/plots/door/angle/deg",
        "/plots/door/base/distance_m",
        "/plots/contact/grasp/y",
        "/plots/force/x",
        "/plots/force/y",
        "/plots/base/dx",
    ):
        assert entity in text, entity
