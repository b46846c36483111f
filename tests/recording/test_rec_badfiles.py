"""Bad files given to ``hitl replay``: empty, random bytes, text renamed .mcap, cut at 20 bytes
and at half, a corrupt first chunk, a corrupt middle chunk, a chunk length claiming
gigabytes — each one line ``hitl: ...`` and exit 2, no traceback, no hang, no huge
allocation. What is readable is used only with ``--salvage``, which says what was lost;
``hitl record recover`` repairs them. A write torn by a kill leaves every earlier chunk
readable by the plain ``mcap`` reader."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
import zstandard
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from rec_helpers import ROOT, rerun_convert

from hitl import messages as m
from hitl.record import reader
from hitl.record.cli import run_with_robot
from hitl.record.mcap_scan import ScanReport, scan
from hitl.record.mcap_writer import CrashSafeWriter
from hitl.record.reader import DamagedRecording
from hitl.record.recorder import RecorderConfig, SessionWriter
from hitl.record.recover import RecoverError, recover
from hitl.record.replay import schedule

DEMO = ROOT / "recordings" / "demo" / "session.mcap"
N_MSGS = 3000  # 3 s of stiffness at 1 kHz
MAX_RSS_MB = 400  # a CLI process: Python, NumPy, Zenoh (~110 MB here) and the file: no gigabytes


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    """A finished recording of 3 s in 6 chunks of 0.5 s."""
    path = tmp_path_factory.mktemp("good") / "good.mcap"
    w = SessionWriter(path, {"scene": "empty"}, RecorderConfig(min_free_bytes=0))
    t0 = 1_700_000_000 * 1_000_000_000
    for i in range(N_MSGS):
        k = np.diag([100.0 + i, 200.0, 300.0, 10.0, 10.0, 10.0])
        b = m.encode(m.stiffness(i * 1e-3, "world", k))
        w.write("hitl/moca/cmd/stiffness", b, m.encode_attachment(i + 1, "op"), t0 + i * 10**6)
    w.close()
    return path


_ORIGINALS: dict[Path, set[bytes]] = {}


def _original_payloads(path: Path) -> set[bytes]:
    if path not in _ORIGINALS:
        with open(path, "rb") as f:
            _ORIGINALS[path] = {msg.data for _, _, msg in make_reader(f).iter_messages()}
    return _ORIGINALS[path]


def _chunks(path: Path) -> list:
    rep = ScanReport(path=path)
    for _ in scan(path, rep):
        pass
    assert rep.complete and len(rep.chunk_indexes) >= 6
    return rep.chunk_indexes


def _flip(data: bytes, at: int, n: int = 64) -> bytes:
    b = bytearray(data)
    for i in range(at, at + n):
        b[i] ^= 0x5A
    return bytes(b)


def _bad_files(good: Path, tmp: Path) -> dict[str, Path]:
    data = good.read_bytes()
    ci = _chunks(good)
    first, mid = ci[0], ci[len(ci) // 2]
    gb = bytearray(data)
    struct.pack_into("<Q", gb, mid.chunk_start_offset + 1, 5 * 10**9)  # the record's length
    files = {
        "empty": b"",
        "random": np.random.default_rng(18).bytes(50_000),
        "text": (ROOT / "README.md").read_bytes(),
        "cut20": data[:20],
        "cut_half": data[: len(data) // 2],
        "corrupt_first_chunk": _flip(data, first.chunk_start_offset + 80),
        "corrupt_middle_chunk": _flip(data, mid.chunk_start_offset + 80),
        "chunk_claims_gigabytes": bytes(gb),
    }
    out = {}
    for name, content in files.items():
        p = tmp / f"{name}.mcap"
        p.write_bytes(content)
        out[name] = p
    return out


_PEAK_RSS = """
import runpy, sys
out, sys.argv = sys.argv[1], ["hitl", *sys.argv[2:]]
try:
    runpy.run_module("hitl.cli", run_name="__main__", alter_sys=True)
finally:  # this process' own peak (VmHWM is reset at exec, unlike ru_maxrss)
    with open("/proc/self/status") as f, open(out, "w") as o:
        o.write(next(line.split()[1] for line in f if line.startswith("VmHWM")))
