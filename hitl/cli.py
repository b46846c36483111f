"""``hitl``: the command line, and the composition root (the only module that wires
devices, the robot side, the simulator and the bus together).

Commands: ``robot``, ``operator``, ``demo``, ``probe stiffness``.
Every command takes the Zenoh flags ``--mode/--connect/--listen/--config`` and the Rerun flags
``--save/--spawn/--rerun-url/--headless``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

# single-threaded BLAS (robot_side/SAFETY.md §5): OpenBLAS reads this when NumPy loads, so it is
# set before anything imports NumPy (``hitl``'s console script and ``python -m hitl.cli``)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from hitl import bus as busmod  # noqa: E402
from hitl import feedback as fb  # noqa: E402


def _common(p: argparse.ArgumentParser) -> None:
    busmod.add_cli_flags(p)
    fb.add_cli_flags(p)
    p.add_argument("--robot", default="moca", help="robot id in the keys (default: moca)")


# --------------------------------------------------------------------- robot
def cmd_robot(args: argparse.Namespace) -> int:
    from hitl.bus import Bus
    from robot_side.controllers.whole_body_impedance import ImpedanceConfig
    from robot_side.core import RobotConfig, RobotCore
    from robot_side.node import NodeConfig, RobotNode
    from robot_side.viz import RobotViz

    cfg = RobotConfig(scene=args.scene, initial_base=tuple(args.base_start))
    if args.k_null is not None:
        cfg.impedance = ImpedanceConfig(k_null=args.k_null)
    core = RobotCore(cfg)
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
            rt_priority=args.rt_priority,
            spin=args.spin,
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
        self.last_active = None

    def add(self, s: Any) -> None:
        if self.first is None:
            self.first = s
        self.last = s
        if s.mode.value != "hold":
            self.last_active = s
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
            "base_displacement_m": (
                [round(float(x), 5) for x in self.last.base_pose - self.first.base_pose]
                if self.first is not None
                else [0.0, 0.0, 0.0]
            ),
            "modes": [[round(t, 3), mode.value, reason] for t, mode, reason in core.mode_events],
            "final_mode": core.mode.value,
            "final_k_rendered_diag": [
                round(float(x), 1) for x in np.diag(core.ctrl.stiffness.current)
            ],
            # the rendered stiffness in the last state before any safe hold (the operator's
            # last word; after it stops, the watchdog holds the robot compliantly)
            "active_k_rendered_diag": (
                [round(float(x), 1) for x in np.diag(self.last_active.k_rendered)]
                if self.last_active is not None
                else None
            ),
            "active_mode": self.last_active.mode.value if self.last_active is not None else None,
            "stiffness_clipped": core.ctrl.clipped_count,
            "priority": {
                "preset": core.ctrl.priority,
                "eta": [round(float(x), 6) for x in core.ctrl.eta],
            },
            "rt_priority_error": node.rt_priority_error,
            "grasps": [[round(t, 3), body] for t, body in core.grasp_events],
            **(
                {"door_angle_deg": round(math.degrees(core.world.door_angle()), 2)}
                if core.cfg.scene == "door"
                else {}
            ),
            "mujoco_warnings": core.world.warnings(),
        }


# ------------------------------------------------------------------ operator
def _mocap_device(source: str, file: str | None, fmt: str | None, args: argparse.Namespace) -> Any:
    from devices.mocap.devices import MocapLive, MocapReplay, MocapSynthetic

    if source == "replay":
        if not file:
            raise SystemExit("hitl operator: --source replay needs --file (C3D, TRC, BVH or MVNX)")
        if not Path(file).is_file():
            raise FileNotFoundError(f"mocap file not found: {file}")
        return MocapReplay(file, fmt, speed=args.speed, markers=args.markers)  # type: ignore[arg-type]
    if source == "synthetic":
        return MocapSynthetic(args.script or "lean", seed=args.seed)
    return MocapLive(args.port, host=args.host)


def _emg_device(source: str, file: str | None, args: argparse.Namespace) -> Any:
    from devices.emg.calibration import EmgCalibration
    from devices.emg.device import EmgLiveMyo, EmgReplay, EmgSynthetic

    cal = EmgCalibration.load(args.calibration) if args.calibration else None
    if source == "replay":
        if not file:
            raise SystemExit("hitl operator: EMG replay needs a file (--file or --emg-file)")
        if not Path(file).is_file():
            raise FileNotFoundError(f"EMG file not found: {file}")
        return EmgReplay(file, tuple(args.channels.split(",")), calibration=cal)
    if source == "synthetic":
        return EmgSynthetic()
    if cal is None:
        raise SystemExit("hitl operator: live EMG needs --calibration (run `hitl calibrate emg`)")
    if not args.myo_address:
        raise SystemExit("hitl operator: live EMG needs --myo-address (the armband's BLE address)")
    import time

    return EmgLiveMyo(args.myo_address, cal, clock=time.monotonic)


def make_devices(args: argparse.Namespace) -> list[Any]:
    """The operator's devices from the CLI flags."""
    if args.source is None:  # a file given without --source is a replay of it
        args.source = "replay" if args.file else "synthetic"
    if args.device == "scripted":
        from devices.scripted import ScriptedOperator

        return [ScriptedOperator()]
    if args.device == "mocap":
        return [_mocap_device(args.source, args.file, args.format, args)]
    if args.device == "emg":
        return [_emg_device(args.source, args.file, args)]
    if args.device == "teleop":
        from devices.teleop import TeleopOperator

        mocap = _mocap_device(args.source, args.file, args.format, args)
        emg = _emg_device(args.emg_source, args.emg_file, args) if args.emg_source else None
        return [TeleopOperator(mocap, emg)]
    raise SystemExit(f"hitl operator: unknown device {args.device!r}")


