"""Rerun view of the tele-impedance interface (operator side).

Series (``plots/emg/...``): the raw EMG (the newest sample per operator tick), the envelopes,
the normalized activations and a_cc; 3-D (``operator/arm/...``): the human stiffness
ellipsoid at the hand (shoulder frame, scaled 1e-4 m per N/m, like the robot's).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr

from hitl.feedback import RerunSink, stiffness_ellipsoid


class EmgViz:
    def __init__(
        self, sink: RerunSink, device: Any, hand: Any | None = None, every: int = 5
    ) -> None:
        self.sink = sink
        self.device = device
        self.hand = hand  # optional object with ``hand_in_shoulder`` (the mocap device)
        self.every = every
        self._n = 0

    def log(self, t: float) -> None:
        d, sink = self.device, self.sink
        if not sink.enabled:
            return
        raw = getattr(d, "last_raw", None)
        for i, name in enumerate(("biceps", "triceps")):
            if raw is not None:
                sink.scalar(f"plots/emg/raw/{name}", t, float(raw[i]))
            sink.scalar(f"plots/emg/envelope/{name}", t, float(d.last_envelope[i]))
            sink.scalar(f"plots/emg/activation/{name}", t, float(d.last_activation[i]))
        sink.scalar("plots/emg/a_cc", t, float(d.last_a_cc))
        K = np.asarray(d.last_stiffness, float)
        for i, ax in enumerate("xyz"):
            sink.scalar(f"plots/emg/human_stiffness/k{ax}", t, float(K[i, i]))
        if self._n % self.every == 0:
            centre = np.zeros(3)
            if self.hand is not None and getattr(self.hand, "hand_in_shoulder", None) is not None:
                centre = np.asarray(self.hand.hand_in_shoulder, float)
            hs, q = stiffness_ellipsoid(K)
            sink.log(
                "operator/arm/human_stiffness",
                t,
                rr.Ellipsoids3D(
                    half_sizes=[hs],
                    centers=[centre],
                    quaternions=[q],
                    colors=[[255, 80, 80, 80]],
                    fill_mode="majorwireframe",
                ),
            )
        self._n += 1
        sink.end_frame()
