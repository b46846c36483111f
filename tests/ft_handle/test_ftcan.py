"""The shared CAN codec (hitl/ftcan): bytes built from the protocol tables, round trips within
the quantization bound, corrupt and truncated frames rejected and counted (hypothesis fuzz),
ATI calibration XML, and CAN logs in python-can's formats."""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hitl.ftcan import (
    AtiCalibration,
    AtiConfig,
    AtiEncoder,
    FtCanDecoder,
    Jr3Config,
    Jr3Encoder,
    SwitchEncoder,
    SwitchSample,
    WrenchSample,
)
from hitl.ftcan.logs import CanLog, decode_log

CAL_FILE = Path(__file__).parents[1] / "data" / "ft" / "FT-HITL-0001.xml"


def _m(i: int, data: bytes, t: float = 0.0, **kw) -> can.Message:
    return can.Message(arbitration_id=i, data=data, timestamp=t, is_extended_id=False, **kw)


@pytest.fixture(scope="module")
def cal() -> AtiCalibration:
    return AtiCalibration.load(CAL_FILE)


def test_jr3_bytes_from_the_table() -> None:
    # node 1: forces 0x600+1, moments 0x680+1; 3 x int16 little-endian then the uint16 counter
    cfg = Jr3Config(node=1, force_fs=(100.0, 100.0, 200.0), moment_fs=(5.0, 5.0, 8.0))
    dec = FtCanDecoder("jr3", jr3=cfg)
    assert dec.feed(_m(0x601, struct.pack("<hhhH", 8192, -16384, 1000, 7), 1.0)) is None
    s = dec.feed(_m(0x681, struct.pack("<hhhH", -8192, 0, 16383, 7), 1.001))
    assert isinstance(s, WrenchSample) and s.counter == 7 and s.t == 1.001
    expected = [50.0, -100.0, 1000 * 200 / 16384, -2.5, 0.0, 16383 * 8 / 16384]
    np.testing.assert_allclose(s.wrench, expected)
    # the encoder writes the same bytes
    enc = Jr3Encoder(cfg)
    enc.counter = 7
    f, mo = enc.encode(np.array(expected))
    assert (f.arbitration_id, mo.arbitration_id) == (0x601, 0x681)
    assert bytes(f.data) == struct.pack("<hhhH", 8192, -16384, 1000, 7)
    assert bytes(mo.data) == struct.pack("<hhhH", -8192, 0, 16383, 7)
    # node 5 shifts every id; commands too (start async: cutoff 0.01 Hz, period us)
    e5 = Jr3Encoder(Jr3Config(node=5))
    assert [m.arbitration_id for m in e5.encode(np.zeros(6))] == [0x605, 0x685]
    cmd = e5.command("START_ASYNC", cutoff=2.0, period=10000)
    assert cmd.arbitration_id == 0x205 and bytes(cmd.data) == bytes.fromhex("c80010270000")
    assert e5.command("ZERO_OFFSETS").arbitration_id == 0x305


def test_jr3_refuses_bad_frames_and_counts_them() -> None:
    dec = FtCanDecoder("jr3")
    good_f = struct.pack("<hhhH", 1, 2, 3, 9)
    good_m = struct.pack("<hhhH", 4, 5, 6, 9)
    frames = [
        _m(0x601, good_f[:7]),  # truncated
        _m(0x681, good_m),  # moment with no force frame: orphan
        _m(0x601, good_f),
        _m(0x601, good_f),  # a second force frame: the first set is incomplete
        _m(0x681, struct.pack("<hhhH", 4, 5, 6, 10)),  # counter mismatch: orphan (and the
        # waiting force frame 9 is left without its moments: incomplete at the next force)
        _m(0x601, good_f),
        _m(0x681, good_m),  # a complete set
        _m(0x601, struct.pack("<hhhH", 32767, 0, 0, 11)),
        _m(0x681, struct.pack("<hhhH", 0, 0, 0, 11)),  # saturated gauge
        can.Message(arbitration_id=0x601, data=good_f, is_extended_id=True),
        can.Message(is_error_frame=True),
        can.Message(arbitration_id=0x601, is_remote_frame=True, is_extended_id=False, dlc=8),
        _m(0x123, b"\x00"),  # another node's frame
        _m(0x101, b"\x00"),  # ack: sensor ready
        _m(0x101, b""),  # an empty ack
    ]
    out = dec.feed_all(frames)
    assert len(out) == 1 and out[0].counter == 9
    assert dec.rejected.counts == {
        "length": 2,
        "orphan": 2,
        "incomplete": 2,
        "saturated": 1,
        "extended_id": 1,
        "error_frame": 1,
        "remote_frame": 1,
    }
    assert dec.ignored == 1 and dec.decoder.acks == [{"status": 0}]


