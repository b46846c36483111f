"""Replay: when inputs are due, lockstep replays are bit-identical, --loop passes are new
sources, --only filters, real-time replays stamp on the robot's clock, --save writes the
robot's response as .rrd."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from hitl import messages as m
from hitl.bus import Bus, BusConfig
from hitl.record import reader, schema
from hitl.record.cli import run_with_robot, start_recorder
from hitl.record.reader import Record, Session
from hitl.record.recorder import SessionWriter
from hitl.record.replay import ReplayConfig, Replayer, schedule

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "recordings" / "demo" / "session.mcap"
RERUN = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
NS = 1_000_000_000


def _rec(key: str, source: str, log: int, stamp: int, data: bytes = b"") -> Record:
    info = schema.key_info(key)
    return Record(key, info.kind, info.stream, source, info.msgtype, log, stamp, 0, data)


def test_a_lockstep_input_is_due_at_the_next_ack_of_its_source():
    # robot clock 0..0.03 s; the operator's pose for tick 0.01 carries a stamp of 0.0099999
    # (float drift in a device): it is due at 0.01, the tick whose ack followed it.
    recs = [
        _rec("hitl/moca/state/clock", "robot", 1, 0),
        _rec("hitl/moca/cmd/ack", "operator", 2, 0),
        _rec("hitl/moca/state/clock", "robot", 3, 10_000_000),
        _rec("hitl/moca/cmd/pose", "operator", 4, 9_999_900, b"p1"),
        _rec("hitl/moca/cmd/mode", "operator", 5, 0, b"m1"),
        _rec("hitl/moca/cmd/ack", "operator", 6, 10_000_000),
        _rec("hitl/moca/cmd/ack", "operator", 7, 10_000_000),  # a re-sent clock, re-acked
        _rec("hitl/moca/state/joints", "robot", 8, 20_000_000),
        _rec("hitl/moca/cmd/pose", "operator", 9, 20_000_000, b"p2"),
        _rec("hitl/moca/cmd/ack", "operator", 10, 20_000_000),
        _rec("hitl/moca/cmd/pose", "operator", 11, 30_000_000, b"p3"),  # after the last ack
    ]
    plan = schedule(Session(path=Path("x"), records=recs))
    assert [(i.t_ns, i.data) for i in plan.inputs] == [
        (10_000_000, b"p1"),
        (10_000_000, b"m1"),
        (20_000_000, b"p2"),
        (30_000_000, b"p3"),
    ]
    assert plan.timelines == {"operator": "ack"}
    assert plan.duration_ns == 30_000_000
    only = schedule(Session(path=Path("x"), records=recs), only=["mode"])
    assert [i.data for i in only.inputs] == [b"m1"]


def test_a_realtime_input_is_due_at_its_receive_time_on_the_robots_clock():
    # the robot ran at 2x real time from t=5 s: robot = 5 + 2 (log - 100 s); fit from state
    recs = []
    for k in range(50):
        log = 100 * NS + k * 10_000_000
        recs.append(_rec("hitl/moca/state/joints", "robot", log, 5 * NS + 2 * (log - 100 * NS)))
        if k % 5 == 2:
            recs.append(_rec("hitl/moca/cmd/stiffness", "emg", log + 1_000_000, 0, b"k"))
    plan = schedule(Session(path=Path("x"), records=recs))
    assert plan.timelines == {"emg": "receive"}
    assert plan.origin_ns == 5 * NS
    expected = [2 * ((k * 10 + 1) * 1_000_000) for k in range(50) if k % 5 == 2]
    np.testing.assert_allclose([i.t_ns for i in plan.inputs], expected, atol=2)


def _state_hashes(path: Path) -> dict[str, dict[int, str]]:
    """Per state stream: robot stamp (ns) -> sha256 of the payload with its stamp zeroed."""
    out: dict[str, dict[int, str]] = {}
    for r in reader.load(path).select("state"):
        if r.stream in ("clock", "status"):
            continue
        body = schema.with_stamp(r.data, r.msgtype, 0)
        out.setdefault(r.stream, {})[r.publish_time] = hashlib.sha256(body).hexdigest()
    return out


def test_two_lockstep_replays_of_a_session_give_bit_identical_robot_trajectories(tmp_path):
    """Also with and without the lookahead: inputs published 50 ms ahead of the robot's clock
    are applied at their stamps, exactly where inputs published at the clock are."""
    runs = []
    for k, ahead in enumerate((0.05, 0.05, 0.0)):
        res = run_with_robot(
            DEMO, duration=3.0, record=tmp_path / f"r{k}.mcap", progress=False, lookahead=ahead
        )
        assert res["returncode"] == 0, res["robot_output"]
        runs.append((res, _state_hashes(tmp_path / f"r{k}.mcap")))
    (a, ha), (b, hb), (c, hc) = runs
    assert hc == hb, "without the lookahead the trajectory differs"
    published = sum(a["replay"]["published"].values())
    assert published > 800  # pose, base_wrench, stiffness at 100 Hz + the mode event
    for res in (a, b):
        assert res["robot"]["messages_accepted"] == published
        assert res["robot"]["messages_rejected"] == {}
        assert res["robot"]["sim_time_s"] == 3.0
    # the robot's own per-tick figures (from every state, in the robot process): identical
    for key in ("tracking_error_rms_m", "tracking_error_max_m", "base_travel_m",
                "final_k_rendered_diag", "modes"):  # fmt: skip
        assert a["robot"][key] == b["robot"][key], key
    assert set(ha) >= {"joints", "base_pose", "ee_pose", "wrench", "stiffness_rendered"}
    assert ha.pop("mode") == hb.pop("mode")  # events: published blocking, none lost
    for stream in ha:
        # lockstep is lossless (blocking publishers): every state at 100 Hz for 3 s is in both
        assert set(ha[stream]) == set(hb[stream]), stream
        common = set(ha[stream])
        assert len(common) >= 300, (stream, len(common))
        diff = [t for t in common if ha[stream][t] != hb[stream][t]]
        assert not diff, f"{stream} differs at {sorted(diff)[:3]}"


def test_the_recorded_door_session_opens_the_door_on_a_fresh_robot():
    """recordings/door_opening: drive to the closet, reach, close the hand (the robot welds it to
    the handle, 5 cm radius), pull back as far as the door follows, open the hand, switch back.
    Replayed in lockstep against a robot rebuilt from the session's metadata (scene door, base
    1 m back, the controller's default k_null: no private constant), the door opens past 45°
    (the door scenario's whole-body figure is 46°, sim/SCENARIOS.md)."""
    door = ROOT / "recordings" / "door_opening" / "session.mcap"
    assert "k_null" not in reader.load(door).config
    res = run_with_robot(door, progress=False)
    assert res["returncode"] == 0, res["robot_output"]
    r = res["robot"]
    assert r["messages_rejected"] == {} and r["mujoco_warnings"] == dict.fromkeys(
        ("BADQPOS", "BADQVEL", "BADQACC", "BADCTRL"), 0
    )
    assert [mode for _, mode, _ in r["modes"]] == ["locomotion", "manipulation", "locomotion"]
    (t_grasp, body), (t_release, nothing) = r["grasps"]
    assert body == "door_handle" and nothing is None
    assert 8.9 <= t_grasp <= 9.1 and 16.4 <= t_release <= 16.6  # the script's 9.0 s and 16.5 s
    assert r["door_angle_deg"] >= 45.0


def _tiny_session(path: Path, period_s: float = 0.5) -> int:
    """A lockstep session of ``period_s``: manipulation, then a stiffness ramp at 100 Hz."""
    w = SessionWriter(path, {"scene": "empty", "clock": "lockstep"})
    att = m.encode_attachment
    log = 1
    n_ticks = int(round(period_s * 100))
    seq = 0
    for i in range(n_ticks + 1):
        t = i * 0.01
        w.write("hitl/moca/state/clock", m.encode(m.clock(t)), att(i + 1, "robot"), log)
        log += 1
        if 0 < i < n_ticks:
            if i == 1:
                mode = m.encode(m.mode(t, "manipulation", "tiny"))
                w.write("hitl/moca/cmd/mode", mode, att(1, "operator"), log)
                log += 1
            k = np.diag([300.0 + 10 * i, 500.0, 500.0, 20.0, 20.0, 20.0])
            seq += 1
            w.write("hitl/moca/cmd/stiffness", m.encode(m.stiffness(t, "world", k)),
                    att(seq, "operator"), log)  # fmt: skip
            log += 1
        w.write(
            "hitl/moca/cmd/ack", m.encode(m.clock_ack(t, "operator")), att(i + 1, "operator"), log
        )
        log += 1
    w.close()
    return seq


def _robot(endpoint: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "hitl.cli", "robot", "--listen", endpoint, "--headless",
         "--scene", "empty", *args],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
    )  # fmt: skip