"""


def _hitl(*args: str, timeout: float = 120.0) -> tuple[int, str, str, float]:
    """Run ``hitl ...`` in a fresh process; (exit code, stdout, stderr, its peak RSS in MB).
    A hang fails loudly after ``timeout`` s."""
    with tempfile.NamedTemporaryFile(suffix=".hwm") as hwm:
        p = subprocess.run(
            [sys.executable, "-c", _PEAK_RSS, hwm.name, *args],
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=timeout,
        )
        peak_kb = float(Path(hwm.name).read_text() or "nan")
    return p.returncode, p.stdout, p.stderr, peak_kb / 1024


def test_each_bad_file_gives_one_line_and_exit_2(good, tmp_path):
    files = _bad_files(good, tmp_path)
    files["readme"] = ROOT / "README.md"  # hitl replay README.md --info: no JSON, exit 2
    for name, path in files.items():
        args = ["replay", str(path), "--info"] if name in ("readme", "cut_half") else [
            "replay", str(path), "--no-progress", "--wait-robot", "1"]  # fmt: skip
        rc, out, err, rss = _hitl(*args)
        lines = err.strip().splitlines()
        assert rc == 2, (name, rc, out, err)
        assert out == "", (name, out)
        assert len(lines) == 1 and lines[0].startswith("hitl: "), (name, err)
        assert "Traceback" not in err
        assert rss < MAX_RSS_MB, (name, rss)
        if name in ("cut_half", "corrupt_first_chunk", "corrupt_middle_chunk",
                    "chunk_claims_gigabytes"):  # fmt: skip
            assert "hitl record recover" in lines[0] and "--salvage" in lines[0], lines[0]
        print(f"\n{name}: {lines[0]}")
    # what each says
    assert "not an MCAP file" in _line(files["text"]) and "# hitl" in _line(files["text"])
    assert "empty file" in _line(files["empty"])
    assert "cut off at byte 20" in _line(files["cut20"])
    assert "claims 5.0 GB" in _line(files["chunk_claims_gigabytes"])
    assert "fails its CRC" in _line(files["corrupt_middle_chunk"])


def _line(path: Path) -> str:
    with pytest.raises(DamagedRecording) as exc:
        reader.load(path)
    return str(exc.value)


def test_salvage_uses_the_readable_part_and_says_how_much_was_lost(good, tmp_path):
    files = _bad_files(good, tmp_path)
    ci = _chunks(good)
    with open(good, "rb") as f:
        logs = [msg.log_time for _, _, msg in make_reader(f).iter_messages()]
    for name, chunk in (("corrupt_first_chunk", ci[0]), ("corrupt_middle_chunk", ci[len(ci) // 2]),
                        ("chunk_claims_gigabytes", ci[len(ci) // 2])):  # fmt: skip
        in_chunk = sum(chunk.message_start_time <= t <= chunk.message_end_time for t in logs)
        rc, out, err, _ = _hitl("replay", str(files[name]), "--info", "--salvage")
        assert rc == 0, err
        info = json.loads(out)
        assert info["messages"] == N_MSGS - in_chunk  # every other message is used
        assert f"lost {in_chunk} of {N_MSGS} messages" in err, err
        assert "0.50 s of receive time" in err
        assert info["complete"] is False and info["damage"]
        # the repaired copy: complete, indexed, the same messages
        fixed = tmp_path / f"{name}.fixed.mcap"
        rc, out, err, _ = _hitl("record", "recover", str(files[name]), str(fixed))
        assert rc == 0, err
        assert json.loads(out)["messages"] == N_MSGS - in_chunk
        assert reader.load(fixed).complete
        with open(fixed, "rb") as f:
            r = make_reader(f)
            assert r.get_summary().statistics.message_count == N_MSGS - in_chunk
        assert rerun_convert(fixed, fixed.with_suffix(".rrd")).returncode == 0
    # cut at half: no index; salvage reads every chunk wholly before the cut
    cut = files["cut_half"].stat().st_size
    whole = [c for c in ci if c.chunk_start_offset + c.chunk_length <= cut]
    s = reader.load(files["cut_half"], salvage=True)
    assert s.report is not None and s.report.torn and not s.report.indexed
    assert len(s.records) == sum(t <= whole[-1].message_end_time for t in logs) > 0
    # nothing to salvage in a file that is not MCAP
    for name in ("empty", "random", "text", "cut20"):
        with pytest.raises(DamagedRecording):
            reader.load(files[name], salvage=True)
        rc, _, err, _ = _hitl("record", "recover", str(files[name]), str(tmp_path / "x.mcap"))
        assert rc == 2 and err.startswith("hitl: nothing to recover"), err


def test_a_damaged_session_replays_against_the_robot_only_with_salvage(tmp_path):
    """The demo session (written by the mcap library's writer: schemas and channels inside
    its chunks) with its second chunk corrupt: refused, then replayed with --salvage from the
    summary's definitions."""
    ci = _chunks_any(DEMO)
    damaged = tmp_path / "demo_damaged.mcap"
    damaged.write_bytes(_flip(DEMO.read_bytes(), ci[1].chunk_start_offset + 80))
    with pytest.raises(DamagedRecording, match="--salvage"):
        run_with_robot(damaged, duration=2.5, progress=False)
    res = run_with_robot(damaged, duration=2.5, progress=False, salvage=True)
    assert res["returncode"] == 0, res["robot_output"]
    # every input of the readable part that is due in the 2.5 s went out, and reached the
    # robot (which holds when they stop at the lost chunk: its own timeout, not checked here)
    plan = schedule(reader.load(damaged, salvage=True))
    due = sum(1 for i in plan.inputs if i.t_ns <= 2.5e9)
    robot = res["robot"]
    assert sum(res["replay"]["published"].values()) == due > 300
    assert robot["messages_accepted"] + sum(robot["messages_rejected"].values()) == due
    assert robot["modes"][0][1:] == ["manipulation", "script start"]


