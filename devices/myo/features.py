"""Windowed time-domain EMG features for gesture classification (Hudgins et al. 1993;
Phinyomark et al. 2012): per channel, over each window,

* MAV = (1/W) Σ |x_i|                          (mean absolute value, counts)
* RMS = sqrt((1/W) Σ x_i²)                     (counts)
* WL  = Σ |x_{i+1} − x_i|                      (waveform length, counts)
* ZC  = #{i : x_i x_{i+1} < 0 and |x_i − x_{i+1}| ≥ zc_threshold}     (zero crossings)
* SSC = #{i : (x_i − x_{i−1})(x_i − x_{i+1}) ≥ ssc_threshold}         (slope-sign changes)

Windows of 200 ms every 50 ms (40 and 10 samples at the Myo's 200 Hz). A window is stamped
with its last sample's time: a live classifier decides at that instant, from the past only.
The feature vector is feature-major: [MAV c0..c7, RMS c0..c7, WL ..., ZC ..., SSC ...].
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

F = NDArray[np.float64]

FEATURES: tuple[str, ...] = ("mav", "rms", "wl", "zc", "ssc")


@dataclass(frozen=True, kw_only=True)
class WindowConfig:
    """fs: sample rate (Hz, 1..10000). window_s, step_s: window length and step (s, > 0,
    step ≤ window). zc_threshold (counts ≥ 0) and ssc_threshold (counts² ≥ 0): noise
    thresholds of the zero-crossing and slope-sign-change counts."""

    fs: float = 200.0
    window_s: float = 0.2
    step_s: float = 0.05
    zc_threshold: float = 1.0
    ssc_threshold: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.fs) and 1.0 <= self.fs <= 10000.0):
            raise ValueError(f"fs {self.fs} Hz is outside [1, 10000]")
        if not (0.0 < self.step_s <= self.window_s):
            raise ValueError("need 0 < step_s <= window_s")
        if self.window < 3:
            raise ValueError(f"a window of {self.window_s} s at {self.fs} Hz has < 3 samples")
        if self.zc_threshold < 0 or self.ssc_threshold < 0:
            raise ValueError("feature thresholds must be >= 0")

    @property
    def window(self) -> int:
        """Window length in samples."""
        return int(round(self.window_s * self.fs))

    @property
    def step(self) -> int:
        """Step in samples."""
        return max(1, int(round(self.step_s * self.fs)))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def window_features(windows: F, cfg: WindowConfig) -> F:
    """Features of windows shaped (m, W, C) -> (m, 5 C)."""
    w = np.asarray(windows, dtype=np.float64)
    if w.ndim != 3:
        raise ValueError("windows must be (m, W, C)")
    mav = np.mean(np.abs(w), axis=1)
    rms = np.sqrt(np.mean(w * w, axis=1))
    d = np.diff(w, axis=1)
    wl = np.sum(np.abs(d), axis=1)
    zc = np.sum((w[:, :-1] * w[:, 1:] < 0) & (np.abs(d) >= cfg.zc_threshold), axis=1)
    ssc = np.sum((w[:, 1:-1] - w[:, :-2]) * (w[:, 1:-1] - w[:, 2:]) >= cfg.ssc_threshold, axis=1)
    return np.concatenate([mav, rms, wl, zc.astype(float), ssc.astype(float)], axis=1)


def window_starts(n: int, cfg: WindowConfig) -> NDArray[np.int64]:
    """First-sample indices of the complete windows of an n-sample record."""
    if n < cfg.window:
        return np.zeros(0, dtype=np.int64)
    return np.arange(0, n - cfg.window + 1, cfg.step, dtype=np.int64)


def extract(x: F, cfg: WindowConfig) -> tuple[NDArray[np.int64], F]:
    """(window start indices (m,), features (m, 5 C)) of a record x (n, C)."""
    x = np.asarray(x, dtype=np.float64)
    starts = window_starts(len(x), cfg)
    if len(starts) == 0:
        return starts, np.zeros((0, len(FEATURES) * x.shape[1]))
    view = sliding_window_view(x, cfg.window, axis=0)[starts]  # (m, C, W)
    return starts, window_features(np.swapaxes(view, 1, 2), cfg)
