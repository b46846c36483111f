"""Scenario (b), drilling (issue 4 §6, thesis §4.2.1, Fig. 4.20b), whole-body by default.

The thesis' sequence: a 2 kg drill welded to the hand is brought 0.10 m along x in front of a
pilot hole with K high on x, aimed, then pushed three times along +y into the hole, whose
centre lies 2 cm below the commanded line of contact, with K high on y: K = diag(200, 1500,
200) N/m lets the chamfer slide the bit into the hole with a small z force while the y force
is the push the stiffness commands; isotropic 1500 N/m makes a large z force from the same
misalignment. The arm-only run (base locked) is the contrast. Runs are shared (module-scoped);
real MuJoCo contacts (wall friction 0.3)."""

from __future__ import annotations

import math

import pytest

from robot_side.scenarios import (
    DRILL_LINE_OFFSET,
    DRILL_MASS,
    DRILL_PENETRATION,
    DRILL_PUSHES,
    ScenarioRun,
    simulate_drill,
)

# sim/scenes/drill.xml: chamfer from +-30 mm at the mouth to +-6 mm at the hole bottom over
# 25 mm, bit radius 4 mm. A bit tip resting on the bottom can sit this far off the hole's axis:
_SLOPE = 0.024 / 0.025
_R_BIT = 0.004
TIP_PLAY = (0.030 - _SLOPE * (0.025 - _R_BIT)) - _R_BIT / math.cos(math.atan(_SLOPE))  # 4.3 mm


@pytest.fixture(scope="module")
def soft() -> ScenarioRun:
    return simulate_drill("soft")


@pytest.fixture(scope="module")
def stiff() -> ScenarioRun:
    return simulate_drill("stiff")


@pytest.fixture(scope="module")
def soft_arm_only() -> ScenarioRun:
    return simulate_drill("soft", whole_body=False)


def test_the_reach_brings_the_bit_in_front_of_the_hole(
    soft: ScenarioRun, stiff: ScenarioRun
) -> None:
    """Reach 0.10 m along +x (K high on x): the bit tip ends over the hole's axis (< 1 mm in x),
    and the base takes part in the motion (whole-body)."""
    for run in (soft, stiff):
        s = run.summary
        assert s["reach_m"] == pytest.approx(0.10, abs=1e-3)
        assert abs(s["reach_tip_x_error_m"]) < 1e-3, s
    assert abs(soft.summary["base_dx_final_m"]) > 0.05


def test_commanded_line_is_2cm_above_the_pilot_hole(soft: ScenarioRun, stiff: ScenarioRun) -> None:
    """The operator aims the free drill at the design line in both runs (tool weight included)."""
    for run in (soft, stiff):
        assert run.summary["line_offset_z_m"] == pytest.approx(DRILL_LINE_OFFSET, abs=1e-3)


def test_tool_weight_shows_in_f_ext_z_before_contact(soft: ScenarioRun) -> None:
    """Thesis Fig. 4.20b: grabbing the drill is a negative step of F_ext,z by its weight."""
    assert soft.summary["ft_z_free_N"] == pytest.approx(-DRILL_MASS * 9.81, abs=0.3)


def test_compliant_z_keeps_the_z_interaction_force_below_10N(
    soft: ScenarioRun, soft_arm_only: ScenarioRun
) -> None:
    for run in (soft, soft_arm_only):
        s = run.summary
        assert s["contact_z_peak_abs_N"] < 10.0, s  # wall on drill, every sample from push 1 on
        assert s["ft_tool_z_peak_abs_N"] < 10.0, s  # F/T with the tool's weight removed
        # every push took the bit down the chamfer into the hole: at the bottom, in the play
        assert len(s["tip_y_hold_per_push_m"]) == DRILL_PUSHES == 3
        for y in s["tip_y_hold_per_push_m"]:
            assert y == pytest.approx(s["hole_bottom_y_m"], abs=5e-4)
        assert abs(s["tip_z_error_hold_m"]) <= TIP_PLAY + 5e-4
        assert not s["drill_base_contact"]
        assert s["torque_saturated_fraction"] == 0.0


