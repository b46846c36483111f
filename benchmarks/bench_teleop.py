"""Operator-to-robot latencies of the two interfaces (issues 3 and 4), real processes.

* CoP → base velocity: an operator publishes ``base_wrench`` (τ_v) at the mocap rate; the
  robot process (the same RobotNode/RobotCore as ``hitl robot``, real time) records for each
  command the wall time at which its base admittance first used it (the next ~300 Hz
  admittance tick after intake) — the moment the base velocity command changes.
* EMG → robot stiffness: an operator publishes ``stiffness`` at 100 Hz; the robot records the
  wall time at which the controller's stiffness target took it. The rendered stiffness then
  follows with the first-order filter (τ = 50 ms, reported, not measured here), and upstream
  the causal EMG envelope adds its group delay (reported by devices.emg).

Both processes stamp with CLOCK_MONOTONIC (one machine). Also prints the device pipelines'
costs per frame/sample. ``python benchmarks/bench_teleop.py [--json]``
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
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402


def role_robot(endpoint: str, out: str, seconds: float) -> None:
    from hitl import messages as m
    from hitl.bus import Bus, BusConfig
    from robot_side.core import RobotConfig, RobotCore
    from robot_side.node import NodeConfig, RobotNode

    base_lat: list[float] = []
    k_lat: list[float] = []
    pending: list[float] = []

    class ProbedCore(RobotCore):
        def _step_admittance(self, yaw, out):  # the same admittance, plus a timestamp
            super()._step_admittance(yaw, out)
            now = time.monotonic()
            for stamp in pending:
                base_lat.append(now - stamp)
            pending.clear()

    class ProbedNode(RobotNode):
        def _take(self, stream, sample):
            n = super()._take(stream, sample)
            if n and stream in ("base_wrench", "stiffness"):
                msgtype = (
                    "geometry_msgs/msg/WrenchStamped"
                    if stream == "base_wrench"
                    else "hitl_msgs/msg/Stiffness"
                )
                stamp = m.time_to_stamp(m.decode(sample.payload.to_bytes(), msgtype).header.stamp)
                if stream == "base_wrench":
                    pending.append(stamp)
                else:
                    k_lat.append(time.monotonic() - stamp)
            return n

    core = ProbedCore(RobotConfig(scene="empty"))
    core._base_cmd_time = 0.0
    bus = Bus(BusConfig.robot_default(endpoint), node="robot")
    node = ProbedNode(core, bus, NodeConfig())
    node.run(seconds)
    bus.close()
    Path(out).write_text(json.dumps({"base": base_lat, "stiffness": k_lat}))


def latencies(n: int = 1500) -> dict[str, object]:
    from hitl import messages as m
    from hitl.bus import Bus, BusConfig, free_endpoint
    from hitl.clock import RateLoop, WallClock

    ep = free_endpoint()
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "lat.json")
        seconds = n / 80.0 + 4.0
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
        bus.subscribe_liveliness("robot", lambda s: alive.set())
        alive.wait(60)
        pw = bus.publisher("cmd", "base_wrench")
        pk = bus.publisher("cmd", "stiffness")
        loop = RateLoop(80.0, WallClock())
        K = np.diag([1000.0] * 3 + [50.0] * 3)
        for i in range(n):
            loop.wait()
            f = np.array([10.0 * np.sin(i / 40.0), 0.0, 0.0])
            pw.put(m.wrench_stamped(time.monotonic(), "base", f, np.zeros(3)))
            pk.put(m.stiffness(time.monotonic(), "world", K))
        robot.wait(timeout=seconds + 60)
        bus.close()
        data = json.loads(Path(out).read_text())

    def st(x: list[float]) -> dict[str, float]:
        a = np.array(x) * 1e3
        return {
            "p50_ms": round(float(np.percentile(a, 50)), 3),
            "p99_ms": round(float(np.percentile(a, 99)), 3),
            "samples": int(a.size),
        }

    return {
        "cop_to_base_velocity_command": st(data["base"]),
        "stiffness_to_controller_target": st(data["stiffness"]),
    }


def pipelines() -> dict[str, float]:
    from devices.emg.device import EmgSynthetic
    from devices.mocap.devices import MocapReplay

    dev = MocapReplay(ROOT / "tests/data/mocap/kineticstoolkit_walk/walk.c3d")
    dev.connect()
    t, cost = 0.0, []
    while not dev.finished:
        t0 = time.perf_counter_ns()
        dev.poll(t)
        cost.append((time.perf_counter_ns() - t0) / 1e3)
        t += 0.01
    emg = EmgSynthetic()
    emg.connect()
    ecost = []
    for i in range(1, 1001):
        t0 = time.perf_counter_ns()
        emg.poll(i * 0.01)
        ecost.append((time.perf_counter_ns() - t0) / 1e3)
    return {
        "mocap_device_poll_us_median": round(float(np.median(cost)), 1),
        "emg_device_poll_us_median (20 samples @2 kHz + 1 stiffness)": round(
            float(np.median(ecost)), 1
        ),
        "emg_envelope_delay_ms": round(emg.delay_s * 1e3, 1),
        "stiffness_filter_time_constant_ms": 50.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--role", default="main", choices=["main", "robot"])
    ap.add_argument("--endpoint")
    ap.add_argument("--out")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if a.role == "robot":
        role_robot(a.endpoint, a.out, a.seconds)
        return
    res = {"latency": latencies(), "pipelines": pipelines()}
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