def test_ati_bytes_from_the_manual(cal: AtiCalibration) -> None:
    # base 0x20: replies 0x200 [status u16, sg0, sg2, sg4] and 0x201 [sg1, sg3, sg5], big-endian
    sg = np.array([1200, -340, 5000, 77, -9000, 15])
    dec = FtCanDecoder("ati", ati=AtiConfig(calibration=cal))
    assert dec.feed(_m(0x200, b"", 0.0)) is None  # the host's request: not a rejection
    assert dec.feed(_m(0x200, struct.pack(">Hhhh", 0, sg[0], sg[2], sg[4]), 1.0)) is None
    s = dec.feed(_m(0x201, struct.pack(">hhh", sg[1], sg[3], sg[5]), 1.0005))
    assert isinstance(s, WrenchSample)
    m = cal.matrix
    expected = np.concatenate([m[:3] @ sg / 1000.0, m[3:] @ sg / 20000.0])
    np.testing.assert_allclose(s.wrench, expected, rtol=1e-12)
    assert dec.rejected.total == 0 and dec.decoder.requests == 1
    enc = AtiEncoder(AtiConfig(calibration=cal))
    a, b = enc.encode(expected, 1.0)
    assert bytes(a.data) == struct.pack(">Hhhh", 0, sg[0], sg[2], sg[4])
    assert bytes(b.data) == struct.pack(">hhh", sg[1], sg[3], sg[5])
    # status bit 15 (any error): refused; other base ids; matrix replies are not samples
    dec.feed(_m(0x200, struct.pack(">Hhhh", 0x8000, 1, 2, 3)))
    assert dec.feed(_m(0x201, struct.pack(">hhh", 1, 2, 3))) is None
    assert dec.rejected.counts == {"status_error": 1}
    rows = [f for f in enc.calibration_frames() if f.arbitration_id in (0x202, 0x203, 0x204)]
    assert struct.unpack(">ff", bytes(rows[0].data)) == pytest.approx(tuple(m[0, :2]), rel=1e-6)
    assert dec.feed_all(enc.calibration_frames()) == [] and dec.rejected.counts == {
        "status_error": 1
    }
    e30 = AtiEncoder(AtiConfig(calibration=cal, base=0x30))
    assert [f.arbitration_id for f in e30.encode(np.zeros(6))] == [0x300, 0x301]
    assert e30.request().arbitration_id == 0x300 and len(e30.request().data) == 0


def test_switch_frame() -> None:
    enc, dec = SwitchEncoder(), FtCanDecoder("jr3")
    f = enc.encode(True, 2.0)
    assert f.arbitration_id == 0x050 and bytes(f.data) == b"\x01\x00"
    assert dec.feed(f) == SwitchSample(2.0, True, 0)
    assert dec.feed(enc.encode(False, 2.1)) == SwitchSample(2.1, False, 1)
    assert dec.feed(_m(0x050, b"\x01")) is None and dec.rejected.counts == {"length": 1}


WRENCH = st.lists(st.floats(-150.0, 150.0, allow_nan=False), min_size=3, max_size=3).flatmap(
    lambda f: st.lists(st.floats(-15.0, 15.0, allow_nan=False), min_size=3, max_size=3).map(
        lambda t: np.array(f + t)
    )
)


