"""Clocks and the one rate loop every process uses.

A :class:`RateLoop` ticks at a fixed period on an injectable :class:`Clock`: the wall clock
(real time, optionally scaled by a real-time factor) or a :class:`SimClock` that the robot
advances itself (lockstep, tests). Loops never call ``time.sleep`` directly: they ask the clock
to wait until the next deadline. A late tick runs once and the loop skips ahead to the next
deadline in the future (no catch-up bursts); late ticks are counted as overruns.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float:
        """Current time (s)."""
        ...

    def wait_until(self, t: float) -> None:
        """Return once ``now() >= t`` (or immediately if already past)."""
        ...


class WallClock:
    """Monotonic wall time (s since construction), scaled by ``realtime_factor``.

    ``realtime_factor=4`` makes one second of this clock pass in 0.25 s of wall time.
    ``wait_until`` sleeps the coarse part of the wait and spins the last ``spin`` seconds
    (calling ``sched_yield``), which keeps a 1 kHz loop on time in Python.
    """

    def __init__(self, realtime_factor: float = 1.0, spin: float = 2e-4) -> None:
        if not realtime_factor > 0:
            raise ValueError("realtime_factor must be > 0")
        self.factor = realtime_factor
        self.spin = spin
        self._t0 = time.perf_counter()

    def now(self) -> float:
        return (time.perf_counter() - self._t0) * self.factor

    def wait_until(self, t: float) -> None:
        wall_deadline = self._t0 + t / self.factor
        remaining = wall_deadline - time.perf_counter()
        if remaining > self.spin:
            time.sleep(remaining - self.spin)
        # the last part busy, yielding the CPU to any other runnable thread: the core stays
        # awake (a thread that sleeps comes back to a cold CPU, and on a virtual machine its
        # next tick runs up to 3x slower) without holding back whoever needs it
        while time.perf_counter() < wall_deadline:
            os.sched_yield()


class SimClock:
    """Simulation time owned by its driver: ``wait_until`` jumps there at once."""

    def __init__(self, t0: float = 0.0) -> None:
        self.t = t0

    def now(self) -> float:
        return self.t

    def wait_until(self, t: float) -> None:
        if t > self.t:
            self.t = t

    def advance(self, dt: float) -> None:
        self.t += dt


@dataclass(slots=True)
class LoopStats:
    ticks: int = 0
    overruns: int = 0
    skipped: int = 0
    max_lateness: float = 0.0
    lateness: list[float] = field(default_factory=list)

    def summary(self) -> str:
        pct = 100.0 * self.overruns / self.ticks if self.ticks else 0.0
        return (
            f"{self.ticks} ticks, {self.overruns} overruns ({pct:.2f} %), "
            f"{self.skipped} periods skipped, max lateness {self.max_lateness * 1e3:.2f} ms"
        )


class RateLoop:
    """Fixed-period loop on a clock.

    Usage::

        loop = RateLoop(1000.0, clock)
        while running:
            loop.wait()   # returns at the next deadline
            step()

    ``record_lateness`` keeps every tick's lateness (s) for benchmarks (off by default: no
    allocation in the hot path).
    """

    def __init__(
        self,
        rate_hz: float,
        clock: Clock,
        *,
        tolerance: float | None = None,
        record_lateness: bool = False,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError("rate_hz must be > 0")
        self.period = 1.0 / rate_hz
        self.clock = clock
        self.tolerance = 0.5 * self.period if tolerance is None else tolerance
        self.record = record_lateness
        self.stats = LoopStats()
        self._next: float | None = None

    def wait(self) -> float:
        """Wait for the next deadline; returns the deadline's time (s) on the clock."""
        now = self.clock.now()
        if self._next is None:
            self._next = now
        deadline = self._next
        if now < deadline:
            self.clock.wait_until(deadline)
            late = 0.0
        else:
            late = now - deadline
        self.stats.ticks += 1
        if late > self.tolerance:
            self.stats.overruns += 1
            missed = int(late / self.period)
            self.stats.skipped += missed
            deadline += missed * self.period  # skip ahead, never burst to catch up
        if late > self.stats.max_lateness:
            self.stats.max_lateness = late
        if self.record:
            self.stats.lateness.append(late)
        self._next = deadline + self.period
        return deadline
