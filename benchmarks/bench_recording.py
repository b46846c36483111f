"""Recording and replay benchmarks (issue 5).

1. Recorder throughput: a publisher process sends JointState messages (~330 B) at a target
   rate for a few seconds to ``hitl record`` (its own process); the highest rate at which every
   message is on file (no drop, no sequence gap) and the recorder keeps pace (its receive span
   within 5 % + 50 ms of the publish span). CPU per 1 kHz stream: the recorder process' CPU
   time (user + system, from wait4) with one 1 kHz stream, minus an idle recorder's, per s.
2. Lockstep replay speed: a 60 s session (the scripted demo operator, 60 s, recorded in
   lockstep) replayed in lockstep without Rerun, as a multiple of real time; beside it the
   robot alone (RobotCore, no bus) and the robot in lockstep with a bare clock acker (no
   inputs), which splits the time per 10 ms period into physics + control, state publication +
   clock/ack round trip, and command intake.
3. Crash-safety cost (in process, no bus): the recorder's file writer keeps the file a complete,
   indexed MCAP after every chunk by rewriting its tail (summary + footer) with each chunk. An
   hour of chunks (7200 at 0.5 s, 20 channels each) is written with one message per channel
   per chunk; per write: time (ms) and tail size at the start and after the hour; and the
   writer's message rate (per wall and per CPU second) with JointState on 20 channels.
4. Replay timing at 1x: a real-time replay of the demo session (15 s) against a real-time
   robot, recorded by a separate ``hitl record``; p99 of |replayed - recorded| interval between
   consecutive inputs of one stream (receive times at the recorder vs the schedule).

    python benchmarks/bench_recording.py [--json] [--quick] [--parts throughput,cpu,writer,...]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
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
sys.path.insert(0, str(ROOT / "recordings"))

PY = [sys.executable, "-m"]


# ----------------------------------------------------------------- helpers
def _recorder(endpoint: str, out: Path) -> subprocess.Popen:
    p = subprocess.Popen(
        [*PY, "hitl.record.cli", "record", "--listen", endpoint, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )
    line = p.stdout.readline()  # type: ignore[union-attr]
    if not line.startswith("hitl record: recording"):
        raise RuntimeError(line + p.communicate()[0])
    return p


def _stop_recorder(p: subprocess.Popen) -> tuple[dict[str, Any], float]:
    """SIGTERM, the recorder's JSON stats, and its CPU time (s, user + system)."""
    p.send_signal(signal.SIGTERM)
    out = p.stdout.read()  # type: ignore[union-attr]
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    return json.loads(out.strip().splitlines()[-1]), ru.ru_utime + ru.ru_stime


def role_publisher(endpoint: str, rate: float, seconds: float, out: str) -> None:
    """Publish JointState at ``rate`` msg/s (in 1 ms batches) for ``seconds``, blocking."""
    import threading

    from hitl import messages as m
    from hitl.bus import Bus, BusConfig
    from hitl.clock import RateLoop, WallClock

    bus = Bus(BusConfig.client_default(endpoint), node="bench")
    pub = bus.publisher("state", "joints", block=True)
    matched = threading.Event()
    lst = pub._pub.declare_matching_listener(lambda s: matched.set() if s.matching else None)
    if not matched.wait(30):
        raise RuntimeError("no recorder")
    lst.undeclare()
    names = [f"joint_{i}" for i in range(10)]
    payloads = [
        m.encode(m.joint_state(k * 1e-3, names, q, q, q))
        for k, q in enumerate(np.linspace(0.0, 1.0, 500)[:, None] * np.ones(10))
    ]
    clock = WallClock()
    loop = RateLoop(1000.0, clock)
    n = 0
    t0 = None
    while True:
        t = loop.wait()
        t0 = t if t0 is None else t0
        if t - t0 >= seconds:
            break
        due = int(rate * (clock.now() - t0))  # by elapsed time: a late tick catches up
        while n < due:  # pre-encoded payloads: the publisher must not be the bottleneck
            pub.put_bytes(payloads[n % len(payloads)])
            n += 1
    span = clock.now() - t0
    bus.close()
    Path(out).write_text(json.dumps({"published": n, "span_s": span}))