@settings(max_examples=200, deadline=None)
@given(WRENCH)
def test_round_trip_within_the_quantization_bound(w: np.ndarray) -> None:
    cal = AtiCalibration.load(CAL_FILE)
    cfg = Jr3Config()
    (s,) = FtCanDecoder("jr3", jr3=cfg).feed_all(Jr3Encoder(cfg).encode(w))
    assert np.all(np.abs(s.wrench - w) <= 0.5 * cfg.scale + 1e-12)  # half a count
    (s,) = FtCanDecoder("ati", ati=AtiConfig(calibration=cal)).feed_all(
        AtiEncoder(AtiConfig(calibration=cal)).encode(w)
    )
    # gauges rounded by at most half a count each: |Δw_i| <= 0.5 Σ_j |M_ij| / counts_i
    bound = 0.5 * np.abs(cal.matrix).sum(axis=1) / cal.divisor
    assert np.all(np.abs(s.wrench - w) <= bound + 1e-12)


FRAME = st.builds(
    lambda i, data, ext, err, rtr: can.Message(
        arbitration_id=i,
        data=data if not rtr else None,
        is_extended_id=ext,
        is_error_frame=err,
        is_remote_frame=rtr,
        dlc=len(data),
    ),
    st.sampled_from([0x050, 0x200, 0x201, 0x202, 0x20F, 0x601, 0x681, 0x101, 0x701, 0x7FF, 3]),
    st.binary(min_size=0, max_size=8),
    st.booleans(),
    st.booleans(),
    st.booleans(),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(FRAME, max_size=40), st.sampled_from(["jr3", "ati"]))
def test_fuzzed_frames_never_crash_and_are_all_accounted(frames, protocol) -> None:
    cal = AtiCalibration.load(CAL_FILE)
    dec = FtCanDecoder(protocol, ati=AtiConfig(calibration=cal))
    out = [dec.feed(f) for f in frames]
    samples = [s for s in out if s is not None]
    for s in samples:
        if isinstance(s, WrenchSample):
            assert s.wrench.shape == (6,) and np.all(np.isfinite(s.wrench))
    assert dec.frames == len(frames)
    # a frame is a sample, part of one, ignored, rejected, or protocol traffic; never more
    # samples than frames, never a rejection count above the frame count
    assert len(samples) + dec.ignored + dec.rejected.total <= len(frames)


def test_calibration_xml(tmp_path: Path, cal: AtiCalibration) -> None:
    assert cal.serial == "FT-HITL-0001" and cal.counts_per_force == 1000.0
    np.testing.assert_allclose(cal.wrench(cal.gauges(np.arange(6.0))), np.arange(6.0), atol=1e-12)
    text = CAL_FILE.read_text()
    p = tmp_path / "c.xml"
    p.write_text(text.replace("MatrixTZ", "MatrixTz").replace("MatrixFX>", "matrixfx>"))
    np.testing.assert_array_equal(AtiCalibration.load(p).matrix, cal.matrix)
    for bad, msg in [
        (text.replace("<CountsPerTorque>20000", "<CountsPerTorque>0"), "> 0"),
        (
            text.replace("<MatrixFY>", "<MatrixFQ>").replace("</MatrixFY>", "</MatrixFQ>"),
            "missing <MatrixFY>",
        ),
        (text.replace("-0.00868 ", ""), "5 values"),
        (text.replace("<ForceUnits>N<", "<ForceUnits>lbf<"), "only N"),
        (text.replace("</FTSensor>", ""), "not XML"),
    ]:
        p.write_text(bad)
        with pytest.raises(ValueError, match=msg):
            AtiCalibration.load(p)
    with pytest.raises(ValueError, match="singular"):
        AtiCalibration(np.ones((6, 6)), 1.0, 1.0)