def test_loop_passes_are_new_sources_the_robot_accepts_and_only_filters(endpoint, tmp_path):
    path = tmp_path / "tiny.mcap"
    n_stiff = _tiny_session(path)  # 49 stiffness inputs + 1 mode in 0.5 s
    summary = tmp_path / "robot.json"
    robot = _robot(endpoint, "--lockstep", "--lockstep-sources", "replay", "--duration", "1.6",
                   "--summary-json", str(summary))  # fmt: skip
    rec = start_recorder(BusConfig.client_default(endpoint), tmp_path / "replayed.mcap")
    bus = Bus(BusConfig.client_default(endpoint), node="replay")
    try:
        assert rec.wait_for_robot(60)
        plan = schedule(reader.load(path), only=["stiffness"])
        # lookahead 0: every input published is due by the robot's last clock (counted below)
        cfg = ReplayConfig(lockstep=True, loop=True, progress=False, lookahead=0.0)
        rp = Replayer(bus, plan, cfg)
        stats = rp.run()
        out, _ = robot.communicate(timeout=120)
    finally:
        bus.close()
        rec.stop()
        if robot.poll() is None:
            robot.kill()
    assert robot.returncode == 0, out
    # passes start at 0, 0.5, 1.0, 1.5 s; the robot's clock stops at 1.59 s
    assert stats.passes == 4 and len(set(stats.sources)) == 4
    assert stats.published == {"stiffness": 3 * n_stiff + 9}  # --only: no mode
    res = json.loads(summary.read_text())
    assert res["messages_rejected"] == {}  # each pass is a new source: the order check accepts
    assert res["messages_accepted"] == 3 * n_stiff + 9
    replayed = reader.load(tmp_path / "replayed.mcap")
    by_source: dict[str, list[int]] = {}
    for r in replayed.select("cmd", ["stiffness"]):
        by_source.setdefault(r.source, []).append(r.sequence)
        assert r.publish_time % 10_000_000 == 0  # fresh stamps: the robot's clock ticks
    assert sorted(by_source) == sorted(stats.sources)
    for seqs in by_source.values():  # each source numbers its own samples from 1
        assert seqs == list(range(1, len(seqs) + 1))


