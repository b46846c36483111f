"""The real-time loop's scheduling aid: SCHED_FIFO for the loop thread (NodeConfig.rt_priority,
``hitl robot --rt-priority N``). It either takes effect on the calling thread or says why not;
it never raises."""

from __future__ import annotations

import os
import threading

from robot_side.node import set_fifo_priority


def _in_thread(priority: int) -> tuple[str, int]:
    """set_fifo_priority in a fresh thread (the policy is per thread: the test's own thread
    keeps its scheduler); returns the message and the thread's policy afterwards."""
    out: list[tuple[str, int]] = []

    def run() -> None:
        err = set_fifo_priority(priority)
        out.append((err, os.sched_getscheduler(0)))

    t = threading.Thread(target=run)
    t.start()
    t.join()
    return out[0]


def test_out_of_range_priorities_are_refused_with_the_range_and_change_nothing():
    for bad in (0, 100, -5):
        err, policy = _in_thread(bad)
        assert "1..99" in err and str(bad) in err
        assert policy == os.SCHED_OTHER


def test_a_valid_priority_takes_effect_on_the_calling_thread_or_says_why_not():
    err, policy = _in_thread(10)
    if err:  # not root and no CAP_SYS_NICE: the reason, and the normal scheduler
        assert err.startswith("SCHED_FIFO 10 not set") and policy == os.SCHED_OTHER
    else:
        assert policy == os.SCHED_FIFO
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # this thread is untouched


def test_node_config_refuses_a_negative_or_non_finite_spin_and_a_bad_priority():
    """A negative spin would make the loop sleep past its deadlines; say so at start."""
    import math

    import pytest

    from robot_side.node import NodeConfig

    for spin in (-1e-4, math.nan, math.inf):
        with pytest.raises(ValueError, match="spin"):
            NodeConfig(spin=spin)
    with pytest.raises(ValueError, match="1..99"):
        NodeConfig(rt_priority=0)
    assert NodeConfig(spin=1e-3, rt_priority=50).spin == 1e-3
