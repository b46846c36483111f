"""From per-window classifications to gesture events: one gesture yields one event.

:class:`GestureDebouncer` keeps the last ``votes`` window decisions. The vote's winner becomes
the debounced pose when it holds at least ``min_fraction`` of the votes and its windows' mean
posterior is at least ``threshold``; otherwise the debounced pose stays as it was. An event is
emitted when the debounced pose changes to a non-rest pose, unless the last event was less than
``refractory_s`` ago (the change is then taken silently: holding the pose afterwards emits
nothing). Holding a fist for 3 s is one event; fist, rest, fist (past the refractory period)
is two. :class:`StreamingClassifier` windows a live sample stream (causally: each window is
decided at its last sample) and feeds the debouncer.
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from devices.myo.classifier import GestureModel
from devices.myo.features import extract
from hitl.commands import GestureCommand

F = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class DebounceConfig:
    """votes: windows in the majority vote (1..50; 5 windows = 250 ms at a 50 ms step).
    min_fraction: share of the votes the winner needs (0.5..1). threshold: mean posterior of
    the winner's windows (0..1). refractory_s: s after an event in which no other event is
    emitted (>= 0). rest: the pose that is "no gesture"."""

    votes: int = 5
    min_fraction: float = 0.6
    threshold: float = 0.7
    refractory_s: float = 1.0
    rest: str = "rest"

    def __post_init__(self) -> None:
        if not 1 <= self.votes <= 50:
            raise ValueError(f"votes {self.votes} outside [1, 50]")
        if not 0.5 <= self.min_fraction <= 1.0:
            raise ValueError(f"min_fraction {self.min_fraction} outside [0.5, 1]")
        if not 0.0 <= self.threshold <= 1.0:
            raise ValueError(f"threshold {self.threshold} outside [0, 1]")
        if not (np.isfinite(self.refractory_s) and self.refractory_s >= 0.0):
            raise ValueError("refractory_s must be >= 0")


class GestureDebouncer:
    """See the module docstring. :meth:`push` takes one window decision (time s, pose,
    posterior) and returns the event it triggers, or None."""

    def __init__(self, config: DebounceConfig | None = None) -> None:
        self.config = config or DebounceConfig()
        self._votes: deque[tuple[str, float]] = deque(maxlen=self.config.votes)
        self.current = self.config.rest
        self._last_event = -np.inf
        self.suppressed = 0

    def push(self, t: float, pose: str, confidence: float) -> GestureCommand | None:
        cfg = self.config
        self._votes.append((pose, float(confidence)))
        winner, count = Counter(p for p, _ in self._votes).most_common(1)[0]
        if count < cfg.min_fraction * cfg.votes:
            return None
        conf = float(np.mean([c for p, c in self._votes if p == winner]))
        if conf < cfg.threshold or winner == self.current:
            return None
        self.current = winner
        if winner == cfg.rest:
            return None
        if t - self._last_event < cfg.refractory_s:
            self.suppressed += 1
            return None
        self._last_event = t
        return GestureCommand(winner, min(1.0, conf), t)


class StreamingClassifier:
    """Causal windowing of a live or replayed sample stream through a :class:`GestureModel`.

    :meth:`push` takes samples (times (n,) s, values (n, 8)) in order and returns the events
    of the windows completed by them. ``last`` holds the latest window decision (t, pose,
    posterior)."""

    def __init__(self, model: GestureModel, debounce: DebounceConfig | None = None) -> None:
        self.model = model
        self.debouncer = GestureDebouncer(debounce)
        w = model.window
        self._buf_t = np.zeros(0)
        self._buf_x = np.zeros((0, model.n_channels))
        self._next = w.window - 1  # index (in the buffer) of the next window's last sample
        self.last: tuple[float, str, float] | None = None
        self.windows = 0

    def push(self, t: F, x: F) -> list[GestureCommand]:
        t = np.asarray(t, dtype=np.float64)
        x = np.asarray(x, dtype=np.float64).reshape(len(t), self.model.n_channels)
        if len(t) == 0:
            return []
        self._buf_t = np.concatenate([self._buf_t, t])
        self._buf_x = np.concatenate([self._buf_x, x])
        w = self.model.window
        out: list[GestureCommand] = []
        n = len(self._buf_t)
        if self._next < n:
            first = self._next - (w.window - 1)
            _, feats = extract(self._buf_x[first:], w)
            idx, conf = self.model.predict(feats)
            ends = first + w.window - 1 + np.arange(len(idx)) * w.step
            for e, i, c in zip(ends, idx, conf, strict=True):
                te = float(self._buf_t[e])
                pose = self.model.classes[int(i)]
                self.last = (te, pose, float(c))
                self.windows += 1
                ev = self.debouncer.push(te, pose, float(c))
                if ev is not None:
                    out.append(ev)
            self._next = int(ends[-1]) + w.step
        keep = self._next - (w.window - 1)  # first sample the next window needs
        if keep > 0:
            self._buf_t, self._buf_x = self._buf_t[keep:], self._buf_x[keep:]
            self._next -= keep
        return out