def _chunks_any(path: Path) -> list:
    rep = ScanReport(path=path)
    for _ in scan(path, rep):
        pass
    assert rep.indexed
    return rep.chunk_indexes


def test_a_write_torn_by_a_kill_leaves_every_earlier_chunk_readable(tmp_path):
    """The recorder's writes are one pwrite each: a kill during one leaves a prefix of the new
    bytes over the old tail. Every such prefix is built here from two consecutive states of a
    file; the plain streaming reader reads every message of the earlier state before it stops,
    and recover turns each into a complete file."""
    path = tmp_path / "w.mcap"
    w = CrashSafeWriter(path)
    w.start(profile="ros2")
    cid = w.register_channel("/x", "application/octet-stream", 0, {})
    states: list[tuple[bytes, int]] = []  # (file bytes, data end) after each write
    log = 1
    for _ in range(3):
        for _ in range(200):
            w.add_message(cid, log, log, log, np.random.default_rng(log).bytes(50))
            log += 1
        w.flush()
        states.append((path.read_bytes(), w.data_end))
    w.close()
    (old, at), (new, _) = states[1], states[2]
    n_old = 400
    cuts = sorted({0, 1, 8, 9, 40, 200, (len(new) - at) // 2, len(new) - at - 9,
                   len(new) - at - 1})  # fmt: skip
    for c in cuts:
        torn = new[: at + c] + old[at + c :]
        p = tmp_path / f"torn{c}.mcap"
        p.write_bytes(torn)
        got = []
        with open(p, "rb") as f:
            try:
                got = [msg.sequence for _, _, msg in
                       NonSeekingReader(f).iter_messages(log_time_order=False)]  # fmt: skip
            except (McapError, ValueError, struct.error, zstandard.ZstdError):
                pass  # the tear ends the stream (how depends on its bytes); what came before
                # it was yielded
        s = reader.load(p, salvage=True)
        assert len(s.records) >= n_old, c
        assert [r.sequence for r in s.records][:n_old] == list(range(1, n_old + 1))
        fixed = recover(p, tmp_path / f"fixed{c}.mcap")
        assert fixed.messages == len(s.records) and reader.load(fixed.out).complete
        if got:
            assert got[:n_old] == list(range(1, n_old + 1)), c


@settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    edits=st.lists(
        st.tuples(st.floats(0.0, 1.0), st.binary(min_size=1, max_size=16)), min_size=1, max_size=4
    ),
    cut=st.one_of(st.none(), st.floats(0.0, 1.0)),
)
def test_fuzzed_damage_gives_a_damage_report_never_an_exception(good, tmp_path, edits, cut):
    """Random bytes written over random places of a sound file, and a random cut: the reader
    reports, never raises; load refuses with DamagedRecording or returns; salvage and recover
    keep only sound messages (each one byte-identical to one of the original file's)."""
    data = bytearray(good.read_bytes())
    for where, junk in edits:
        at = int(where * (len(data) - len(junk)))
        data[at : at + len(junk)] = junk
    if cut is not None:
        data = data[: int(cut * len(data))]
    p = tmp_path / f"fuzz{len(data)}_{abs(hash(bytes(data))) % 10**9}.mcap"
    p.write_bytes(bytes(data))
    try:
        s = reader.load(p)
    except DamagedRecording as exc:
        assert "\n" not in str(exc) and str(exc)
        try:
            s = reader.load(p, salvage=True)
        except DamagedRecording:
            return  # not MCAP any more, or the header is gone: nothing to salvage
    originals = _original_payloads(good)
    assert all(r.data in originals for r in s.records)
    try:
        res = recover(p, tmp_path / "fixed.mcap")
    except RecoverError:
        return
    assert res.messages == len(s.records)
    assert reader.load(res.out).complete
