"""Fault tests with real processes over real Zenoh on loopback.

* Operator killed (SIGKILL) or frozen (SIGSTOP) at random moments, one robot process across
  all trials and a fresh operator process per trial (20 trials here, 100 in ``make soak``).
  Measured on the robot's clock from its own state stream: the hold starts by t_cmd + timeout
  and the base command is 0 by t_hold + v/a_max (+ one admittance step; v: the base command's
  speed at the hold, from the robot's status), the real base is still (≤ 1 mm/s) one
  actuator settling time later, and from then on the EE moves ≤ 5 mm over 5 s in the base
  frame. The robot runs at 3x real time (its watchdog runs on its own clock; the operators run
  at the same factor), so that 20 trials fit in CI.
* Robot killed: the operator reports the loss within 2 s and keeps running; a new robot finds
  it again.
* Zenoh peer disconnect and reconnect: the robot holds, stays in hold after the reconnection
  and with stale commands, and resumes only with fresh ones, from its measured state.
* Lockstep: the watchdog works on simulation time; a lost lockstep source is not waited for.
"""

from __future__ import annotations

import json
import signal
import time

import numpy as np
import pytest
from safety_helpers import A_LIN, ACTUATOR_SETTLE, STOPPED
from safety_stream import LineProc, RobotWatch, hitl, operator_script

from hitl import messages as m
from hitl.bus import Bus, BusConfig
from hitl.commands import BaseWrenchCommand, Mode, ModeCommand, PoseCommand, StiffnessCommand
from hitl.validation import encode_command

TIMEOUT = 0.1  # s, the robot's command timeout (default)
H = 0.003  # s, one admittance step (3 ticks at 1 kHz)
FACTOR = 3.0
ZERO_WARNINGS = {"BADQPOS": 0, "BADQVEL": 0, "BADQACC": 0, "BADCTRL": 0}


def _robot(endpoint: str, *extra: str) -> LineProc:
    return LineProc(hitl("robot", "--listen", endpoint, "--scene", "empty", "--headless", *extra))


def _finish(robot: LineProc) -> dict:
    robot.p.send_signal(signal.SIGTERM)
    robot.p.wait(60)
    out = "".join(robot.all)
    assert robot.p.returncode == 0, out
    return json.loads(out[out.index("{") :])


def _check_trial(watch: RobotWatch, t_sig: float, trips_before: int) -> dict:
    """The hold after the operator's death, measured from the robot's state stream. ``t_sig``:
    the robot's time as last seen when the signal was sent (the hold follows the last command,
    which the robot received at most a state period and the bus latency before that)."""
    st = watch.wait(
        lambda: next(
            (s for s in watch.status if s.hold_since >= t_sig - 0.05 and s.watchdog != "ok"),
            None,
        )
    )
    t_hold, t_cmd = st.hold_since, st.last_command_time
    # holds before the fault (the operator stalled > 100 ms of robot time under load) are
    # counted, not failed: the robot did what it must, and resumed on fresh commands
    spurious = int(st.watchdog_trips) - trips_before - 1
    assert st.watchdog_reason.startswith(("timeout:", "operator_lost:"))
    assert t_cmd <= t_hold <= t_cmd + TIMEOUT + 0.001 + 1e-9
    # the hold mode event was published
    watch.wait(lambda: any(abs(t - t_hold) < 1e-6 and mode == "hold" for t, mode, _ in watch.modes))
    watch.wait_time(t_hold + 0.5 + 5.0 + ACTUATOR_SETTLE)
    s = watch.series(t_cmd - 0.02, t_hold + 6.0)
    t, v_cmd, v_meas = s["t"], s["v_cmd"], s["v_meas"]
    # v0: the base command's speed when the hold began, as the robot reports it (the 100 Hz
    # state samples can miss the last 10 ms of an accelerating base); it ramps to 0 at a_max
    # from the next admittance step
    v0 = float(st.hold_base_speed)
    assert v0 >= 0.0
    # consistent with the last state sample before the hold, if the observer got one (a
    # real-time robot's state publishers drop under load): the base command changes at most
    # a_max per second, in admittance steps of H
    before = np.flatnonzero((t <= t_hold) & (t >= t_hold - 0.02))
    if before.size:
        k = before[-1]
        assert abs(v0 - v_cmd[k]) <= A_LIN * (t_hold - t[k] + H) + 1e-9, (v0, v_cmd[k])
    bound = t_hold + v0 / A_LIN + H + 0.001
    assert bound <= t_cmd + TIMEOUT + v0 / A_LIN + H + 0.002 + 1e-9
    assert np.all(v_cmd[t >= bound] == 0.0), (v0, bound - t_hold)
    assert np.all(v_meas[t >= bound + ACTUATOR_SETTLE] <= STOPPED)
    still = (v_meas <= STOPPED) & (t >= t_hold)
    i = int(np.argmax(still))
    j = int(np.searchsorted(t, t[i] + 5.0, side="right"))
    assert t[j - 1] - t[i] >= 5.0 - 0.011  # the whole 5 s window was observed
    drift = float(np.max(np.linalg.norm(s["ee_base"][i:j] - s["ee_base"][i], axis=1)))
    assert drift <= 5e-3, drift
    return {
        "v0": v0,
        "stop_after_cmd": float(t[i] - t_cmd),
        "bound": bound - t_cmd,
        "drift": drift,
        "spurious": spurious,
    }


