"""The mapping file, the dead-zone, the outputs per mode, replay of a recorded event log, the
synthetic sources and the registry."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices.joystick.device import JoystickConfig, JoystickDevice
from devices.joystick.log import read_event_log
from devices.joystick.mapping import (
    D_ADM_THESIS,
    PRIORITY_PRESETS,
    apply_dead_zone,
    load_mapping,
    parse_mapping,
)
from devices.joystick.sources import ReplaySource, Step, SyntheticSource
from hitl.commands import BaseWrenchCommand, HandCommand, Mode, ModeCommand
from hitl.device import DeviceError, RobotFeedback, make_device


def _run(dev: JoystickDevice, until: float, dt: float = 0.01) -> list[tuple[float, list]]:
    rows = []
    k = 0
    while k * dt <= until + 1e-9:
        t = round(k * dt, 6)
        rows.append((t, dev.poll(t)))
        k += 1
    return rows


def _of(rows, kind):  # noqa: ANN001, ANN202
    return [(t, c) for t, out in rows for c in out if isinstance(c, kind)]


# ---------------------------------------------------------------- dead-zone
@settings(max_examples=300, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(0, 0.9))
def test_dead_zone_is_zero_inside_continuous_monotone_and_reaches_full_scale(a, b, d):
    fa, fb = apply_dead_zone(a, d), apply_dead_zone(b, d)
    assert abs(fa) <= 1.0
    if abs(a) <= d:
        assert fa == 0.0
    if a <= b:
        assert fa <= fb
    assert abs(fa - fb) <= abs(a - b) / (1 - d) + 1e-12  # Lipschitz: no jump at the edge
    assert apply_dead_zone(1.0, d) == 1.0 and apply_dead_zone(-1.0, d) == -1.0
    u = apply_dead_zone(a, d, unipolar=True)
    assert 0.0 <= u <= 1.0 + 1e-12
    assert apply_dead_zone(-1.0, d, unipolar=True) == 0.0
    assert apply_dead_zone(1.0, d, unipolar=True) == pytest.approx(1.0)


# ------------------------------------------------------------------ mapping
def test_the_default_mapping_loads_and_names_every_output():
    m = load_mapping()
    assert m.output == "torque" and m.drives_base and m.drives_hand
    assert {a.target for a in m.axes.values()} == {"x", "y", "yaw", "hand"}
    assert {b.mode for b in m.buttons.values() if b.mode} == {
        Mode.LOCOMOTION,
        Mode.MANIPULATION,
        Mode.IDLE,
    }
    assert {b.priority for b in m.buttons.values() if b.priority} == set(PRIORITY_PRESETS)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"axes": {"ABS_X": {"target": "z"}}}, "target must be one of x, y, yaw, hand"),
        ({"axes": {"ABS_X": {"target": "x", "dead_zone": 1.0}}}, r"dead_zone must be in \[0, 1\)"),
        ({"axes": {"ABS_X": {"target": "x", "scale": 0}}}, "finite and non-zero"),
        ({"axes": {"ABS_X": {"target": "x", "gain": 2}}}, "unknown key 'gain'"),
        ({"buttons": {"BTN_A": {"mode": "fly"}}}, "mode must be one of idle, locomotion"),
        ({"buttons": {"BTN_A": {"priority": "arms"}}}, "arm, base, balanced, pallet_jack"),
        ({"buttons": {"BTN_A": {"hand": 1.5}}}, r"hand must be toggle, hold or a closure"),
        ({"buttons": {"BTN_A": {"mode": "idle", "hand": 1}}}, "must be one of"),
        ({"output": "speed", "axes": {"ABS_X": {"target": "x"}}}, "'torque' or 'velocity'"),
        ({"force": -3, "axes": {"ABS_X": {"target": "x"}}}, "force must be a number > 0"),
        ({"damping": [1, 2], "axes": {"ABS_X": {"target": "x"}}}, r"damping must be \[D_x"),
        (
            {"axes": {"BTN_A": {"target": "x"}}, "buttons": {"BTN_A": {"mode": "idle"}}},
            "as an axis and as a button",
        ),
        ({}, "maps no axis and no button"),
        ({"axis": {}}, "unknown key 'axis'"),
    ],
)
def test_a_bad_mapping_is_refused_in_one_line(table, message):
    with pytest.raises(DeviceError, match=message) as e:
        parse_mapping(table, "m.toml")
    assert "\n" not in str(e.value) and str(e.value).startswith("m.toml")


def test_missing_or_unreadable_mapping_files(tmp_path):
    with pytest.raises(DeviceError, match="mapping not found"):
        load_mapping(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[axes\n")
    with pytest.raises(DeviceError, match="not a readable TOML mapping"):
        load_mapping(bad)


def _held(mapping, axes, seconds=1.0, **kw):  # noqa: ANN001, ANN003, ANN202
    """The last base command with the sticks held at ``axes`` (b values)."""
    dev = JoystickDevice(SyntheticSource([Step(seconds, axes, ramp=0.0, **kw)]), mapping)
    with dev:
        rows = _run(dev, seconds - 0.05)
    return rows


def test_torque_output_is_force_times_deflection_and_velocity_output_is_d_times_v():
    """torque: τ = (F x, F y, T_z yaw); velocity: τ = D_adm ⊙ v_des, v_des = (s x, s y, ω yaw)
    (the steady state of Eq. 2.17 with the thesis' D_adm)."""
    axes = {
        "ABS_Y": {"target": "x", "scale": -1.0, "dead_zone": 0.0},
        "ABS_X": {"target": "y", "scale": -1.0, "dead_zone": 0.0},
        "ABS_RX": {"target": "yaw", "scale": -1.0, "dead_zone": 0.0},
    }
    pos = {"ABS_Y": -0.5, "ABS_X": 0.25, "ABS_RX": -1.0}
    b = [round(0.5 * 32767) / 32767, -round(0.25 * 32767) / 32767, 1.0]
    torque = parse_mapping({"force": 40.0, "torque_z": 8.0, "axes": axes})
    (_, c), *_ = _of(_held(torque, pos)[-1:], BaseWrenchCommand)
    np.testing.assert_allclose([*c.force, c.torque_z], [40 * b[0], 40 * b[1], 8 * b[2]])
    vel = parse_mapping({"output": "velocity", "speed": 0.4, "yaw_rate": 0.6, "axes": axes})
    (_, c), *_ = _of(_held(vel, pos)[-1:], BaseWrenchCommand)
    d = D_ADM_THESIS
    want = [d[0] * 0.4 * b[0], d[1] * 0.4 * b[1], d[2] * 0.6 * b[2]]
    np.testing.assert_allclose([*c.force, c.torque_z], want)


def test_a_stick_inside_its_dead_zone_sends_zero_and_beyond_it_grows_from_zero():
    m = load_mapping()  # 10 % dead-zone on the sticks
    for b, expect in ((-0.09, 0.0), (-0.1, 0.0), (-0.55, 0.5 * 30.0), (-1.0, 30.0)):
        (_, c), *_ = _of(_held(m, {"ABS_Y": b})[-1:], BaseWrenchCommand)
        assert c.force[0] == pytest.approx(expect, abs=30.0 / 32767 * 1.2), b


def test_buttons_modes_on_press_edges_hand_toggle_hold_and_inert_priority():
    m = parse_mapping(
        {
            "buttons": {
                "BTN_SOUTH": {"mode": "locomotion"},
                "BTN_WEST": {"hand": "toggle"},
                "BTN_NORTH": {"hand": "hold"},
                "BTN_TR": {"hand": 0.3},
                "BTN_TL": {"priority": "pallet_jack"},
            }
        }
    )
    script = [
        Step(0.2, hold=("BTN_SOUTH",), name="pressed from the start"),
        Step(0.2, name="released"),
        Step(0.2, press=("BTN_SOUTH",), name="pressed"),
        Step(0.2, press=("BTN_WEST",), name="toggle: closed"),
        Step(0.2, hold=("BTN_NORTH",), name="hold: closed while held"),
        Step(0.2, name="hold released: open"),
        Step(0.2, press=("BTN_TR",), name="preset closure"),
        Step(0.2, press=("BTN_WEST",), name="toggle from 0.3: closed"),
        Step(0.2, press=("BTN_TL",), name="priority preset"),
    ]
    dev = JoystickDevice(SyntheticSource(script), m)
    with dev:
        rows = _run(dev, 1.75)
    modes = _of(rows, ModeCommand)
    assert [(round(t, 2), c.mode) for t, c in modes] == [
        (0.0, Mode.LOCOMOTION),
        (0.4, Mode.LOCOMOTION),
    ]
    assert not _of(rows, BaseWrenchCommand)  # no axis mapped: no base stream
    hand = {round(t, 2): c.closure for t, c in _of(rows, HandCommand)}
    assert hand[0.55] == 0.0 and hand[0.65] == 1.0 and hand[0.85] == 1.0 and hand[1.05] == 0.0
    assert hand[1.25] == 0.3 and hand[1.45] == 1.0 and hand[1.7] == 1.0
    assert dev.priority_requests == [(1.6, "pallet_jack")]  # validated, counted, sent nowhere
    assert dev.rejected.counts == {"priority_stream_absent": 1}
    assert not any(type(c).__name__ == "PriorityCommand" for _, out in rows for c in out)


def test_nothing_is_sent_after_a_script_ends_or_during_an_unplug():
    script = [
        Step(0.3, {"ABS_Y": -1.0}, ramp=0.0),
        Step(0.3, unplug=True),
        Step(0.3, {"ABS_Y": -1.0}, ramp=0.0),
    ]
    dev = JoystickDevice(SyntheticSource(script))
    with dev:
        rows = _run(dev, 1.2)
    sent = [t for t, out in rows if out]
    assert sent[0] == 0.0 and max(t for t in sent if t < 0.3) == pytest.approx(0.29)
    assert not [t for t in sent if 0.3 <= t < 0.6]  # unplugged: silent
    assert min(t for t in sent if t >= 0.6) == pytest.approx(0.6)  # back, state re-read
    assert max(sent) == pytest.approx(0.89) and dev.finished  # the script ended: silent
    assert dev.rejected.counts["device_gone"] == 1


def test_a_recorded_session_replays_to_the_same_commands(tmp_path):
    """Record a synthetic session (with a dropout) to an event log, replay it: the same
    commands at the same poll times, the dropout included."""
    log = tmp_path / "pad.jsonl"
    script = [
        Step(0.3),
        Step(0.4, {"ABS_Y": -0.8, "ABS_RX": 0.4}, press=("BTN_SOUTH",), ramp=0.2),
        Step(0.2, unplug=True),
        Step(0.4, {"ABS_X": -0.6, "ABS_RZ": 0.5}, press=("BTN_EAST",)),
        Step(0.2),
    ]
    rec = JoystickDevice(SyntheticSource(script), record=log)
    with rec:
        original = _run(rec, 1.5)
    parsed = read_event_log(log)
    assert parsed.api == "synthetic" and parsed.entries[-1].end
    assert sum(1 for e in parsed.entries if e.gone) == 1
    assert sum(1 for e in parsed.entries if e.back) == 1
    rep = JoystickDevice(ReplaySource(log))
    with rep:
        replayed = _run(rep, 1.5)

    def flat(rows):  # noqa: ANN001, ANN202
        out = []
        for t, cmds in rows:
            for c in cmds:
                v = [*c.force, c.torque_z] if isinstance(c, BaseWrenchCommand) else None
                v = v or ([c.closure] if isinstance(c, HandCommand) else [c.mode.value])
                out.append((t, type(c).__name__, v))
        return out

    assert flat(replayed) == flat(original)
    assert rep.finished and rep.dropouts and rec.dropouts
    assert [round(t, 2) for t, _ in rep.dropouts] == [round(t, 2) for t, _ in rec.dropouts]


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (["{}"], "no 'hitl-joystick-events' header"),
        (["HEADER", "not json"], "line 2: not JSON"),
        (["HEADER", '{"t": 1, "names": ["ABS_X"], "kind": "axis", "value": 1.5}'], "line 2"),
        (["HEADER", '{"t": NaN, "names": ["ABS_X"], "kind": "axis", "value": 1}'], "finite"),
        (
            [
                "HEADER",
                '{"t": 1, "names": ["ABS_X"], "kind": "axis", "value": 1}',
                '{"t": 0.5, "names": ["ABS_X"], "kind": "axis", "value": 2}',
            ],
            "line 3: t 0.5 goes back in time",
        ),
        (["HEADER", '{"t": 1, "names": [], "kind": "axis", "value": 1}'], "names must be"),
        (["HEADER", '{"t": 1, "names": ["X"], "kind": "hat", "value": 1}'], "axis or button"),
    ],
)
def test_a_bad_event_log_is_refused_at_connect_naming_the_line(tmp_path, lines, message):
    header = json.dumps({"format": "hitl-joystick-events", "version": 1, "axes": {}})
    path = tmp_path / "log.jsonl"
    path.write_text("\n".join(header if x == "HEADER" else x for x in lines) + "\n")
    dev = JoystickDevice(ReplaySource(path))
    with pytest.raises(DeviceError, match=message):
        dev.connect()


