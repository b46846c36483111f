"""The command line's contracts: JSON output, clear errors on bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def hitl(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hitl.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
    )


def test_probe_stiffness_json_has_commanded_and_measured_3x3():
    p = hitl("probe", "stiffness", "--k", "500", "800", "1200", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    kc, km = np.array(out["commanded"]), np.array(out["measured"])
    assert kc.shape == km.shape == (3, 3)
    np.testing.assert_allclose(kc, np.diag([500.0, 800.0, 1200.0]))
    assert np.linalg.norm(km - kc) / np.linalg.norm(kc) < 0.05


def test_bad_input_gives_a_clear_error_and_exit_code_2(tmp_path):
    p = hitl("probe", "stiffness", "--k", "1", "2")
    assert p.returncode == 2 and "3 (diagonal) or 9" in p.stderr
    p = hitl("probe", "stiffness", "--k", "100", "-5", "100")
    assert p.returncode == 2 and "positive-definite" in p.stderr
    p = hitl("cop", str(tmp_path / "missing.c3d"))
    assert p.returncode == 2 and "not found" in p.stderr
    p = hitl("emg", str(tmp_path / "missing.c3d"))
    assert p.returncode == 2 and "not found" in p.stderr
    p = hitl(
        "operator", "--device", "mocap", "--source", "replay", "--file", str(tmp_path / "nope.bvh")
    )
    assert p.returncode == 2 and "not found" in p.stderr


def test_impossible_loop_and_replay_settings_are_refused_at_start(endpoint):
    """A negative busy-wait would sleep past every deadline; a priority outside 1..99 and a
    lookahead past the robot's staleness bound cannot work: each is named, exit code 2."""
    p = hitl("robot", "--listen", endpoint, "--headless", "--scene", "empty", "--spin", "-0.001")
    assert p.returncode == 2 and "spin must be" in p.stderr
    p = hitl("robot", "--listen", endpoint, "--headless", "--scene", "empty", "--rt-priority", "0")
    assert p.returncode == 2 and "1..99" in p.stderr
    demo = str(ROOT / "recordings" / "demo" / "session.mcap")
    p = hitl("replay", demo, "--lockstep", "--lookahead", "0.2", "--connect", endpoint)
    assert p.returncode == 2 and "lookahead must be in [0, 0.1)" in p.stderr


def test_operator_without_robot_says_so(endpoint):
    p = hitl("operator", "--connect", endpoint, "--wait-robot", "1")
    assert p.returncode == 2 and "no robot alive" in p.stderr


def test_cop_cli_writes_the_per_frame_columns(tmp_path):
    out = tmp_path / "cop.csv"
    walk = ROOT / "tests" / "data" / "mocap" / "kineticstoolkit_walk" / "walk.c3d"
    p = hitl("cop", str(walk), "--out", str(out), "--json")
    assert p.returncode == 0, p.stderr
    header = out.read_text().splitlines()[0].split(",")
    for col in (
        "time",
        "com_x",
        "com_y",
        "com_z",
        "cop_x",
        "cop_y",
        "polygon_area",
        "delta_cop_x",
        "delta_cop_y",
        "tau_x",
        "tau_y",
        "measured_cop_x",
        "measured_cop_y",
    ):
        assert col in header, (col, header)
    summary = json.loads(p.stdout[p.stdout.index("{") :])
    assert summary["rmse"][0] < summary["rmse_baseline"][0]  # beats the pelvis projection