def _trials(endpoint: str, n: int, seed: int) -> list[dict]:
    robot = _robot(endpoint, "--realtime-factor", str(FACTOR))
    bus = Bus(BusConfig.client_default(endpoint), node="observer")
    watch = RobotWatch(bus)
    rng = np.random.default_rng(seed)
    results = []
    ops: list[LineProc] = []

    def prestart(k: int) -> LineProc:
        p = LineProc(
            operator_script(
                *("--connect", endpoint, "--node", f"op{k}", "--realtime-factor", str(FACTOR)),
                *("--drive", "0.6" if k % 4 < 2 else "-0.6"),  # back and forth
            ),
            stdin=True,
        )
        ops.append(p)
        return p

    wall0 = time.monotonic()
    try:
        watch.wait(lambda: watch.alive.get("robot"), 120)
        nxt = prestart(0)
        for k in range(n):
            op = nxt
            op.expect("ready")
            n_modes = len(watch.modes)
            trips = watch.last_status().watchdog_trips if watch.status else 0
            op.send("go")
            watch.wait(
                lambda n0=n_modes: any(mode == "manipulation" for _, mode, _ in watch.modes[n0:]),
                60,
            )
            t_start = next(t for t, mode, _ in watch.modes[n_modes:] if mode == "manipulation")
            nxt = prestart(k + 1) if k + 1 < n else None
            watch.wait_time(t_start + rng.uniform(0.3, 3.0))
            sig = signal.SIGKILL if k % 2 == 0 else signal.SIGSTOP
            t_sig = watch.t
            op.p.send_signal(sig)
            r = _check_trial(watch, t_sig, trips)
            r["signal"] = sig.name
            results.append(r)
            op.kill()  # a stopped one too
            watch.wait(lambda node=f"op{k}": watch.alive.get(node) is False, 30)
        summary = _finish(robot)
        assert summary["mujoco_warnings"] == ZERO_WARNINGS
        wall = time.monotonic() - wall0
        print(
            f"\nrobot: {summary['sim_time_s']:.1f} s of robot time in {wall:.1f} s, "
            f"{summary['overruns']} overruns, loop {summary['loop_rate_hz']} Hz"
        )
    finally:
        for p in ops:
            p.kill()
        robot.kill()
        bus.close()
    return results


def _report(results: list[dict]) -> None:
    """One line for the log (pytest -s): the figures of the trials."""
    a = {k: np.array([r[k] for r in results]) for k in ("v0", "stop_after_cmd", "bound", "drift")}
    print(
        f"\n{len(results)} trials: base speed at the fault up to {a['v0'].max():.3f} m/s; "
        f"stopped {1e3 * a['stop_after_cmd'].min():.0f}-{1e3 * a['stop_after_cmd'].max():.0f} ms "
        f"after the last command (bound {1e3 * a['bound'].max():.0f} ms + settle); "
        f"EE drift over 5 s max {1e3 * a['drift'].max():.2f} mm; "
        f"{sum(r['spurious'] for r in results)} holds before a fault (operator stalls)"
    )


# In CI again: its one failure under CPU load came from the bound's v, then taken as the
# largest sampled base command before the hold; the 100 Hz samples can miss the last 10 ms of an
# accelerating base. The robot now reports the speed at the hold in its status.
def test_operator_killed_or_stopped_at_random_moments_20_trials(endpoint):
    results = _trials(endpoint, 20, seed=6)
    _report(results)
    assert len(results) == 20
    assert {r["signal"] for r in results} == {"SIGKILL", "SIGSTOP"}
    assert max(r["v0"] for r in results) > 0.2  # the base was driving in some of them