def test_a_realtime_replay_stamps_its_inputs_on_the_robots_clock(endpoint, tmp_path):
    path = tmp_path / "tiny.mcap"
    _tiny_session(path, period_s=1.0)
    robot = _robot(endpoint, "--duration", "2.5")
    got: list[float] = []  # replayed stamp - the robot's time when it arrived (s)
    last_state = [0, 0.0]  # the newest robot state: stamp (ns), perf_counter at arrival (s)
    lock = threading.Lock()
    bus = Bus(BusConfig.client_default(endpoint), node="replay")
    watch = Bus(BusConfig.client_default(endpoint), node="watch")

    def on_state(s: zenoh.Sample) -> None:
        t = schema.stamp_ns(s.payload.to_bytes(), "sensor_msgs/msg/JointState")
        with lock:
            last_state[:] = [t, time.perf_counter()]

    def on_cmd(s: zenoh.Sample) -> None:
        stamp = schema.stamp_ns(s.payload.to_bytes(), "hitl_msgs/msg/Stiffness")
        with lock:
            if last_state[0]:
                robot_now = last_state[0] * 1e-9 + time.perf_counter() - last_state[1]
                got.append(stamp * 1e-9 - robot_now)

    watch.subscribe_callback("hitl/moca/state/joints", on_state)
    watch.subscribe_callback("hitl/moca/cmd/stiffness", on_cmd)
    try:
        rp = Replayer(bus, schedule(reader.load(path)), ReplayConfig(progress=False))
        stats = rp.run()
        out, _ = robot.communicate(timeout=120)
    finally:
        bus.close()
        watch.close()
        if robot.poll() is None:
            robot.kill()
    assert robot.returncode == 0, out
    assert stats.published == {"mode": 1, "stiffness": 99}
    # setpoints go out best effort (as from a live operator): the watcher, which shares this
    # process with the replay, may miss some; every one it gets is checked
    assert len(got) >= 50
    # the stamp is the robot's time when the input left, within two state periods (20 ms):
    # far inside the robot's 100 ms staleness bound
    assert np.max(np.abs(got)) < 0.02, np.max(np.abs(got))
    res = json.loads(out[out.index("{") :])
    assert res["messages_rejected"] == {}  # fresh stamps and sequences: nothing stale or old
    assert res["modes"][0][1] == "manipulation"  # the mode event (FIFO intake) arrived
    assert res["messages_accepted"] <= 100  # setpoints are latest-only per 1 ms tick


def test_replay_save_writes_the_robots_response_as_rrd_with_the_live_blueprint(tmp_path):
    out = tmp_path / "walk.rrd"
    walk = ROOT / "recordings" / "walk_locomotion" / "session.mcap"
    p = subprocess.run(
        [sys.executable, "-m", "hitl.record.cli", "replay", str(walk), "--save", str(out),
         "--duration", "1.0", "--no-progress"],
        capture_output=True, text=True, timeout=300, cwd=ROOT,
    )  # fmt: skip
    assert p.returncode == 0, p.stdout + p.stderr
    res = json.loads(p.stdout.strip().splitlines()[-1])
    assert res["robot"]["sim_time_s"] == 1.0
    assert res["robot"]["modes"][0][1] == "locomotion"  # the recorded operator's first event
    assert res["replay"]["published"]["base_wrench"] > 90
    v = subprocess.run([RERUN, "rrd", "verify", str(out)], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout + v.stderr
    stats = subprocess.run([RERUN, "rrd", "stats", str(out)], capture_output=True, text=True)
    assert "/plots/force" in stats.stdout and "/world/bodies" in stats.stdout
