"""Make the sessions in recordings/: ``.venv/bin/python recordings/make_sessions.py [NAME...]``.

Each session is recorded the way a user records one: a ``hitl robot --lockstep`` process, the
operator's devices driven by :class:`hitl.operator.OperatorNode` in this process, and a
:class:`hitl.record.Recorder` on the same bus, all over Zenoh on loopback. Lockstep makes the
sessions reproducible (the same inputs at the same robot ticks on every machine).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from devices.base import Device, DeviceOutput  # noqa: E402
from hitl.bus import Bus, BusConfig, free_endpoint  # noqa: E402
from hitl.commands import (  # noqa: E402
    BaseWrenchCommand,
    HandCommand,
    Mode,
    ModeCommand,
    PoseCommand,
    StiffnessCommand,
    TwistCommand,
)
from hitl.operator import OperatorConfig, OperatorNode  # noqa: E402
from hitl.record.cli import robot_args_for  # noqa: E402

HERE = Path(__file__).resolve().parent


def record_session(
    out: Path,
    devices: Sequence[Any],
    *,
    duration: float,
    session: dict[str, Any],
    operator_duration: float | None = None,
    timeout: float = 600.0,
) -> dict[str, Any]:
    """Record one lockstep session of ``duration`` s of robot time to ``out``.

    Three processes, as a user runs them: ``hitl robot --lockstep``, ``hitl record`` and the
    operator (this process).
    """
    endpoint = free_endpoint()
    tmp = Path(tempfile.mkdtemp(prefix="hitl-session-"))
    summary = tmp / "robot.json"
    py = [sys.executable, "-m"]
    robot = subprocess.Popen(
        [
            *py, "hitl.cli", "robot", "--listen", endpoint, "--lockstep",
            "--lockstep-sources", "operator", "--duration", f"{duration:.6f}", "--headless",
            "--summary-json", str(summary), *robot_args_for(session),
        ],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    meta = {"clock": "lockstep", **session}
    rec = subprocess.Popen(
        [
            *py, "hitl.record.cli", "record", "--connect", endpoint, "--out", str(out),
            "--until-robot-exits", "--clock", "lockstep", "--session-json", json.dumps(meta),
        ],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        ready = rec.stdout.readline()  # type: ignore[union-attr]
        if not ready.startswith("hitl record: recording"):
            raise RuntimeError(f"recorder did not start: {ready}{rec.communicate()[0]}")
        bus = Bus(BusConfig.client_default(endpoint), node="operator")
        if not wait_robot(bus, 120):
            raise RuntimeError("robot did not come up")
        node = OperatorNode(bus, devices, OperatorConfig(lockstep=True))
        for d in devices:
            d.connect()
        try:
            node.run(operator_duration)
        finally:
            for d in devices:
                d.disconnect()
            bus.close()
        robot_out, _ = robot.communicate(timeout=timeout)
        if robot.returncode != 0:
            raise RuntimeError(f"robot failed:\n{robot_out}")
        rec_out, _ = rec.communicate(timeout=60)
    finally:
        for proc in (robot, rec):
            if proc.poll() is None:
                proc.kill()
    return {
        "robot": json.loads(summary.read_text()),
        "recorder": json.loads(rec_out.strip().splitlines()[-1]),
        "published": node.published,
    }


def wait_robot(bus: Bus, timeout: float) -> bool:
    """Block until the robot's liveliness token is on the bus."""
    import threading

    import zenoh

    seen = threading.Event()
    bus.subscribe_liveliness(
        "robot", lambda s: seen.set() if s.kind == zenoh.SampleKind.PUT else None
    )
    return seen.wait(timeout)


