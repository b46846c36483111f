"""Rerun view of the locomotion interface (operator side).

Entities (``operator/...`` 3-D in the mocap ground frame, ``plots/operator/...`` series):
the skeleton keypoints, the CoM and its ground projection, the estimated CoP, the measured
CoP (force plates of a replayed file, or the synthetic operator's physical CoP), the support
polygon and the dead-zone, the ΔC_P arrow and τ_v (base frame, N). The base velocity it
produces is in the robot's recording (``plots/base_velocity``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr

from hitl.feedback import RerunSink


def _closed(poly: np.ndarray, z: float = 0.001) -> np.ndarray:
    p = np.asarray(poly, float)
    if len(p) == 0:
        return np.zeros((0, 3))
    p = np.vstack([p, p[:1]])
    return np.column_stack([p, np.full(len(p), z)])


class MocapViz:
    """Logs a mocap device's latest pipeline result every call (the operator's rate)."""

    def __init__(self, sink: RerunSink, device: Any, every: int = 2) -> None:
        self.sink = sink
        self.device = device
        self.every = every
        self._n = 0
        self._measured: np.ndarray | None = None
        trial = getattr(device, "trial", None)
        if trial is not None and getattr(trial, "plates", None):
            _, self._measured = trial.plate_force_at_frames()

    def _measured_cop(self) -> np.ndarray | None:
        frame = getattr(self.device, "last_frame", None)
        if frame is not None:  # synthetic operator: physical CoP from contact forces
            return np.asarray(frame.cop, float)
        if self._measured is not None:
            i = max(0, min(len(self._measured) - 1, getattr(self.device, "_i", 1) - 1))
            c = self._measured[i]
            return c if np.all(np.isfinite(c)) else None
        return None

    def log(self, t: float) -> None:
        r = getattr(self.device, "last_result", None)
        sink = self.sink
        if r is None or not sink.enabled:
            return
        for i, ax in enumerate("xy"):
            sink.scalar(f"plots/operator/tau_v/{ax}", t, float(r.tau_base[i]))
            sink.scalar(f"plots/operator/delta_cop/{ax}", t, float(r.delta_base[i]))
            sink.scalar(f"plots/operator/cop/{ax}", t, float(r.cop[i]))
        meas = self._measured_cop()
        if meas is not None:
            for i, ax in enumerate("xy"):
                sink.scalar(f"plots/operator/cop_measured/{ax}", t, float(meas[i]))
        if self._n % self.every == 0:
            kp = getattr(self.device, "_last_keypoints", None)
            if kp:
                pts = np.array([v for v in kp.values() if np.all(np.isfinite(v))])
                sink.log(
                    "operator/skeleton", t, rr.Points3D(pts, radii=0.012, colors=[[200, 200, 200]])
                )
            com = np.asarray(r.com, float)
            sink.log(
                "operator/com",
                t,
                rr.Points3D(
                    np.array([com, [com[0], com[1], 0.0]]),
                    radii=0.02,
                    colors=[[255, 200, 0], [255, 200, 0]],
                ),
            )
            sink.log(
                "operator/cop_estimate",
                t,
                rr.Points3D([[*r.cop, 0.0]], radii=0.015, colors=[[30, 120, 255]]),
            )
            if meas is not None:
                sink.log(
                    "operator/cop_measured",
                    t,
                    rr.Points3D([[*meas, 0.0]], radii=0.015, colors=[[220, 30, 30]]),
                )
            sink.log(
                "operator/support_polygon",
                t,
                rr.LineStrips3D([_closed(r.polygon)], colors=[[120, 200, 120]]),
            )
            sink.log(
                "operator/dead_zone",
                t,
                rr.LineStrips3D([_closed(r.dead_zone)], colors=[[255, 140, 0]]),
            )
            d = np.asarray(r.delta, float)
            sink.log(
                "operator/delta_cop",
                t,
                rr.Arrows3D(
                    vectors=[[d[0], d[1], 0.0]],
                    origins=[[r.cop[0] - d[0], r.cop[1] - d[1], 0.0]],
                    colors=[[220, 30, 220]],
                ),
            )
        self._n += 1
        sink.end_frame()
