"""A fault-test operator process: ``hitl operator --device scripted`` whose start is gated.

It imports everything, prints ``ready``, and waits for a line on stdin before it opens its
Zenoh session, so that a test can start the next trial's process while the current trial is
still being observed (the imports take about a second). Then it runs the spine's scripted
operator (:class:`devices.scripted.ScriptedOperator`, its script compressed so that the base
drives at up to 0.4 m/s within 3 s) through :class:`hitl.operator.OperatorNode` exactly as
``hitl operator`` does, and prints ``running`` once the robot is alive.

    python tests/safety/_operator_proc.py --connect ENDPOINT --node ID [--realtime-factor X]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from devices.scripted import DemoScript, ScriptedOperator  # noqa: E402
from hitl.bus import Bus, BusConfig  # noqa: E402
from hitl.operator import OperatorConfig, OperatorNode  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--connect", required=True)
    p.add_argument("--node", default="operator")
    p.add_argument("--robot", default="moca")
    p.add_argument("--realtime-factor", type=float, default=1.0)
    p.add_argument("--no-gate", action="store_true", help="start at once (no stdin line)")
    p.add_argument("--drive", type=float, default=0.6, help="m the base drives (sign: +-x)")
    args = p.parse_args()
    print("ready", flush=True)
    if not args.no_gate and not sys.stdin.readline():
        return 1
    bus = Bus(BusConfig.client_default(args.connect), robot=args.robot, node=args.node)
    # the demo script, faster: the base drives `drive` m in 0.2..3 s (peak 0.4 m/s for 0.6 m)
    script = DemoScript(
        drive=args.drive,
        drive_start=0.2,
        drive_end=3.0,
        reach_start=3.0,
        reach_end=5.0,
        k_start=5.0,
        k_end=8.0,
        duration=8.0,
    )
    dev = ScriptedOperator(script)
    node = OperatorNode(bus, [dev], OperatorConfig(realtime_factor=args.realtime_factor))
    if not node.robot_alive.wait(30.0):
        print("no robot", flush=True)
        return 2
    print("running", flush=True)
    dev.connect()
    node.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