# ------------------------------------------------------------------ devices
class WalkOperator(Device):
    """A real walking trial as the locomotion operator: ``locomotion`` at start, then the CoP
    virtual torques of :class:`devices.mocap.devices.MocapReplay` (``base_wrench``).

    The trial's marker set is lower-body only (no hands), so the arm-gesture mode switch cannot
    fire; the session requests locomotion itself, as an operator's start button would.
    """

    name = "walk_operator"
    output_streams = {
        "mode": "hitl_msgs/msg/Mode",
        "base_wrench": "geometry_msgs/msg/WrenchStamped",
    }

    def __init__(self, mocap: Device) -> None:
        super().__init__()
        self.mocap = mocap
        self._started = False

    def connect(self) -> None:
        self.mocap.connect()
        super().connect()

    def poll(self, t: float) -> list[DeviceOutput]:
        out: list[DeviceOutput] = []
        if not self._started:
            reason = "session start (lower-body markers: no arm gestures)"
            out.append(DeviceOutput("mode", ModeCommand(Mode.LOCOMOTION, reason, t)))
            self._started = True
        return out + self.mocap.poll(t)

    @property
    def finished(self) -> bool:
        return self.mocap.finished


class ArmTeleImpedanceOperator(Device):
    """A real arm recording as the manipulation operator (thesis §4.2.1):

    * ``manipulation`` at start;
    * EE targets from the right hand's displacement in the shoulder frame Σ_S, measured by the
      recording's markers (GH centre and thorax frame from :func:`arm_from_markers`), through
      :class:`devices.emg.planner.HandMotionPlanner` (started on the robot's EE pose);
    * the tele-impedance stiffness of :class:`devices.emg.device.EmgReplay` (biceps EMG4,
      triceps EMG5, simple mode), the newest one per 10 ms poll;
    * with each target, the planner's twist (the target's velocity: feed-forward).
    """

    name = "arm_tele_impedance"
    output_streams = {
        "mode": "hitl_msgs/msg/Mode",
        "pose": "geometry_msgs/msg/PoseStamped",
        "twist": "geometry_msgs/msg/TwistStamped",
        "stiffness": "hitl_msgs/msg/Stiffness",
    }

    def __init__(self, c3d: Path, planner: Any = None) -> None:
        import numpy as np

        from devices.emg.arm_model import arm_from_markers, load_c3d_markers
        from devices.emg.device import EmgReplay
        from devices.emg.planner import HandMotionPlanner

        super().__init__()
        points, fs = load_c3d_markers(str(c3d))
        fit = arm_from_markers(points, fs)
        mcp = (points["INDEX"] + points["LASTC"]) / 2
        self.hand_s = np.einsum("nji,nj->ni", fit.R_lab_s, mcp - fit.gh_lab)  # Σ_S, m
        self.fs = fs
        self.emg = EmgReplay(str(c3d))
        self.planner = planner or HandMotionPlanner()
        self._ee: tuple[Any, Any] | None = None
        self._t0: float | None = None
        self._mode_sent = False

    def connect(self) -> None:
        self.emg.connect()
        super().connect()

    def observe(self, ee_pos: Any, ee_quat: Any) -> None:
        self._ee = (ee_pos.copy(), ee_quat.copy())

    def _hand(self, tau: float) -> Any:
        i = min(len(self.hand_s) - 1, max(0, int(round(tau * self.fs))))
        return self.hand_s[i]

    @property
    def finished(self) -> bool:
        return self.emg.finished

    def poll(self, t: float) -> list[DeviceOutput]:
        import numpy as np

        if self._ee is None:
            return []  # waiting for the robot's first feedback
        out: list[DeviceOutput] = []
        if self._t0 is None:
            self._t0 = t
        tau = t - self._t0
        if not self._mode_sent:
            out.append(DeviceOutput("mode", ModeCommand(Mode.MANIPULATION, "session start", t)))
            self._mode_sent = True
        h = self._hand(tau)
        if not self.planner.active and np.all(np.isfinite(h)):
            self.planner.start(h, self._ee[0], self._ee[1])
        if self.planner.active:
            out.append(DeviceOutput("pose", self.planner.target(h, t)))
            out.append(DeviceOutput("twist", self.planner.twist(t)))
        out.extend(self.emg.poll(tau)[-1:])
        return out


