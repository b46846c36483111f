"""Gesture sources: live (BLE), replay (a raw EMG CSV through the classifier, or a pose-event
CSV ``time,pose``) and synthetic (a scripted gesture sequence, or synthetic EMG through the
classifier).

Every source has ``open()``, ``close()``, ``events_until(t) -> list[GestureCommand]`` (t:
operator time, s; events are stamped on the operator clock) and ``finished``. Replays and
scripts start at the first ``events_until`` call: record time 0 is that operator time.
"""

from __future__ import annotations

import csv
import threading
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from devices.myo.ble import MyoBleLink, MyoEmgReceiver
from devices.myo.classifier import GestureModel, train
from devices.myo.debounce import DebounceConfig, StreamingClassifier
from devices.myo.onboard import ClassifierTracker
from devices.myo.protocol import (
    CLASSIFIER_ENABLED,
    CLASSIFIER_EVENT_CHAR,
    EMG_CHARS,
    EMG_MODE_NONE,
    EMG_MODE_RAW,
    IMU_MODE_NONE,
    SLEEP_NEVER,
    SLEEP_NORMAL,
    UNLOCK_HOLD,
    parse_classifier_event,
    set_mode_command,
    sleep_mode_command,
    unlock_command,
)
from devices.myo.recording import EmgRecording, read_emg_csv
from devices.myo.synthetic import PATTERNS, GestureScript, synthetic_emg
from hitl.commands import GESTURE_POSES, GestureCommand, RejectionCounter


class GestureSource(Protocol):
    rejected: RejectionCounter

    def open(self) -> None: ...
    def close(self) -> None: ...
    def events_until(self, t: float) -> list[GestureCommand]: ...
    @property
    def finished(self) -> bool: ...


class _Timed:
    """Shared start-time handling: record time 0 = the first ``events_until`` call."""

    def __init__(self) -> None:
        self.rejected = RejectionCounter()
        self._t0: float | None = None

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass

    def _start(self, t: float) -> float:
        if self._t0 is None:
            self._t0 = t
        return self._t0


