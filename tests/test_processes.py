"""Robot and operator as separate OS processes over a real Zenoh session on loopback."""

from __future__ import annotations

import json
import queue
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import zenoh

from hitl import messages as m
from hitl.bus import Bus, BusConfig
from hitl.commands import StiffnessCommand
from hitl.validation import encode_command

ROOT = Path(__file__).resolve().parents[1]


def _decode(sample, msgtype):
    return m.decode(sample.payload.to_bytes(), msgtype)


def test_commands_reach_the_robot_state_reaches_the_operator_bad_input_is_rejected(spawn, endpoint):
    robot = spawn(
        "robot",
        "--listen",
        endpoint,
        "--lockstep",
        "--duration",
        "1.5",
        "--scene",
        "empty",
        "--headless",
    )
    bus = Bus(BusConfig.client_default(endpoint), node="operator")
    alive = threading.Event()
    bus.subscribe_liveliness(
        "robot", lambda s: alive.set() if s.kind == zenoh.SampleKind.PUT else None
    )
    clocks: queue.Queue = queue.Queue()
    bus.subscribe_callback("hitl/moca/state/clock", clocks.put)
    statuses: list = []
    bus.subscribe_callback(
        "hitl/moca/state/status", lambda s: statuses.append(_decode(s, "hitl_msgs/msg/RobotStatus"))
    )
    kcmds: list = []
    bus.subscribe_callback(
        "hitl/moca/state/stiffness_commanded",
        lambda s: kcmds.append(_decode(s, "hitl_msgs/msg/Stiffness")),
    )
    assert alive.wait(60), "robot never became alive"
    k_good = np.diag([1500.0, 200.0, 200.0, 20.0, 20.0, 20.0])
    k_bad = np.diag([300.0, -5.0, 300.0, 20.0, 20.0, 20.0])
    pub_k = bus.publisher("cmd", "stiffness")
    pub_pose = bus.publisher("cmd", "pose")
    pub_prio = bus.publisher("cmd", "priority", block=True)
    ack = bus.publisher("cmd", "ack", block=True)
    sent = set()
    last_t = -1.0
    times = []
    try:
        while last_t < 1.49:
            t = m.time_to_stamp(_decode(clocks.get(timeout=60), "rosgraph_msgs/msg/Clock").clock)
            if t > last_t:
                times.append(t)
                if t >= 0.1 and "good" not in sent:
                    pub_k.put(encode_command(StiffnessCommand(k_good, t))[1])
                    sent.add("good")
                if t >= 0.3 and "bad" not in sent:
                    pub_k.put(m.stiffness(t, "world", k_bad))
                    pub_pose.put(
                        m.pose_stamped(
                            t, "world", np.array([np.nan, 0.0, 0.5]), np.array([0.0, 0.0, 0.0, 1.0])
                        )
                    )
                    sent.add("bad")
                if t >= 0.2 and "priority" not in sent:  # an event: FIFO, none lost
                    pub_prio.put(m.priority(t, "pallet_jack", np.zeros(4)))
                    pub_prio.put(m.priority(t, "forklift", np.ones(4)))
                    sent.add("priority")
                if t >= 0.4 and "garbage" not in sent:  # the pose stream is latest-only:
                    pub_pose.put_bytes(b"\x00\x01\x00\x00not a pose")  # one per tick
                    sent.add("garbage")
                last_t = t
            ack.put(m.clock_ack(t, "operator"))
        rc, out = robot.wait(120)
    finally:
        bus.close()
    assert rc == 0, out
    # the robot kept stepping after the bad messages, one clock tick per 10 ms
    assert np.allclose(np.diff(times), 0.01)
    final = statuses[-1]
    rejected = dict(zip(final.reject_reasons, (int(c) for c in final.reject_counts), strict=True))
    assert rejected == {
        "not_positive_definite": 1,
        "non_finite": 1,
        "decode": 1,
        "unknown_preset": 1,
    }
    assert final.accepted == 2
    np.testing.assert_allclose(np.asarray(kcmds[-1].stiffness).reshape(6, 6), k_good)
    summary = json.loads(out[out.index("{") :])
    assert summary["messages_rejected"] == rejected
    # the priority event reached the controller, which moved to the pallet-jack weights
    assert summary["priority"]["preset"] == "pallet_jack"
    np.testing.assert_allclose(summary["priority"]["eta"], [1.0, 1.0, 20.0**0.5, 1.0], atol=1e-6)


def test_demo_two_processes_write_a_valid_rrd(tmp_path):
    out = tmp_path / "demo.rrd"
    p = subprocess.run(
        [sys.executable, "-m", "hitl.cli", "demo", "--lockstep", "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    summary = json.loads(p.stdout[p.stdout.index("{") :])
    assert summary["base_travel_m"] > 0.95  # the base drove (at least) 1 m
    # soft → stiff along x (the last state before the watchdog's hold, once the script ends)
    assert summary["active_k_rendered_diag"][0] == 2000.0
    assert summary["active_mode"] == "manipulation"
    assert summary["messages_rejected"] == {}
    assert summary["operator"]["published"]["pose"] > 1000
    assert all(v == 0 for v in summary["mujoco_warnings"].values())
    rerun = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    v = subprocess.run(
        [rerun, "rrd", "verify", str(out)], capture_output=True, text=True, timeout=120
    )
    assert v.returncode == 0, v.stdout + v.stderr
