"""Nothing a peer sends stops the recorder: the issue's poison message (a ``cmd/pose`` stamped
with a negative ``sec``) and malformed samples through a real Zenoh session, a hypothesis fuzz
of random keys, attachments, payloads and receive times (0 crashes, every accepted message on
file, every other one counted with its reason), a full queue counted, a writer thread that
dies ending the process with one line, and a file-size limit hit mid-run leaving a valid file
and an exact count of what was not written."""

from __future__ import annotations

import itertools
import json
import resource
import sys
import textwrap
from pathlib import Path

import numpy as np
import zenoh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rec_helpers import RecorderProc, wait_matching, wait_until

from hitl import messages as m
from hitl.bus import Bus, BusConfig
from hitl.record import reader
from hitl.record import schema as sc
from hitl.record.recorder import (
    EXIT_WRITER_DIED,
    MAX_KEY_BYTES,
    MAX_SOURCE_BYTES,
    Recorder,
    RecorderConfig,
    SessionWriter,
)

POSE_T = "geometry_msgs/msg/PoseStamped"
U64 = 2**64 - 1


def _pose(t: float) -> bytes:
    return m.encode(m.pose_stamped(t, "world", np.array([0.5, 0.0, 0.8]), np.eye(4)[3]))


def test_a_pose_stamped_before_1970_and_malformed_samples_do_not_stop_the_recorder(
    endpoint, tmp_path
):
    path = tmp_path / "poison.mcap"
    src = Bus(BusConfig.robot_default(endpoint), node="rogue")
    rec_bus = Bus(BusConfig.client_default(endpoint), node="recorder")
    fatal: list[BaseException] = []
    poison = sc.with_stamp(_pose(1.5), POSE_T, -3 * 1_000_000_000 + 250)  # sec -3
    assert m.decode(poison, POSE_T).header.stamp.sec == -3
    try:
        rec = Recorder(rec_bus, path, on_fatal=fatal.append).start()
        pose = src.publisher("cmd", "pose", block=True)
        raw = src.session.declare_publisher(
            "hitl/moca/cmd/pose", congestion_control=zenoh.CongestionControl.BLOCK
        )
        wait_matching(pose)
        for i in range(50):
            pose.put_bytes(_pose(1.0 + 0.01 * i))
        pose.put_bytes(poison)  # the message that killed the writer thread
        raw.put(b"\x00\x01")  # too short for a stamp, no attachment
        raw.put(_pose(2.0), attachment=b"\xff")  # a malformed attachment
        raw.put(b"", attachment=m.encode_attachment(U64, "rogue2"))  # empty, a 64-bit sequence
        for i in range(50):
            pose.put_bytes(_pose(2.0 + 0.01 * i))
        assert rec.wait_for(104, 60.0), rec.received
        stats = rec.stop()
    finally:
        src.close()
        rec_bus.close()
    assert fatal == []
    assert stats.messages == 104 and stats.dropped == 0 and stats.not_written == {}
    assert stats.adjusted == {"stamp_negative": 1, "attachment_invalid": 2}
    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        assert r.get_summary().statistics.message_count == 104
        rows = [(ch, msg) for _, ch, msg in r.iter_messages(log_time_order=False)]
    rogue = [msg for ch, msg in rows if ch.metadata["source"] == "rogue"]
    assert [msg.sequence for msg in rogue] == list(range(1, 102))  # nothing after it is lost
    bad = rogue[50]
    assert bad.data == poison and bad.publish_time == 0  # bytes as sent, stamp clamped
    assert rogue[51].publish_time == 2 * 1_000_000_000  # the recording went on
    odd = [msg for ch, msg in rows if ch.metadata["source"] != "rogue"]
    assert [msg.data for msg in odd] == [b"\x00\x01", _pose(2.0), b""]
    assert odd[2].sequence == 0xFFFFFFFF  # the low 32 bits of 2**64 - 1
    s = reader.load(path)
    assert s.finished and s.complete