def operator_views(sink: fb.RerunSink, devices: list[Any]) -> list[Any]:
    """Rerun views of the operator's devices (mocap: CoP and support polygon; EMG: envelopes,
    a_cc and the human stiffness ellipsoid)."""
    from devices.emg.device import EmgDevice
    from devices.emg.viz import EmgViz
    from devices.mocap.devices import _MocapDevice
    from devices.mocap.viz import MocapViz
    from devices.teleop import TeleopOperator

    views: list[Any] = []
    for d in devices:
        parts = [d.mocap, d.emg] if isinstance(d, TeleopOperator) else [d]
        hand = d.mocap if isinstance(d, TeleopOperator) else None
        for p in parts:
            if isinstance(p, _MocapDevice):
                views.append(MocapViz(sink, p))
            elif isinstance(p, EmgDevice):
                views.append(EmgViz(sink, p, hand=hand))
    return views


def cmd_operator(args: argparse.Namespace) -> int:
    from hitl.bus import Bus
    from hitl.operator import OperatorConfig, OperatorNode

    devices = make_devices(args)
    sink = fb.RerunSink(fb.options_from_args(args), app_id="hitl-operator")
    views = operator_views(sink, devices) if sink.enabled else []
    bus = Bus(busmod.config_from_args(args, role="operator"), robot=args.robot, node=args.node)
    node = OperatorNode(
        bus,
        devices,
        OperatorConfig(
            rate_hz=args.rate, lockstep=args.lockstep, realtime_factor=args.realtime_factor
        ),
        feedback=views,
    )

    def _sig(*_: Any) -> None:
        node.stop()

    signal.signal(signal.SIGTERM, _sig)
    signal.signal(signal.SIGINT, _sig)
    from hitl.record.cli import recorder_for
    from hitl.record.recorder import RecordingError

    try:
        meta = {
            "command": "operator",
            "device": args.device,
            "source": args.source,
            "file": args.file,
            "clock": "lockstep" if args.lockstep else "realtime",
        }
        meta.update(json.loads(args.record_meta) if args.record_meta else {})
        rec = recorder_for(args, bus, meta)
    except RecordingError as exc:
        print(f"hitl operator: {exc}", file=sys.stderr)
        bus.close()
        return 2
    if not node.robot_alive.wait(args.wait_robot):
        print(
            f"hitl operator: no robot alive on the bus after {args.wait_robot:g} s "
            "(is `hitl robot` running? check --connect)",
            file=sys.stderr,
            flush=True,
        )
        if rec is not None:
            rec.stop()
        bus.close()
        return 2
    for d in devices:
        d.connect()
    try:
        node.run(args.duration)
    finally:
        for d in devices:
            d.disconnect()
        if rec is not None:
            rec.stop()
        bus.close()
        sink.close()
    print(json.dumps({"published": node.published}), flush=True)
    return 0