def _log(path: Path, frames: list[can.Message]) -> Path:
    with can.Logger(str(path)) as lg:
        for f in frames:
            lg.on_message_received(f)
    return path


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_decode_logs_in_python_can_formats(tmp_path: Path, suffix: str, cal) -> None:
    enc = Jr3Encoder()
    ws = [np.array([k, -k, 2 * k, 0.1 * k, 0, -0.1 * k]) for k in range(20)]
    frames = [f for k, w in enumerate(ws) for f in enc.encode(w, 10.0 + 0.001 * k)]
    frames[5] = _m(0x681, bytes(frames[5].data)[:2], frames[5].timestamp)  # sample 2's moments
    # truncated: rejected, sample 2 is incomplete, the rest decodes
    log = _log(tmp_path / f"j{suffix}", frames)
    s = decode_log(log, "jr3", tmp_path / "w.csv")
    rows = np.loadtxt(tmp_path / "w.csv", delimiter=",", skiprows=1)
    assert s["rows"] == len(rows) == 19 and s["rejected"] == {"length": 1, "incomplete": 1}
    np.testing.assert_allclose(rows[:, 1:], np.array(ws[:2] + ws[3:]), atol=0.0062)
    s = decode_log(log, "jr3", tmp_path / "t.csv", tare=True)
    tared = np.loadtxt(tmp_path / "t.csv", delimiter=",", skiprows=1)
    # tare: the mean of the first 0.1 s (here all rows) is removed (9 significant digits in
    # the CSV of values below 40: 1e-7)
    np.testing.assert_allclose(tared[:, 1:].mean(axis=0), 0.0, atol=1e-7)
    # ATI through the same path
    ae = AtiEncoder(AtiConfig(calibration=cal))
    log = _log(tmp_path / f"a{suffix}", [f for w in ws for f in ae.encode(w)])
    s = decode_log(log, "ati", tmp_path / "a.csv", calibration=CAL_FILE)
    assert s["rows"] == 20 and s["rejected"] == {}


def test_corrupt_logs_are_counted_not_fatal(tmp_path: Path) -> None:
    enc = Jr3Encoder()
    log = _log(tmp_path / "j.log", [f for k in range(10) for f in enc.encode(np.ones(6))])
    lines = log.read_text().splitlines()
    lines[3] = "(1.5) vcan0 60Z#zz"
    lines.insert(6, "garbage")
    lines[8] = lines[8][:-9]  # cut inside the data
    log.write_text("\n".join(lines) + "\n")
    s = decode_log(log, "jr3", tmp_path / "w.csv")
    assert s["corrupt_lines"] == 2 and s["rows"] >= 7
    blf = _log(tmp_path / "j.blf", [f for k in range(50) for f in enc.encode(np.ones(6))])
    blf.write_bytes(blf.read_bytes()[:-20])
    s = decode_log(blf, "jr3", tmp_path / "w.csv")
    assert 0 < s["rows"] < 50
    bad = tmp_path / "x.asc"
    bad.write_bytes(b"\x00\xff" * 100)
    garbage = CanLog(bad)
    assert all(isinstance(f, can.Message) for f in garbage.frames())  # never raises
    with pytest.raises(ValueError, match="unknown CAN log format"):
        CanLog(tmp_path / "w.txt" if (tmp_path / "w.txt").write_text("x") else bad)


def test_cli_ft_decode(tmp_path: Path) -> None:
    enc = Jr3Encoder()
    log = _log(tmp_path / "j.log", [f for k in range(5) for f in enc.encode(np.full(6, 2.0))])
    py = [sys.executable, "-m", "hitl.cli", "ft", "decode"]
    r = subprocess.run(
        [*py, str(log), "--protocol", "jr3", "--out", str(tmp_path / "w.csv")],
        capture_output=True,
        text=True,
        check=True,
    )
    assert '"rows": 5' in r.stdout
    assert (tmp_path / "w.csv").read_text().splitlines()[0] == "time,fx,fy,fz,tx,ty,tz"
    for argv, msg in [
        ([str(log), "--protocol", "ati"], "needs --calibration"),
        ([str(tmp_path / "none.log"), "--protocol", "jr3"], "not found"),
        ([str(log), "--protocol", "ati", "--calibration", str(tmp_path / "no.xml")], "not found"),
    ]:
        r = subprocess.run([*py, *argv], capture_output=True, text=True)
        assert r.returncode == 2 and r.stderr.startswith("hitl: ") and msg in r.stderr