# ---------------------------------------------------------------- fuzz
VALID_KEYS = [
    "hitl/moca/cmd/pose",
    "hitl/moca/cmd/stiffness",
    "hitl/moca/state/joints",
    "hitl/moca/state/clock",
    "hitl/moca/feedback/whatever",
]
keys_st = st.one_of(
    st.sampled_from(VALID_KEYS),
    st.text(max_size=30),
    st.text(min_size=MAX_KEY_BYTES - 2, max_size=MAX_KEY_BYTES + 5),
    st.sampled_from(["", "hitl/moca/cmd/\ud800", "/", "hitl/moca/cmd/pose/extra/level"]),
    st.integers(),  # not even a str
)
attachments_st = st.one_of(
    st.none(),
    st.binary(max_size=12),
    st.builds(
        m.encode_attachment,
        st.integers(0, U64),
        st.one_of(st.sampled_from(["op", "robot", ""]), st.text(max_size=MAX_SOURCE_BYTES + 40)),
    ),
)
stamped_st = st.builds(
    lambda sec, nsec: sc.with_stamp(_pose(0.0), POSE_T, sec * 1_000_000_000 + nsec),
    st.integers(-(2**31), 2**31 - 1),
    st.integers(0, 999_999_999),
)
payloads_st = st.one_of(st.binary(max_size=150), stamped_st, st.just(b""), st.text(max_size=5))
recv_st = st.one_of(st.integers(-(2**70), 2**70), st.integers(10**18, 2 * 10**18))
samples_st = st.lists(st.tuples(keys_st, attachments_st, payloads_st, recv_st), max_size=40)
FUZZ_CFG = RecorderConfig(max_message_bytes=120, max_channels=6, min_free_bytes=0)
_n = itertools.count()


def _oracle_source(att: object) -> str:
    """The source id the recorder's documented contract gives an attachment."""
    if not isinstance(att, bytes) or len(att) < 8:
        return ""
    try:
        source = att[8:].decode()
    except UnicodeDecodeError:
        return ""
    return "" if len(source.encode()) > MAX_SOURCE_BYTES else source


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(samples=samples_st)
def test_fuzzed_samples_never_crash_the_writer_and_every_accepted_one_is_on_file(samples, tmp_path):
    path = tmp_path / f"fuzz{next(_n)}.mcap"
    w = SessionWriter(path, config=FUZZ_CFG)
    accepted = []
    channels: set[tuple[str, str]] = set()
    last_log = 0
    for key, att, payload, recv in samples:
        ok = w.write(key, payload, att, recv)  # never raises
        # an independent oracle of the documented checks
        valid_key = isinstance(key, str) and key != ""
        if valid_key:
            try:
                valid_key = len(key.encode()) <= MAX_KEY_BYTES
            except UnicodeEncodeError:
                valid_key = False
        expect = (
            valid_key
            and isinstance(payload, bytes)
            and len(payload) <= FUZZ_CFG.max_message_bytes
            and max(recv, last_log + 1) <= U64
        )
        if expect:
            ch = (key, _oracle_source(att))
            if ch not in channels and len(channels) >= FUZZ_CFG.max_channels:
                expect = False
            else:
                channels.add(ch)
        assert ok == expect, (key, att, payload, recv)
        if ok:
            last_log = max(recv, last_log + 1)
            accepted.append((key, payload, last_log))
    stats = w.close()
    assert stats.messages == len(accepted)
    assert stats.dropped == len(samples) - len(accepted)
    with open(path, "rb") as f:
        r = make_reader(f)
        assert r.get_summary().statistics.message_count == len(accepted)
        got = [(ch.metadata["key"], msg.data, msg.log_time) for _, ch, msg in r.iter_messages()]
    assert got == accepted  # every accepted message, in order, bytes and receive time intact


