"""Synthetic Myo data for end-to-end tests: scripted gesture sequences, and 8-channel raw EMG
with gesture-specific channel patterns.

Each pose activates the eight pods with its own amplitude pattern (counts, standard deviation of
a 20–90 Hz band-limited Gaussian signal): roughly, wave_in the flexor side (pods 0–2), wave_out
the extensor side (pods 4–6), fist all pods, fingers_spread pods 3–5 and 7, double_tap a short
burst on every pod. Rest is 2-count noise. Samples are rounded and clipped to int8, as a Myo
sends them. The patterns are made up to be separable, not measured.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from hitl.commands import GESTURE_POSES

F = NDArray[np.float64]

PATTERNS: dict[str, tuple[float, ...]] = {
    "rest": (2, 2, 2, 2, 2, 2, 2, 2),
    "fist": (40, 45, 40, 30, 35, 30, 30, 35),
    "wave_in": (45, 40, 35, 8, 4, 4, 6, 12),
    "wave_out": (5, 4, 8, 12, 45, 40, 35, 8),
    "fingers_spread": (6, 8, 10, 35, 30, 35, 6, 30),
    "double_tap": (25, 25, 25, 25, 25, 25, 25, 25),
}


@dataclass(frozen=True)
class GestureScript:
    """A scripted sequence: ``steps`` of (pose, duration s), played in order from t = 0."""

    steps: tuple[tuple[str, float], ...]

    def __post_init__(self) -> None:
        for pose, d in self.steps:
            if pose not in GESTURE_POSES:
                raise ValueError(f"script pose {pose!r} is not a Myo pose")
            if not (np.isfinite(d) and d > 0):
                raise ValueError(f"script step duration {d} must be > 0")

    @property
    def duration(self) -> float:
        return float(sum(d for _, d in self.steps))

    def onsets(self) -> list[tuple[float, str]]:
        """(start time s, pose) of every step."""
        out, t = [], 0.0
        for pose, d in self.steps:
            out.append((t, pose))
            t += d
        return out

    def pose_at(self, t: F) -> NDArray[np.str_]:
        ends = np.cumsum([d for _, d in self.steps])
        k = np.minimum(np.searchsorted(ends, np.asarray(t), side="right"), len(self.steps) - 1)
        return np.array([self.steps[i][0] for i in k], dtype=np.str_)

    @classmethod
    def parse(cls, text: str) -> GestureScript:
        """``"rest:1,fist:1.5,rest:1"`` -> a script."""
        steps = []
        for part in text.split(","):
            pose, sep, d = part.partition(":")
            if not sep:
                raise ValueError(f"script step {part!r} is not POSE:SECONDS")
            try:
                steps.append((pose.strip(), float(d)))
            except ValueError:
                raise ValueError(f"script step {part!r}: duration is not a number") from None
        return cls(tuple(steps))


DEFAULT_SCRIPT = GestureScript(
    (
        ("rest", 1.0),
        ("double_tap", 0.6),
        ("rest", 1.5),
        ("wave_in", 1.0),
        ("rest", 1.5),
        ("fist", 1.0),
        ("rest", 1.5),
        ("wave_out", 1.0),
        ("rest", 1.5),
        ("fist", 1.0),
        ("rest", 1.0),
    )
)
"""The co-carrying sequence of thesis Fig. 4.6: call, arm priority, grasp, base priority,
release."""


def synthetic_emg(
    script: GestureScript,
    fs: float = 200.0,
    seed: int = 0,
    patterns: dict[str, tuple[float, ...]] | None = None,
) -> tuple[F, F, NDArray[np.str_]]:
    """(t (n,) s, x (n, 8) int8-valued counts, labels (n,)) for ``script``."""
    patterns = patterns or PATTERNS
    rng = np.random.default_rng(seed)
    n = int(round(script.duration * fs))
    t = np.arange(n) / fs
    labels = script.pose_at(t)
    sos = signal.butter(4, [20.0, min(90.0, 0.45 * fs)], btype="bandpass", fs=fs, output="sos")
    noise = signal.sosfilt(sos, rng.standard_normal((n + 200, 8)), axis=0)[200:]
    noise /= noise.std(axis=0)
    amp = np.array([patterns[str(p)] for p in labels], dtype=float)
    # smooth the amplitude so that a pose change ramps over ~50 ms, like a muscle
    k = max(1, int(0.05 * fs))
    amp = signal.lfilter(np.ones(k) / k, [1.0], amp, axis=0)
    x = np.clip(np.round(amp * noise * (1 + 0.1 * rng.standard_normal((n, 1)))), -128, 127)
    return t, x, labels


def pose_sequence(steps: Sequence[tuple[str, float]]) -> GestureScript:
    return GestureScript(tuple(steps))
