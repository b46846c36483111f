"""The robot as an observer on the bus sees it: its state stream, decoded, keyed by the robot's
clock. Used by the fault tests (real processes, real Zenoh)."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from queue import Empty, Queue
from typing import Any

import numpy as np
import zenoh

from hitl import messages as m

ROOT = Path(__file__).resolve().parents[2]


def _rz(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class RobotWatch:
    """Decodes ``state/{joints, ee_pose, base_twist, status, mode}`` of one robot.

    ``joints[t] = (q, v)``, ``ee[t] = p_world``, ``twist[t] = v_base_cmd (vx, vy, wz)``,
    ``status``: RobotStatus messages in arrival order, ``modes``: (t, mode, reason);
    ``alive[node]``: liveliness seen. :meth:`wait` blocks on a condition (no sleeps)."""

    def __init__(self, bus: Any) -> None:
        self.joints: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.ee: dict[float, np.ndarray] = {}
        self.twist: dict[float, np.ndarray] = {}
        self.status: list[Any] = []
        self.modes: list[tuple[float, str, str]] = []
        self.alive: dict[str, bool] = {}
        self.t = -1.0
        self.cv = threading.Condition()
        r = bus.robot
        bus.subscribe_callback(f"hitl/{r}/state/joints", self._on_joints)
        bus.subscribe_callback(f"hitl/{r}/state/ee_pose", self._on_ee)
        bus.subscribe_callback(f"hitl/{r}/state/base_twist", self._on_twist)
        bus.subscribe_callback(f"hitl/{r}/state/status", self._on_status)
        bus.subscribe_callback(f"hitl/{r}/state/mode", self._on_mode)
        bus.subscribe_liveliness(None, self._on_alive)

    def _put(self, fn: Callable[[], None]) -> None:
        with self.cv:
            fn()
            self.cv.notify_all()

    def _on_joints(self, s: Any) -> None:
        msg = m.decode(s.payload.to_bytes(), "sensor_msgs/msg/JointState")
        t = m.time_to_stamp(msg.header.stamp)
        q, v = np.asarray(msg.position), np.asarray(msg.velocity)
        self._put(lambda: self.joints.__setitem__(t, (q, v)))

    def _on_ee(self, s: Any) -> None:
        msg = m.decode(s.payload.to_bytes(), "geometry_msgs/msg/PoseStamped")
        t = m.time_to_stamp(msg.header.stamp)
        p = m.vec3(msg.pose.position)

        def f() -> None:
            self.ee[t] = p
            self.t = max(self.t, t)

        self._put(f)

    def _on_twist(self, s: Any) -> None:
        msg = m.decode(s.payload.to_bytes(), "geometry_msgs/msg/TwistStamped")
        t = m.time_to_stamp(msg.header.stamp)
        v = np.array([msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z])
        self._put(lambda: self.twist.__setitem__(t, v))

    def _on_status(self, s: Any) -> None:
        msg = m.decode(s.payload.to_bytes(), "hitl_msgs/msg/RobotStatus")
        self._put(lambda: self.status.append(msg))

    def _on_mode(self, s: Any) -> None:
        msg = m.decode(s.payload.to_bytes(), "hitl_msgs/msg/Mode")
        row = (m.time_to_stamp(msg.header.stamp), msg.mode, msg.reason)
        self._put(lambda: self.modes.append(row))

    def _on_alive(self, s: Any) -> None:
        node = str(s.key_expr).rsplit("/", 1)[-1]
        alive = s.kind == zenoh.SampleKind.PUT
        self._put(lambda: self.alive.__setitem__(node, alive))

    def wait(self, pred: Callable[[], Any], timeout: float = 60.0) -> Any:
        """Block until ``pred()`` is truthy (checked on every new sample); returns its value."""
        with self.cv:
            ok = self.cv.wait_for(pred, timeout)
        assert ok, "timed out waiting on the robot's state stream"
        return ok

    def poll(self, pred: Callable[[], Any], timeout: float) -> Any:
        """Like :meth:`wait` but returns the falsy value on timeout instead of failing."""
        with self.cv:
            return self.cv.wait_for(pred, timeout)

    def last_status(self) -> Any:
        with self.cv:
            return self.status[-1] if self.status else None

    def wait_time(self, t: float, timeout: float = 60.0) -> None:
        self.wait(lambda: self.t >= t, timeout)

    def series(self, t0: float, t1: float) -> dict[str, np.ndarray]:
        """Samples with t0 <= t <= t1 present in every stream: t, base speed measured and
        commanded, EE in the base frame."""
        with self.cv:
            ts = sorted(
                t for t in self.ee if t0 <= t <= t1 and t in self.joints and t in self.twist
            )
            rows = [(t, self.joints[t], self.ee[t], self.twist[t]) for t in ts]
        t = np.array([r[0] for r in rows])
        v_meas = np.array([np.hypot(r[1][1][0], r[1][1][1]) for r in rows])
        v_cmd = np.array([np.hypot(r[3][0], r[3][1]) for r in rows])
        ee_b = np.array(
            [_rz(r[1][0][2]).T @ (r[2] - np.array([r[1][0][0], r[1][0][1], 0.0])) for r in rows]
        )
        return {"t": t, "v_meas": v_meas, "v_cmd": v_cmd, "ee_base": ee_b}


class LineProc:
    """A child process whose output lines are read by a thread, each with its arrival time
    (time.monotonic()), so that a test can wait for a line with a timeout."""

    def __init__(self, args: list[str], *, stdin: bool = False) -> None:
        self.p = subprocess.Popen(
            args,
            stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=ROOT,
        )
        self.lines: Queue[tuple[float, str]] = Queue()
        self.all: list[str] = []
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self) -> None:
        assert self.p.stdout is not None
        for line in self.p.stdout:
            self.all.append(line)
            self.lines.put((time.monotonic(), line))

    def expect(self, text: str, timeout: float = 60.0) -> float:
        """Wait for a line containing ``text``; returns its arrival time."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                t, line = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except Empty:
                raise AssertionError(f"no {text!r} in: {''.join(self.all)}") from None
            if text in line:
                return t

    def send(self, line: str) -> None:
        assert self.p.stdin is not None
        self.p.stdin.write(line + "\n")
        self.p.stdin.flush()

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
        self.p.wait(30)


def hitl(*args: str) -> list[str]:
    return [sys.executable, "-m", "hitl.cli", *args]


def operator_script(*args: str) -> list[str]:
    return [sys.executable, str(ROOT / "tests" / "safety" / "_operator_proc.py"), *args]