def test_a_policy_source_steers_from_the_robots_feedback():
    """Closed loop (what a navigation scenario needs): a proportional pilot (gain 4 per rad)
    on the base yaw the robot reports; the plant is the admittance's steady state ω = τ_z/D.
    The yaw approaches the target without overshoot and stops where |4 err| enters the
    stick's 10 % dead-zone, err ≤ 0.025 rad."""
    target, gain = 0.5, 4.0

    def pilot(t: float, fb: RobotFeedback | None) -> dict[str, float]:
        if fb is None or fb.base_pose is None:
            return {}
        err = target - fb.base_pose[2]
        return {"ABS_RX": -max(-1.0, min(1.0, gain * err))}

    dev = JoystickDevice(SyntheticSource(policy=pilot, duration=8.0))
    yaw, torques, errors = 0.0, [], []
    with dev:
        for k in range(700):
            t = k * 0.01
            dev.observe(RobotFeedback(t=t, base_pose=(0.0, 0.0, yaw)))
            for c in dev.poll(t):
                if isinstance(c, BaseWrenchCommand):
                    yaw += c.torque_z / D_ADM_THESIS[2] * 0.01
                    torques.append(c.torque_z)
            errors.append(target - yaw)
    assert torques[0] == pytest.approx(6.0)  # a 0.5 rad error: full deflection, 6 N m
    assert min(errors) >= 0.0  # no overshoot
    assert 0.025 - 1e-3 <= errors[-1] <= 0.025 + 5e-3
    assert 0.0 <= torques[-1] < 0.01  # at the dead-zone's edge the command fades to 0


