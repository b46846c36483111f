"""The motion-vector self-tuning policy driving the real robot core in the material scenes,
wired from outside ``RobotCore`` (the wiring the core is to take over). Not a test and not the
scenario runner: a measurement of how the drag coefficients chosen on the offline plant
(tests/selftune/_plant.py) transfer to MOCA in MuJoCo.

Per 1 kHz tick: ``PolicyInputs.update`` from the measured EE pose, the controller's
equilibrium, ``SimWorld.ft_wrench_world`` and I_task; ``policy.step``; the target pushed to
``ctrl.set_stiffness`` when it changed, every 10th tick (100 Hz, the stiffness stream's rate).
The operator side commands pose and twist (feed-forward) at 100 Hz.

Protocol, per material: the hand points down, the 27 cm tool above the material's -x end;
the tool goes 10 cm down in 4 s with I_task off (its tip 5 cm deep), rests 2 s with I_task on,
strokes 18 cm along +x in 8 s (minimum jerk), rests 0.5 s.

Usage::

    python benchmarks/check_selftune_robot.py explore [--whole-body]      # Table 3.1
    python benchmarks/check_selftune_robot.py fault [--shift 0.14]        # Fig. 3.17
    python benchmarks/check_selftune_robot.py obstacle [--depth 0.09]     # Fig. 3.19
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hitl.commands import Mode, PoseCommand, StiffnessCommand, TwistCommand  # noqa: E402
from robot_side.controllers.expectancy import BoxRegion, ExpectancyField  # noqa: E402
from robot_side.controllers.stiffness_policy import (  # noqa: E402
    ConstantPolicy,
    PolicyInputs,
    SelfTuningVectorPolicy,
    StiffnessPolicy,
    VectorPolicyConfig,
)
from robot_side.controllers.whole_body_impedance import ImpedanceConfig  # noqa: E402
from robot_side.core import RobotConfig, RobotCore, rot_to_quat  # noqa: E402
from robot_side.scenarios import DRILL_HAND_ROTATION, min_jerk, solve_arm_ik  # noqa: E402

F = np.ndarray
MATERIALS = ("seeds", "clay", "soil")
THESIS = {"seeds": 1100.0, "clay": 1330.0, "soil": 1650.0}


@dataclass
class Result:
    k_st_max: float
    fz_peak: float
    dp_max: float
    tank_min: float
    fault: object
    contact_t: float | None


def run(
    material: str,
    make: Callable[[ExpectancyField, F], StiffnessPolicy] | None = None,
    scene: str = "materials",
    whole_body: bool = False,
    depth: float = 0.10,
    shift: float = 0.0,
) -> Result:
    core = RobotCore(
        RobotConfig(
            scene=scene,
            base_locked=not whole_body,
            impedance=ImpedanceConfig(k_null=100.0),
            grasp_closure=None,
        )
    )
    w = core.world
    centre = w.site_box(f"drag_{material}")[0]
    start = np.array([centre[0] - 0.09, centre[1], 0.82])  # the tool's tip 5 cm above
    best = None
    for j7 in (0.785 - math.pi / 2, 0.785 + math.pi / 2):
        seed = w.q.copy()
        seed[9] = j7
        q, err = solve_arm_ik(core.model, seed, start, DRILL_HAND_ROTATION)
        if err < 1e-8 and best is None:
            best = q
    assert best is not None, "no IK solution"
    w.set_state(best)
    core.ctrl.set_null_posture(best[3:])
    core.reset_equilibrium()
    core.request_mode(Mode.MANIPULATION, "check")
    regions = ExpectancyField(
        tuple(
            BoxRegion(n, w.site_box(f"drag_{n}")[0], w.site_box(f"drag_{n}")[2]) for n in MATERIALS
        )
    )  # the perception's belief, taken before the container may be shifted
    ee, R = w.ee_pose()
    offset = R.T @ (w.site_position("tool_tip") - ee)
    if make is None:
        policy: StiffnessPolicy = SelfTuningVectorPolicy(
            VectorPolicyConfig(regions=regions, tool_offset=tuple(offset))
        )
    else:
        policy = make(regions, offset)
    watch = None
    if shift:
        w.set_mocap_pose("container", w.body_pose("container")[0] - [shift, 0.0, 0.0])
        watch = w.watch_contacts(np.array([w.model.geom("tool").id]), w.body_geoms("container"))
    core.apply(StiffnessCommand(policy.output.stiffness.copy()))
    quat = rot_to_quat(DRILL_HAND_ROTATION)
    p0 = core.snapshot().ee_pos.copy()
    down = p0 + [0.0, 0.0, -depth]
    end = down + [0.18, 0.0, 0.0]
    legs = [(4.0, p0, down, False), (2.0, down, down, True), (8.0, down, end, True)]
    legs.append((0.5, end, end, True))
    inp = PolicyInputs()
    res = Result(0.0, -math.inf, 0.0, math.inf, None, None)
    t0 = core.time
    for duration, a, b, task in legs:
        t_leg = core.time
        for i in range(int(round(duration * 1000))):
            t = core.time
            if i % 10 == 0:
                s = (t - t_leg) / duration
                core.apply(PoseCommand(a + (b - a) * min_jerk(s), quat))
                ds = 30 * s**2 - 60 * s**3 + 30 * s**4 if 0 < s < 1 else 0.0
                core.apply(TwistCommand((b - a) * ds / duration, np.zeros(3)))
            ee, R = w.ee_pose()
            inp.update(t, core.dt, ee, R, core.ctrl.p_d, core.ctrl.R_d, w.ft_wrench_world(), task)
            inp.k_rendered = core.ctrl.stiffness.current
            inp.d_rendered = core.ctrl.damping
            out = policy.step(inp)
            if out.changed and (i % 10 == 0 or out.fault is not None):
                core.ctrl.set_stiffness(out.stiffness)
            core.tick()
            tel = out.telemetry
            if watch is not None and watch.count and res.contact_t is None:
                res.contact_t = core.time - t0
            if out.fault is not None and res.fault is None:
                res.fault = out.fault
            if task:
                res.fz_peak = max(res.fz_peak, float(inp.f_ext[2]))
                res.dp_max = max(res.dp_max, abs(float(core.ctrl.p_d[0] - ee[0])))
            if tel.k_st == tel.k_st:
                res.k_st_max = max(res.k_st_max, tel.k_st)
            if tel.tank_energy == tel.tank_energy:
                res.tank_min = min(res.tank_min, tel.tank_energy)
    if res.fault is not None:
        res.fault = (res.fault.kind.value, round(res.fault.t - t0, 3))  # type: ignore[attr-defined]
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("explore", "fault", "obstacle"))
    ap.add_argument("--whole-body", action="store_true", help="base free (admittance)")
    ap.add_argument("--shift", type=float, default=0.14, help="fault: container shift, m")
    ap.add_argument("--depth", type=float, default=0.10, help="obstacle: EE descent, m")
    a = ap.parse_args()
    if a.what == "explore":
        for m in MATERIALS:
            r = run(m, whole_body=a.whole_body)
            err = 100 * (r.k_st_max / THESIS[m] - 1)
            print(
                f"{m:6s} k_st max {r.k_st_max:6.0f} N/m (thesis {THESIS[m]:.0f}, {err:+.1f} %)"
                f"  T min {r.tank_min:.3f} J  fault {r.fault}"
            )
    elif a.what == "fault":
        r = run("seeds", shift=a.shift)
        print(f"contact at {r.contact_t} s, fault {r.fault}")
    else:

        def tuned(regions: ExpectancyField, offset: F) -> StiffnessPolicy:
            p = SelfTuningVectorPolicy(
                VectorPolicyConfig(regions=regions, tool_offset=tuple(offset), slope=None)
            )
            p.memory["seeds"] = 1100.0  # learned in exploration: a "Task" visit
            return p

        for name, make in (
            ("constant 1100", lambda r, o: ConstantPolicy.isotropic(1100.0, 50.0)),
            ("constant 500", lambda r, o: ConstantPolicy.isotropic(500.0, 50.0)),
            ("self-tuning", tuned),
        ):
            r = run("seeds", make=make, scene="materials_obstacle", depth=a.depth)
            print(
                f"{name:14s} F_z peak {r.fz_peak:5.1f} N  dP max {100 * r.dp_max:4.2f} cm"
                f"  k_st max {r.k_st_max:5.0f}  fault {r.fault}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