@dataclass(kw_only=True)
class DoorScript:
    """Times (s from the first poll), distances (m) and gains of the door session.

    The handle's grip axis is at ``handle`` (world, sim/scenes/door.xml, closed door); the base
    starts ``drive`` m before the pose of the door scenario (robot_side/scenarios.py: base at the
    world origin, hand on the handle, 45° down). Stiffness: ``k_reach`` while reaching; the
    scenario's "directional" K (stiff along the pull, soft across it) for the pull; 50 Nm/rad
    rotational (the hand rolls about the bar). The pull is the door scenario's operator
    (robot_side.scenarios.DoorPuller) on what this one sees, the robot's EE: it never leads the
    hand by more than ``max_pull_force`` over K_x, and stops once the hand has stopped
    (``stop_speed`` for ``stop_time``) after moving ``stop_after`` m: the target goes onto the
    hand in 0.5 s (minimum jerk) and stays there.
    """

    drive: float = 1.0
    drive_start: float = 0.5
    drive_end: float = 5.5
    switch_manip: float = 6.0
    reach_end: float = 9.0
    close_hand: float = 9.0
    pull_start: float = 9.5
    pull_end: float = 14.5
    open_hand: float = 16.5
    switch_loco: float = 17.0
    end: float = 18.0
    pull: float = 0.5
    handle: tuple[float, float, float] = (0.62, 0.0, 1.0)
    hand_pitch: float = math.radians(45.0)
    closure: float = 0.7
    k_reach: tuple[float, float, float] = (800.0, 800.0, 800.0)
    k_pull: tuple[float, float, float] = (1500.0, 200.0, 200.0)
    k_rot: float = 50.0
    base_damping: float = 104.0  # D_adm x: base torque = D v for the path velocity (Eq. 2.17)
    max_pull_force: float = 150.0  # N
    stop_speed: float = 0.01  # m/s
    stop_time: float = 0.3  # s
    stop_after: float = 0.05  # m


def _hand_rotation(pitch: float) -> Any:
    """EE rotation for the handle: approach axis z forward (+x) and ``pitch`` down, fingers
    closing along world y (as in robot_side/scenarios.py)."""
    import numpy as np

    a = np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
    y = np.array([0.0, -1.0, 0.0])
    return np.column_stack([np.cross(y, a), y, a])


