"""Spine benchmarks (issue 2), all in one run on the same code path `hitl robot` runs.

Prints: the controller step, mj_step alone, pin.computeAllTerms alone, MocaModel.update and
the full 1 kHz tick (µs, median and p99); the ratio tick / (mj_step + computeAllTerms); the
headless real-time factor; operator→robot command latency over Zenoh (p50, p99) measured at
the robot loop's intake, beside a raw zenoh-python ping between two processes.

    python benchmarks/bench_spine.py [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _timeit(fn, n: int) -> np.ndarray:
    out = np.empty(n)
    pc = time.perf_counter_ns
    for i in range(n):
        t0 = pc()
        fn()
        out[i] = pc() - t0
    return out / 1e3


def _stats(us: np.ndarray) -> dict[str, float]:
    return {
        "median_us": round(float(np.median(us)), 2),
        "p99_us": round(float(np.percentile(us, 99)), 2),
    }


def micro(n: int = 5000) -> dict[str, object]:
    from robot_side.core import RobotConfig, RobotCore

    core = RobotCore(RobotConfig(scene="table"))
    core.run(0.5)
    w, model = core.world, core.model
    q, v = w.q, w.v
    d2 = mujoco.MjData(w.model)
    d2.qpos[:], d2.qvel[:], d2.ctrl[:] = w.data.qpos, w.data.qvel, w.data.ctrl
    res = {
        "mj_step": _stats(_timeit(lambda: mujoco.mj_step(w.model, d2), n)),
        "pin_computeAllTerms": _stats(
            _timeit(lambda: pin.computeAllTerms(model.model, model.data, q, v), n)
        ),
        "model_update": _stats(_timeit(lambda: model.update(q, v), n)),
    }
    model.update(q, v)
    res["controller_step"] = _stats(_timeit(lambda: core.ctrl.compute(model, q, v, core.dt), n))
    res["full_tick"] = _stats(_timeit(core.tick, n))
    ref = res["mj_step"]["median_us"] + res["pin_computeAllTerms"]["median_us"]
    res["tick_over_step_plus_terms"] = round(res["full_tick"]["median_us"] / ref, 2)
    core = RobotCore(RobotConfig(scene="table"))
    t0 = time.perf_counter()
    core.run(10.0)
    res["headless_realtime_factor"] = round(10.0 / (time.perf_counter() - t0), 2)
    return res


# ------------------------------------------------------------------ latency
def role_robot(endpoint: str, out: str, seconds: float) -> None:
    """A `hitl robot` node whose intake also records the arrival time of each command."""
    from hitl import messages as m
    from hitl.bus import Bus, BusConfig
    from robot_side.core import RobotConfig, RobotCore
    from robot_side.node import NodeConfig, RobotNode

    lat: list[float] = []

    class ProbedNode(RobotNode):
        def _take(self, stream, sample):  # same path, plus a timestamp
            now = time.monotonic()
            try:
                msg = m.decode(sample.payload.to_bytes(), "hitl_msgs/msg/Stiffness")
                lat.append(now - m.time_to_stamp(msg.header.stamp))
            except Exception:  # noqa: BLE001
                pass
            return super()._take(stream, sample)

    bus = Bus(BusConfig.robot_default(endpoint), node="robot")
    node = ProbedNode(RobotCore(RobotConfig(scene="empty")), bus, NodeConfig())
    node.run(seconds)
    bus.close()
    Path(out).write_text(
        json.dumps(
            {
                "latency_s": lat,
                "loop_rate_hz": node.loop_rate_hz,
                "overruns": node.loop.stats.overruns if node.loop else 0,
            }
        )
    )


def role_echo(endpoint: str) -> None:
    import zenoh

    from hitl.bus import BusConfig

    with zenoh.open(BusConfig.client_default(endpoint).to_zenoh()) as s:
        pub = s.declare_publisher("bench/pong", express=True)
        s.declare_subscriber("bench/ping", lambda smp: pub.put(smp.payload))
        s.liveliness().declare_token("bench/echo")
        threading.Event().wait(60)


def latency(n: int = 2000) -> dict[str, object]:
    import zenoh

    from hitl import messages as m
    from hitl.bus import Bus, BusConfig, free_endpoint

    res: dict[str, object] = {}
    # raw zenoh-python ping through an echo process (round trip / 2)
    ep = free_endpoint()
    with zenoh.open(BusConfig.robot_default(ep).to_zenoh()) as s:
        echo = subprocess.Popen([sys.executable, __file__, "--role", "echo", "--endpoint", ep])
        got = threading.Event()
        alive = threading.Event()
        s.liveliness().declare_subscriber("bench/echo", lambda smp: alive.set(), history=True)
        rtts: list[float] = []
        t_send = [0.0]
        s.declare_subscriber(
            "bench/pong", lambda smp: (rtts.append(time.perf_counter() - t_send[0]), got.set())
        )
        pub = s.declare_publisher("bench/ping", express=True)
        alive.wait(30)
        payload = bytes(100)
        for _ in range(n + 100):
            got.clear()
            t_send[0] = time.perf_counter()
            pub.put(payload)
            got.wait(1.0)
        echo.kill()
    one_way = np.array(rtts[100:]) / 2 * 1e3
    res["zenoh_raw_ping_one_way_ms"] = {
        "p50": round(float(np.percentile(one_way, 50)), 3),
        "p99": round(float(np.percentile(one_way, 99)), 3),
    }
    # operator -> robot loop intake, over the toolkit's bus and validation path
    ep = free_endpoint()
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "lat.json")
        seconds = n / 100.0 + 3.0
        robot = subprocess.Popen(
            [
                sys.executable,
                __file__,
                "--role",
                "robot",
                "--endpoint",
                ep,
                "--out",
                out,
                "--seconds",
                str(seconds),
            ]
        )
        bus = Bus(BusConfig.client_default(ep), node="operator")
        alive = threading.Event()
        bus.subscribe_liveliness("robot", lambda smp: alive.set())
        alive.wait(60)
        pub = bus.publisher("cmd", "stiffness")
        from hitl.clock import RateLoop, WallClock

        loop = RateLoop(100.0, WallClock())
        K = np.diag([1000.0] * 3 + [50.0] * 3)
        for _ in range(n):
            loop.wait()
            pub.put(m.stiffness(time.monotonic(), "world", K))
        robot.wait(timeout=seconds + 60)
        bus.close()
        data = json.loads(Path(out).read_text())
    lat = np.array(data["latency_s"]) * 1e3
    res["operator_to_robot_intake_ms"] = {
        "p50": round(float(np.percentile(lat, 50)), 3),
        "p99": round(float(np.percentile(lat, 99)), 3),
        "samples": int(lat.size),
    }
    res["robot_loop_rate_hz_during_latency_run"] = round(data["loop_rate_hz"], 1)
    res["robot_overruns_during_latency_run"] = data["overruns"]
    return res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--role", choices=["main", "robot", "echo"], default="main")
    ap.add_argument("--endpoint")
    ap.add_argument("--out")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if a.role == "robot":
        role_robot(a.endpoint, a.out, a.seconds)
        return
    if a.role == "echo":
        role_echo(a.endpoint)
        return
    res = {"micro": micro(), "latency": latency()}
    if a.json:
        print(json.dumps(res, indent=2))
        return
    mi, la = res["micro"], res["latency"]
    print("spine benchmark (µs: median / p99)")
    for k in ("controller_step", "mj_step", "pin_computeAllTerms", "model_update", "full_tick"):
        print(f"  {k:22s} {mi[k]['median_us']:8.1f} / {mi[k]['p99_us']:8.1f}")
    print(f"  tick / (mj_step + computeAllTerms) = {mi['tick_over_step_plus_terms']} (target <= 3)")
    print(
        f"  headless real-time factor at 1 kHz = {mi['headless_realtime_factor']}x (target >= 20)"
    )
    zr, op = la["zenoh_raw_ping_one_way_ms"], la["operator_to_robot_intake_ms"]
    print(f"  raw zenoh ping one way      p50 {zr['p50']:.3f} ms  p99 {zr['p99']:.3f} ms")
    print(
        f"  operator -> robot intake    p50 {op['p50']:.3f} ms  p99 {op['p99']:.3f} ms"
        " (target p99 <= 2)"
    )


if __name__ == "__main__":
    main()