@pytest.mark.soak
def test_operator_killed_or_stopped_at_random_moments_100_trials(endpoint):
    results = _trials(endpoint, 100, seed=60)
    _report(results)
    assert len(results) == 100


def test_robot_killed_operator_reports_within_2s_and_keeps_running(endpoint):
    robot = _robot(endpoint)
    op = LineProc(hitl("operator", "--connect", endpoint, "--device", "scripted"))
    bus = Bus(BusConfig.client_default(endpoint), node="observer")
    watch = RobotWatch(bus)
    robot2 = None
    try:
        watch.wait(lambda: watch.last_status() is not None and watch.last_status().accepted > 50)
        robot.p.kill()
        t_kill = time.monotonic()
        t_report = op.expect("robot lost", 10)
        print(f"\nthe operator reported the robot's loss {1e3 * (t_report - t_kill):.0f} ms after")
        assert t_report - t_kill <= 2.0
        assert op.p.poll() is None  # still running
        # a new robot on the same endpoint: the operator finds it and commands it again
        n_status = len(watch.status)
        robot2 = _robot(endpoint)
        op.expect("robot back", 60)
        watch.wait(
            lambda: (
                len(watch.status) > n_status
                and watch.status[-1].ticks < 1e6
                and watch.status[-1].accepted > 10
            ),
            60,
        )
        assert op.p.poll() is None
        summary = _finish(robot2)
        assert summary["messages_accepted"] > 10
    finally:
        op.kill()
        robot.kill()
        if robot2 is not None:
            robot2.kill()
        bus.close()


class _EchoOperator:
    """An operator in the test process: on every EE pose the robot publishes (its clock t) it
    sends pose (a fixed target), stiffness and a small base command stamped t; no sleeps."""

    def __init__(self, endpoint: str) -> None:
        self.endpoint = endpoint
        self.bus: Bus | None = None
        self.active = False
        self.mode: Mode | None = None  # sent (once) with the next fresh commands
        self.first_fresh: float | None = None
        self.target: tuple[np.ndarray, np.ndarray] | None = None
        self.K = np.diag([800.0, 800.0, 800.0, 40.0, 40.0, 40.0])

    def connect(self) -> None:
        self.bus = Bus(BusConfig.client_default(self.endpoint), node="operator")
        self.bus.subscribe_callback("hitl/moca/state/ee_pose", self._on_ee)

    def disconnect(self) -> None:
        bus, self.bus = self.bus, None
        if bus is not None:
            bus.close()

    def publish(self, cmd) -> None:
        stream, msg = encode_command(cmd)
        bus = self.bus
        if bus is not None:
            bus.publisher("cmd", stream, block=stream == "mode").put(msg)

    def _on_ee(self, s) -> None:
        msg = m.decode(s.payload.to_bytes(), "geometry_msgs/msg/PoseStamped")
        t = m.time_to_stamp(msg.header.stamp)
        if self.target is None:
            self.target = (m.vec3(msg.pose.position), m.quat_xyzw(msg.pose.orientation))
        if not self.active:
            return
        if self.first_fresh is None:
            self.first_fresh = t
        if self.mode is not None:
            self.publish(ModeCommand(self.mode, "test", t))
            self.mode = None
        self.send_at(t)

    def send_at(self, t: float) -> None:
        p, q = self.target
        self.publish(PoseCommand(p, q, t))
        self.publish(StiffnessCommand(self.K, t))
        self.publish(BaseWrenchCommand(np.array([5.0, 0.0]), 0.0, t))


def _mode_is(watch: RobotWatch, mode: str) -> bool:
    st = watch.last_status()
    return st is not None and st.mode == mode


def _rejected(watch: RobotWatch) -> dict[str, int]:
    st = watch.last_status()
    return dict(zip(st.reject_reasons, (int(c) for c in st.reject_counts), strict=True))


def _engage(watch: RobotWatch, op: _EchoOperator) -> None:
    """Request manipulation until the robot is in it (right after a session opens, the first
    commands can reach the robot more than the timeout after the state they are stamped
    with, and are rejected as stale: the mode event is sent again)."""
    for _ in range(30):
        op.mode = Mode.MANIPULATION
        if watch.poll(lambda: _mode_is(watch, "manipulation"), 2.0):
            return
    raise AssertionError("the robot never entered manipulation")