class DoorOpeningOperator(Device):
    """A scripted loco-manipulation operator for the closet door (sim/scenes/door.xml):

    locomotion, drive ``drive`` m to the closet (base virtual torque D_adm v(t), minimum jerk);
    switch to manipulation; bring the hand from where it is (the robot's EE feedback) to the
    handle in 3 s (minimum jerk, orientation slerp); close the hand; pull the handle back along
    -x (at most 0.5 m in 5 s) with the directional stiffness as far as the door follows, stop
    when it stops, hold; open the hand; switch back to locomotion. Each pose goes with its
    twist (feed-forward). Every stream, once started, is sent at 100 Hz to the end (a stream
    that goes quiet trips the robot's command watchdog).
    """

    name = "door_opening"
    output_streams = {
        "mode": "hitl_msgs/msg/Mode",
        "base_wrench": "geometry_msgs/msg/WrenchStamped",
        "pose": "geometry_msgs/msg/PoseStamped",
        "twist": "geometry_msgs/msg/TwistStamped",
        "stiffness": "hitl_msgs/msg/Stiffness",
        "hand": "hitl_msgs/msg/HandCommand",
    }

    def __init__(self, script: DoorScript | None = None) -> None:
        from hitl.profiles import StallWatch

        super().__init__()
        self.s = script or DoorScript()
        self._t0: float | None = None
        self._ee: tuple[Any, Any] | None = None
        self._reach_from: tuple[Any, Any] | None = None
        self._events: set[str] = set()
        self._watch = StallWatch(self.s.stop_speed, self.s.stop_time)
        self._prev_ee: Any = None
        self._ee_speed = 0.0
        self._pull_from: Any = None
        self._held: Any = None
        self._relax_from: Any = None
        self._last_p: Any = None

    def observe(self, ee_pos: Any, ee_quat: Any) -> None:
        import numpy as np

        if self._prev_ee is not None:
            self._ee_speed = float(np.linalg.norm(ee_pos - self._prev_ee)) * 100.0  # 100 Hz
        self._prev_ee = ee_pos.copy()
        self._ee = (ee_pos.copy(), ee_quat.copy())

    @property
    def finished(self) -> bool:
        return self._t0 is not None and "end" in self._events

    def _once(self, name: str, tau: float, at: float) -> bool:
        if tau + 1e-9 >= at and name not in self._events:
            self._events.add(name)
            return True
        return False

    def _pose(self, tau: float) -> tuple[Any, Any]:
        """The pose command and its twist at script time tau (s)."""
        import numpy as np
        from scipy.spatial.transform import Rotation, Slerp

        from devices.scripted import min_jerk
        from hitl.profiles import lead_limited

        s = self.s
        assert self._reach_from is not None and self._ee is not None
        p0, q0 = self._reach_from
        handle = np.asarray(s.handle)
        r_grip = Rotation.from_matrix(_hand_rotation(s.hand_pitch))
        dur = s.reach_end - s.switch_manip
        a, da = min_jerk((tau - s.switch_manip) / dur)
        rots = Rotation.from_quat(np.stack([q0, r_grip.as_quat()]))
        quat = Slerp([0.0, 1.0], rots)(a).as_quat()
        p = p0 + a * (handle - p0)
        ee = self._ee[0]
        if tau + 1e-9 >= s.pull_start:
            if self._pull_from is None:
                self._pull_from = ee.copy()
            if float(np.linalg.norm(ee - self._pull_from)) > s.stop_after:
                self._watch.arm()
            if self._held is None and self._watch.update(tau, self._ee_speed):
                self._held = ee.copy()
                self._relax_from = self._last_p.copy()
            if self._held is not None:  # relax onto the hand in 0.5 s (no jump)
                r, _ = min_jerk((tau - self._watch.stopped_at) / 0.5)
                p = self._relax_from + r * (self._held - self._relax_from)
            else:
                b, _ = min_jerk((tau - s.pull_start) / (s.pull_end - s.pull_start))
                lead = s.max_pull_force / s.k_pull[0]
                p = p + np.array([lead_limited(-s.pull * b, ee[0] - handle[0], lead), 0, 0])
            v = np.zeros(3) if self._last_p is None else (p - self._last_p) * 100.0
        else:
            v = (handle - p0) * (da / dur)
        self._last_p = p.copy()
        return PoseCommand(p, quat / np.linalg.norm(quat)), TwistCommand(v, np.zeros(3))

    def poll(self, t: float) -> list[DeviceOutput]:
        import numpy as np

        from devices.scripted import min_jerk

        if self._ee is None:
            return []  # waiting for the robot's first feedback
        if self._t0 is None:
            self._t0 = t
        s = self.s
        tau = t - self._t0
        out: list[DeviceOutput] = []
        if self._once("loco", tau, 0.0):
            out.append(DeviceOutput("mode", ModeCommand(Mode.LOCOMOTION, "walk to the closet")))
        dur = s.drive_end - s.drive_start
        _, v = min_jerk((tau - s.drive_start) / dur)
        force = np.array([s.base_damping * s.drive * v / dur, 0.0])
        out.append(DeviceOutput("base_wrench", BaseWrenchCommand(force)))
        if self._once("manip", tau, s.switch_manip):
            out.append(DeviceOutput("mode", ModeCommand(Mode.MANIPULATION, "at the closet")))
            self._reach_from = self._ee
        if self._reach_from is not None:
            pose, twist = self._pose(tau)
            out.append(DeviceOutput("pose", pose))
            out.append(DeviceOutput("twist", twist))
            k3 = s.k_pull if tau + 1e-9 >= s.close_hand else s.k_reach
            out.append(DeviceOutput("stiffness", StiffnessCommand(np.diag([*k3, *[s.k_rot] * 3]))))
        if tau + 1e-9 >= s.close_hand:
            closed = s.closure if tau + 1e-9 < s.open_hand else 0.0
            out.append(DeviceOutput("hand", HandCommand(closed)))
        if self._once("loco_back", tau, s.switch_loco):
            out.append(DeviceOutput("mode", ModeCommand(Mode.LOCOMOTION, "door open")))
        self._once("end", tau, s.end)
        return out


