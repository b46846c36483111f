"""A recording survives a SIGKILL at any moment: ``hitl record`` killed at random moments while
a publisher sends 1 kHz poses and 100 Hz joint states over a real Zenoh session; every file is
read by the plain ``mcap`` + ``mcap-ros2-support`` readers (streaming and indexed) in a process
that cannot import hitl, the loss is measured against what the publisher sent (at most the
last second), ``hitl record recover`` rebuilds each file, and ``rerun mcap convert`` opens
both. 20 trials here, 100 in ``make soak``."""

from __future__ import annotations

import random
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rec_helpers import (
    RecorderProc,
    read_without_hitl,
    rerun_convert,
    wait_matching,
    wait_unmatched,
)

from hitl import keys
from hitl import messages as m
from hitl.bus import Bus, BusConfig, Publisher
from hitl.clock import RateLoop, WallClock
from hitl.record import reader
from hitl.record.mcap_scan import ScanReport, scan
from hitl.record.recover import recover

POSE = "/hitl/moca/cmd/pose"
MAX_LOSS_S = 1.0
"""The issue's bound: a killed recorder loses at most the last second."""


def _epoch_ns() -> int:
    """The recorder's receive-time clock: the monotonic clock offset to the Unix epoch."""
    return time.time_ns()


def _one_trial(src: Bus, endpoint: str, path: Path, k: int, run_s: float) -> dict[str, Any]:
    rec = RecorderProc("--connect", endpoint, "--out", str(path))
    source = f"op{k}"
    pose = Publisher(src.session, keys.cmd("moca", "pose"), source, block=True)
    joints = Publisher(src.session, keys.state("moca", "joints"), source, block=True)
    try:
        rec.expect("hitl record: recording")
        wait_matching(pose)
        wait_matching(joints)
        clock = WallClock()
        loop = RateLoop(100.0, clock)  # 10 poses per 10 ms tick: 1 kHz, 100 wake-ups a second
        quat = np.array([0.0, 0.0, 0.0, 1.0])
        names = [f"j{i}" for i in range(10)]
        q = np.zeros(10)
        sent_at: list[int] = []  # epoch ns when each pose's put returned
        t0 = _epoch_ns()
        end = t0 + int(run_s * 1e9)
        while _epoch_ns() < end:
            t = loop.wait()
            for i in range(10):
                pose.put(m.pose_stamped(t + i * 1e-3, "world", np.array([0.5, 0.0, 0.8]), quat))
                sent_at.append(_epoch_ns())
            joints.put(m.joint_state(t, names, q, q, q))
        t_kill = _epoch_ns()
        rec.p.kill()  # SIGKILL
        rc = rec.wait(timeout=60)
        # the next trial's recorder must be the only subscriber when its matching is awaited
        wait_unmatched(pose)
        wait_unmatched(joints)
    finally:
        rec.kill()
        pose.undeclare()
        joints.undeclare()
    assert rc == -9, (rc, rec.out, rec.err)
    return {"path": path, "source": source, "sent_at": sent_at, "t0": t0, "t_kill": t_kill}


