"""The rate loop on an injectable clock: deadlines, overruns and skip-ahead."""

from __future__ import annotations

import pytest

from hitl.clock import RateLoop, SimClock, WallClock


def test_rate_loop_ticks_on_period_with_sim_clock() -> None:
    clock = SimClock()
    loop = RateLoop(1000.0, clock)
    ts = [loop.wait() for _ in range(5)]
    assert ts == pytest.approx([0.0, 0.001, 0.002, 0.003, 0.004])
    assert loop.stats.overruns == 0


def test_late_tick_runs_once_and_skips_ahead() -> None:
    clock = SimClock()
    loop = RateLoop(100.0, clock)  # 10 ms period
    assert loop.wait() == 0.0
    clock.advance(0.0355)  # the work took 35.5 ms: deadlines 10, 20 and 30 ms have passed
    t = loop.wait()
    assert t == pytest.approx(0.03)  # runs once, for the latest passed deadline
    assert loop.stats.overruns == 1 and loop.stats.skipped == 2  # 10 and 20 ms never run
    t2 = loop.wait()
    assert t2 == pytest.approx(0.04)  # next deadline in the future, no burst
    assert clock.now() == pytest.approx(0.04)


def test_wall_clock_realtime_factor() -> None:
    with pytest.raises(ValueError):
        WallClock(0.0)
    c = WallClock(realtime_factor=50.0)
    t0 = c.now()
    c.wait_until(t0 + 0.5)  # 0.5 s of clock time = 10 ms of wall time
    assert c.now() >= t0 + 0.5