def _publish(endpoint: str, rate: float, seconds: float, tmp: Path) -> dict[str, Any]:
    res = tmp / "pub.json"
    subprocess.run(
        [sys.executable, __file__, "--role", "publisher", "--endpoint", endpoint,
         "--rate", str(rate), "--seconds", str(seconds), "--out", str(res)],
        check=True, cwd=ROOT,
    )  # fmt: skip
    return json.loads(res.read_text())


# -------------------------------------------------------------- throughput
def throughput(rates: list[float], seconds: float) -> dict[str, Any]:
    from hitl.bus import free_endpoint

    rows = []
    best = 0.0
    for rate in rates:
        tmp = Path(tempfile.mkdtemp(prefix="hitl-bench-rec-"))
        ep = free_endpoint()
        rec = _recorder(ep, tmp / "t.mcap")
        pub = _publish(ep, rate, seconds, tmp)
        time.sleep(0.5)  # let the last samples arrive before the recorder is stopped
        stats, cpu = _stop_recorder(rec)
        got = stats["per_topic"].get("/hitl/moca/state/joints", 0)
        kept_pace = stats["duration_s"] <= pub["span_s"] * 1.05 + 0.05
        ok = got == pub["published"] and stats["sequence_gaps"] == 0 and stats["dropped"] == 0
        achieved = pub["published"] / pub["span_s"]
        sustained = ok and kept_pace and achieved >= 0.98 * rate
        rows.append(
            {
                "target_msg_s": rate,
                "published_msg_s": round(achieved),
                "recorded": got,
                "published": pub["published"],
                "receive_span_s": stats["duration_s"],
                "publish_span_s": round(pub["span_s"], 3),
                "recorder_cpu_s": round(cpu, 3),
                "sustained": sustained,
            }
        )
        if sustained:
            best = max(best, achieved)
        else:
            break
    return {"rows": rows, "max_sustained_msg_s": round(best)}


def cpu_per_stream(seconds: float) -> dict[str, Any]:
    from hitl.bus import free_endpoint

    tmp = Path(tempfile.mkdtemp(prefix="hitl-bench-cpu-"))
    ep = free_endpoint()
    rec = _recorder(ep, tmp / "idle.mcap")
    from hitl.bus import Bus, BusConfig

    # idle: the same wall time with no traffic (a session connected, nothing published)
    bus = Bus(BusConfig.client_default(ep), node="idle")
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds + 0.5:
        time.sleep(0.05)  # a benchmark's idle wait, not a test synchronisation
    bus.close()
    _, cpu_idle = _stop_recorder(rec)
    rec = _recorder(ep, tmp / "one.mcap")
    pub = _publish(ep, 1000.0, seconds, tmp)
    time.sleep(0.5)  # as long as the idle run's tail
    stats, cpu = _stop_recorder(rec)
    return {
        "seconds": seconds,
        "recorder_cpu_idle_s": round(cpu_idle, 3),
        "recorder_cpu_1khz_s": round(cpu, 3),
        "cpu_per_1khz_stream_percent": round(100 * (cpu - cpu_idle) / pub["span_s"], 2),
        "recorded": stats["messages"],
        "published": pub["published"],
    }


