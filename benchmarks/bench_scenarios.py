"""Scenario runs: wall time, real-time factor and the headline figures (sim/SCENARIOS.md).

Runs every door variant (three stiffnesses whole-body, directional arm-only), the drill (soft
and stiff whole-body, the defaults, and both arm-only) and the pallet jack (plain and weighted)
once each after a warm-up run, in-process, with no Rerun logging. Usage:
``python benchmarks/bench_scenarios.py [--json]``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robot_side.scenario_cart import run_cart  # noqa: E402
from robot_side.scenarios import run_door, run_drill  # noqa: E402

DOOR_KEYS: tuple[str, ...] = (
    "angle_max_deg",
    "opening_end_s",
    "fx_peak_opening_N",
    "fy_peak_opening_N",
    "f_final_N",
    "base_dx_final_m",
    "base_dy_final_m",
    "base_drift_after_stop_m",
    "base_yaw_max_abs_rad",
    "door_base_min_distance_m",
    "door_base_contact",
    "door_base_first_contact_deg",
    "door_base_contact_peak_N",
    "torque_saturated_fraction",
)
DRILL_KEYS: tuple[str, ...] = (
    "reach_tip_x_error_m",
    "line_offset_z_m",
    "commanded_push_N",
    "contact_y_hold_mean_per_push_N",
    "contact_z_peak_abs_N",
    "contact_z_hold_mean_N",
    "tip_z_error_hold_m",
    "base_dx_final_m",
    "base_yaw_max_abs_rad",
    "torque_saturated_fraction",
)
CART_KEYS: tuple[str, ...] = (
    "error_rms_m",
    "error_max_m",
    "error_max_after_15s_m",
    "base_yaw_max_abs_rad",
    "base_yaw_rate_rms_rad_s",
    "base_yaw_drift_in_hold_rad",
    "cart_travel_m",
    "cart_turn_rad",
    "cart_rear_slip_max_m_s",
    "torque_saturated_fraction",
)


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def main() -> int:
    run_door("soft", True)  # warm-up: numba cache load, model builds
    rows: list[tuple[str, dict, tuple[str, ...]]] = []
    for k, wb in (("directional", True), ("stiff", True), ("soft", True), ("directional", False)):
        s = run_door(k, wb)
        rows.append((f"door {k} {'whole-body' if wb else 'arm-only'}", s, DOOR_KEYS))
    for k, wb in (("soft", True), ("stiff", True), ("soft", False), ("stiff", False)):
        s = run_drill(k, wb)
        rows.append((f"drill {k} {'whole-body' if wb else 'arm-only'}", s, DRILL_KEYS))
    for p in ("balanced", "pallet_jack"):
        rows.append((f"cart {p}", run_cart(p), CART_KEYS))
    out = []
    for name, s, keys in rows:
        rtf = s["sim_time_s"] / s["wall_time_s"]
        out.append(
            {"run": name, "wall_s": s["wall_time_s"], "realtime_factor": rtf}
            | {k: s[k] for k in keys}
        )
        if "--json" not in sys.argv:
            figs = "  ".join(f"{k}={_fmt(s[k])}" for k in keys)
            print(f"{name:32s} {s['wall_time_s']:5.2f} s wall  {rtf:4.1f}x real time  {figs}")
    if "--json" in sys.argv:
        json.dump(out, sys.stdout, indent=1)
        sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
