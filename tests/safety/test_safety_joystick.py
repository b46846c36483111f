"""A joystick driving the real robot core (in process, real validation and safety supervisor,
MuJoCo on the simulation clock): its velocity mapping gives the commanded base velocity
(Eq. 2.17's steady state), and when it drops out it sends nothing, so the watchdog holds the
robot; back, its fresh commands re-engage it (3 fresh samples, robot_side/SAFETY.md)."""

from __future__ import annotations

import numpy as np
import pytest
from safety_helpers import A_LIN, ACTUATOR_SETTLE, STOPPED, Rig

from devices.joystick.device import JoystickDevice
from devices.joystick.mapping import parse_mapping
from devices.joystick.sources import Step, SyntheticSource
from hitl.commands import Mode

TIMEOUT = 0.1
SPEED = 0.4  # m/s at full deflection


def test_joystick_velocity_then_dropout_holds_the_base_and_its_return_reengages():
    mapping = parse_mapping(
        {
            "output": "velocity",
            "speed": SPEED,
            "axes": {"ABS_Y": {"target": "x", "scale": -1.0}},
            "buttons": {"BTN_SOUTH": {"mode": "locomotion"}},
        }
    )
    script = [
        Step(0.3, press=("BTN_SOUTH",), name="locomotion"),
        Step(3.0, {"ABS_Y": -1.0}, name="full forward"),
        Step(1.5, unplug=True, name="unplugged"),
        Step(0.5, name="back, stick released"),
        Step(1.0, {"ABS_Y": -1.0}, name="drive again"),
    ]
    dev = JoystickDevice(SyntheticSource(script), mapping)
    rig = Rig.make()
    core = rig.core
    rows = []
    sent_at: list[float] = []
    with dev:
        for k in range(6300):
            if k % 10 == 0:
                out = dev.poll(core.time)
                if out:
                    sent_at.append(core.time)
                for c in out:
                    assert rig.send(c)
            rig.tick()
            s = core.snapshot()
            rows.append((s.t, s.v[0], float(np.hypot(*s.base_velocity_cmd[:2])), core.mode))
    t = np.array([r[0] for r in rows])
    v = np.array([r[1] for r in rows])
    v_cmd = np.array([r[2] for r in rows])
    # full deflection in velocity mode: the base settles at SPEED (τ = D v, v = τ/D)
    steady = (t > 2.8) & (t < 3.3)
    np.testing.assert_allclose(v[steady], SPEED, rtol=0.01)
    # unplugged at 3.3 s: nothing sent, the watchdog holds at t_last + 100 ms, base stops
    t_last = max(x for x in sent_at if x < 3.3 + 1e-9)
    assert not [x for x in sent_at if 3.3 + 1e-9 < x < 4.8 - 1e-9]
    holds = [(tm, reason) for tm, m, reason in core.mode_events if m is Mode.HOLD]
    assert holds, core.mode_events
    t_hold, reason = holds[0]
    assert TIMEOUT < t_hold - t_last <= TIMEOUT + core.dt + 1e-9
    assert reason == "timeout:base_wrench"
    h = core.dt * core.cfg.admittance_every
    bound = t_last + TIMEOUT + SPEED / A_LIN + h + core.dt
    assert np.all(v_cmd[(t >= bound) & (t < 4.8)] == 0.0)
    assert np.all(np.abs(v[(t >= bound + ACTUATOR_SETTLE) & (t < 4.8)]) <= STOPPED)
    # back at 4.8 s: the state is re-read and sent every poll; the third fresh base_wrench
    # re-engages locomotion (SAFETY.md: 3 fresh commands on every armed stream)
    assert dev.dropouts and dev.dropouts[0][0] == pytest.approx(3.3, abs=0.011)
    resumes = [(tm, m, r) for tm, m, r in core.mode_events if tm > t_hold]
    assert resumes and resumes[0][1] is Mode.LOCOMOTION and resumes[0][2].startswith("resume")
    assert 4.8 < resumes[0][0] <= 4.8 + 3 * 0.01 + 2 * core.dt
    assert v[-1] > 0.5 * SPEED  # driving again