# ------------------------------------------------------------- writer cost
def writer_cost(chunks: int, channels: int = 20) -> dict[str, Any]:
    from hitl import messages as m
    from hitl.record.recorder import RecorderConfig, SessionWriter

    tmp = Path(tempfile.mkdtemp(prefix="hitl-bench-wr-"))
    names = [f"joint_{i}" for i in range(10)]
    q = np.linspace(0.0, 1.0, 10)
    payload = m.encode(m.joint_state(1.0, names, q, q, q))
    keys_ = ["hitl/moca/state/joints"] * channels  # a channel per (key, source)
    att = [m.encode_attachment(1, f"src{i}") for i in range(channels)]
    w = SessionWriter(tmp / "hour.mcap", {}, RecorderConfig(min_free_bytes=0))
    t_ns = 1_700_000_000 * 10**9
    flush_ms: list[float] = []
    for _ in range(chunks):
        for i in range(channels):
            w.write(keys_[i], payload, att[i], t_ns)
            t_ns += 1000
        t0 = time.perf_counter()
        w.flush_chunk()
        flush_ms.append((time.perf_counter() - t0) * 1e3)
        t_ns += 500_000_000
    tail_end = (tmp / "hour.mcap").stat().st_size - w._writer.data_end
    w.close()
    first = float(np.median(flush_ms[:100]))
    last = float(np.median(flush_ms[-100:]))
    # message rate of the writer (no bus): 1 s chunks of 20 channels at 1 kHz each
    w = SessionWriter(tmp / "rate.mcap", {}, RecorderConfig(min_free_bytes=0))
    n = 200_000
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(n):
        w.write(keys_[k % channels], payload, att[k % channels], t_ns + k * 50_000)
    w.close()
    rate = n / (time.perf_counter() - t0)
    cpu_rate = n / (time.process_time() - c0)  # per CPU second: robust on a busy machine
    return {
        "chunks": chunks,
        "channels": channels,
        "write_ms_first_100_median": round(first, 3),
        "write_ms_last_100_median": round(last, 3),
        "tail_bytes_at_end": tail_end,
        "tail_bytes_per_chunk": round(tail_end / chunks, 1),
        "writer_msg_per_s": round(rate),
        "writer_msg_per_cpu_s": round(cpu_rate),
    }


