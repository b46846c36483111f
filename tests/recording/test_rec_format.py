"""The recording format: a byte copy of the bus in MCAP (ROS 2 profile), readable without hitl
and by Rerun; bad paths fail at start. (Crashes: test_rec_crash.py; bad input:
test_rec_robust.py; bad files: test_rec_badfiles.py.)"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import threading
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from hitl import messages as m
from hitl.bus import Bus, BusConfig
from hitl.record import reader, schema
from hitl.record.recorder import Recorder, RecorderConfig, RecordingError, SessionWriter

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "recordings" / "demo" / "session.mcap"
RERUN = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")


def _wait_matching(pub, timeout: float = 20.0) -> None:
    """Wait until a publisher's key has a subscriber (zenoh matching status)."""
    ev = threading.Event()
    listener = pub._pub.declare_matching_listener(lambda s: ev.set() if s.matching else None)
    try:
        assert ev.wait(timeout), "the recorder's subscriber never matched"
    finally:
        listener.undeclare()


def test_a_recording_is_the_bus_bytes_with_stamps_sequences_schemas_and_metadata(
    endpoint, tmp_path
):
    path = tmp_path / "s.mcap"
    src = Bus(BusConfig.robot_default(endpoint), node="operator")
    rec_bus = Bus(BusConfig.client_default(endpoint), node="recorder")
    sent: dict[str, list[bytes]] = {"pose": [], "stiffness": [], "clock": []}
    try:
        rec = Recorder(rec_bus, path, session={"scene": "table", "clock": "lockstep"}).start()
        # blocking senders: this checks the recorder copies every sample, so the sender must
        # not drop any under load (the bus's default for setpoints is drop-if-congested)
        pose = src.publisher("cmd", "pose", block=True)
        stiff = src.publisher("cmd", "stiffness", block=True)
        clock = src.publisher("state", "clock", block=True)
        raw = src.session.declare_publisher("hitl/moca/feedback/unknown_stream")
        _wait_matching(pose)
        _wait_matching(clock)
        for i in range(40):
            t = 0.25 + 0.01 * i
            b = m.encode(m.pose_stamped(t, "world", np.array([0.5, 0.0, 0.8]), np.eye(4)[3]))
            pose.put_bytes(b)
            sent["pose"].append(b)
            k = np.diag([100.0 + i, 200.0, 300.0, 10.0, 10.0, 10.0])
            b = m.encode(m.stiffness(t, "world", k))
            stiff.put_bytes(b)
            sent["stiffness"].append(b)
            b = m.encode(m.clock(t))
            clock.put_bytes(b)
            sent["clock"].append(b)
        raw.put(b"\x01\x02not-a-hitl-type")
        assert rec.wait_for(121, 20.0)
        stats = rec.stop()
    finally:
        src.close()
        rec_bus.close()
    assert stats.messages == 121 and stats.dropped == 0 and stats.sequence_gaps == 0
    assert stats.unknown_keys == 1

    with open(path, "rb") as f:
        r = make_reader(f)
        assert r.get_header().profile == "ros2"
        summary = r.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        for name in ("geometry_msgs/msg/PoseStamped", "hitl_msgs/msg/Stiffness"):
            assert schemas[name].encoding == "ros2msg"
            assert schemas[name].data.decode() == m.msg_definition(name)
        by_topic: dict[str, list] = {}
        for sch, ch, msg in r.iter_messages(log_time_order=False):
            by_topic.setdefault(ch.topic, []).append((sch, ch, msg))
        meta = {md.name: md.metadata for md in r.iter_metadata()}

    for stream, kind in (("pose", "cmd"), ("stiffness", "cmd"), ("clock", "state")):
        rows = by_topic[f"/hitl/moca/{kind}/{stream}"]
        assert [msg.data for _, _, msg in rows] == sent[stream]  # a copy of the bytes
        assert [msg.sequence for _, _, msg in rows] == list(range(1, 41))  # attachment seq
        # publish_time = the message's own stamp (ns)
        stamps = [m.stamp_to_time(0.25 + 0.01 * i) for i in range(40)]
        assert [msg.publish_time for _, _, msg in rows] == [
            st.sec * 1_000_000_000 + st.nanosec for st in stamps
        ]
        ch = rows[0][1]
        assert ch.message_encoding == "cdr"
        assert ch.metadata["source"] == "operator" and ch.metadata["stream"] == stream
    log_times = [msg.log_time for rows in by_topic.values() for _, _, msg in rows]
    assert len(set(log_times)) == len(log_times)  # receive times, strictly increasing in file
    (unknown,) = by_topic["/hitl/moca/feedback/unknown_stream"]
    assert unknown[0] is None and unknown[1].message_encoding == "application/octet-stream"
    assert unknown[2].data == b"\x01\x02not-a-hitl-type"

    session = json.loads(meta["hitl.session"]["config"])
    assert session == {"robot": "moca", "scene": "table", "clock": "lockstep"}
    model_hash = hashlib.sha256((ROOT / "sim" / "models" / "moca.xml").read_bytes()).hexdigest()
    assert meta["hitl.model"]["sha256"] == model_hash
    assert meta["hitl.software"]["hitl"] == version("hitl")
    assert json.loads(meta["hitl.stats"]["messages"]) == 121


