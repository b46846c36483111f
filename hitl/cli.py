"""``hitl``: the command line, and the composition root (the only module that wires
devices, the robot side, the simulator and the bus together).

Commands: ``robot``, ``operator``, ``demo``, ``probe stiffness``.
Every command takes the Zenoh flags ``--mode/--connect/--listen/--config`` and the Rerun flags
``--save/--spawn/--rerun-url/--headless``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

import numpy as np

from hitl import bus as busmod
from hitl import feedback as fb


def _common(p: argparse.ArgumentParser) -> None:
    busmod.add_cli_flags(p)
    fb.add_cli_flags(p)
    p.add_argument("--robot", default="moca", help="robot id in the keys (default: moca)")


# --------------------------------------------------------------------- robot
def cmd_robot(args: argparse.Namespace) -> int:
    from hitl.bus import Bus
    from robot_side.core import RobotConfig, RobotCore
    from robot_side.node import NodeConfig, RobotNode
    from robot_side.viz import RobotViz

    core = RobotCore(RobotConfig(scene=args.scene, initial_base=tuple(args.base_start)))
    sink = fb.RerunSink(fb.options_from_args(args), app_id="hitl")
    viz = RobotViz(sink, core.world) if sink.enabled else None
    bus = Bus(busmod.config_from_args(args, role="robot"), robot=args.robot, node="robot")
    node = RobotNode(
        core,
        bus,
        NodeConfig(
            realtime_factor=args.realtime_factor,
            lockstep=args.lockstep,
            lockstep_sources=tuple(args.lockstep_sources.split(",")),
        ),
        feedback=viz,
    )
    stats = _TrackingStats()
    stop = threading.Event()

    def _sig(*_: Any) -> None:
        node.stop()
        stop.set()

    signal.signal(signal.SIGTERM, _sig)
    signal.signal(signal.SIGINT, _sig)
    print(
        f"hitl robot: listening ({', '.join(bus_endpoints(args))}), "
        f"{'lockstep' if args.lockstep else f'real time x{args.realtime_factor:g}'}",
        flush=True,
    )
    try:
        node.run(args.duration, on_state=stats.add)
    finally:
        sink.close()
        summary = stats.summary(node)
        bus.close()
    text = json.dumps(summary, indent=2)
    print(text, flush=True)
    if args.summary_json:
        Path(args.summary_json).write_text(text)
    return 0


def bus_endpoints(args: argparse.Namespace) -> list[str]:
    return list(args.listen) or [busmod.DEFAULT_ENDPOINT]


class _TrackingStats:
    """Tracking error between EE and its commanded target, over manipulation mode."""

    def __init__(self) -> None:
        self.errors: list[float] = []
        self.first = None
        self.last = None

    def add(self, s: Any) -> None:
        if self.first is None:
            self.first = s
        self.last = s
        if s.mode.value == "manipulation":
            self.errors.append(float(np.linalg.norm(s.ee_pos - s.ee_target_pos)))

    def summary(self, node: Any) -> dict[str, Any]:
        e = np.array(self.errors) if self.errors else np.zeros(1)
        core = node.core
        stats = node.loop.stats if node.loop is not None else None
        base_travel = (
            float(np.linalg.norm(self.last.base_pose[:2] - self.first.base_pose[:2]))
            if self.first is not None
            else 0.0
        )
        return {
            "sim_time_s": round(core.time, 4),
            "ticks": core.tick_count,
            "loop_rate_hz": round(node.loop_rate_hz, 1),
            "overruns": stats.overruns if stats else 0,
            "messages_received": node.received,
            "messages_accepted": node.intake.accepted,
            "messages_rejected": dict(node.intake.rejected.counts),
            "tracking_error_rms_m": float(np.sqrt(np.mean(e**2))),
            "tracking_error_max_m": float(np.max(e)),
            "base_travel_m": base_travel,
            "final_mode": core.mode.value,
            "final_k_rendered_diag": [
                round(float(x), 1) for x in np.diag(core.ctrl.stiffness.current)
            ],
            "stiffness_clipped": core.ctrl.clipped_count,
            "mujoco_warnings": core.world.warnings(),
        }


# ------------------------------------------------------------------ operator
def make_devices(args: argparse.Namespace) -> list[Any]:
    if args.device == "scripted":
        from devices.scripted import ScriptedOperator

        return [ScriptedOperator()]
    raise SystemExit(f"hitl operator: unknown device {args.device!r}")


def cmd_operator(args: argparse.Namespace) -> int:
    from hitl.bus import Bus
    from hitl.operator import OperatorConfig, OperatorNode

    devices = make_devices(args)
    bus = Bus(busmod.config_from_args(args, role="operator"), robot=args.robot, node=args.node)
    node = OperatorNode(
        bus,
        devices,
        OperatorConfig(
            rate_hz=args.rate, lockstep=args.lockstep, realtime_factor=args.realtime_factor
        ),
    )

    def _sig(*_: Any) -> None:
        node.stop()

    signal.signal(signal.SIGTERM, _sig)
    signal.signal(signal.SIGINT, _sig)
    if not node.robot_alive.wait(args.wait_robot):
        print(
            f"hitl operator: no robot alive on the bus after {args.wait_robot:g} s "
            "(is `hitl robot` running? check --connect)",
            file=sys.stderr,
            flush=True,
        )
        bus.close()
        return 2
    for d in devices:
        d.connect()
    try:
        node.run(args.duration)
    finally:
        for d in devices:
            d.disconnect()
        bus.close()
    print(json.dumps({"published": node.published}), flush=True)
    return 0


# ---------------------------------------------------------------------- demo
def cmd_demo(args: argparse.Namespace) -> int:
    """Robot and operator as two OS processes over Zenoh on loopback; writes the .rrd."""
    endpoint = busmod.free_endpoint()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="hitl-demo-"))
    summary_file = tmp / "robot_summary.json"
    py = [sys.executable, "-m", "hitl.cli"]
    timing = ["--lockstep"] if args.lockstep else ["--realtime-factor", str(args.realtime_factor)]
    robot = subprocess.Popen(
        [
            *py,
            "robot",
            "--listen",
            endpoint,
            "--save",
            str(out),
            "--duration",
            str(args.duration + 1.0),
            "--summary-json",
            str(summary_file),
            "--scene",
            "table",
            "--base-start",
            "-1.0",
            "0",
            "0",
            *timing,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    operator = subprocess.Popen(
        [
            *py,
            "operator",
            "--connect",
            endpoint,
            "--device",
            "scripted",
            "--duration",
            str(args.duration),
            *timing,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        rout, _ = robot.communicate(timeout=args.timeout)
    except subprocess.TimeoutExpired:
        robot.kill()
        operator.kill()
        print("hitl demo: the robot process did not finish in time", file=sys.stderr)
        return 1
    try:
        oout, _ = operator.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        operator.send_signal(signal.SIGTERM)
        oout, _ = operator.communicate(timeout=10)
    if robot.returncode != 0 or not summary_file.exists():
        print(rout, file=sys.stderr)
        print(oout, file=sys.stderr)
        return 1
    summary = json.loads(summary_file.read_text())
    summary["operator"] = _last_json(oout)
    summary["rrd"] = str(out)
    print(
        "hitl demo: base drove {base_travel_m:.2f} m, EE tracking RMS {e:.1f} mm (max {m:.1f} mm), "
        "loop {loop_rate_hz:.0f} Hz, {messages_accepted} commands accepted, {rej} rejected, "
        "final K diag {final_k_rendered_diag}; wrote {rrd}".format(
            e=summary["tracking_error_rms_m"] * 1e3,
            m=summary["tracking_error_max_m"] * 1e3,
            rej=sum(summary["messages_rejected"].values()),
            **summary,
        )
    )
    if args.json:
        print(json.dumps(summary, indent=2))
    return 0


def _last_json(text: str) -> Any:
    for line in reversed(text.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except ValueError:
                continue
    return None


# --------------------------------------------------------------------- probe
def cmd_probe_stiffness(args: argparse.Namespace) -> int:
    from robot_side.probe import parse_k, probe_stiffness

    try:
        k = parse_k(args.k)
        r = probe_stiffness(k)
    except ValueError as exc:
        print(f"hitl probe stiffness: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(
            json.dumps(
                {
                    "commanded": r.commanded.tolist(),
                    "measured": r.measured.tolist(),
                    "relative_error": r.relative_error,
                }
            )
        )
    else:
        np.set_printoptions(precision=1, suppress=True)
        print("commanded K (N/m):\n", r.commanded)
        print("measured K (N/m):\n", r.measured)
        print(f"relative error ‖Km − Kc‖_F/‖Kc‖_F = {100 * r.relative_error:.2f} %")
    return 0


# ---------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hitl", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("robot", help="run MOCA in MuJoCo under whole-body impedance control")
    _common(r)
    r.add_argument("--scene", default="table")
    r.add_argument(
        "--base-start",
        type=float,
        nargs=3,
        default=[0.0, 0.0, 0.0],
        metavar=("X", "Y", "YAW"),
        help="initial base pose in the world (m, m, rad)",
    )
    r.add_argument(
        "--duration", type=float, default=None, help="s of robot time (default: forever)"
    )
    r.add_argument("--realtime-factor", type=float, default=1.0)
    r.add_argument("--lockstep", action="store_true", help="step on simulation time with acks")
    r.add_argument("--lockstep-sources", default="operator", help="comma-separated node ids")
    r.add_argument("--summary-json", default=None)
    r.set_defaults(func=cmd_robot)

    o = sub.add_parser("operator", help="publish commands from a device source")
    _common(o)
    o.add_argument("--device", default="scripted", choices=["scripted"])
    o.add_argument("--source", default="synthetic", choices=["live", "replay", "synthetic"])
    o.add_argument("--file", default=None)
    o.add_argument("--duration", type=float, default=None)
    o.add_argument("--rate", type=float, default=100.0)
    o.add_argument("--realtime-factor", type=float, default=1.0)
    o.add_argument("--lockstep", action="store_true")
    o.add_argument("--node", default="operator", help="node id (liveliness and source id)")
    o.add_argument("--wait-robot", type=float, default=10.0)
    o.set_defaults(func=cmd_operator)

    d = sub.add_parser("demo", help="robot + synthetic operator over Zenoh; writes demo.rrd")
    _common(d)
    d.add_argument("--out", default="demo.rrd")
    d.add_argument("--duration", type=float, default=20.0)
    d.add_argument("--realtime-factor", type=float, default=1.0)
    d.add_argument("--lockstep", action="store_true")
    d.add_argument("--timeout", type=float, default=300.0)
    d.add_argument("--json", action="store_true")
    d.set_defaults(func=cmd_demo)

    pr = sub.add_parser("probe", help="checks of the controller")
    psub = pr.add_subparsers(dest="probe", required=True)
    ps = psub.add_parser("stiffness", help="identify the rendered translational stiffness")
    ps.add_argument(
        "--k",
        type=float,
        nargs="+",
        default=[1000.0, 1000.0, 1000.0],
        help="3 diagonal or 9 row-major values (N/m)",
    )
    ps.add_argument("--json", action="store_true")
    ps.set_defaults(func=cmd_probe_stiffness)
    return p


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except FileNotFoundError as exc:
        print(f"hitl: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