def test_peer_disconnect_and_reconnect_resumes_only_after_fresh_commands(endpoint):
    robot = _robot(endpoint)
    obs = Bus(BusConfig.client_default(endpoint), node="observer")
    watch = RobotWatch(obs)
    op = _EchoOperator(endpoint)
    try:
        watch.wait(lambda: watch.alive.get("robot"), 120)
        op.connect()
        watch.wait(lambda: op.target is not None)
        op.active = True
        _engage(watch, op)
        watch.wait(lambda: watch.last_status().accepted > 100)
        op.active = False
        t_disc = watch.t
        op.disconnect()  # the session closes: its liveliness token goes
        st = watch.wait(
            lambda: next((s for s in reversed(watch.status) if s.watchdog != "ok"), None)
        )
        assert st.mode == "hold" and st.hold_since >= t_disc - 1e-6
        op.connect()  # same node id, new session
        watch.wait(lambda: watch.alive.get("operator") is True)
        t_back = watch.t
        watch.wait_time(t_back + 0.5)
        assert all(s.watchdog != "ok" for s in watch.status if s.sim_time >= st.hold_since), [
            (s.sim_time, s.watchdog, s.watchdog_reason, s.mode, s.hold_since)
            for s in watch.status
            if s.sim_time >= st.hold_since - 0.05
        ][:20]
        # commands stamped before the disconnection are stale: rejected, still in hold
        n_stale = _rejected(watch).get("stale", 0)
        op.send_at(t_disc)  # pose, stiffness, base_wrench (latest-only rings: one each)
        watch.wait(lambda: _rejected(watch).get("stale", 0) >= n_stale + 3)
        t_stale = watch.t
        watch.wait_time(t_stale + 0.3)
        assert watch.last_status().watchdog != "ok" and watch.last_status().mode == "hold"
        # fresh commands: it resumes
        op.first_fresh = None
        op.active = True
        st2 = watch.wait(
            lambda: next(
                (s for s in watch.status if s.sim_time > t_stale and s.watchdog == "ok"), None
            )
        )
        assert st2.mode == "manipulation" and st2.watchdog_resumes >= 1
        assert op.first_fresh is not None and st2.sim_time > op.first_fresh
        assert st2.sim_time - op.first_fresh <= 0.1  # 3 fresh commands of each stream
        # nothing jumped: the EE moved < 1 m/s · 10 ms between state samples around resume
        watch.wait_time(st2.sim_time + 0.5)
        with watch.cv:
            ts = sorted(t for t in watch.ee if st2.sim_time - 0.2 <= t <= st2.sim_time + 0.5)
            P = np.array([watch.ee[t] for t in ts])
        assert np.max(np.linalg.norm(np.diff(P, axis=0), axis=1)) < 0.01
        op.active = False
        summary = _finish(robot)
        assert summary["mujoco_warnings"] == ZERO_WARNINGS
    finally:
        op.disconnect()
        robot.kill()
        obs.close()


def test_lockstep_watchdog_runs_on_simulation_time_and_a_lost_source_is_not_waited_for(
    endpoint,
):
    robot = _robot(endpoint, "--lockstep", "--duration", "3.0")
    obs = Bus(BusConfig.client_default(endpoint), node="observer")
    watch = RobotWatch(obs)
    op = _EchoOperator(endpoint)
    sent: list[float] = []
    try:
        watch.wait(lambda: watch.alive.get("robot"), 120)
        op.connect()
        ack = op.bus.publisher("cmd", "ack", block=True)

        def on_clock(s) -> None:
            t = m.time_to_stamp(m.decode(s.payload.to_bytes(), "rosgraph_msgs/msg/Clock").clock)
            if t <= 1.0 and (not sent or t > sent[-1]):
                if not sent:
                    op.publish(ModeCommand(Mode.MANIPULATION, "test", t))
                if op.target is not None:
                    op.send_at(t)
                    sent.append(t)
            if t <= 1.5:
                ack.put(m.clock_ack(t, "operator"))

        op.bus.subscribe_callback("hitl/moca/state/clock", on_clock)
        # the last command at t = 1.0 (sim time): hold at the first tick past 1.1
        st = watch.wait(lambda: next((s for s in watch.status if s.watchdog != "ok"), None), 120)
        assert st.watchdog_reason.startswith("timeout:")
        assert st.last_command_time == pytest.approx(sent[-1])
        assert TIMEOUT < st.hold_since - st.last_command_time <= TIMEOUT + 0.001 + 1e-9
        # no more acks after 1.5 s: once the operator's session is gone the robot goes on
        watch.wait_time(1.5)
        op.disconnect()
        watch.wait_time(2.9, 60)
        rc = robot.p.wait(60)
        assert rc == 0
    finally:
        op.disconnect()
        robot.kill()
        obs.close()