# ----------------------------------------------------------- lockstep speed
def _acker_speed(seconds: float) -> float:
    """Robot in lockstep against a bare clock acker (acks from the clock callback)."""
    from hitl import messages as m
    from hitl.bus import Bus, BusConfig, free_endpoint
    from hitl.record import schema as sc

    ep = free_endpoint()
    robot = subprocess.Popen(
        [*PY, "hitl.cli", "robot", "--listen", ep, "--lockstep", "--lockstep-sources", "replay",
         "--duration", str(seconds), "--headless", "--scene", "table"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
    )  # fmt: skip
    bus = Bus(BusConfig.client_default(ep), node="replay")
    ack = bus.publisher("cmd", "ack", block=True)
    tmpl = m.encode(m.clock_ack(0.0, "replay"))
    seen: list[tuple[float, int]] = []

    def on_clock(s: Any) -> None:
        t = sc.stamp_ns(s.payload.to_bytes(), "rosgraph_msgs/msg/Clock")
        if not seen or t > seen[-1][1]:
            seen.append((time.perf_counter(), t))
        ack.put_bytes(sc.with_stamp(tmpl, "hitl_msgs/msg/ClockAck", t))

    bus.subscribe_callback("hitl/moca/state/clock", on_clock)
    robot.communicate(timeout=3600)
    bus.close()
    (w0, t0), (w1, t1) = seen[0], seen[-1]
    return (t1 - t0) * 1e-9 / (w1 - w0)


def _robot_costs(seconds: float) -> dict[str, float]:
    """In the robot process' code path, no bus peers: ms per 10 ms period of 10 ticks, and of
    one state publication (snapshot + 11 CDR encodes + puts); the core's real-time factor."""
    from hitl.bus import Bus, BusConfig, free_endpoint
    from robot_side.core import RobotConfig, RobotCore
    from robot_side.node import NodeConfig, RobotNode

    bus = Bus(BusConfig.robot_default(free_endpoint()), node="robot")
    core = RobotCore(RobotConfig(scene="table", initial_base=(-1.0, 0.0, 0.0)))
    node = RobotNode(core, bus, NodeConfig(lockstep=True))
    core.run(0.5)
    t0 = time.perf_counter()
    core.run(seconds)
    rtf = seconds / (time.perf_counter() - t0)
    n = 300
    t0 = time.perf_counter()
    for _ in range(n):
        node.publish_state()
    pub_ms = (time.perf_counter() - t0) / n * 1e3
    bus.close()
    return {"core_speed_x": rtf, "ticks_ms": 10.0 / rtf, "publish_state_ms": pub_ms}


def lockstep_speed(session_s: float) -> dict[str, Any]:
    from make_sessions import record_session

    from devices.scripted import ScriptedOperator
    from hitl.record.cli import run_with_robot

    tmp = Path(tempfile.mkdtemp(prefix="hitl-bench-ls-"))
    path = tmp / "long.mcap"
    session = {"name": "bench", "scene": "table", "base_start": [-1.0, 0.0, 0.0]}
    t0 = time.perf_counter()
    made = record_session(
        path, [ScriptedOperator()], duration=session_s, session=session, operator_duration=None
    )
    record_wall = time.perf_counter() - t0
    res = run_with_robot(path, progress=False)
    if res["returncode"] != 0:
        raise RuntimeError(res["robot_output"])
    full = res["replay"]["lockstep_speed"]
    acker = _acker_speed(min(session_s, 20.0))
    costs = _robot_costs(min(session_s, 10.0))
    period_ms = 10.0
    per = {
        "total_ms": round(period_ms / full, 3),
        "physics_and_control_10_ticks_ms": round(costs["ticks_ms"], 3),
        "state_publication_ms": round(costs["publish_state_ms"], 3),
        "rest_clock_ack_round_trip_intake_scheduling_ms": round(
            period_ms / full - costs["ticks_ms"] - costs["publish_state_ms"], 3
        ),
    }
    return {
        "session_s": session_s,
        "session_inputs": sum(made["published"].values()),
        "recording_wall_s": round(record_wall, 2),
        "replay_lockstep_speed_x": full,
        "robot_with_bare_acker_speed_x": round(acker, 3),
        "robot_core_alone_speed_x": round(costs["core_speed_x"], 3),
        "per_10ms_period": per,
        "robot_accepted": res["robot"]["messages_accepted"],
        "robot_rejected": res["robot"]["messages_rejected"],
        "session_file_mb": round(path.stat().st_size / 2**20, 2),
    }


# ----------------------------------------------------------- timing at 1x
def timing_error(seconds: float) -> dict[str, Any]:
    from hitl.bus import Bus, BusConfig, free_endpoint
    from hitl.record import reader
    from hitl.record.replay import ReplayConfig, Replayer, schedule

    demo = ROOT / "recordings" / "demo" / "session.mcap"
    plan = schedule(reader.load(demo))
    tmp = Path(tempfile.mkdtemp(prefix="hitl-bench-rt-"))
    ep = free_endpoint()
    robot = subprocess.Popen(
        [*PY, "hitl.cli", "robot", "--listen", ep, "--duration", str(seconds + 60), "--headless",
         "--scene", "table", "--base-start", "-1", "0", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
    )  # fmt: skip
    rec = subprocess.Popen(
        [*PY, "hitl.record.cli", "record", "--connect", ep, "--out", str(tmp / "rt.mcap")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
    )  # fmt: skip
    assert rec.stdout.readline().startswith("hitl record")  # type: ignore[union-attr]
    bus = Bus(BusConfig.client_default(ep), node="replay")
    try:
        stats = Replayer(bus, plan, ReplayConfig(end_s=seconds, progress=False)).run()
    finally:
        bus.close()
        robot.send_signal(signal.SIGTERM)
        robot.communicate(timeout=120)
        _stop_recorder(rec)
    got = reader.load(tmp / "rt.mcap")
    out: dict[str, Any] = {"seconds": seconds}
    errs_all = []
    for stream in ("pose", "stiffness", "base_wrench"):
        due = np.array([i.t_ns for i in plan.inputs if i.stream == stream], dtype=np.int64)
        rows = [r for r in got.select("cmd", [stream]) if r.sequence <= len(due)]
        seq = np.array([r.sequence for r in rows], dtype=np.int64)  # k-th input of the stream
        recv = np.array([r.log_time for r in rows], dtype=np.int64)
        ok = np.diff(seq) == 1  # intervals between consecutive inputs that both arrived
        err = np.abs(np.diff(recv) - np.diff(due[seq - 1]))[ok] * 1e-6  # ms
        errs_all.append(err)
        out[stream] = {
            "n": int(len(rows)),
            "of": int(len(due)),
            "p50_ms": round(float(np.median(err)), 4),
            "p99_ms": round(float(np.percentile(err, 99)), 4),
            "max_ms": round(float(err.max()), 4),
        }
    allerr = np.concatenate(errs_all)
    out["all_p99_ms"] = round(float(np.percentile(allerr, 99)), 4)
    out["publish_lateness_p99_ms"] = stats.as_dict()["lateness_p99_ms"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--role", choices=["main", "publisher"], default="main")
    ap.add_argument("--endpoint")
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--out")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="shorter runs (20 s session)")
    ap.add_argument(
        "--parts",
        default="throughput,cpu,writer,lockstep,timing",
        help="comma-separated: throughput,cpu,writer,lockstep,timing",
    )
    a = ap.parse_args()
    if a.role == "publisher":
        role_publisher(a.endpoint, a.rate, a.seconds, a.out)
        return
    rates = [1000.0, 5000.0, 10000.0, 20000.0, 40000.0, 80000.0]
    parts = set(a.parts.split(","))
    runs = {
        "throughput": lambda: throughput(rates, 3.0 if a.quick else 5.0),
        "cpu": lambda: cpu_per_stream(5.0 if a.quick else 10.0),
        "writer": lambda: writer_cost(720 if a.quick else 7200),
        "lockstep": lambda: lockstep_speed(20.0 if a.quick else 60.0),
        "timing": lambda: timing_error(10.0 if a.quick else 15.0),
    }
    res = {name: run() for name, run in runs.items() if name in parts}
    if a.json:
        print(json.dumps(res, indent=2))
        return
    print("recording benchmark")
    if "throughput" in res:
        _print_throughput(res["throughput"])
    if "cpu" in res:
        print(f"  recorder CPU per 1 kHz stream: {res['cpu']['cpu_per_1khz_stream_percent']} %")
    if "writer" in res:
        wr = res["writer"]
        print(
            f"  crash-safe writer: {wr['chunks']} chunks x {wr['channels']} channels, write "
            f"{wr['write_ms_first_100_median']} ms at the start, "
            f"{wr['write_ms_last_100_median']} ms at the end, tail {wr['tail_bytes_at_end']} B "
            f"({wr['tail_bytes_per_chunk']} B/chunk); {wr['writer_msg_per_s']} msg/s in process "
            f"({wr['writer_msg_per_cpu_s']} per CPU second)"
        )
    if "lockstep" in res:
        _print_lockstep(res["lockstep"])
    if "timing" in res:
        _print_timing(res["timing"])


def _print_throughput(th: dict[str, Any]) -> None:
    for r in th["rows"]:
        print(
            f"  {r['target_msg_s']:>7.0f} msg/s: published {r['published_msg_s']}/s, recorded "
            f"{r['recorded']}/{r['published']}, receive span {r['receive_span_s']:.2f} s vs "
            f"{r['publish_span_s']:.2f} s -> {'ok' if r['sustained'] else 'NOT sustained'}"
        )
    print(f"  max sustained, no drops: {th['max_sustained_msg_s']} msg/s")


def _print_lockstep(ls: dict[str, Any]) -> None:
    print(
        f"  lockstep replay of a {ls['session_s']:.0f} s session: {ls['replay_lockstep_speed_x']}x "
        f"real time (target >= 20x); robot + bare acker {ls['robot_with_bare_acker_speed_x']}x; "
        f"robot core alone {ls['robot_core_alone_speed_x']}x"
    )
    print(f"  per 10 ms period: {ls['per_10ms_period']}")


def _print_timing(tm: dict[str, Any]) -> None:
    print(
        f"  replay timing at 1x: p99 |replayed - recorded interval| = {tm['all_p99_ms']} ms "
        f"(pose {tm['pose']['p99_ms']}, stiffness {tm['stiffness']['p99_ms']}, base_wrench "
        f"{tm['base_wrench']['p99_ms']}); publish lateness p99 {tm['publish_lateness_p99_ms']} ms"
    )


if __name__ == "__main__":
    main()