def test_y_force_reaches_the_push_the_stiffness_commands(
    soft: ScenarioRun, soft_arm_only: ScenarioRun
) -> None:
    """At rest against the hole bottom, F_y = K_y x (commanded EE - EE at contact), at each
    of the three pushes, whole-body as arm-only: with τ_v^ext in the base admittance (Eq.
    2.17) the base feels the wall's reaction, so the push does not drive it on.

    Tolerance 2 % (0.9 N, 0.6 mm of position at 1500 N/m): the tip sinks into MuJoCo's soft
    contact (measured 0.01 mm) and the hand turns slightly under its 100 N m/rad rotational
    stiffness; the impedance itself is exact at rest (README: 0.05 % at 1000 N/m)."""
    for run in (soft, soft_arm_only):
        s = run.summary
        assert s["penetration_m"] == pytest.approx(DRILL_PENETRATION, abs=1e-4)
        push = s["commanded_push_N"]
        assert push == pytest.approx(1500.0 * DRILL_PENETRATION, rel=0.01)
        for f in s["contact_y_hold_mean_per_push_N"]:
            assert -f == pytest.approx(push, rel=0.02), s["contact_y_hold_mean_per_push_N"]
        assert -s["ft_y_hold_mean_N"] == pytest.approx(push, rel=0.02)  # F/T sees the same


def test_stiff_z_would_make_a_large_z_force(soft: ScenarioRun, stiff: ScenarioRun) -> None:
    """Same misalignment, isotropic 1500 N/m: the chamfer has to force the bit down."""
    zs, zk = soft.summary, stiff.summary
    assert abs(zk["contact_z_hold_mean_N"]) > 10.0, zk
    assert abs(zk["contact_z_hold_mean_N"]) > 3.0 * abs(zs["contact_z_hold_mean_N"])
    # and the bit still reached the bottom: the y push is the same
    assert -zk["contact_y_hold_mean_N"] == pytest.approx(zk["commanded_push_N"], rel=0.02)


def test_z_force_at_rest_is_the_tip_stiffness_times_the_misalignment(
    soft: ScenarioRun, soft_arm_only: ScenarioRun
) -> None:
    """Quasi-static model: the tip's z stiffness is K_z in series with k_rot / L^2 (L = 0.224
    m), pressed (line offset - final tip error) down; within 10 % (measured 2 % soft, whole-
    body and arm-only): static friction on the chamfer and the hole bottom (mu = 0.3) could
    hold part of it. (Stiff and whole-body, joint 5 holds the pressed tip at its 12 N m limit,
    so the z force stays 12 % under the model: sim/SCENARIOS.md.)"""
    for run in (soft, soft_arm_only):
        s = run.summary
        assert s["tip_lever_m"] == pytest.approx(0.224, abs=1e-3)
        assert s["contact_z_hold_mean_N"] == pytest.approx(
            s["contact_z_hold_spring_model_N"], rel=0.1
        )


def test_whole_body_base_stays_put_while_the_arm_pushes(soft: ScenarioRun) -> None:
    s = soft.summary
    assert s["base_yaw_max_abs_rad"] < 0.1, s


def test_without_the_external_base_torque_the_pushes_yaw_the_base() -> None:
    """The comparison (the switch exists for it): without τ_v^ext the base admittance sees
    only the controller's own push (J_mᵀ F_imp), 45 N ahead of the base, which drives and yaws
    the base (measured 2.1 rad) while the arm holds the drill in the hole; F_y overshoots the
    command (measured +18 % on the first push)."""
    s = simulate_drill("soft", external=False).summary
    assert s["base_yaw_max_abs_rad"] > 0.5, s
    assert max(-f for f in s["contact_y_hold_mean_per_push_N"]) > 1.1 * s["commanded_push_N"], s
