"""Camera benchmark (issue 17 §1): what a frame costs, and what the cameras cost the 1 kHz loop.

1. Render and encode cost per frame (p50/p99, ms) of each camera (``camera_wrist``,
   ``camera_base``) at 320 x 240 and 640 x 480, on the table scene with the arm moving, with
   the default settings (no shadows, no reflection, no multisampling) and with shadows on
   (1024² shadow map); plus the JPEG size.
2. The 1 kHz tick of a headless RobotCore run on the wall clock (table scene, manipulation, EE
   target on a 5 cm circle at 0.2 Hz, 100 Hz commands; the node's loop policy: gc frozen and
   off in the loop, a young collection once a second, 0.2 ms spin): tick duration p50/p99/max,
   start lateness p99 and deadline misses, for

   * ``none``     no camera;
   * ``thread``   ``CameraWorker(mode="thread")``: a thread of the loop's process renders
                  both cameras at 15 Hz, 320 x 240;
   * ``process``  ``CameraWorker(mode="process")``: the same rendering in a child process
                  (the snapshot in shared memory under a process lock, frames back through a
                  pipe to a receiver thread).

   With ``--fifo N`` the three run again with the loop thread under SCHED_FIFO N (set after
   the camera's threads exist): the machine's other load then cannot delay the loop, and what
   is left is what the camera costs it (the GIL, in thread mode). Also the time from the start
   of a snapshot's rendering to its frame reaching ``on_frame`` in the loop's process (the two
   cameras render one after the other). Each variant runs in a fresh process, the variants
   interleaved over ``--rounds`` rounds (the machine is shared: interleaving spreads its load
   over all three).

    python benchmarks/bench_camera.py [--seconds 10] [--rounds 3] [--frames 100] [--fifo 50]
    python benchmarks/bench_camera.py --only cost      # part 1 only
    python benchmarks/bench_camera.py --only loop      # part 2 only
    python benchmarks/bench_camera.py --json
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

VARIANTS = ("none", "thread", "process")


def _pct(a: list[float] | np.ndarray) -> dict[str, float]:
    x = np.asarray(a) * 1e3
    p50, p99 = np.percentile(x, [50, 99])
    return {"p50_ms": round(float(p50), 3), "p99_ms": round(float(p99), 3)}


# ------------------------------------------------------------------ part 1: cost per frame
def moving_states(n: int) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """n states 0.1 s apart of the table scene, the arm swinging under a joint-space PD."""
    from sim import SimWorld

    w = SimWorld(scene="table")
    q0 = w.q[3:].copy()
    out = []
    for k in range(n):
        for _ in range(100):
            t = w.time
            qd = q0 + 0.4 * np.sin(2 * math.pi * 0.5 * t) * np.array([1, 0.5, 0, 0.5, 0, 0.5, 1])
            w.set_arm_torque(np.clip(200 * (qd - w.q[3:]) - 20 * w.v[3:], -80, 80))
            w.step()
        out.append((w.time, w.data.qpos.copy(), w.data.qvel.copy()))
        del k
    return out


def frame_costs(frames: int) -> dict[str, Any]:
    from sim import build_model
    from sim.camera import CAMERAS, CameraRenderer, RenderSettings, encode_jpeg, select_backend

    backend = select_backend()
    model = build_model("table")
    states = moving_states(frames)
    res: dict[str, Any] = {"backend": backend, "frames": frames}
    perf = time.perf_counter
    for shadows in (False, True):
        for w, h in ((320, 240), (640, 480)):
            settings = RenderSettings(w, h, shadows=shadows)
            with CameraRenderer(model, CAMERAS, settings, backend) as r:
                for cam in CAMERAS:
                    r.set_state(states[0][1], states[0][2])
                    r.render(cam)  # first draw uploads textures
                    rt, et, sizes = [], [], []
                    for t, qpos, qvel in states:
                        r.set_state(qpos, qvel, t)
                        t0 = perf()
                        rgb = r.render(cam)
                        t1 = perf()
                        jpg = encode_jpeg(rgb, 85)
                        t2 = perf()
                        rt.append(t1 - t0)
                        et.append(t2 - t1)
                        sizes.append(len(jpg))
                    key = f"{cam} {w}x{h}{' shadows' if shadows else ''}"
                    res[key] = {
                        "render": _pct(rt),
                        "encode": _pct(et),
                        "jpeg_kB": round(float(np.mean(sizes)) / 1e3, 1),
                    }
    return res


# ------------------------------------------------------------ part 2: the loop's tick
def run_loop(
    variant: str, seconds: float, fifo: int | None = None, nice: int = 10
) -> dict[str, Any]:
    """One headless 1 kHz RobotCore run on the wall clock with the given camera variant;
    ``fifo``: the loop thread under SCHED_FIFO at that priority (set after the camera's
    threads exist, so they keep the normal scheduler)."""
    from hitl.clock import RateLoop, WallClock
    from hitl.commands import Mode, PoseCommand
    from robot_side.core import RobotConfig, RobotCore
    from robot_side.node import TickTiming, set_fifo_priority, warm_up
    from sim.camera import CameraConfig, CameraWorker

    warm_up()
    core = RobotCore(RobotConfig(scene="table"))
    core.request_mode(Mode.MANIPULATION)
    p0 = core.model.ee_pos.copy()
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    cam: CameraWorker | None = None
    delivery: list[float] = []  # s from the start of a snapshot's rendering to its frame here

    def on_frame(f: Any) -> None:
        delivery.append(time.time() - f.wall_time)

    if variant != "none":
        cfg = CameraConfig(rate_hz=15.0, mode=variant, nice=nice)
        cam = CameraWorker(core.world.model, cfg, on_frame=on_frame).start()
    data = core.world.data
    timing = TickTiming(1.0 / core.cfg.rate_hz)
    clock = WallClock(1.0, spin=2e-4)
    loop = RateLoop(core.cfg.rate_hz, clock)
    n = int(round(seconds * core.cfg.rate_hz))
    fifo_error = set_fifo_priority(fifo) if fifo is not None else ""
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        for k in range(n):
            deadline = loop.wait()
            start = clock.now()
            if k % 10 == 0:
                a = 2 * math.pi * 0.2 * core.time
                p = p0 + 0.05 * np.array([math.cos(a) - 1.0, math.sin(a), 0.0])
                core.apply(PoseCommand(position=p, quaternion=quat, stamp=core.time))
            core.tick()
            if cam is not None:
                cam.offer(data)
            if k % 1000 == 999:
                gc.collect(0)
            timing.add(start - deadline, clock.now() - start)
    finally:
        gc.enable()
    timing.skipped = loop.stats.skipped
    out: dict[str, Any] = {"variant": variant, "fifo_error": fifo_error, **timing.summary()}
    if cam is not None:
        cam.stop()
        out.update(snapshots=cam.snapshots, frames=cam.frames, dropped=cam.dropped)
        out["delivery"] = delivery
    return out


def loop_rounds(
    seconds: float, rounds: int, fifo: int | None = None, nice: int = 10
) -> dict[str, Any]:
    runs: dict[str, list[dict[str, Any]]] = {v: [] for v in VARIANTS}
    for _ in range(rounds):
        for v in VARIANTS:
            with tempfile.NamedTemporaryFile(suffix=".json") as f:
                cmd = [sys.executable, __file__, "--role", v, "--seconds", str(seconds)]
                cmd += ["--out", f.name, "--nice", str(nice)]
                cmd += [] if fifo is None else ["--fifo", str(fifo)]
                subprocess.run(cmd, check=True)
                runs[v].append(json.loads(Path(f.name).read_text()))
    summary: dict[str, Any] = {}
    for v, rs in runs.items():
        summary[v] = {
            "tick_p50_us": round(float(np.median([r["tick_p50_us"] for r in rs])), 1),
            "tick_p99_us_per_round": [round(r["tick_p99_us"], 1) for r in rs],
            "tick_max_us_per_round": [round(r["tick_max_us"], 1) for r in rs],
            "lateness_p99_us_per_round": [round(r["lateness_p99_us"], 1) for r in rs],
            "deadline_miss_pct_per_round": [round(r["deadline_miss_pct"], 3) for r in rs],
            "snapshots_rendered": [r.get("frames", 0) // 2 for r in rs],
            "frames_dropped": [r.get("dropped", 0) for r in rs],
        }
        d = [x for r in rs for x in r.get("delivery", [])]
        if d:
            summary[v]["frame_delivery"] = _pct(d)
    errors = {r["fifo_error"] for rs in runs.values() for r in rs if r["fifo_error"]}
    return {
        "seconds_per_run": seconds,
        "rounds": rounds,
        "fifo": fifo,
        "nice": nice,
        "fifo_error": "; ".join(sorted(errors)),
        "variants": summary,
    }


def _print_costs(c: dict[str, Any]) -> None:
    print(f"render + JPEG encode per frame, {c['frames']} frames, backend {c['backend']}")
    print(f"{'camera, size':<34} {'render p50/p99 ms':>18} {'encode p50/p99 ms':>18} {'kB':>6}")
    for k, v in c.items():
        if isinstance(v, dict):
            r, e = v["render"], v["encode"]
            print(
                f"{k:<34} {r['p50_ms']:>8.2f} / {r['p99_ms']:<7.2f} "
                f"{e['p50_ms']:>8.2f} / {e['p99_ms']:<7.2f} {v['jpeg_kB']:>6.1f}"
            )


def _print_loop(res: dict[str, Any]) -> None:
    print(
        f"1 kHz RobotCore tick (table, manipulation), {res['rounds']} rounds x "
        f"{res['seconds_per_run']:g} s per variant, cameras at 15 Hz (nice {res['nice']}), loop "
        + (f"SCHED_FIFO {res['fifo']}" if res["fifo"] is not None else "normal scheduler")
        + (f" ({res['fifo_error']})" if res["fifo_error"] else "")
    )
    for v, s in res["variants"].items():
        print(
            f"{v:<8} tick p50 {s['tick_p50_us']:.0f} us | p99 per round "
            f"{s['tick_p99_us_per_round']} us | max {s['tick_max_us_per_round']} us | "
            f"lateness p99 {s['lateness_p99_us_per_round']} us | misses "
            f"{s['deadline_miss_pct_per_round']} % | snapshots {s['snapshots_rendered']} "
            f"(dropped {s['frames_dropped']})"
            + (
                f" | render start -> frame here p50/p99 {s['frame_delivery']['p50_ms']:.1f} / "
                f"{s['frame_delivery']['p99_ms']:.1f} ms"
                if "frame_delivery" in s
                else ""
            )
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--only", choices=("cost", "loop"), default=None)
    ap.add_argument("--json", action="store_true")
    ap.add_argument(
        "--fifo", type=int, default=None, help="also run with the loop thread under SCHED_FIFO N"
    )
    ap.add_argument("--nice", type=int, default=10, help="the renderer's niceness (default 10)")
    ap.add_argument("--role", choices=VARIANTS, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.role is not None:
        Path(a.out).write_text(json.dumps(run_loop(a.role, a.seconds, a.fifo, a.nice)))
        return 0
    res: dict[str, Any] = {}
    if a.only in (None, "cost"):
        res["frame_cost"] = frame_costs(a.frames)
        if not a.json:
            _print_costs(res["frame_cost"])
    if a.only in (None, "loop"):
        res["loop"] = loop_rounds(a.seconds, a.rounds, None, a.nice)
        if not a.json:
            _print_loop(res["loop"])
        if a.fifo is not None:
            res["loop_fifo"] = loop_rounds(a.seconds, a.rounds, a.fifo, a.nice)
            if not a.json:
                _print_loop(res["loop_fifo"])
    if a.json:
        print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
