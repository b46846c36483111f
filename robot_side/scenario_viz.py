"""Rerun view of the manipulation scenarios (issue 4 §6, §8; issue 10 §7): the robot
(:class:`RobotViz`) plus the scenario's own series under ``plots/...``: door angle, door-base
distance and contact force, tool contact forces, base displacement, the pallet jack's error
and steering.

The scenario series get their own time-series views: the blueprint of
:func:`scenario_blueprint` (the default one plus a "scenario" column) is sent once when the
view is created.
"""

from __future__ import annotations

from typing import Any

import rerun.blueprint as rrb

from hitl.feedback import RerunSink
from robot_side.core import RobotSnapshot
from robot_side.viz import RobotViz


def scenario_blueprint() -> rrb.Blueprint:
    """3-D view, the robot's standard plots and the scenario's plots side by side."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="MOCA", origin="world"),
            rrb.Vertical(
                rrb.TimeSeriesView(name="F_ext (N)", origin="plots/force"),
                rrb.TimeSeriesView(name="stiffness diagonal (N/m)", origin="plots/stiffness"),
                rrb.TimeSeriesView(name="base velocity (m/s, rad/s)", origin="plots/base_velocity"),
                rrb.TimeSeriesView(name="EE tracking error (m)", origin="plots/tracking"),
                rrb.TimeSeriesView(name="priority η, preset", origin="plots/priority"),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(name="door angle (deg)", origin="plots/door/angle"),
                rrb.TimeSeriesView(name="door-base (m, N)", origin="plots/door/base"),
                rrb.TimeSeriesView(name="contact forces (N)", origin="plots/contact"),
                rrb.TimeSeriesView(name="base displacement (m, rad)", origin="plots/base"),
                rrb.TimeSeriesView(name="cart: error (m), steering (rad)", origin="plots/cart"),
                rrb.TimeSeriesView(name="τ_v^ext (N, N m)", origin="plots/base_external"),
            ),
            column_shares=[3, 2, 2],
        ),
        collapse_panels=True,
    )


class ScenarioViz:
    """Logs the robot (via :class:`RobotViz`) and named scenario scalars at each sample."""

    def __init__(self, sink: RerunSink, world: Any) -> None:
        self.sink = sink
        self.robot = RobotViz(sink, world)
        if sink.enabled and sink.rec is not None:
            sink.rec.send_blueprint(scenario_blueprint(), make_active=True, make_default=True)

    def log(self, snapshot: RobotSnapshot, series: dict[str, float]) -> None:
        """``series`` maps entity paths below ``plots/`` (e.g. ``door/angle/deg``) to values."""
        if not self.sink.enabled:
            return
        t = snapshot.t
        for path, value in series.items():
            self.sink.scalar(f"plots/{path}", t, value)
        self.robot.log(snapshot)  # ends the frame

    def close(self) -> None:
        self.sink.close()