_STANDALONE = r"""
import sys
for name in ("hitl", "robot_side", "devices", "sim", "rosbags"):
    sys.modules[name] = None  # any import of them raises ImportError
try:
    import hitl  # noqa: F401
except ImportError:
    pass
else:
    raise SystemExit("hitl is importable")
import json
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

counts, first = {}, {}
with open(sys.argv[1], "rb") as f:
    r = make_reader(f, decoder_factories=[DecoderFactory()])
    total = r.get_summary().statistics.message_count
    for schema, channel, message, ros in r.iter_decoded_messages():
        counts[schema.name] = counts.get(schema.name, 0) + 1
        if channel.topic.endswith("/cmd/stiffness") and "k" not in first:
            first["k"] = list(ros.stiffness)
            first["k_stamp"] = [ros.header.stamp.sec, ros.header.stamp.nanosec]
        if channel.topic.endswith("/state/mode"):
            first.setdefault("modes", []).append([ros.mode, ros.reason])
        if channel.topic.endswith("/state/joints") and "q" not in first:
            first["q"] = list(ros.position)
            first["names"] = list(ros.name)
print(json.dumps({"total": total, "counts": counts, "first": first}))
"""


def test_recordings_decode_with_mcap_and_mcap_ros2_alone_without_hitl(tmp_path):
    script = tmp_path / "standalone.py"
    script.write_text(_STANDALONE)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    p = subprocess.run(
        [sys.executable, str(script), str(DEMO)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=120,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    out = json.loads(p.stdout)
    assert sum(out["counts"].values()) == out["total"]  # every message decoded
    assert {"hitl_msgs/msg/Stiffness", "hitl_msgs/msg/Mode", "hitl_msgs/msg/ClockAck"} <= set(
        out["counts"]
    )
    # the same values as hitl's own decoder gives
    s = reader.load(DEMO)
    k0 = next(s.select("cmd", ["stiffness"])).decode()
    assert out["first"]["k"] == list(k0.stiffness)
    assert out["first"]["k_stamp"] == [k0.header.stamp.sec, k0.header.stamp.nanosec]
    modes = [[r.decode().mode, r.decode().reason] for r in s.select("state", ["mode"])]
    assert out["first"]["modes"] == modes
    js = next(s.select("state", ["joints"])).decode()
    assert out["first"]["q"] == list(js.position) and out["first"]["names"] == list(js.name)


def test_rerun_converts_a_recording_with_the_fields_decoded(tmp_path):
    path = tmp_path / "small.mcap"
    w = SessionWriter(path, {"scene": "empty"})
    k = np.diag([1234.5, 200.0, 300.0, 10.0, 20.0, 30.25])
    att = m.encode_attachment
    w.write("hitl/moca/cmd/stiffness", m.encode(m.stiffness(1.5, "world", k)), att(7, "op"), 1)
    w.write("hitl/moca/cmd/mode", m.encode(m.mode(1.5, "manipulation", "gesture")), att(1, "op"), 2)
    q = np.linspace(-0.5, 0.4, 10)
    js = m.joint_state(1.5, [f"j{i}" for i in range(10)], q, np.zeros(10), np.zeros(10))
    w.write("hitl/moca/state/joints", m.encode(js), att(3, "robot"), 3)
    w.close()
    rrd = tmp_path / "small.rrd"
    conv = subprocess.run(
        [RERUN, "mcap", "convert", str(path), "-o", str(rrd)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert conv.returncode == 0, conv.stderr
    shown = subprocess.run(
        [RERUN, "rrd", "print", "-vvv", str(rrd)], capture_output=True, text=True, timeout=120
    )
    assert shown.returncode == 0, shown.stderr
    text = shown.stdout
    assert "mode: manipulation, reason: gesture" in text  # a hitl_msgs type, field by field
    assert "stiffness: [1234.5, 0.0, 0.0" in text
    assert "/hitl/moca/state/joints/position" in text  # sensor_msgs/JointState as scalars


def test_an_unwritable_path_or_a_full_disk_fails_at_start(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    p = subprocess.run(
        [sys.executable, "-m", "hitl.record.cli", "record", "--out", str(blocker / "s.mcap")],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert p.returncode == 2
    assert "cannot record to" in p.stderr and str(blocker) in p.stderr
    with pytest.raises(RecordingError, match="cannot record to /proc/hitl-test.mcap"):
        SessionWriter("/proc/hitl-test.mcap")  # procfs refuses new files, even to root
    with pytest.raises(RecordingError, match="the disk is full"):
        SessionWriter(tmp_path / "s.mcap", config=RecorderConfig(min_free_bytes=2**62))
    assert not (tmp_path / "s.mcap").exists()
    # a device that is full (every write: ENOSPC) fails when the header and metadata are written
    with pytest.raises(RecordingError, match="cannot write /dev/full: No space left on device"):
        SessionWriter("/dev/full", config=RecorderConfig(min_free_bytes=0))


def test_schema_stamp_helpers_read_and_rewrite_the_leading_stamp():
    data = m.encode(m.mode(12.345678912, "idle", "x"))
    assert schema.stamp_ns(data, "hitl_msgs/msg/Mode") == 12_345_678_912
    new = schema.with_stamp(data, "hitl_msgs/msg/Mode", 3_000_000_007)
    msg = m.decode(new, "hitl_msgs/msg/Mode")
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 7)
    assert msg.mode == "idle" and msg.reason == "x" and len(new) == len(data)
    clk = m.encode(m.clock(4.5))
    assert schema.stamp_ns(clk, "rosgraph_msgs/msg/Clock") == 4_500_000_000


def test_a_replay_warns_when_the_recording_used_another_robot_model(tmp_path):
    from mcap.writer import Writer

    same = tmp_path / "same.mcap"
    SessionWriter(same).close()
    assert reader.load(same).model_mismatch() == ""
    other = tmp_path / "other.mcap"
    with open(other, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2")
        w.add_metadata("hitl.model", {"file": "sim/models/moca.xml", "sha256": "0" * 64})
        w.finish()
    assert "another robot model" in reader.load(other).model_mismatch()
