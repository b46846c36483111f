"""Run one :mod:`hitl.device` device on the bus as events arrive (``hitl ar panel``).

:class:`DeviceRelay` publishes what the device's :meth:`~hitl.device.Device.poll` returns on
the device's ``cmd`` streams (event streams block rather than drop: no intent is lost), and
hands it the robot's EE pose and wrench (``state/ee_pose``, ``state/wrench``) as a
:class:`~hitl.device.RobotFeedback`. A device with an ``intent_ready`` event (the AR device)
is polled as soon as something arrives, not at the next tick, so the relay adds no period to
the latency. Commands are stamped on the operator's estimate of the robot's clock: the last
robot stamp seen plus the wall time since, or the relay's own clock before the robot is seen.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from hitl import messages as m
from hitl import streams
from hitl.bus import Bus, Publisher
from hitl.device import Device, RobotFeedback
from hitl.validation import encode_command, warm_codecs


class DeviceRelay:
    """Polls a device and publishes its commands (module docstring)."""

    def __init__(self, bus: Bus, device: Device, *, period: float = 0.01) -> None:
        self.bus = bus
        self.device = device
        self.period = period
        """s: the longest wait for the device between two looks at the robot's state."""
        self.published: dict[str, int] = {}
        self._pubs: dict[str, Publisher] = {}
        self._ee = bus.subscribe_latest("state", "ee_pose")
        self._wrench = bus.subscribe_latest("state", "wrench")
        self._last_wrench: Any = None
        self._robot: tuple[float, float] | None = None  # (robot stamp, monotonic then)
        self._t0 = time.monotonic()
        self._stop = threading.Event()
        warm_codecs()

    def robot_time(self) -> float:
        now = time.monotonic()
        if self._robot is None:
            return now - self._t0
        stamp, then = self._robot
        return stamp + (now - then)

    def _observe(self) -> None:
        w = self._wrench.try_recv()
        if w is not None:
            try:
                wm = m.decode(w.payload.to_bytes(), "geometry_msgs/msg/WrenchStamped")
                self._last_wrench = [*m.vec3(wm.wrench.force), *m.vec3(wm.wrench.torque)]
            except Exception:  # noqa: BLE001 - a bad state sample is ignored
                pass
        s = self._ee.try_recv()
        if s is None:
            return
        try:
            msg = m.decode(s.payload.to_bytes(), "geometry_msgs/msg/PoseStamped")
        except Exception:  # noqa: BLE001 - a bad state sample is ignored
            return
        t = m.time_to_stamp(msg.header.stamp)
        self._robot = (t, time.monotonic())
        self.device.observe(
            RobotFeedback(
                t=t,
                ee_pos=m.vec3(msg.pose.position),
                ee_quat_xyzw=m.quat_xyzw(msg.pose.orientation),
                wrench=None if self._last_wrench is None else np.array(self._last_wrench),
            )
        )

    def publish(self, command: Any) -> str:
        stream, msg = encode_command(command)
        pub = self._pubs.get(stream)
        if pub is None:
            pub = self.bus.publisher("cmd", stream, block=streams.stream("cmd", stream).event)
            self._pubs[stream] = pub
        pub.put(msg)
        self.published[stream] = self.published.get(stream, 0) + 1
        return stream

    def step(self) -> int:
        """Wait up to ``period`` for the device, publish what it has; the number published."""
        ready = getattr(self.device, "intent_ready", None)
        if isinstance(ready, threading.Event):
            ready.wait(self.period)
        else:
            self._stop.wait(self.period)
        self._observe()
        commands = self.device.poll(self.robot_time())
        for c in commands:
            self.publish(c)
        return len(commands)

    def stop(self) -> None:
        self._stop.set()

    def run(self, duration: float | None = None) -> None:
        """Until :meth:`stop`, ``duration`` s (wall clock) or the device is finished."""
        t_end = None if duration is None else time.monotonic() + duration
        while not self._stop.is_set() and not self.device.finished:
            if t_end is not None and time.monotonic() >= t_end:
                break
            self.step()
