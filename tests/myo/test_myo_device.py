"""The Myo device's replay and synthetic sources, its registry config, the offline CLI tools,
the gesture -> action map and the gesture stream on the bus."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest
from _myo_data import DATA, LABELS

from devices.myo.actions import (
    ActionState,
    Approach,
    GestureActionMap,
    SetGrasp,
    SetPriority,
    actions_for,
    thesis_map,
)
from devices.myo.device import MyoConfig, MyoDevice, make_myo
from devices.myo.sources import PoseEventReplay, ScriptedGestures
from devices.myo.synthetic import DEFAULT_SCRIPT, GestureScript
from hitl import messages as m
from hitl.commands import GestureCommand, HandleCommand
from hitl.validation import CommandIntake, encode_command


def _run(dev, seconds: float, dt: float = 0.01, t0: float = 0.0):
    out = []
    with dev:
        for k in range(int(seconds / dt) + 1):
            out += dev.poll(t0 + k * dt)
    return out


def test_synthetic_emg_end_to_end_gives_the_scripted_sequence_once_each() -> None:
    dev = make_myo(MyoConfig(source="synthetic", mode="emg", seed=3))
    out = _run(dev, DEFAULT_SCRIPT.duration + 0.5, t0=50.0)
    expected = [(t, p) for t, p in DEFAULT_SCRIPT.onsets() if p != "rest"]
    assert [o.pose for o in out] == [p for _, p in expected]
    for o, (onset, _) in zip(out, expected, strict=True):
        assert 0.0 < o.stamp - (50.0 + onset) < 0.4  # vote of 5 x 50 ms + one 200 ms window
    assert all(isinstance(o, GestureCommand) for o in out) and dev.finished


def test_scripted_and_pose_csv_replay(tmp_path) -> None:
    src = ScriptedGestures(GestureScript.parse("rest:1,fist:0.5,rest:1,wave_out:1"))
    dev = MyoDevice(src)
    out = _run(dev, 4.0, t0=10.0)
    assert [(o.pose, o.stamp) for o in out] == [("fist", 11.0), ("wave_out", 12.5)]
    p = tmp_path / "poses.csv"
    p.write_text("time,pose,confidence\n0.5,double_tap,0.9\n1.0,rest,0.8\n2.0,fist,0.95\n")
    out = _run(MyoDevice(PoseEventReplay(p)), 3.0, t0=5.0)
    assert [(o.pose, o.stamp, o.confidence) for o in out] == [
        ("double_tap", 5.5, 0.9),
        ("fist", 7.0, 0.95),
    ]
    for bad, msg in [
        ("t,p\n", "header"),
        ("time,pose\n1,jump\n", "not a Myo pose"),
        ("time,pose\n2,fist\n1,fist\n", "backwards"),
        ("time,pose,confidence\n1,fist,1.5\n", "confidence"),
    ]:
        p.write_text(bad)
        with pytest.raises(ValueError, match=msg):
            PoseEventReplay(p)


def test_real_emg_replay_held_out_every_gesture_once(myo_records) -> None:
    """Train on everything but the last 30 s of one gesture file, replay those 30 s (three
    held gestures) through the device's EMG stream. Measured: each gesture is one event,
    0.25-0.66 s after its labelled onset; spurious events over the three replays: 4 (opening a
    fist reads as wave_out, 3 times; one fist after a wave_out)."""
    from devices.myo.classifier import train
    from devices.myo.recording import EmgRecording
    from devices.myo.sources import EmgStreamGestures

    def cut(r, a, b):
        return EmgRecording(r.t[a:b] - r.t[a], r.x[a:b], r.labels[a:b])

    spurious = 0
    for k, pose in ((1, "wave_in"), (2, "wave_out"), (3, "fist")):
        recs = [cut(r, 0, 6000) if i == k else r for i, r in enumerate(myo_records)]
        held = cut(myo_records[k], 6000, len(myo_records[k].t))
        dev = MyoDevice(EmgStreamGestures(held, train(recs)))
        out = _run(dev, 31.0, t0=100.0)
        lab = held.labels
        onsets = [i / 200 for i in np.flatnonzero((lab[1:] == pose) & (lab[:-1] != pose)) + 1]
        assert len(onsets) == 3
        for t_on in onsets:
            hits = [o for o in out if o.pose == pose and 0 < o.stamp - 100.0 - t_on < 1.0]
            assert len(hits) == 1, (pose, t_on, out)
        spurious += len(out) - 3
    assert spurious <= 4


def test_config_is_validated() -> None:
    with pytest.raises(ValueError, match="BLE address"):
        MyoConfig(source="live")
    with pytest.raises(ValueError, match="needs a file"):
        MyoConfig(source="replay")
    with pytest.raises(ValueError, match="--model"):
        MyoConfig(source="replay", mode="emg", file="x.csv")
    with pytest.raises(ValueError, match="not a Myo pose"):
        MyoConfig(script="rest:1,jump:1")
    with pytest.raises(FileNotFoundError):
        make_myo(MyoConfig(source="replay", file="/no/such.csv"))


def test_gesture_action_map_thesis_defaults() -> None:
    amap = thesis_map()
    s = ActionState()
    acts, s = actions_for(amap, GestureCommand("double_tap"), s)
    assert acts == [Approach()]
    acts, s = actions_for(amap, GestureCommand("wave_in"), s)
    assert isinstance(acts[0], SetPriority) and acts[0].preset == "arm"
    assert acts[0].eta_base > acts[0].eta_arm  # Eq. A.10: the arm gets the mobility
    acts, s = actions_for(amap, GestureCommand("fist"), s)
    assert acts == [SetGrasp(closure=1.0, k_z=1800.0)] and s.hand_closed
    acts, s = actions_for(amap, GestureCommand("wave_out"), s)
    assert acts[0].preset == "base" and acts[0].eta_base < acts[0].eta_arm
    acts, s = actions_for(amap, GestureCommand("fist"), s)
    assert acts == [SetGrasp(closure=0.0, k_z=300.0)] and not s.hand_closed
    assert actions_for(amap, GestureCommand("fingers_spread"), s) == ([], s)


def test_gesture_action_map_json_and_validation(tmp_path) -> None:
    amap = thesis_map()
    amap.save(tmp_path / "map.json")
    assert GestureActionMap.load(tmp_path / "map.json") == amap
    d = amap.to_dict()
    d["fist"]["modes"] = ["conjoined"]
    d["fist"]["min_confidence"] = 0.8
    m2 = GestureActionMap.from_dict(d)
    assert actions_for(m2, GestureCommand("fist"), mode="autonomous")[0] == []
    assert actions_for(m2, GestureCommand("fist", 0.7), mode="conjoined")[0] == []
    assert actions_for(m2, GestureCommand("fist", 0.9), mode="conjoined")[0][0].k_z == 1800
    bad = json.loads(json.dumps(amap.to_dict()))
    bad["fist"]["actions"][0]["close"]["k_z"] = 5000.0
    with pytest.raises(ValueError, match="k_z"):
        GestureActionMap.from_dict(bad)
    bad = json.loads(json.dumps(amap.to_dict()))
    bad["wave_in"]["actions"][0]["eta_base"] = 0.5  # arm preset with eta_B < eta_A
    with pytest.raises(ValueError, match="Eq. A.10"):
        GestureActionMap.from_dict(bad)
    with pytest.raises(ValueError, match="not a Myo pose"):
        GestureActionMap.from_dict({"jump": {"actions": []}})
    with pytest.raises(ValueError, match="unknown action"):
        GestureActionMap.from_dict({"fist": {"actions": [{"kind": "dance"}]}})


def test_gesture_and_handle_events_on_the_wire() -> None:
    intake = CommandIntake()
    for seq, cmd in enumerate([GestureCommand("wave_in", 0.83, 2.5), HandleCommand(True, 3.0)]):
        stream, msg = encode_command(cmd)
        got = intake.accept(stream, m.encode(msg), m.encode_attachment(seq + 1, "myo"))
        assert got == cmd
    for seq, (msg, reason) in enumerate(
        [
            (m.gesture(1.0, "jump", 0.5), "unknown_gesture"),
            (m.gesture(1.0, "fist", 1.5), "out_of_bounds"),
            (m.gesture(1.0, "fist", float("nan")), "non_finite"),
        ]
    ):
        assert intake.accept("gesture", m.encode(msg), m.encode_attachment(10 + seq, "x")) is None
        assert intake.rejected.counts[reason] == 1
    from hitl import streams

    assert streams.stream("cmd", "gesture").event and streams.stream("cmd", "handle").event


def test_cli_calibrate_and_classify(tmp_path) -> None:
    model = tmp_path / "m.npz"
    py = [sys.executable, "-m", "hitl.cli"]
    r = subprocess.run(
        [
            *py,
            "calibrate",
            "myo",
            str(DATA / "0.txt"),
            str(DATA / "1.txt"),
            str(DATA / "7.txt"),
            "--out",
            str(model),
            "--labels",
            LABELS,
            "--folds",
            "3",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    summary = json.loads(r.stdout)
    assert summary["classes"] == ["fist", "rest", "wave_in"] and model.is_file()
    assert summary["cross_validation"]["accuracy"] > 0.9
    # a labelled CSV with a header, made from the held-out wave_out-free part of 1.txt
    rows = [ln.split(",") for ln in (DATA / "1.txt").read_text().split()]
    held = tmp_path / "held.csv"
    with held.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([f"e{k}" for k in range(1, 9)] + ["label"])
        for r_ in rows[6000:]:
            w.writerow(r_[:8] + [{"0": "rest", "1": "wave_in"}[r_[8]]])
    out = tmp_path / "poses.csv"
    r = subprocess.run(
        [*py, "myo", str(held), "--model", str(model), "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    s = json.loads(r.stdout)
    assert set(s) >= {"accuracy", "per_class", "confusion"}
    assert s["classes"] == ["fist", "rest", "wave_in"] and s["accuracy"] > 0.85
    lines = out.read_text().splitlines()
    assert lines[0] == "time,pose,confidence"
    poses = [ln.split(",")[1] for ln in lines[1:]]
    assert 2 <= poses.count("wave_in") <= 4  # 3 held wave-ins in the last 30 s
    times = np.array([float(ln.split(",")[0]) for ln in lines[1:]])
    assert np.all(np.diff(times) > 0)
    # user errors: one line, exit 2
    for argv, msg in [
        ([*py, "myo", str(DATA / "1.txt"), "--model", str(model), "--out", str(out)], "label map"),
        ([*py, "myo", str(held), "--model", str(tmp_path / "none.json")], "not found"),
        ([*py, "calibrate", "myo", str(tmp_path / "no.csv"), "--out", str(model)], "not found"),
    ]:
        r = subprocess.run(argv, capture_output=True, text=True)
        assert r.returncode == 2 and r.stderr.startswith("hitl: ") and msg in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
