"""Scenario runs of issue 4 §6: wall time, real-time factor and the headline figures.

Runs every door variant (three stiffnesses whole-body, directional arm-only) and the drill
(soft and stiff arm-only, soft whole-body) once each after a warm-up run, in-process, with no
Rerun logging. Usage: ``python benchmarks/bench_scenarios.py [--json]``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robot_side.scenarios import run_door, run_drill  # noqa: E402

DOOR_KEYS: tuple[str, ...] = (
    "angle_max_deg",
    "fy_peak_N",
    "fx_peak_N",
    "base_dx_final_m",
    "base_yaw_max_abs_rad",
    "door_base_min_distance_m",
    "door_base_contact",
    "door_base_first_contact_deg",
    "door_base_contact_peak_N",
    "torque_saturated_fraction",
)
DRILL_KEYS: tuple[str, ...] = (
    "line_offset_z_m",
    "commanded_push_N",
    "contact_y_hold_mean_N",
    "contact_z_peak_abs_N",
    "contact_z_hold_mean_N",
    "tip_z_error_hold_m",
    "base_yaw_max_abs_rad",
    "torque_saturated_fraction",
)


def main() -> int:
    run_door("soft", True)  # warm-up: numba cache load, model builds
    rows: list[tuple[str, dict, tuple[str, ...]]] = []
    for k, wb in (("directional", True), ("stiff", True), ("soft", True), ("directional", False)):
        s = run_door(k, wb)
        rows.append((f"door {k} {'whole-body' if wb else 'arm-only'}", s, DOOR_KEYS))
    for k, wb in (("soft", False), ("stiff", False), ("soft", True)):
        s = run_drill(k, wb)
        rows.append((f"drill {k} {'whole-body' if wb else 'arm-only'}", s, DRILL_KEYS))
    out = []
    for name, s, keys in rows:
        rtf = s["sim_time_s"] / s["wall_time_s"]
        out.append(
            {"run": name, "wall_s": s["wall_time_s"], "realtime_factor": rtf}
            | {k: s[k] for k in keys}
        )
        if "--json" not in sys.argv:
            figs = "  ".join(
                f"{k}={s[k]:.3g}" if isinstance(s[k], float) else f"{k}={s[k]}" for k in keys
            )
            print(f"{name:32s} {s['wall_time_s']:5.2f} s wall  {rtf:4.1f}x real time  {figs}")
    if "--json" in sys.argv:
        json.dump(out, sys.stdout, indent=1)
        sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
