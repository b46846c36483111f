"""``hitl operator``: polls device sources and publishes their commands on the bus.

Real time: a :class:`~hitl.clock.RateLoop` on the wall clock polls every device at the
operator rate (default 100 Hz). Lockstep: the operator follows the robot's ``state/clock``:
for each clock time t it polls the devices at t, publishes what they produce, then
acknowledges t on ``cmd/ack`` — the robot steps past t only after that acknowledgement.

Devices may observe the robot's feedback (its EE pose, as the operator sees it on a screen)
through an optional ``observe(ee_pos, ee_quat_xyzw)`` method; they never see the robot itself.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hitl import messages as m
from hitl import streams
from hitl.bus import Bus
from hitl.clock import RateLoop, WallClock
from hitl.commands import Command
from hitl.validation import encode_command


@dataclass(kw_only=True)
class OperatorConfig:
    rate_hz: float = 100.0
    realtime_factor: float = 1.0
    lockstep: bool = False
    wait_robot: float = 10.0


class OperatorNode:
    """Publishes device commands; tracks the robot's liveliness and state."""

    def __init__(
        self,
        bus: Bus,
        devices: Sequence[Any],
        config: OperatorConfig | None = None,
        feedback: Sequence[Any] = (),
    ) -> None:
        self.bus = bus
        self.devices = list(devices)
        self.feedback = list(feedback)  # objects with log(t): the operator's Rerun views
        self.cfg = config or OperatorConfig()
        self.published: dict[str, int] = {}
        self.robot_alive = threading.Event()
        self.robot_lost = threading.Event()
        self.robot_lost_at: float | None = None
        self.robot_losses = 0
        self._stop = threading.Event()
        self._pubs: dict[str, Any] = {}
        self._ee_sub = bus.subscribe_latest("state", "ee_pose")
        self._base_sub = bus.subscribe_latest("state", "base_pose")
        self._clocks: queue.Queue[Any] = queue.Queue()
        if self.cfg.lockstep:
            bus.subscribe_callback(f"hitl/{bus.robot}/state/clock", self._clocks.put)
        self._ack_pub = bus.publisher("cmd", "ack", block=True)
        self.robot_time = 0.0
        bus.subscribe_liveliness("robot", self._on_robot_liveliness)

    def _on_robot_liveliness(self, sample: Any) -> None:
        """The robot's liveliness token came or went (Zenoh thread). A loss is reported on
        stderr (and a return after a loss); the operator keeps running either way."""
        import sys
        import time

        import zenoh

        if sample.kind == zenoh.SampleKind.PUT:
            if self.robot_lost.is_set():
                print(f"hitl operator: robot back ({sample.key_expr})", file=sys.stderr, flush=True)
            self.robot_alive.set()
            self.robot_lost.clear()
        else:
            self.robot_lost_at = time.monotonic()
            self.robot_lost.set()
            self.robot_alive.clear()
            self.robot_losses += 1
            print(
                f"hitl operator: robot lost ({sample.key_expr} gone); still running, "
                "waiting for it to come back",
                file=sys.stderr,
                flush=True,
            )

    def publish(self, command: Command) -> None:
        stream, msg = encode_command(command)
        pub = self._pubs.get(stream)
        if pub is None:
            # events never drop; in lockstep nothing does (the robot waits for the ack anyway)
            event = streams.stream("cmd", stream).event
            pub = self.bus.publisher("cmd", stream, block=event or self.cfg.lockstep)
            self._pubs[stream] = pub
        pub.put(msg)
        self.published[stream] = self.published.get(stream, 0) + 1

    def _observe(self) -> None:
        b = self._base_sub.try_recv()
        if b is not None:
            try:
                bm = m.decode(b.payload.to_bytes(), "geometry_msgs/msg/PoseStamped")
                q = bm.pose.orientation
                yaw = float(np.arctan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2)))
                for d in self.devices:
                    ob = getattr(d, "observe_base", None)
                    if ob is not None:
                        ob(bm.pose.position.x, bm.pose.position.y, yaw)
            except Exception:  # noqa: BLE001 - bad feedback is ignored
                pass
        s = self._ee_sub.try_recv()
        if s is None:
            return
        try:
            msg = m.decode(s.payload.to_bytes(), "geometry_msgs/msg/PoseStamped")
        except Exception:  # noqa: BLE001 - bad feedback is ignored
            return
        self.robot_time = m.time_to_stamp(msg.header.stamp)
        p = m.vec3(msg.pose.position)
        q = m.quat_xyzw(msg.pose.orientation)
        for d in self.devices:
            obs = getattr(d, "observe", None)
            if obs is not None:
                obs(p, q)

    def step(self, t: float) -> None:
        self._observe()
        for d in self.devices:
            for out in d.poll(t):
                self.publish(_restamp(out.command, t))
        for f in self.feedback:
            f.log(t)

    @property
    def finished(self) -> bool:
        return all(getattr(d, "finished", False) for d in self.devices)

    def stop(self) -> None:
        self._stop.set()

    def run(self, duration: float | None = None) -> None:
        from hitl.validation import warm_codecs

        warm_codecs()  # else the first commands go out tens of ms after their stamp: stale
        if self.cfg.lockstep:
            self._run_lockstep(duration)
            return
        loop = RateLoop(self.cfg.rate_hz, WallClock(self.cfg.realtime_factor))
        t0 = None
        while not self._stop.is_set():
            t = loop.wait()
            t0 = t if t0 is None else t0
            if duration is not None and t - t0 > duration:
                break
            self._observe()  # stamp with the robot time seen now, not at the last poll
            self.step(self.robot_time if self.robot_time > 0 else t - t0)
            if self.finished:
                break

    def _run_lockstep(self, duration: float | None) -> None:
        """Follow the robot's clock: for each new t, poll at t, publish, acknowledge t.

        A repeated clock value (the robot re-sends while it waits) is only re-acknowledged.
        Ends when the robot's liveliness is lost, on stop(), or after ``duration``.
        """
        last_t = -1.0
        while not self._stop.is_set():
            try:
                s = self._clocks.get(timeout=0.05)
            except queue.Empty:
                if self.robot_lost.is_set():
                    break
                continue
            try:
                msg = m.decode(s.payload.to_bytes(), "rosgraph_msgs/msg/Clock")
            except Exception:  # noqa: BLE001
                continue
            t = m.time_to_stamp(msg.clock)
            if t > last_t:
                self.robot_time = t
                if duration is None or t <= duration:
                    self.step(t)
                last_t = t
            self._ack_pub.put(m.clock_ack(t, self.bus.node))


def _restamp(command: Command, t: float) -> Command:
    """Stamp a command with the operator's estimate of the robot's clock (s)."""
    import dataclasses

    if command.stamp == 0.0:
        return dataclasses.replace(command, stamp=t)
    return command
