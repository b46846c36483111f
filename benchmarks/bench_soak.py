"""Soak benchmark (issue 6, §6): the robot at 1 kHz in real time for minutes, with an operator
and the recorder running, as separate processes over Zenoh on loopback.

Reports, per variant of the loop's timekeeping aids: deadline misses (% of periods: ticks that
ended after the next deadline, plus periods the loop skipped), the tick's duration p50/p99/max,
the start lateness p99/max, garbage-collector pauses in the loop (count, max, total), the
container objects allocated per tick, the watchdog's trips (must be 0: the operator never
stops) and MuJoCo's warning counters.

Variants (each a fresh robot process, so that the BLAS thread count can differ):

* ``baseline``   no gc.freeze, automatic collection on, OpenBLAS with its default threads;
* ``freeze``     gc.freeze() after start-up, automatic collection on, OPENBLAS_NUM_THREADS=1;
* ``default``    what ``hitl robot`` does: freeze, no automatic collection in the loop (a
  young-generation collection once a second after a state publication), single-threaded BLAS;
* ``blas``       ``default`` but OpenBLAS with its default threads;
* ``spin``       ``default`` but busy-waiting the whole period instead of sleeping until 0.2 ms
  before each deadline.

    python benchmarks/bench_soak.py --minutes 10                      # the full soak (default)
    python benchmarks/bench_soak.py --minutes 1 --variants all        # 60 s of each variant
    python benchmarks/bench_soak.py --minutes 1 --no-recorder --json
    python benchmarks/bench_soak.py --cold-cpu                        # why sleeping costs

The operator is a synthetic teleoperation that never ends (the EE target on a 5 cm circle,
0.2 Hz; the base driven back and forth, ±0.1 m/s; the stiffness between 500 and 1500 N/m;
100 Hz). The recorder is ``hitl record`` (hitl/record); without it the soak runs without one
and says so.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

VARIANTS: dict[str, dict[str, Any]] = {
    "baseline": {"gc_freeze": False, "gc_disable": False, "blas1": False, "spin": 2e-4},
    "freeze": {"gc_freeze": True, "gc_disable": False, "blas1": True, "spin": 2e-4},
    "default": {"gc_freeze": True, "gc_disable": True, "blas1": True, "spin": 2e-4},
    "blas": {"gc_freeze": True, "gc_disable": True, "blas1": False, "spin": 2e-4},
    "spin": {"gc_freeze": True, "gc_disable": True, "blas1": True, "spin": 1e-3},
    "fifo": {"gc_freeze": True, "gc_disable": True, "blas1": True, "spin": 2e-4, "fifo": 50},
    "spin_fifo": {"gc_freeze": True, "gc_disable": True, "blas1": True, "spin": 1e-3, "fifo": 50},
}


# ------------------------------------------------------------------- operator role
def role_operator(endpoint: str) -> None:
    import numpy as np

    from devices.base import Device, DeviceOutput
    from hitl.bus import Bus, BusConfig
    from hitl.commands import BaseWrenchCommand, Mode, ModeCommand, PoseCommand, StiffnessCommand
    from hitl.operator import OperatorConfig, OperatorNode
    from hitl.streams import command_types

    class EndlessTeleop(Device):
        """Manipulation forever: EE circle (5 cm, 0.2 Hz), base ±0.1 m/s, K 500..1500 N/m."""

        name = "endless"
        output_streams = command_types("pose", "base_wrench", "stiffness", "mode")

        def __init__(self) -> None:
            super().__init__()
            self.p0: Any = None
            self.q0: Any = None
            self.t0: float | None = None
            self.sent_mode = False

        def observe(self, p: Any, q: Any) -> None:
            if self.p0 is None:
                self.p0, self.q0 = p.copy(), q.copy()

        def poll(self, t: float) -> list[DeviceOutput]:
            if self.p0 is None:
                return []
            if self.t0 is None:
                self.t0 = t
            tau = t - self.t0
            out = []
            if not self.sent_mode or int(tau) % 5 == 0 and tau - int(tau) < 0.01:
                out.append(DeviceOutput("mode", ModeCommand(Mode.MANIPULATION, "soak")))
                self.sent_mode = True
            w = 2 * math.pi * 0.2
            v_base = 0.1 * math.sin(2 * math.pi * 0.05 * tau)
            p = self.p0 + 0.05 * np.array([math.cos(w * tau) - 1, math.sin(w * tau), 0.0])
            p[0] += 0.1 * (1 - math.cos(2 * math.pi * 0.05 * tau)) / (2 * math.pi * 0.05)
            k = 1000 + 500 * math.sin(2 * math.pi * 0.1 * tau)
            out += [
                DeviceOutput("pose", PoseCommand(p, self.q0.copy())),
                DeviceOutput("base_wrench", BaseWrenchCommand(np.array([104.0 * v_base, 0.0]))),
                DeviceOutput("stiffness", StiffnessCommand(np.diag([k, k, k, 50, 50, 50.0]))),
            ]
            return out

    bus = Bus(BusConfig.client_default(endpoint), node="operator")
    node = OperatorNode(bus, [EndlessTeleop()], OperatorConfig())
    if not node.robot_alive.wait(60):
        raise SystemExit("no robot")
    node.run()


# ---------------------------------------------------------------------- robot role
def role_robot(endpoint: str, seconds: float, variant: str, out: str) -> None:
    import gc

    from hitl.bus import Bus, BusConfig
    from robot_side.core import RobotConfig, RobotCore
    from robot_side.node import NodeConfig, RobotNode

    v = VARIANTS[variant]
    pauses: list[float] = []
    t_start = [0.0]

    def on_gc(phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            t_start[0] = time.perf_counter()
        else:
            pauses.append(time.perf_counter() - t_start[0])

    core = RobotCore(RobotConfig(scene="table", initial_base=(-1.0, 0.0, 0.0)))
    bus = Bus(BusConfig.robot_default(endpoint), node="robot")
    node = RobotNode(
        core,
        bus,
        NodeConfig(
            gc_freeze=v["gc_freeze"],
            gc_disable=v["gc_disable"],
            spin=v["spin"],
            rt_priority=v.get("fifo"),
        ),
    )

    counts: list[tuple[int, int]] = []  # (tick, gc generation-0 count) at every state

    def first_state(_: Any) -> None:  # the loop has started: count its collections only
        if on_gc not in gc.callbacks:
            gc.callbacks.append(on_gc)
        counts.append((core.tick_count, gc.get_count()[0]))

    wall0 = time.perf_counter()
    node.run(seconds, on_state=first_state)
    wall = time.perf_counter() - wall0
    if on_gc in gc.callbacks:
        gc.callbacks.remove(on_gc)
    st = node.safety.status
    # net container objects allocated per tick: the growth of the generation-0 count between
    # two states (10 ticks) with no collection in between (the count only drops at one)
    growth = [
        (c1 - c0) / (k1 - k0)
        for (k0, c0), (k1, c1) in zip(counts, counts[1:], strict=False)
        if c1 >= c0 and k1 > k0
    ]
    growth.sort()
    res = {
        "containers_per_tick_p50": round(growth[len(growth) // 2], 1) if growth else None,
        "variant": variant,
        "config": v,
        "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default"),
        "robot_seconds": round(core.time, 3),
        "wall_seconds": round(wall, 3),
        **{k: round(x, 4) for k, x in node.timing.summary().items()},
        "overruns": node.loop.stats.overruns if node.loop else 0,
        "gc_pauses": len(pauses),
        "gc_pause_max_us": round(1e6 * max(pauses, default=0.0), 1),
        "gc_pause_total_ms": round(1e3 * sum(pauses), 2),
        "rt_priority_error": node.rt_priority_error,
        "watchdog_trips": st.trips,
        "accepted": node.intake.accepted,
        "rejected": dict(node.intake.rejected.counts),
        "mujoco_warnings": core.world.warnings(),
    }
    Path(out).write_text(json.dumps(res))
    bus.close()


# ------------------------------------------------------------------- cold CPU check
def cold_cpu(n: int = 3000, idle: float = 6e-4) -> dict[str, dict[str, float]]:
    """RobotCore.tick (µs, p50/p99) in a tight loop and after ``idle`` s spent three ways:
    sleeping, spinning in Python, spinning with sched_yield (in this process, no bus)."""
    import numpy as np

    from robot_side.core import RobotConfig, RobotCore

    core = RobotCore(RobotConfig(scene="table", initial_base=(-1.0, 0.0, 0.0)))
    core.run(0.3)
    out = {}
    for way in ("tight", "sleep", "spin", "yield"):
        ts = np.empty(n)
        for i in range(n):
            t_end = time.perf_counter() + idle
            if way == "sleep":
                time.sleep(idle)
            elif way == "spin":
                while time.perf_counter() < t_end:
                    pass
            elif way == "yield":
                while time.perf_counter() < t_end:
                    os.sched_yield()
            t0 = time.perf_counter()
            core.tick()
            ts[i] = time.perf_counter() - t0
        out[way] = {
            "p50_us": round(float(np.median(ts)) * 1e6, 1),
            "p99_us": round(float(np.percentile(ts, 99)) * 1e6, 1),
        }
    return out


# -------------------------------------------------------------------------- driver
def _recorder_available() -> bool:
    try:
        import hitl.record.cli  # noqa: F401
    except Exception:  # noqa: BLE001
        return False
    return True


def run_variant(
    variant: str, seconds: float, recorder: bool, operator: bool, nice_others: int = 0
) -> dict[str, Any]:
    from hitl.bus import free_endpoint

    endpoint = free_endpoint()
    tmp = Path(tempfile.mkdtemp(prefix="hitl-soak-"))
    out = tmp / "robot.json"
    env = dict(os.environ)
    env.pop("OPENBLAS_NUM_THREADS", None)
    if VARIANTS[variant]["blas1"]:
        env["OPENBLAS_NUM_THREADS"] = "1"
    me = [sys.executable, str(Path(__file__).resolve())]
    robot = subprocess.Popen(
        [*me, "--role", "robot", "--endpoint", endpoint, "--seconds", str(seconds)]
        + ["--variant", variant, "--out", str(out)],
        env=env,
        cwd=ROOT,
    )
    others = []
    if operator:
        others.append(
            subprocess.Popen(
                [*me, "--role", "operator", "--endpoint", endpoint],
                cwd=ROOT,
                preexec_fn=(lambda: os.nice(nice_others)) if nice_others else None,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
    if recorder:
        others.append(
            subprocess.Popen(
                [sys.executable, "-m", "hitl.cli", "record", "--connect", endpoint]
                + ["--out", str(tmp / "soak.mcap"), "--until-robot-exits"],
                cwd=ROOT,
                preexec_fn=(lambda: os.nice(nice_others)) if nice_others else None,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
    try:
        robot.wait(seconds * 3 + 120)
    finally:
        for p in others:
            if p.poll() is None:
                p.terminate()
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()
    res = json.loads(out.read_text())
    res["operator"] = operator
    res["nice_others"] = nice_others
    res["recorder"] = recorder
    mcap = tmp / "soak.mcap"
    if mcap.exists():
        res["recording_mb"] = round(mcap.stat().st_size / 1e6, 1)
    return res


def _line(name: str, r: dict[str, Any]) -> str:
    return (
        f"{name:9s} {r['robot_seconds']:6.0f} s: deadline misses {r['deadline_miss_pct']:.3f} %"
        f" ({r['deadline_misses']} late, {r['skipped_periods']} skipped); tick p50"
        f" {r['tick_p50_us']:.0f} p99 {r['tick_p99_us']:.0f} max {r['tick_max_us']:.0f} µs;"
        f" lateness p99 {r['lateness_p99_us']:.0f} max {r['lateness_max_us']:.0f} µs;"
        f" gc pauses {r['gc_pauses']} (max {r['gc_pause_max_us']:.0f} µs);"
        f" {r['containers_per_tick_p50']} containers/tick;"
        f" watchdog trips {r['watchdog_trips']}; recorder {'on' if r['recorder'] else 'off'}"
        f"{'; others nice +' + str(r['nice_others']) if r.get('nice_others') else ''}"
    )


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--minutes", type=float, default=10.0, help="run length per variant")
    p.add_argument(
        "--variants",
        default="default",
        help="comma-separated, or 'all' (" + ",".join(VARIANTS) + ")",
    )
    p.add_argument("--no-recorder", action="store_true")
    p.add_argument("--no-operator", action="store_true")
    p.add_argument(
        "--nice-others",
        type=int,
        default=0,
        metavar="N",
        help="start the operator and the recorder with niceness +N (the robot keeps 0)",
    )
    p.add_argument("--json", action="store_true")
    p.add_argument(
        "--cold-cpu",
        action="store_true",
        help="only: the tick after sleeping, spinning or yielding 0.6 ms (no processes)",
    )
    p.add_argument("--role", choices=["driver", "robot", "operator"], default="driver")
    p.add_argument("--endpoint", default=None)
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--variant", default="default")
    p.add_argument("--out", default=None)
    args = p.parse_args()
    if args.role == "robot":
        role_robot(args.endpoint, args.seconds, args.variant, args.out)
        return 0
    if args.role == "operator":
        role_operator(args.endpoint)
        return 0
    if args.cold_cpu:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        for way, r in cold_cpu().items():
            print(f"tick after {way:6s}: p50 {r['p50_us']:.0f} µs, p99 {r['p99_us']:.0f} µs")
        return 0
    names = list(VARIANTS) if args.variants == "all" else args.variants.split(",")
    recorder = not args.no_recorder and _recorder_available()
    if not args.no_recorder and not recorder:
        print("bench_soak: hitl.record not available: running without a recorder", flush=True)
    results = []
    for name in names:
        r = run_variant(name, args.minutes * 60.0, recorder, not args.no_operator, args.nice_others)
        results.append(r)
        print(_line(name, r), flush=True)
    if args.json:
        print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