# ------------------------------------------------------------------ pose events
def read_pose_csv(path: str | Path) -> list[tuple[float, str, float]]:
    """``time,pose[,confidence]`` rows (header required): [(time s, pose, confidence)].
    ValueError with the line on a bad row (unknown pose, time not increasing, NaN)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"pose file not found: {p}")
    with p.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if r]
    if not rows or [c.strip() for c in rows[0][:2]] != ["time", "pose"]:
        raise ValueError(f"{p}: first line must be the header time,pose[,confidence]")
    has_conf = len(rows[0]) > 2 and rows[0][2].strip() == "confidence"
    out: list[tuple[float, str, float]] = []
    for i, r in enumerate(rows[1:], start=2):
        try:
            t = float(r[0])
            c = float(r[2]) if has_conf else 1.0
        except (ValueError, IndexError):
            raise ValueError(f"{p}: line {i}: bad time or confidence") from None
        pose = r[1].strip() if len(r) > 1 else ""
        if pose not in GESTURE_POSES:
            raise ValueError(f"{p}: line {i}: {pose!r} is not a Myo pose")
        if not (np.isfinite(t) and np.isfinite(c) and 0.0 <= c <= 1.0):
            raise ValueError(f"{p}: line {i}: time must be finite, confidence in [0, 1]")
        if out and t < out[-1][0]:
            raise ValueError(f"{p}: line {i}: time goes backwards")
        out.append((t, pose, c))
    return out


class PoseEventReplay(_Timed):
    """Replays a pose-event CSV (``hitl myo --out`` writes one). Rest rows emit nothing."""

    def __init__(self, path: str | Path) -> None:
        super().__init__()
        self.events = read_pose_csv(path)
        self._k = 0

    def events_until(self, t: float) -> list[GestureCommand]:
        t0 = self._start(t)
        out = []
        while self._k < len(self.events) and t0 + self.events[self._k][0] <= t:
            te, pose, c = self.events[self._k]
            self._k += 1
            if pose != "rest":
                out.append(GestureCommand(pose, c, t0 + te))
        return out

    @property
    def finished(self) -> bool:
        return self._k >= len(self.events)


class ScriptedGestures(_Timed):
    """A scripted gesture sequence: one event at the onset of every non-rest step."""

    def __init__(self, script: GestureScript) -> None:
        super().__init__()
        self.script = script
        self._events = [(t, p) for t, p in script.onsets() if p != "rest"]
        self._k = 0

    def events_until(self, t: float) -> list[GestureCommand]:
        t0 = self._start(t)
        out = []
        while self._k < len(self._events) and t0 + self._events[self._k][0] <= t:
            te, pose = self._events[self._k]
            self._k += 1
            out.append(GestureCommand(pose, 1.0, t0 + te))
        return out

    @property
    def finished(self) -> bool:
        return self._k >= len(self._events)


# --------------------------------------------------------------- EMG streams
class EmgStreamGestures(_Timed):
    """Raw EMG samples (a record) streamed through the classifier and the debouncer as
    operator time passes."""

    def __init__(
        self, record: EmgRecording, model: GestureModel, debounce: DebounceConfig | None = None
    ) -> None:
        super().__init__()
        if record.x.shape[1] != model.n_channels:
            raise ValueError(f"the record has {record.x.shape[1]} channels, the model wants 8")
        self.record = record
        self.classifier = StreamingClassifier(model, debounce)
        self._k = 0

    def events_until(self, t: float) -> list[GestureCommand]:
        t0 = self._start(t)
        rt = self.record.t - self.record.t[0]
        j = int(np.searchsorted(rt, t - t0, side="right"))
        if j <= self._k:
            return []
        ts, xs = t0 + rt[self._k : j], self.record.x[self._k : j]
        self._k = j
        return self.classifier.push(ts, xs)

    @property
    def finished(self) -> bool:
        return self._k >= len(self.record.t)


def emg_replay(
    path: str | Path,
    model: GestureModel,
    label_map: dict[str, str] | None = None,
    debounce: DebounceConfig | None = None,
) -> EmgStreamGestures:
    """Replay of a raw EMG CSV (``e1,…,e8[,label]``) through ``model``."""
    return EmgStreamGestures(read_emg_csv(path, label_map), model, debounce)


def synthetic_model(seed: int = 1, fs: float = 200.0) -> GestureModel:
    """A model trained on a synthetic calibration run with every pose (its own seed), as a
    user would record one."""
    steps: list[tuple[str, float]] = []
    for pose in PATTERNS:
        if pose != "rest":
            steps += [("rest", 2.0), (pose, 3.0)]
    t, x, lab = synthetic_emg(GestureScript(tuple(steps)), fs, seed)
    return train([EmgRecording(t, x, lab, "synthetic-calibration")])


def synthetic_emg_gestures(
    script: GestureScript,
    model: GestureModel | None = None,
    seed: int = 0,
    debounce: DebounceConfig | None = None,
) -> EmgStreamGestures:
    """Synthetic 8-channel EMG of ``script`` through the classifier (trained on a separate
    synthetic calibration run unless ``model`` is given)."""
    t, x, lab = synthetic_emg(script, seed=seed)
    return EmgStreamGestures(
        EmgRecording(t, x, lab, "synthetic"), model or synthetic_model(seed + 1), debounce
    )


# ------------------------------------------------------------------------- live
class LiveMyoGestures:
    """A Myo over BLE (bleak).

    mode ``onboard``: set mode {EMG none, IMU none, classifier on}; pose events from the
    classifier-event characteristic (:class:`~devices.myo.onboard.ClassifierTracker`).
    mode ``emg``: set mode {EMG raw, IMU none, classifier on} (the classifier only for the arm
    sync state); the 4 EMG characteristics feed the project's ``model``.
    unlock ``hold``: ``unlock hold`` at connect and after every arm sync; ``none``: the user
    unlocks the armband with its own gesture, poses while locked are dropped.
    clock: operator clock (s), stamps the indications and the first EMG sample.
    """

    def __init__(
        self,
        address: str,
        clock: Callable[[], float],
        *,
        mode: str = "onboard",
        model: GestureModel | None = None,
        unlock: str = "hold",
        debounce: DebounceConfig | None = None,
        client_factory: Callable[[str], Any] | None = None,
        timeout: float = 20.0,
    ) -> None:
        if mode not in ("onboard", "emg"):
            raise ValueError(f"Myo mode {mode!r} is not onboard or emg")
        if mode == "emg" and model is None:
            raise ValueError("Myo mode emg needs a gesture model (hitl calibrate myo)")
        if unlock not in ("hold", "none"):
            raise ValueError(f"unlock policy {unlock!r} is not hold or none")
        self.rejected = RejectionCounter()
        self.clock = clock
        self.mode = mode
        self.unlock = unlock
        deb = debounce or DebounceConfig()
        self.tracker = ClassifierTracker(
            gate_sync=mode == "onboard",
            refractory_s=deb.refractory_s,
            on_sync=self._on_sync if unlock == "hold" else None,
            rejected=self.rejected,
        )
        self._lock = threading.Lock()
        self._events: deque[GestureCommand] = deque()
        self.indications = 0
        subs: dict[str, Callable[[Any, bytearray], None]] = {
            CLASSIFIER_EVENT_CHAR: self.handle_classifier
        }
        self.receiver: MyoEmgReceiver | None = None
        self.classifier: StreamingClassifier | None = None
        if mode == "emg" and model is not None:
            self.receiver = MyoEmgReceiver(clock)
            self.classifier = StreamingClassifier(model, deb)
            subs.update({u: self.receiver.handle_notification for u in EMG_CHARS})
        emg = EMG_MODE_RAW if mode == "emg" else EMG_MODE_NONE
        setup = [
            sleep_mode_command(SLEEP_NEVER),
            set_mode_command(emg, IMU_MODE_NONE, CLASSIFIER_ENABLED),
        ]
        if unlock == "hold":
            setup.append(unlock_command(UNLOCK_HOLD))
        self.link = MyoBleLink(
            address,
            setup=setup,
            teardown=[
                set_mode_command(EMG_MODE_NONE, IMU_MODE_NONE, 0),
                sleep_mode_command(SLEEP_NORMAL),
            ],
            subscriptions=subs,
            client_factory=client_factory,
            timeout=timeout,
        )

    def _on_sync(self) -> None:
        self.link.send(unlock_command(UNLOCK_HOLD))

    def handle_classifier(self, sender: Any, data: bytes | bytearray) -> None:
        """bleak callback for the classifier-event characteristic (never raises)."""
        t = float(self.clock())
        try:
            ev = parse_classifier_event(data)
        except ValueError:
            with self._lock:
                self.rejected.add("malformed")
            return
        with self._lock:
            self.indications += 1
            if self.mode == "emg" and ev.pose is not None:
                return  # the project's classifier decides the poses
            out = self.tracker.handle(ev, t)
            if out is not None:
                self._events.append(out)

    def open(self) -> None:
        self.link.open()

    def close(self) -> None:
        self.link.close()

    def events_until(self, t: float) -> list[GestureCommand]:
        out: list[GestureCommand] = []
        if self.receiver is not None and self.classifier is not None:
            ts, xs = self.receiver.read_until(t)
            for k, v in self.receiver.rejected.items():
                self.rejected.counts[f"emg_{k}"] = v
            events = self.classifier.push(ts, xs)
            with self._lock:
                wearing = self.tracker.wearing
            if not wearing and events:
                for _ in events:
                    self.rejected.add("arm_unsynced")
                events = []
            out.extend(events)
        with self._lock:
            while self._events and self._events[0].stamp <= t:
                out.append(self._events.popleft())
        out.sort(key=lambda e: e.stamp)
        return out

    @property
    def finished(self) -> bool:
        return False