# ---------------------------------------------------------------------- demo
def cmd_demo_replay(args: argparse.Namespace) -> int:
    """``hitl demo --replay SESSION.mcap``: the recorded operator against a fresh robot."""
    from hitl.record.cli import run_with_robot

    if not Path(args.replay).is_file():
        raise FileNotFoundError(f"session not found: {args.replay}")
    out = Path(args.save or args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    res = run_with_robot(
        args.replay,
        lockstep=args.lockstep,
        save=None if args.headless else str(out),
        record=args.record,
    )
    if res["returncode"] != 0 or res["robot"] is None:
        print(res.get("robot_output", ""), file=sys.stderr)
        return 1
    summary = res["robot"]
    print(
        f"hitl demo --replay: base drove {summary['base_travel_m']:.2f} m, EE tracking RMS "
        f"{summary['tracking_error_rms_m'] * 1e3:.1f} mm, {summary['messages_accepted']} commands "
        f"accepted, {sum(summary['messages_rejected'].values())} rejected; wrote {out}"
    )
    if args.json:
        print(json.dumps({**summary, "replay": res["replay"], "rrd": str(out)}, indent=2))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """Robot and operator as two OS processes over Zenoh on loopback; writes the .rrd."""
    if args.replay:
        return cmd_demo_replay(args)
    endpoint = busmod.free_endpoint()
    out = Path(args.save or args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    viewer = ["--spawn"] if args.spawn else []
    if args.rerun_url:
        viewer = ["--rerun-url", args.rerun_url]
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
            *(["--headless"] if args.headless else ["--save", str(out)] + viewer),
            "--duration",
            # lockstep: the robot's clock waits for the operator; real time: the robot runs
            # until the operator's script is over (it is stopped with SIGTERM then), so a slow
            # operator start-up does not cut the script short
            str(args.duration + 1.0 if args.lockstep else args.duration + 120.0),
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
            # the scripted device ends by itself after its 20 s script (counted from its first
            # feedback); in lockstep the duration also bounds it on the robot's clock
            *(["--duration", str(args.duration)] if args.lockstep else []),
            *timing,
            *(
                [
                    "--record",
                    args.record,
                    "--record-meta",
                    json.dumps({"scene": "table", "base_start": [-1.0, 0.0, 0.0], "demo": True}),
                ]
                if args.record
                else []
            ),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    if not args.lockstep:
        try:
            operator.wait(timeout=args.timeout)
        except subprocess.TimeoutExpired:
            operator.kill()
        robot.send_signal(signal.SIGTERM)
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
        "K diag at the end of the script {active_k_rendered_diag}; wrote {rrd}".format(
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

    sink = fb.RerunSink(fb.options_from_args(args), app_id="hitl-probe")
    try:
        k = parse_k(args.k)
        r = probe_stiffness(k, sink=sink)
    except ValueError as exc:
        print(f"hitl probe stiffness: {exc}", file=sys.stderr)
        return 2
    finally:
        sink.close()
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


# ------------------------------------------------------- offline analysis
def cmd_cop(args: argparse.Namespace) -> int:
    from devices.mocap.cop_cli import run_cop

    if not Path(args.file).is_file():
        raise FileNotFoundError(f"mocap file not found: {args.file}")
    result = run_cop(args.file, args.format, args.out, markers=args.markers)
    if args.json:
        print(json.dumps(result, default=lambda o: np.asarray(o).tolist()))
    return 0


def cmd_emg(args: argparse.Namespace) -> int:
    from devices.emg.emg_cli import run_emg

    if not Path(args.file).is_file():
        raise FileNotFoundError(f"EMG file not found: {args.file}")
    summary = run_emg(
        args.file,
        tuple(args.channels.split(",")),
        args.out,
        kinematics=args.kinematics,
        zero_phase=args.zero_phase,
        calibration=args.calibration,
    )
    print(json.dumps(summary, indent=2, default=str))
    return 0


def cmd_calibrate_emg(args: argparse.Namespace) -> int:
    from devices.emg.calibration import calibrate_emg
    from devices.emg.sources import C3dEmgSource, CsvEmgSource, SyntheticEmgSource

    src: SyntheticEmgSource | C3dEmgSource | CsvEmgSource
    if args.source == "synthetic":
        src = SyntheticEmgSource()
        rest = src.phase_windows("rest")[0]
        mvc = [src.phase_windows("mvc_biceps")[0], src.phase_windows("mvc_triceps")[0]]
    else:
        if not args.file or not Path(args.file).is_file():
            raise FileNotFoundError(f"EMG file not found: {args.file}")
        chans = tuple(args.channels.split(","))
        src = (
            C3dEmgSource(args.file, chans)
            if args.file.lower().endswith(".c3d")
            else CsvEmgSource(args.file, chans)
        )
        if not args.rest or len(args.mvc) != 2:
            raise SystemExit(
                "hitl calibrate emg: give --rest T0 T1 and two --mvc T0 T1 windows "
                "(biceps, then triceps), in s from the record's start"
            )
        rest, mvc = tuple(args.rest), [tuple(w) for w in args.mvc]
    cal = calibrate_emg(src, rest, mvc, out=args.out)
    print(
        json.dumps(
            {
                "out": args.out,
                "muscles": list(cal.muscles),
                "rest": list(cal.rest),
                "mvc": list(cal.mvc),
                "units": cal.units,
            }
        )
    )
    return 0


def cmd_calibrate_tele_impedance(args: argparse.Namespace) -> int:
    """Scale K_syn to measured endpoint stiffnesses: JSON list of {q (7, rad), a_cc, K (3x3)}."""
    from devices.emg.stiffness import FullStiffnessModel, calibrate_tele_impedance

    path = Path(args.measurements)
    if not path.is_file():
        raise FileNotFoundError(f"measurements file not found: {path}")
    rows = json.loads(path.read_text())
    model = FullStiffnessModel()
    try:
        c = calibrate_tele_impedance(
            model,
            [np.asarray(r["q"], float) for r in rows],
            [float(r["a_cc"]) for r in rows],
            [np.asarray(r["K"], float) for r in rows],
        )
    except (KeyError, ValueError) as exc:
        print(f"hitl calibrate tele-impedance: {exc}", file=sys.stderr)
        return 2
    out = {"k_syn_scale": c, "k_syn": np.asarray(model.k_syn).tolist(), "n_measurements": len(rows)}
    Path(args.out).write_text(json.dumps(out, indent=2))
    print(json.dumps({"k_syn_scale": c, "out": args.out}))
    return 0


def cmd_calibrate_myo(args: argparse.Namespace) -> int:
    """Train the Myo gesture classifier (devices/myo/offline.py); prints the CV score."""
    from devices.myo.offline import calibrate_myo

    out = calibrate_myo(args.files, args.out, args.labels, args.folds)
    print(json.dumps(out, indent=2))
    return 0


def cmd_myo(args: argparse.Namespace) -> int:
    """Classify raw Myo EMG into gesture events (devices/myo/offline.py)."""
    from devices.myo.offline import classify_myo

    out = classify_myo(args.file, args.model, args.out, args.labels, windows=args.windows)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        n = out.get("events", out.get("rows"))
        acc = f", window accuracy {out['accuracy']:.3f}" if "accuracy" in out else ""
        print(f"hitl myo: {out['windows']} windows, {n} rows -> {out['out']}{acc}")
    return 0


def cmd_ft_decode(args: argparse.Namespace) -> int:
    """Decode a CAN log of a force/torque sensor to wrench rows (hitl/ftcan/logs.py)."""
    from hitl.ftcan import Jr3Config
    from hitl.ftcan.logs import decode_log

    jr3 = Jr3Config(
        node=args.node,
        **(
            {}
            if args.full_scales is None
            else {"force_fs": tuple(args.full_scales[:3]), "moment_fs": tuple(args.full_scales[3:])}
        ),
    )
    out = decode_log(args.log, args.protocol, args.out, args.calibration, args.tare, jr3=jr3)
    print(json.dumps(out, indent=2))
    return 0


def cmd_scenario(args: argparse.Namespace) -> int:
    """The manipulation scenarios in MuJoCo (door opening, drilling, pallet jack), JSON."""
    from robot_side import scenarios

    args.save = args.save if not args.headless else None
    print(json.dumps(scenarios.run(args), indent=2))
    return 0


# ------------------------------------------------------------------------ ar
def cmd_ar(args: argparse.Namespace) -> int:
    """``hitl ar panel|run``: the AR device (devices/ar) on the bus; intents on cmd/intent."""
    from devices.ar.device import ARConfig, ARDevice
    from devices.ar.intake import IntakeConfig
    from hitl.bus import Bus
    from hitl.device import DeviceError
    from hitl.relay import DeviceRelay

    live = args.source == "live"
    cfg = ARConfig(
        source=args.source,
        host=args.host,
        udp_port=None if args.no_udp else args.udp_port,
        http_port=args.http_port if live and args.ar_command == "panel" else None,
        file=args.file,
        speed=args.speed,
        script=args.script,
        seed=args.seed,
        registration=args.registration,
        targets_file=args.targets,
        log=args.log,
        intake=IntakeConfig(allow_registration=args.allow_registration),
    )
    device = ARDevice(cfg)
    bus = Bus(busmod.config_from_args(args, role="operator"), robot=args.robot, node=args.node)
    relay = DeviceRelay(bus, device)
    signal.signal(signal.SIGTERM, lambda *_: relay.stop())
    signal.signal(signal.SIGINT, lambda *_: relay.stop())
    from hitl.record.cli import recorder_for
    from hitl.record.recorder import RecordingError

    try:
        rec = recorder_for(args, bus, {"command": f"ar {args.ar_command}", "source": args.source})
        device.connect()
    except (DeviceError, RecordingError) as exc:
        bus.close()
        print(f"hitl: {exc}", file=sys.stderr)
        return 2
    try:
        b = device.bridge
        where = [f"source {args.source}"]
        if b is not None and b.url:
            where.append(f"panel {b.url}")
        if b is not None and b.udp_address:
            where.append(f"headset UDP {b.udp_address[0]}:{b.udp_address[1]}")
        print(f"hitl ar: {', '.join(where)}; intents on hitl/{args.robot}/cmd/intent", flush=True)
        relay.run(args.duration)
    finally:
        device.disconnect()
        if rec is not None:
            rec.stop()
        bus.close()
    summary = {
        "published": relay.published,
        "accepted": device.intake.accepted,
        "rejected": device.rejected.counts,
    }
    print(json.dumps(summary), flush=True)
    return 0


def _ar_parser(sub: Any) -> None:
    from hitl.record.cli import add_record_flag

    ar = sub.add_parser("ar", help="AR intents and feedback: the headset bridge and its panel")
    asub = ar.add_subparsers(dest="ar_command", required=True)
    for name, text in (
        ("panel", "serve the browser panel (stands in for the headset) and the UDP bridge"),
        ("run", "the AR device from a live headset, a datagram log or a scripted user"),
    ):
        q = asub.add_parser(name, help=text)
        _common(q)
        q.add_argument("--source", choices=["live", "replay", "synthetic"], default="live")
        q.add_argument("--host", default="127.0.0.1", help="bind address (0.0.0.0 for WiFi)")
        q.add_argument("--udp-port", type=int, default=9871, help="headset UDP port")
        q.add_argument("--no-udp", action="store_true", help="WebSocket panel only")
        q.add_argument("--http-port", type=int, default=9872, help="panel HTTP/WebSocket port")
        q.add_argument("--file", default=None, help="replay: a datagram log (.arlog.jsonl)")
        q.add_argument("--speed", type=float, default=1.0)
        q.add_argument("--script", default="pouring", help="synthetic: script name or steps")
        q.add_argument("--seed", type=int, default=0)
        q.add_argument("--registration", default=None, help="JSON file: T_W_H (PROTOCOL.md)")
        q.add_argument("--allow-registration", action="store_true")
        q.add_argument("--targets", default=None, help="JSON file: named targets in the world")
        q.add_argument("--log", default=None, help="write a datagram log (live, synthetic)")
        q.add_argument("--duration", type=float, default=None, help="s (default: forever)")
        q.add_argument("--node", default="ar", help="node id (liveliness and source id)")
        add_record_flag(q)
        q.set_defaults(func=cmd_ar)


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
    r.add_argument(
        "--k-null",
        type=float,
        default=None,
        help="null-space posture stiffness, N m/rad per arm joint (default 10; the door needs"
        " 100, see sim/SCENARIOS.md)",
    )
    r.add_argument("--realtime-factor", type=float, default=1.0)
    r.add_argument(
        "--rt-priority",
        type=int,
        default=None,
        metavar="N",
        help="run the 1 kHz loop under SCHED_FIFO priority N (1..99; needs root or CAP_SYS_NICE)",
    )
    r.add_argument(
        "--spin",
        type=float,
        default=2e-4,
        metavar="S",
        help="s of each period the real-time loop busy-waits before its deadline (default 0.0002;"
        " 0.001 spins the whole period: fewest deadline misses, one core busy)",
    )
    r.add_argument("--lockstep", action="store_true", help="step on simulation time with acks")
    r.add_argument("--lockstep-sources", default="operator", help="comma-separated node ids")
    r.add_argument("--summary-json", default=None)
    r.set_defaults(func=cmd_robot)

    o = sub.add_parser("operator", help="publish commands from a device source")
    _common(o)
    o.add_argument(
        "--device",
        default="scripted",
        choices=["scripted", "mocap", "emg", "teleop"],
        help="scripted: the spine's demo operator; mocap: CoP locomotion + mode "
        "switch; emg: tele-impedance stiffness; teleop: mocap + EMG + motion planner",
    )
    o.add_argument(
        "--source",
        default=None,
        choices=["live", "replay", "synthetic"],
        help="default: replay with --file, else synthetic",
    )
    o.add_argument(
        "--file", default=None, help="replay file (mocap: C3D/TRC/BVH/MVNX; emg: C3D/CSV)"
    )
    o.add_argument("--format", default=None, choices=["c3d", "trc", "bvh", "mvnx"])
    o.add_argument(
        "--markers",
        default=None,
        metavar="MAP.toml",
        help="mocap C3D/TRC: marker labels of each landmark (default: detect Plug-in Gait, "
        "Helen Hayes or ISB names)",
    )
    o.add_argument("--speed", type=float, default=1.0, help="replay speed factor")
    o.add_argument("--script", default=None, help="synthetic mocap script: lean | arms")
    o.add_argument("--seed", type=int, default=0)
    o.add_argument("--port", type=int, default=9763, help="live mocap: Xsens MVN UDP port")
    o.add_argument("--host", default="127.0.0.1", help="live mocap: address to bind")
    o.add_argument(
        "--emg-source",
        default=None,
        choices=["live", "replay", "synthetic"],
        help="teleop: the EMG source (none: no tele-impedance)",
    )
    o.add_argument("--emg-file", default=None)
    o.add_argument("--channels", default="EMG4,EMG5", help="EMG channels: BICEPS,TRICEPS")
    o.add_argument("--calibration", default=None, help="EMG calibration JSON (hitl calibrate emg)")
    o.add_argument("--myo-address", default=None)
    from hitl.record.cli import add_record_flag, register

    add_record_flag(o)
    o.add_argument("--record-meta", default=None, help=argparse.SUPPRESS)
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
    d.add_argument(
        "--replay",
        metavar="SESSION.mcap",
        default=None,
        help="replay a recorded operator (e.g. recordings/demo/session.mcap)",
    )
    add_record_flag(d)
    d.set_defaults(func=cmd_demo)

    c = sub.add_parser("cop", help="CoP, CoM and virtual torques of a mocap file, per frame")
    c.add_argument("file")
    c.add_argument("--format", choices=["c3d", "trc", "bvh", "mvnx"], default=None)
    c.add_argument(
        "--markers",
        default=None,
        metavar="MAP.toml",
        help="C3D/TRC: marker labels of each landmark (default: detect Plug-in Gait, Helen "
        "Hayes or ISB names)",
    )
    c.add_argument("--out", default="cop.csv")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=cmd_cop)

    e = sub.add_parser("emg", help="envelopes, co-contraction and stiffness of an EMG file")
    e.add_argument("file")
    e.add_argument("--channels", default="EMG4,EMG5", help="BICEPS,TRICEPS channel names")
    e.add_argument("--out", default="stiffness.csv")
    e.add_argument("--kinematics", action="store_true", help="full Eq. 4.4 model from markers")
    e.add_argument("--zero-phase", action="store_true", help="offline zero-phase filtering")
    e.add_argument("--calibration", default=None)
    e.set_defaults(func=cmd_emg)

    cal = sub.add_parser("calibrate", help="per-user calibrations")
    csub = cal.add_subparsers(dest="what", required=True)
    ce = csub.add_parser("emg", help="rest and MVC per muscle -> calibration JSON")
    ce.add_argument("--source", choices=["replay", "synthetic"], default="replay")
    ce.add_argument("--file", default=None)
    ce.add_argument("--channels", default="EMG4,EMG5")
    ce.add_argument("--rest", type=float, nargs=2, metavar=("T0", "T1"))
    ce.add_argument(
        "--mvc",
        type=float,
        nargs=2,
        action="append",
        default=[],
        metavar=("T0", "T1"),
        help="one window per muscle (biceps, then triceps)",
    )
    ce.add_argument("--out", default="emg_calibration.json")
    ce.set_defaults(func=cmd_calibrate_emg)
    ct = csub.add_parser("tele-impedance", help="scale K_syn to measured endpoint stiffness")
    ct.add_argument("--measurements", required=True, help="JSON: [{q, a_cc, K}, ...]")
    ct.add_argument("--out", default="tele_impedance.json")
    ct.set_defaults(func=cmd_calibrate_tele_impedance)
    cm = csub.add_parser("myo", help="train the Myo gesture classifier on raw EMG CSVs")
    cm.add_argument("files", nargs="+", metavar="TRAIN.csv", help="e1,...,e8,label at 200 Hz")
    cm.add_argument("--out", required=True, metavar="MODEL", help="model file (.json or .npz)")
    cm.add_argument("--labels", default=None, help="numeric labels: 0=rest,1=wave_in,...")
    cm.add_argument("--folds", type=int, default=5, help="CV folds (0: no cross-validation)")
    cm.set_defaults(func=cmd_calibrate_myo)

    my = sub.add_parser("myo", help="classify raw Myo EMG into gesture events")
    my.add_argument("file", metavar="FILE.csv")
    my.add_argument("--model", required=True, help="model from `hitl calibrate myo`")
    my.add_argument("--out", default="poses.csv", help="CSV time,pose,confidence")
    my.add_argument("--labels", default=None, help="numeric labels: 0=rest,1=wave_in,...")
    my.add_argument("--windows", action="store_true", help="every window, not the events")
    my.add_argument("--json", action="store_true", help="summary (and scores) as JSON")
    my.set_defaults(func=cmd_myo)

    ft = sub.add_parser("ft", help="force/torque sensor tools (CAN)")
    fsub = ft.add_subparsers(dest="ft_command", required=True)
    fd = fsub.add_parser("decode", help="a CAN log (.log/.asc/.blf) -> time,fx,fy,fz,tx,ty,tz")
    fd.add_argument("log", metavar="LOG")
    fd.add_argument("--protocol", choices=["jr3", "ati"], required=True)
    fd.add_argument("--calibration", default=None, help="ATI calibration XML (ati)")
    fd.add_argument("--tare", action="store_true", help="subtract the first 0.1 s mean")
    fd.add_argument("--out", default="wrench.csv")
    fd.add_argument("--node", type=int, default=1, help="JR3 CAN node id (default 1)")
    fd.add_argument(
        "--full-scales",
        type=float,
        nargs=6,
        default=None,
        metavar=("FX", "FY", "FZ", "MX", "MY", "MZ"),
        help="JR3 full scales, N and N m (default 200 N, 20 N m)",
    )
    fd.set_defaults(func=cmd_ft_decode)

    sc = sub.add_parser("scenario", help="manipulation scenarios: door, drilling, pallet jack")
    ssub = sc.add_subparsers(dest="scenario", required=True)
    sd = ssub.add_parser("door", help="open a closet door (pull back as far as it follows)")
    sd.add_argument("--k", choices=["directional", "soft", "stiff"], default="directional")
    sd.add_argument("--arm-only", action="store_true", help="lock the base (arm-only control)")
    sr = ssub.add_parser("drill", help="reach a wall's pilot hole, push a 2 kg drill in 3 times")
    sr.add_argument("--k", choices=["soft", "stiff"], default="soft")
    sr.add_argument("--arm-only", action="store_true", help="lock the base (arm-only control)")
    sj = ssub.add_parser("cart", help="pull a pallet jack 3.2 m with a 90 deg turn")
    sj.add_argument("--priority", choices=["balanced", "pallet_jack"], default="pallet_jack")
    for q in (sd, sr, sj):
        fb.add_cli_flags(q)
        q.set_defaults(func=cmd_scenario)

    register(sub)  # record, replay (hitl.record)
    _ar_parser(sub)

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
    fb.add_cli_flags(ps)
    ps.set_defaults(func=cmd_probe_stiffness)
    return p


def dispatch(parser: argparse.ArgumentParser, argv: list[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen command; a missing file or an impossible setting is
    reported in one line (``hitl: <reason>``) with exit code 2."""
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (FileNotFoundError, ValueError) as exc:
        print(f"hitl: {exc}", file=sys.stderr)
        return 2


def main(argv: list[str] | None = None) -> int:
    return dispatch(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