def test_a_full_queue_is_counted_and_what_was_queued_is_written(endpoint, tmp_path):
    src = Bus(BusConfig.robot_default(endpoint), node="op")
    rec_bus = Bus(BusConfig.client_default(endpoint), node="recorder")
    try:
        rec = Recorder(rec_bus, tmp_path / "q.mcap", config=RecorderConfig(queue_limit=3))
        rec.subscribe()  # the writer thread is not running yet: the queue fills up
        pub = src.publisher("cmd", "pose", block=True)
        wait_matching(pub)
        for i in range(10):
            pub.put_bytes(_pose(0.01 * i))
        wait_until(lambda: rec.seen == 10, 60.0, "the recorder to see 10 samples")
        rec.start_writer()
        stats = rec.stop()
    finally:
        src.close()
        rec_bus.close()
    assert stats.messages == 3 and stats.not_written == {"queue_full": 7}
    assert json.loads(reader.load(tmp_path / "q.mcap").metadata["hitl.stats"]["dropped"]) == 7


def test_a_writer_thread_that_dies_ends_the_process_with_one_line(endpoint, tmp_path):
    """A fault injected into the writer (standing for a bug): the recorder process must not go
    on running without recording."""
    path = tmp_path / "died.mcap"
    script = textwrap.dedent(
        f"""
        import sys
        from hitl.record import recorder

        write, n = recorder.SessionWriter.write, [0]

        def failing(self, *args):
            n[0] += 1
            if n[0] == 30:
                raise RuntimeError("injected fault in the writer")
            return write(self, *args)

        recorder.SessionWriter.write = failing
        from hitl.record.cli import main

        sys.exit(main(["record", "--connect", {endpoint!r}, "--out", {str(path)!r}]))
        """
    )
    src = Bus(BusConfig.robot_default(endpoint), node="op")
    rec = RecorderProc(argv=[sys.executable, "-c", script])
    try:
        rec.expect("hitl record: recording")
        pub = src.publisher("cmd", "pose", block=True)
        wait_matching(pub)
        for i in range(100):
            pub.put_bytes(_pose(0.01 * i))
        rc = rec.wait(timeout=120)
    finally:
        rec.kill()
        src.close()
    assert rc == EXIT_WRITER_DIED
    assert len(rec.err) == 1, rec.err
    assert "writer thread died (RuntimeError: injected fault in the writer)" in rec.err[0]
    assert str(path) in rec.err[0]
    s = reader.load(path)  # a valid file: what was written before the fault
    assert s.complete and s.metadata["hitl.session"]["robot"] == "moca"


def _limit_file_size() -> None:
    limit = 200_000
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def test_a_file_size_limit_hit_mid_run_ends_the_recording_with_a_valid_file(endpoint, tmp_path):
    """RLIMIT_FSIZE stands for a disk that fills up mid-run: the write that crosses it fails
    (EFBIG) after part of it reached the file. The recording ends at once with one line, the
    file is put back to its last complete write, and the end summary counts what was lost."""
    path = tmp_path / "full.mcap"
    src = Bus(BusConfig.robot_default(endpoint), node="op")
    rec = RecorderProc(
        "--connect", endpoint, "--out", str(path), "--min-free-mb", "0",
        preexec_fn=_limit_file_size,
    )  # fmt: skip
    rng = np.random.default_rng(3)
    sent = 0
    try:
        rec.expect("hitl record: recording")
        pub = src.publisher("feedback", "noise", block=True)
        wait_matching(pub)
        blob = rng.bytes(2000)  # incompressible: the limit is reached in about 0.1 s
        while rec.p.poll() is None and sent < 100_000:
            pub.put_bytes(blob[sent % 1000 :] + blob[: sent % 1000])
            sent += 1
        rc = rec.wait(timeout=120)
    finally:
        rec.kill()
        src.close()
    assert rc == 1, (rec.out, rec.err)
    assert len(rec.err) == 1, rec.err  # said when it happens; the JSON summary follows
    assert "File too large" in rec.err[0] and "the recording ended" in rec.err[0]
    summary = json.loads(rec.out[-1])
    assert summary["not_written"].get("write_failed", 0) > 0  # the chunk that did not fit
    assert summary["messages"] + summary["dropped"] <= sent
    assert path.stat().st_size <= 200_000
    s = reader.load(path)  # sound: the previous tail was put back
    assert s.complete and not s.finished
    assert len(s.records) == summary["messages"] > 0
    assert Path(path).read_bytes()[-8:] == b"\x89MCAP0\r\n"