def test_registry_builds_each_source_and_validates_the_config(tmp_path):
    d = make_device("joystick", JoystickConfig(source="synthetic", script="buttons"))
    assert isinstance(d, JoystickDevice)
    with d:
        rows = _run(d, 3.6)
    assert [c.mode for _, c in _of(rows, ModeCommand)] == [
        Mode.LOCOMOTION,
        Mode.MANIPULATION,
        Mode.IDLE,
    ]
    hand = [c.closure for _, c in _of(rows, HandCommand)]
    assert max(hand) == pytest.approx((0.5 - 0.05) / 0.95, abs=1e-4)  # trigger halfway
    assert d.priority_requests and d.priority_requests[0][1] == "pallet_jack"
    for kw, msg in (
        ({"source": "replay"}, "needs file="),
        ({"source": "synthetic", "script": "dance"}, "not one of drive, buttons"),
        ({"source": "live", "api": "hid"}, "not one of evdev, js"),
        ({"source": "replay", "file": "x", "speed": 0}, "must be > 0"),
    ):
        with pytest.raises(ValueError, match=msg):
            JoystickConfig(**kw)
    with pytest.raises(DeviceError, match="no joystick"):
        make_device("joystick", JoystickConfig(source="live", api="js", path=None)).connect()
    assert math.isfinite(d.mapping.force)
