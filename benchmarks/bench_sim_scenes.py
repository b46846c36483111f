"""The co-carry, polishing and pouring scenes (sim/SCENARIOS.md): step costs and physics figures.

Usage: ``python benchmarks/bench_sim_scenes.py [--json] [--no-particles]``.

- Cost of one ``SimWorld.step()`` (median over 3000 steps, µs), idle and while the scene's
  model works (clamped and pulled, pad pressed, pouring), with the ``table`` scene for scale.
- The rejected alternative for pouring: n free spheres (r 3 mm, water density) in a beaker-sized
  cup, ms per ``mj_step`` (885 spheres make the 100 g of beaker_a).
- Physics, on simulation time: the clamp's break force for a slow (1 cm/s) and a fast
  (10 cm/s) pull, as the weld and as the handle's F/T read it; the F/T at rest against the
  handle's weight; the polishing contact against the worker's push; the scale against a placed
  mass; a staged pour (onset vs the fill angle, the flow, the reading against the content).
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sim import SimWorld  # noqa: E402
from sim.holds import CartesianHold, JointHold, LipPourer, mocap_held  # noqa: E402
from sim.partner import WristTrajectory  # noqa: E402


def _step_us(w: SimWorld, hold: JointHold | CartesianHold, n: int = 3000) -> tuple[float, float]:
    """(median, minimum) of one ``w.step()`` [µs] over n steps (the minimum is what an idle
    core gives; on a loaded machine the median is the other processes' share too)."""
    times = []
    for _ in range(n):
        w.set_arm_torque(hold.torque())
        t = time.perf_counter()
        w.step()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e6, min(times) * 1e6


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.ravel())
    return q


def _seat(w: SimWorld, hold: JointHold) -> None:
    assert w.partner is not None and w.handle is not None and w.clamp is not None
    p0, _ = w.partner.wrist_pose()
    pc, Rc = w.handle.clamp_pose()
    q = _quat(Rc)
    t0 = w.time
    w.partner.play(WristTrajectory.from_arrays([t0, t0 + 1.5, t0 + 2.0], [p0, pc, pc], [q, q, q]))
    hold.step(2000)
    assert w.clamp.engage()


def step_costs() -> dict[str, float]:
    out: dict[str, float] = {}
    w = SimWorld(scene="table")
    out["table_idle_us"], out["table_idle_min_us"] = _step_us(w, JointHold(w))
    w = SimWorld(scene="co_carry")
    hold = JointHold(w)
    out["co_carry_idle_us"], out["co_carry_idle_min_us"] = _step_us(w, hold)
    _seat(w, hold)
    assert w.partner is not None and w.handle is not None
    pc, Rc = w.handle.clamp_pose()
    w.partner.set_wrist_target(pc + Rc @ np.array([0.0, -0.02, 0.0]), _quat(Rc))  # 10 N pull
    out["co_carry_clamped_pulled_us"], out["co_carry_clamped_pulled_min_us"] = _step_us(w, hold)
    w = SimWorld(scene="polishing")
    w.grasp("polisher")
    ch = CartesianHold(
        w, np.array([0, 2000, 2000, 100, 100, 100.0]), np.array([40, 120, 120, 8, 8, 8.0])
    )
    out["polishing_held_us"], out["polishing_held_min_us"] = _step_us(w, ch)
    assert w.worker is not None
    w.worker.push(10.0)
    ch.step(3000)
    out["polishing_pressed_us"], out["polishing_pressed_min_us"] = _step_us(w, ch)
    w = SimWorld(scene="pouring")
    out["pouring_idle_us"], out["pouring_idle_min_us"] = _step_us(w, JointHold(w))
    w, k = mocap_held("pouring", "beaker_a")
    hold = JointHold(w)
    pr = LipPourer(
        w, k, hold, np.array([0, -0.0275, 0.05]), np.array([0.68, -0.12, 0.95]),
        np.array([0.68, -0.185, 0.905]),
    )  # fmt: skip
    start = w.body_pose("beaker_a")[0]
    pr.place(start, 0.0)
    pr.go(start, start + [0, 0, 0.15], 1.0)
    pr.go(start + [0, 0, 0.15], pr.up, 1.0)
    pr.tilt(np.deg2rad(75.0), 2.0)
    assert w.pour is not None and w.pour.flow_rate("beaker_a") > 0
    out["pouring_flowing_us"], out["pouring_flowing_min_us"] = _step_us(w, hold, 1000)
    return out