# ----------------------------------------------------------------- sessions
def make_demo(out_dir: Path) -> dict[str, Any]:
    from devices.scripted import ScriptedOperator

    session = {
        "name": "demo",
        "scene": "table",
        "base_start": [-1.0, 0.0, 0.0],
        "operator": "devices.scripted.ScriptedOperator (the 20 s demo script)",
    }
    return record_session(
        out_dir / "session.mcap",
        [ScriptedOperator()],
        duration=21.0,
        session=session,
        operator_duration=20.0,
    )


def make_walk(out_dir: Path) -> dict[str, Any]:
    from devices.mocap.devices import MocapReplay

    trial = ROOT / "tests" / "data" / "mocap" / "kineticstoolkit_walk" / "walk.c3d"
    session = {
        "name": "walk_locomotion",
        "scene": "empty",
        "base_start": [0.0, 0.0, 0.0],
        "operator": "WalkOperator(MocapReplay(walk.c3d)): CoP locomotion (Eq. 4.3)",
        "source_file": "tests/data/mocap/kineticstoolkit_walk/walk.c3d",
    }
    return record_session(
        out_dir / "session.mcap",
        [WalkOperator(MocapReplay(trial))],
        duration=3.5,
        session=session,
    )


def make_emg(out_dir: Path) -> dict[str, Any]:
    from devices.emg.planner import HandMotionPlanner

    c3d = ROOT / "tests" / "data" / "emg" / "pyomeca_biceps_triceps" / "markers_analogs.c3d"
    session = {
        "name": "emg_tele_impedance",
        "scene": "empty",
        "base_start": [0.0, 0.0, 0.0],
        "operator": "ArmTeleImpedanceOperator(markers_analogs.c3d): hand planner (scale 0.5) + "
        "EMG stiffness (simple mode)",
        "source_file": "tests/data/emg/pyomeca_biceps_triceps/markers_analogs.c3d",
    }
    return record_session(
        out_dir / "session.mcap",
        [ArmTeleImpedanceOperator(c3d, HandMotionPlanner(scale=0.5))],
        duration=6.5,
        session=session,
    )


def make_door(out_dir: Path) -> dict[str, Any]:
    script = DoorScript()
    session = {
        "name": "door_opening",
        "scene": "door",
        "base_start": [-script.drive, 0.0, 0.0],
        "operator": "DoorOpeningOperator: drive 1 m, switch, reach, grasp, pull 0.5 m, release, "
        "switch back",
    }
    return record_session(
        out_dir / "session.mcap",
        [DoorOpeningOperator(script)],
        duration=script.end + 0.5,
        session=session,
    )


SESSIONS: dict[str, Callable[[Path], dict[str, Any]]] = {
    "demo": make_demo,
    "walk_locomotion": make_walk,
    "emg_tele_impedance": make_emg,
    "door_opening": make_door,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("names", nargs="*", metavar="NAME", help=f"default: all of {list(SESSIONS)}")
    ap.add_argument("--out", default=str(HERE))
    args = ap.parse_args(argv)
    unknown = set(args.names) - set(SESSIONS)
    if unknown:
        ap.error(f"unknown session(s) {sorted(unknown)}; choose from {list(SESSIONS)}")
    for name in args.names or list(SESSIONS):
        out_dir = Path(args.out) / name
        out_dir.mkdir(parents=True, exist_ok=True)
        res = SESSIONS[name](out_dir)
        (out_dir / "make_summary.json").write_text(json.dumps(res, indent=2) + "\n")
        print(name, json.dumps(res["recorder"] | {"robot": res["robot"]}, indent=None)[:2000])
    return 0


if __name__ == "__main__":
    sys.exit(main())
