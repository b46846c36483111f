"""Rerun feedback: one recording stream, a blueprint built once, batched time series.

Entity layout (namespaced): ``world/...`` 3-D scene (robot bodies, EE target vs actual, F_ext
arrow, stiffness ellipsoids), ``plots/...`` time series (forces, stiffness diagonal, base
velocity, mode, rejections). Everything is on the ``sim_time`` timeline (s of the robot's
clock). Time series and body transforms are buffered and sent as columns
(``rr.send_columns``) every ``flush_every`` frames, so logging does not slow the loop.

Output: ``--save FILE.rrd`` (a file), ``--spawn`` (start a viewer), ``--rerun-url URL``
(stream to a running viewer, e.g. ``rerun+http://127.0.0.1:9876/proxy``), ``--headless``
(no viewer and no file: logging off).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

TIMELINE = "sim_time"


@dataclass(kw_only=True)
class RerunOptions:
    save: str | None = None
    spawn: bool = False
    url: str | None = None
    headless: bool = False

    @property
    def enabled(self) -> bool:
        return not self.headless and bool(self.save or self.spawn or self.url)


def add_cli_flags(parser: Any) -> None:
    g = parser.add_argument_group("rerun")
    g.add_argument("--save", metavar="FILE.rrd", default=None, help="write a Rerun recording")
    g.add_argument("--spawn", action="store_true", help="start a Rerun viewer")
    g.add_argument("--rerun-url", metavar="URL", default=None, help="stream to a running viewer")
    g.add_argument("--headless", action="store_true", help="no viewer, no Rerun output")


def options_from_args(args: Any) -> RerunOptions:
    return RerunOptions(
        save=args.save, spawn=args.spawn, url=args.rerun_url, headless=args.headless
    )


def default_blueprint() -> rrb.Blueprint:
    """The live view and the exported recordings share this blueprint: a robot tab (MOCA in
    3-D, forces, stiffness, base velocity, tracking, status) and an operator tab (skeleton,
    CoP, support polygon and dead-zone; virtual torques; EMG and co-contraction)."""
    robot = rrb.Horizontal(
        rrb.Spatial3DView(name="MOCA", origin="world"),
        rrb.Vertical(
            rrb.TimeSeriesView(name="F_ext (N)", origin="plots/force"),
            rrb.TimeSeriesView(name="stiffness diagonal (N/m)", origin="plots/stiffness"),
            rrb.TimeSeriesView(name="base velocity (m/s, rad/s)", origin="plots/base_velocity"),
            rrb.TimeSeriesView(name="EE tracking error (m)", origin="plots/tracking"),
            rrb.TimeSeriesView(name="mode / status", origin="plots/status"),
            rrb.TimeSeriesView(name="priority η, preset", origin="plots/priority"),
        ),
        column_shares=[3, 2],
        name="robot",
    )
    operator = rrb.Horizontal(
        rrb.Spatial3DView(name="operator", origin="operator"),
        rrb.Vertical(
            rrb.TimeSeriesView(name="CoP, ΔC_P (m), τ_v (N)", origin="plots/operator"),
            rrb.TimeSeriesView(name="EMG, a_cc, human stiffness", origin="plots/emg"),
            rrb.TimeSeriesView(name="scenario", origin="plots/scenario"),
        ),
        column_shares=[3, 2],
        name="operator",
    )
    return rrb.Blueprint(rrb.Tabs(robot, operator), collapse_panels=True)


class RerunSink:
    """A Rerun recording stream with batched time series and transforms."""

    def __init__(
        self,
        options: RerunOptions,
        app_id: str = "hitl",
        flush_every: int = 50,
        recording_id: str | None = None,
    ) -> None:
        self.options = options
        self.enabled = options.enabled
        self.flush_every = flush_every
        self._times: list[float] = []
        self._scalars: dict[str, list[float]] = defaultdict(list)
        self._scalar_times: dict[str, list[float]] = defaultdict(list)
        self._tf: dict[str, tuple[list[float], list[np.ndarray], list[np.ndarray]]] = {}
        self._frames = 0
        self.rec: rr.RecordingStream | None = None
        if not self.enabled:
            return
        self.rec = rr.RecordingStream(app_id, recording_id=recording_id)
        bp = default_blueprint()
        sinks: list[Any] = []
        if options.spawn:
            rr.spawn(connect=False)  # a viewer process listening on the default gRPC port
            sinks.append(rr.GrpcSink())
        elif options.url:
            sinks.append(rr.GrpcSink(options.url))
        if options.save:
            Path(options.save).parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(options.save))
        self.rec.set_sinks(*sinks, default_blueprint=bp)
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    # --------------------------------------------------------------- static
    def log_static(self, path: str, archetype: Any) -> None:
        if self.rec is not None:
            self.rec.log(path, archetype, static=True)

    # ------------------------------------------------------------ per frame
    def scalar(self, path: str, t: float, value: float) -> None:
        if self.rec is None:
            return
        self._scalar_times[path].append(t)
        self._scalars[path].append(float(value))

    def transform(self, path: str, t: float, pos: np.ndarray, quat_xyzw: np.ndarray) -> None:
        if self.rec is None:
            return
        ts, ps, qs = self._tf.setdefault(path, ([], [], []))
        ts.append(t)
        ps.append(np.asarray(pos, dtype=np.float32))
        qs.append(np.asarray(quat_xyzw, dtype=np.float32))

    def log(self, path: str, t: float, archetype: Any) -> None:
        """Immediate (unbatched) logging, for decimated shapes such as arrows and ellipsoids."""
        if self.rec is None:
            return
        self.rec.set_time(TIMELINE, duration=t)
        self.rec.log(path, archetype)

    def end_frame(self) -> None:
        self._frames += 1
        if self._frames % self.flush_every == 0:
            self.flush()

    def flush(self) -> None:
        if self.rec is None:
            return
        for path, vals in self._scalars.items():
            if vals:
                self.rec.send_columns(
                    path,
                    indexes=[rr.TimeColumn(TIMELINE, duration=self._scalar_times[path])],
                    columns=rr.Scalars.columns(scalars=vals),
                )
                vals.clear()
                self._scalar_times[path].clear()
        for path, (ts, ps, qs) in self._tf.items():
            if ts:
                self.rec.send_columns(
                    path,
                    indexes=[rr.TimeColumn(TIMELINE, duration=ts)],
                    columns=rr.Transform3D.columns(
                        translation=np.stack(ps), quaternion=np.stack(qs)
                    ),
                )
                ts.clear()
                ps.clear()
                qs.clear()

    def close(self) -> None:
        if self.rec is None:
            return
        self.flush()
        # a dead viewer must not hang the process: bounded flush, then drop the sinks
        try:
            self.rec.flush(timeout_sec=5.0)
        except RuntimeError as exc:  # an unreachable viewer: the file sink is still written
            import sys

            print(f"hitl: Rerun viewer unreachable, live view dropped ({exc})", file=sys.stderr)
        self.rec.disconnect()
        self.rec = None


def stiffness_ellipsoid(k3: np.ndarray, scale: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """Half sizes (m) and quaternion (xyzw) of the ellipsoid of a 3x3 SPD stiffness.

    Axes along K's eigenvectors, half sizes ``scale`` x eigenvalue (default 0.1 m per 1000 N/m).
    """
    w, u = np.linalg.eigh(0.5 * (k3 + k3.T))
    if np.linalg.det(u) < 0:
        u[:, 0] = -u[:, 0]
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(u).as_quat()  # xyzw
    return np.maximum(w, 1e-6) * scale, q