def particle_costs(counts: tuple[int, ...] = (100, 300, 885)) -> dict[str, float]:
    """ms per mj_step for n spheres settled in a cup of the source beaker's size."""
    out: dict[str, float] = {}
    r = 0.003
    walls = "".join(
        f'<geom type="box" size="0.002 0.03 0.06" pos="{0.0295 * np.cos(a)} '
        f'{0.0295 * np.sin(a)} 0.06" euler="0 0 {a}"/>'
        for a in np.linspace(0, 2 * np.pi, 16, endpoint=False)
    )
    for n in counts:
        side = int(np.ceil(np.sqrt(n / 10)))
        parts = []
        for i in range(n):
            lay, j = divmod(i, side * side)
            x, y = ((j % side) - side / 2) * 2.05 * r, ((j // side) - side / 2) * 2.05 * r
            parts.append(
                f'<body pos="{x} {y} {0.01 + lay * 2.05 * r}"><freejoint/>'
                f'<geom type="sphere" size="{r}" density="1000"/></body>'
            )
        xml = (
            '<mujoco><compiler angle="radian"/>'
            '<option timestep="0.001" integrator="implicitfast"/><worldbody>'
            f'<body name="cup" mocap="true"><geom type="box" size="0.03 0.03 0.002"/>{walls}'
            f"</body>{''.join(parts)}</worldbody></mujoco>"
        )
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
        for _ in range(300):  # settle
            mujoco.mj_step(m, d)
        reps = 100 if n <= 300 else 30
        t = time.perf_counter()
        for _ in range(reps):
            mujoco.mj_step(m, d)
        out[f"particles_{n}_ms"] = (time.perf_counter() - t) / reps * 1e3
        out[f"particles_{n}_contacts"] = float(d.ncon)
    return out


def clamp_figures() -> dict[str, float]:
    out: dict[str, float] = {}
    for label, speed in (("slow_1cm_s", 0.01), ("fast_10cm_s", 0.10)):
        w = SimWorld(scene="co_carry")
        w.lock_base(True)
        hold = JointHold(w)
        _seat(w, hold)
        assert w.partner is not None and w.handle is not None and w.clamp is not None
        pc, Rc = w.handle.clamp_pose()
        out_dir = Rc @ np.array([0.0, -1.0, 0.0])
        q = _quat(Rc)
        t0 = w.time
        ft = 0.0
        while w.clamp.clamped and w.time - t0 < 30:
            w.partner.set_wrist_target(pc + out_dir * speed * (w.time - t0), q, out_dir * speed)
            hold.step()
            ft = float(np.linalg.norm((w.handle.wrench() - w.handle.weight_wrench())[:3]))
        ev = w.clamp.events[-1]
        out[f"clamp_{label}_break_N"] = ev.force
        out[f"clamp_{label}_ft_at_break_N"] = ft
        out[f"clamp_{label}_time_s"] = ev.time - t0
    w = SimWorld(scene="co_carry")
    hold = JointHold(w)
    hold.step(3000)
    assert w.handle is not None
    out["ft_rest_max_error_N_or_Nm"] = float(
        np.abs(w.handle.wrench() - w.handle.weight_wrench()).max()
    )
    return out


def polishing_figures() -> dict[str, float]:
    w = SimWorld(scene="polishing")
    w.grasp("polisher")
    ch = CartesianHold(
        w, np.array([0, 2000, 2000, 100, 100, 100.0]), np.array([40, 120, 120, 8, 8, 8.0])
    )
    assert w.worker is not None
    w.worker.push(10.0)
    ch.step(4000)
    f = []
    for _ in range(1000):
        ch.step()
        f.append(w.worker.normal_force())
    return {"polish_10N_mean_N": float(np.mean(f)), "polish_10N_std_N": float(np.std(f))}


def scale_figures() -> dict[str, float]:
    w = SimWorld(scene="pouring")
    hold = JointHold(w)
    hold.step(500)
    assert w.scale is not None and w.pour is not None
    out = {"scale_gross_empty_beaker_kg": w.scale.gross()}
    w.scale.tare()
    w.pour.set_content("beaker_scale", 0.05)
    hold.step(1000)
    r = []
    for _ in range(1000):
        hold.step()
        r.append(w.scale.reading())
    out["scale_50g_mean_err_g"] = (float(np.mean(r)) - 0.05) * 1e3
    out["scale_50g_max_err_g"] = float(np.abs(np.array(r) - 0.05).max()) * 1e3
    return out


def pour_figures() -> dict[str, float]:
    w, k = mocap_held("pouring", "beaker_a")
    assert w.pour is not None and w.scale is not None
    pour, scale = w.pour, w.scale
    hold = JointHold(w)
    rows: list[tuple[float, float, float, float]] = []
    onset: list[float] = []

    def on_step() -> None:
        rows.append(
            (pour.content("beaker_scale"), scale.reading(), pour.flow_rate("beaker_a"),
             pour.in_flight())
        )  # fmt: skip
        if not onset and pour.flow_rate("beaker_a") > 0:
            onset.append(pour.tilt("beaker_a"))

    pr = LipPourer(
        w, k, hold, np.array([0, -0.0275, 0.05]), np.array([0.68, -0.12, 0.95]),
        np.array([0.68, -0.185, 0.905]), on_step,
    )  # fmt: skip
    fill = pour.fill_angle("beaker_a")
    start = w.body_pose("beaker_a")[0]
    pr.place(start, 0.0)
    hold.step(300)
    scale.tare()
    pr.go(start, start + [0, 0, 0.15], 1.0)
    pr.go(start + [0, 0, 0.15], pr.up, 2.0)
    pr.tilt(np.deg2rad(80.0), 6.0)
    pr.tilt(np.deg2rad(50.0), 0.5)
    pr.wait(1.5)
    a = np.array(rows)
    hold.step()
    final = scale.reading()
    return {
        "pour_fill_angle_deg": float(np.rad2deg(fill)),
        "pour_onset_deg": float(np.rad2deg(onset[0])),
        "pour_peak_flow_g_s": float(a[:, 2].max() * 1e3),
        "pour_poured_g": pour.content("beaker_scale") * 1e3,
        "pour_spilled_g": pour.spilled() * 1e3,
        "pour_in_flight_peak_g": float(a[:, 3].max() * 1e3),
        "pour_reading_minus_content_peak_g": float((a[:, 1] - a[:, 0]).max() * 1e3),
        "pour_final_reading_err_g": (final - pour.content("beaker_scale")) * 1e3,
    }


def main() -> int:
    figs: dict[str, float] = {}
    figs |= step_costs()
    if "--no-particles" not in sys.argv:
        figs |= particle_costs()
    figs |= clamp_figures()
    figs |= polishing_figures()
    figs |= scale_figures()
    figs |= pour_figures()
    if "--json" in sys.argv:
        print(json.dumps(figs, indent=1))
    else:
        for k, v in figs.items():
            print(f"{k:40s} {v:10.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
