"""Scenario (c), pulling a pallet jack (issue 10 §7, thesis §3.3.4, Fig. 3.35): the plain
whole-body controller against the weighted one (``pallet_jack``: η_Byaw = √20).

The robot grips the tiller of a bicycle-model jack on real wheel contacts (sim/scenes/cart.xml)
and pulls it 3.17 m with a 90° turn; the hand turns with the tiller. Runs are shared
(module-scoped). Real MuJoCo, real controller, commands through RobotCore.apply at 100 Hz."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robot_side.scenario_cart import CART_SETTLED_AFTER, CartPath, simulate_cart
from robot_side.scenarios import ScenarioRun

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def plain() -> ScenarioRun:
    return simulate_cart("balanced")


@pytest.fixture(scope="module")
def rrd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cart") / "cart_weighted.rrd"


@pytest.fixture(scope="module")
def weighted(rrd: Path) -> ScenarioRun:
    return simulate_cart("pallet_jack", save=str(rrd))


def test_the_path_is_3m_with_a_90_degree_turn_and_the_tiller_follows_the_jack() -> None:
    """The EE's path: 1 m along −x, a quarter circle of 1 m, 0.6 m along +y; the tiller's
    heading (the jack's kinematics) starts along −x, ends turned by about 90°, and lags the
    path's heading in the turn (the front wheel cuts inside, like a trailer's drawbar)."""
    path = CartPath(np.array([0.6, 0.0, 0.9]))
    assert path.length == pytest.approx(1.0 + np.pi / 2 + 0.6)
    p_end, v_end, h_end, _ = path.at(path.duration)
    np.testing.assert_allclose(p_end, [0.6 - 2.0, 1.0 + 0.6], atol=1e-9)
    np.testing.assert_allclose(v_end, 0.0, atol=1e-12)
    _, _, h0, _ = path.at(0.0)
    assert h0 == pytest.approx(np.pi)
    assert h_end - h0 == pytest.approx(-np.pi / 2, abs=0.15)
    s_mid = 1.0 + np.pi / 4  # half way round the turn: the path heads 3π/4
    t_mid = next(t for t in np.arange(0, path.duration, 0.01) if path.distance(t)[0] >= s_mid)
    assert path.at(t_mid)[2] > 0.75 * np.pi + 0.05
    speeds = [np.linalg.norm(path.at(t)[1]) for t in np.arange(0, path.duration, 0.05)]
    assert max(speeds) == pytest.approx(0.2, rel=1e-9)


def test_the_jack_rolls_without_sideways_slip(plain: ScenarioRun, weighted: ScenarioRun) -> None:
    """Eq. 3.34: the rear axle moves along the chassis, not across it (sideways speed under 1 %
    of its speed), and the jack turns: it is pulled round the corner, not dragged."""
    for run in (plain, weighted):
        s = run.summary
        assert s["cart_travel_m"] > 2.5, s
        assert s["cart_rear_slip_max_m_s"] < 0.01 * s["cart_rear_speed_max_m_s"], s
        assert s["cart_turn_rad"] < -0.6, s  # turned right, towards world +y
        assert not s["cart_base_contact"]
        assert s["torque_saturated_fraction"] == 0.0
        assert s["mujoco_warnings"] == {"BADQPOS": 0, "BADQVEL": 0, "BADQACC": 0, "BADCTRL": 0}


def test_the_weighted_controller_settles_below_3cm_after_15s(weighted: ScenarioRun) -> None:
    """Fig. 3.35b's criterion: after 15 s the weighted controller's error norm stays below
    3 cm (measured 0.8 cm max)."""
    s = weighted.summary
    assert s["settles_below_3cm_after_15s"], s
    t = weighted.samples.array("t_pull")
    e = weighted.samples.array("error")
    assert np.all(e[t >= CART_SETTLED_AFTER] < 0.03)


def test_the_plain_controller_turns_the_base_the_weighted_one_the_arm(
    plain: ScenarioRun, weighted: ScenarioRun
) -> None:
    """The contrast of Fig. 3.35: to turn the hand 90° with the tiller the plain controller
    uses the base's yaw, the cheapest joint in its metric, and keeps turning the base in the
    hold (the posture task pulls the arm back through it); the weighted one turns the hand with
    the arm and leaves the base's heading nearly alone. Both track the path within 2 cm RMS:
    the weights change which joints move, not the rendered force (A.4)."""
    p, w = plain.summary, weighted.summary
    assert abs(p["base_yaw_max_abs_rad"]) > 5.0 * abs(w["base_yaw_max_abs_rad"]), (p, w)
    assert p["base_yaw_rate_rms_rad_s"] > 4.0 * w["base_yaw_rate_rms_rad_s"], (p, w)
    assert abs(p["base_yaw_drift_in_hold_rad"]) > 3.0 * abs(w["base_yaw_drift_in_hold_rad"])
    for s in (p, w):
        assert s["error_rms_m"] < 0.02, s


def test_recording_has_the_weights_the_preset_and_the_base_external_torque(
    weighted: ScenarioRun, rrd: Path
) -> None:
    """Rerun (issue 10 §8): η and the active preset as time series, τ_v^ext as an arrow at the
    base, the jack's error; the file verifies."""
    rerun = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    v = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert v.returncode == 0, v.stderr
    stats = subprocess.run([rerun, "rrd", "stats", str(rrd)], capture_output=True, text=True)
    text = stats.stdout + stats.stderr
    for entity in (
        "/plots/priority/eta_base_yaw",
        "/plots/priority/eta_arm",
        "/plots/priority/preset",
        "/plots/base_external/yaw",
        "/world/base/tau_ext",
        "/plots/cart/error/m",
    ):
        assert entity in text, entity


def test_hitl_scenario_cart_prints_the_summary() -> None:
    """``hitl scenario cart`` runs the same scenario and prints its JSON summary."""
    out = subprocess.run(
        [sys.executable, "-m", "hitl.cli", "scenario", "cart", "--priority", "pallet_jack"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert s["scenario"] == "cart" and s["priority"] == "pallet_jack"
    assert s["settles_below_3cm_after_15s"]