def _trials(endpoint: str, tmp: Path, n: int, seed: int) -> list[dict[str, Any]]:
    rng = random.Random(seed)
    src = Bus(BusConfig.robot_default(endpoint), node="operator")
    trials = []
    try:
        for k in range(n):
            # the kill moment, s after the first message: 0.05-3 s, 39 % of them before the
            # first chunk's 0.5 s
            run_s = 0.05 + 2.95 * rng.random() ** 2
            trials.append(_one_trial(src, endpoint, tmp / f"killed{k}.mcap", k, run_s))
    finally:
        src.close()
    read = read_without_hitl([t["path"] for t in trials], tmp)
    for t in trials:
        path: Path = t["path"]
        got = read[str(path)]
        rep = ScanReport(path=path)
        for _ in scan(path, rep):
            pass
        t["torn"] = rep.torn  # killed during one of the recorder's writes
        stream = got["streaming"]
        seqs = stream["seqs"].get(f"{POSE}|{t['source']}", [])
        # what is on file is a prefix of what was sent, none missing
        holes = [(a, b) for a, b in zip([0, *seqs], seqs, strict=False) if b != a + 1]
        assert not holes, (path.name, holes[:3])
        assert len(seqs) <= len(t["sent_at"])
        last_sent = t["sent_at"][len(seqs) - 1] if seqs else t["t0"]
        t["loss_s"] = (t["t_kill"] - last_sent) * 1e-9
        logs = stream["logs"].get(f"{POSE}|{t['source']}", [])
        # of the loss: the last recorded pose's time from its put to the recorder's receive
        # (the transport and the recorder's intake), and from its receive to the kill
        t["recv_lag_s"] = (logs[-1] - last_sent) * 1e-9 if seqs else 0.0
        t["on_file"] = len(seqs)
        t["sent"] = len(t["sent_at"])
        if not t["torn"]:
            # a complete, indexed MCAP file: the streaming reader ends cleanly, the default
            # (seeking) reader finds the footer, the summary and every message
            assert stream["error"] == "", (path, stream["error"])
            assert got["indexed"]["error"] == "", (path, got["indexed"]["error"])
            assert got["indexed"]["n"] == got["indexed"]["stats"] == stream["n"], path
            conv = rerun_convert(path, path.with_suffix(".rrd"))
            assert conv.returncode == 0, conv.stderr[-2000:]
        # recover: a complete, indexed copy with every readable message
        fixed = path.with_name(path.stem + ".recovered.mcap")
        res = recover(path, fixed)
        assert res.messages == stream["n"], (path, res.as_dict())
        s = reader.load(fixed)
        assert s.complete and s.report is not None and s.report.indexed
        assert [r.sequence for r in s.select("cmd", ["pose"])] == seqs
        assert s.metadata["hitl.session"]["robot"] == "moca"  # the metadata came along
        conv = rerun_convert(fixed, fixed.with_suffix(".rrd"))
        assert conv.returncode == 0, conv.stderr[-2000:]
    return trials


def _report(trials: list[dict[str, Any]]) -> None:
    loss = [t["loss_s"] for t in trials]
    lag = [t["recv_lag_s"] for t in trials]
    print(
        f"\n{len(trials)} SIGKILLs at {min(t['t_kill'] - t['t0'] for t in trials) * 1e-9:.2f}-"
        f"{max(t['t_kill'] - t['t0'] for t in trials) * 1e-9:.2f} s: loss per kill median "
        f"{statistics.median(loss):.3f} s, max {max(loss):.3f} s (of it, the last recorded "
        f"message's put-to-receive lag: median {statistics.median(lag) * 1e3:.1f} ms, max "
        f"{max(lag) * 1e3:.1f} ms); "
        f"{sum(t['on_file'] for t in trials)}/{sum(t['sent'] for t in trials)} poses on file; "
        f"{sum(t['torn'] for t in trials)} files torn by a kill during a write"
    )


def _check(trials: list[dict[str, Any]]) -> None:
    for t in trials:
        assert t["loss_s"] <= MAX_LOSS_S, (t["path"].name, t["loss_s"], t["recv_lag_s"])
    # the trials covered kills before the first chunk was written and long after it
    assert any(t["on_file"] == 0 for t in trials)
    assert max(t["on_file"] for t in trials) > 1500


def test_sigkill_at_20_random_moments_loses_at_most_the_last_second(endpoint, tmp_path):
    trials = _trials(endpoint, tmp_path, 20, seed=18)
    _report(trials)
    _check(trials)


@pytest.mark.soak
def test_sigkill_at_100_random_moments_loses_at_most_the_last_second(endpoint, tmp_path):
    trials = _trials(endpoint, tmp_path, 100, seed=1800)
    _report(trials)
    _check(trials)
