"""F/T handle sources. Each yields decoded samples (:class:`~hitl.ftcan.WrenchSample`,
:class:`~hitl.ftcan.SwitchSample`) stamped on the operator clock via ``samples_until(t)``.

* :class:`BusSamples` (live): any python-can bus (``socketcan`` ``can0``, ``virtual``, ``pcan``
  ...). A ``can.Notifier`` thread receives the frames and stamps each with the operator clock at
  receipt; the shared decoder (:mod:`hitl.ftcan`) turns them into samples.
* :class:`LogSamples` (replay): a CAN log (``.log``, ``.asc``, ``.blf``) through the same
  decoder, on the log's time base shifted to the first poll (``speed`` scales it).
* :class:`MatSamples` (replay): the Panda co-manipulation recordings (``.mat``: a struct array
  ``symbol_data`` with fields ``pos``, ``vel``, ``F``, each 3 × T), the force ``F`` as the
  sensor's (no torque in the data), at ``rate_hz`` (1 kHz, inferred, not stated upstream);
  clamped from the start (the human guides throughout).
* :class:`ScriptedSamples` (synthetic): a scripted wrench and clamp state, encoded into real
  frames by the protocol's encoder (plus the push-switch frame every 20 ms and on change) and
  decoded again: the synthetic path runs the same decoder as a real bus.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import can
import numpy as np
from numpy.typing import NDArray

from hitl.commands import RejectionCounter
from hitl.ftcan import (
    AtiEncoder,
    FtCanDecoder,
    Jr3Encoder,
    Sample,
    SwitchEncoder,
    SwitchSample,
    WrenchSample,
)
from hitl.ftcan.logs import CanLog

F = NDArray[np.float64]


class SampleSource(Protocol):
    rejected: RejectionCounter
    has_switch: bool

    def open(self) -> None: ...
    def close(self) -> None: ...
    def samples_until(self, t: float) -> list[Sample]: ...
    @property
    def finished(self) -> bool: ...


def _restamp(s: Sample, t: float) -> Sample:
    if isinstance(s, WrenchSample):
        return WrenchSample(t, s.wrench, s.counter)
    return SwitchSample(t, s.clamped, s.counter)


class BusSamples:
    """Live frames from a python-can bus (see the module docstring). ``bus`` is owned: closed
    at :meth:`close`."""

    has_switch = True

    def __init__(self, bus: can.BusABC, decoder: FtCanDecoder, clock: Callable[[], float]) -> None:
        self.bus = bus
        self.decoder = decoder
        self.rejected = decoder.rejected
        self.clock = clock
        self._lock = threading.Condition()
        self._buf: deque[Sample] = deque()
        self._notifier: can.Notifier | None = None
        self.received = 0

    def on_message_received(self, msg: can.Message) -> None:
        """python-can listener callback (the notifier's thread): decode and buffer."""
        t = float(self.clock())
        with self._lock:
            self.received += 1
            s = self.decoder.feed(msg)
            if s is not None:
                self._buf.append(_restamp(s, t))
            self._lock.notify_all()

    def wait_received(self, n: int, timeout: float) -> bool:
        """Block until ``n`` frames have been received in all (or ``timeout`` s)."""
        with self._lock:
            return self._lock.wait_for(lambda: self.received >= n, timeout)

    def open(self) -> None:
        self._notifier = can.Notifier(self.bus, [self.on_message_received], timeout=0.01)

    def close(self) -> None:
        if self._notifier is not None:
            self._notifier.stop()
            self._notifier = None
        self.bus.shutdown()

    def samples_until(self, t: float) -> list[Sample]:
        out: list[Sample] = []
        with self._lock:
            while self._buf and self._buf[0].t <= t:
                out.append(self._buf.popleft())
        return out

    @property
    def finished(self) -> bool:
        return False


def open_bus(interface: str, channel: str, bitrate: int | None = None) -> can.BusABC:
    """A python-can bus (``interface``: socketcan, virtual, pcan, kvaser, slcan ...)."""
    kw: dict[str, Any] = {"interface": interface, "channel": channel}
    if bitrate is not None:
        kw["bitrate"] = bitrate
    try:
        return can.Bus(**kw)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise OSError(f"cannot open CAN {interface} {channel}: {exc}") from None


class _TimedReplay:
    """Samples on a record time base; record time ``t_first`` maps to the first poll."""

    def __init__(self, samples: Sequence[Sample], speed: float = 1.0) -> None:
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"replay speed {speed} must be > 0")
        self.samples = list(samples)
        self.speed = speed
        self._k = 0
        self._t0: float | None = None
        self._r0 = self.samples[0].t if self.samples else 0.0

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass

    def samples_until(self, t: float) -> list[Sample]:
        if self._t0 is None:
            self._t0 = t
        out = []
        while self._k < len(self.samples):
            s = self.samples[self._k]
            ts = self._t0 + (s.t - self._r0) / self.speed
            if ts > t:
                break
            out.append(_restamp(s, ts))
            self._k += 1
        return out

    @property
    def finished(self) -> bool:
        return self._k >= len(self.samples)


class LogSamples(_TimedReplay):
    """A CAN log through the decoder (decoded at open: a corrupt log is counted, not fatal)."""

    has_switch = True

    def __init__(self, path: str | Path, decoder: FtCanDecoder, speed: float = 1.0) -> None:
        self.log = CanLog(Path(path))
        self.decoder = decoder
        self.rejected = decoder.rejected
        samples = [s for m in self.log.frames() if (s := decoder.feed(m)) is not None]
        if self.log.corrupt_lines:
            self.rejected.counts["log_corrupt_lines"] = self.log.corrupt_lines
        if self.log.corrupt_tail:
            self.rejected.counts["log_corrupt_tail"] = self.log.corrupt_tail
        # no push-switch frames in the log: the handle is taken as clamped from the start
        self.has_switch = any(isinstance(s, SwitchSample) for s in samples)
        if not self.has_switch and samples:
            samples.insert(0, SwitchSample(samples[0].t, True, 0))
        super().__init__(samples, speed)


def read_mat(path: str | Path, index: int = 0) -> tuple[F, F]:
    """(force (T, 3) N, velocity (T, 3) m/s) of recording ``index`` of a Panda
    co-manipulation ``.mat`` file."""
    import scipy.io

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"recording not found: {p}")
    try:
        d = scipy.io.loadmat(str(p))
    except (ValueError, OSError, NotImplementedError) as exc:
        raise ValueError(f"{p}: not a readable .mat file ({exc})") from None
    if "symbol_data" not in d:
        raise ValueError(f"{p}: no 'symbol_data' struct (the Panda co-manipulation layout)")
    sd = d["symbol_data"].ravel()
    if not 0 <= index < len(sd):
        raise ValueError(f"{p}: recording {index} out of range (0..{len(sd) - 1})")
    rec = sd[index]
    f = np.asarray(rec["F"], dtype=np.float64)
    v = np.asarray(rec["vel"], dtype=np.float64)
    if f.ndim != 2 or f.shape[0] != 3:
        raise ValueError(f"{p}: F must be 3 x T, got {f.shape}")
    return f.T, v.T


class MatSamples(_TimedReplay):
    """The Panda co-manipulation recordings (see the module docstring); non-finite force
    samples are dropped and counted (``non_finite``)."""

    has_switch = False

    def __init__(
        self, path: str | Path, index: int = 0, rate_hz: float = 1000.0, speed: float = 1.0
    ) -> None:
        self.rejected = RejectionCounter()
        force, _ = read_mat(path, index)
        samples: list[Sample] = [SwitchSample(0.0, True, 0)]
        for k, f in enumerate(force):
            if not np.all(np.isfinite(f)):
                self.rejected.add("non_finite")
                continue
            samples.append(WrenchSample(k / rate_hz, np.concatenate([f, np.zeros(3)]), k))
        super().__init__(samples, speed)


@dataclass(frozen=True)
class WrenchScript:
    """Keyframes (t s, wrench (6,) N / N m in Σ_FT, clamped): the wrench is linear between
    keyframes, the clamp state steps at each keyframe."""

    keys: tuple[tuple[float, tuple[float, ...], bool], ...]

    def __post_init__(self) -> None:
        ts = [k[0] for k in self.keys]
        if not self.keys or any(b <= a for a, b in zip(ts, ts[1:], strict=False)):
            raise ValueError("wrench script keyframes need strictly increasing times")
        for _, w, _ in self.keys:
            if len(w) != 6 or not np.all(np.isfinite(w)):
                raise ValueError("each keyframe needs a finite 6-vector wrench")

    @property
    def duration(self) -> float:
        return self.keys[-1][0]

    def at(self, t: float) -> tuple[F, bool]:
        ts = np.array([k[0] for k in self.keys])
        w = np.array([k[1] for k in self.keys])
        i = int(np.searchsorted(ts, t, side="right")) - 1
        clamped = self.keys[max(i, 0)][2]
        return np.array([np.interp(t, ts, w[:, j]) for j in range(6)]), clamped


def default_script(weight_ft: F | None = None) -> WrenchScript:
    """Unclamped 0.5 s, clamp, 2 s pushing 10 N along world/EE +x, 1 s lifting 8 N along +z,
    let go, release at 5 s. ``weight_ft``: the handle's weight on the sensor (added to every
    keyframe, as a real sensor would measure it)."""
    g = np.zeros(6) if weight_ft is None else np.asarray(weight_ft)

    def k(t: float, w: Sequence[float], c: bool) -> tuple[float, tuple[float, ...], bool]:
        return (t, tuple(float(v) for v in np.asarray(w) + g), c)

    z = [0.0] * 6
    return WrenchScript(
        (
            k(0.0, z, False),
            k(0.5, z, True),
            k(1.0, [10, 0, 0, 0, 0, 0], True),
            k(3.0, [10, 0, 0, 0, 0, 0], True),
            k(3.2, [0, 0, 8, 0, 0, 0], True),
            k(4.2, [0, 0, 8, 0, 0, 0], True),
            k(4.4, z, True),
            k(5.0, z, False),
            k(5.5, z, False),
        )
    )


class ScriptedSamples:
    """Synthetic: ``script`` sampled at ``rate_hz``, encoded into real frames (``encoder``:
    a :class:`~hitl.ftcan.Jr3Encoder` or :class:`~hitl.ftcan.AtiEncoder`), the push-switch
    frame every ``switch_period`` s and on every change, all decoded by ``decoder``."""

    has_switch = True

    def __init__(
        self,
        script: WrenchScript,
        encoder: Jr3Encoder | AtiEncoder,
        decoder: FtCanDecoder,
        rate_hz: float = 500.0,
        switch_period: float = 0.02,
    ) -> None:
        self.script = script
        self.encoder = encoder
        self.switch = SwitchEncoder()
        self.decoder = decoder
        self.rejected = decoder.rejected
        self.rate_hz = rate_hz
        self.switch_period = switch_period
        self._t0: float | None = None
        self._k = 0
        self._last_switch: tuple[float, bool] | None = None
        self.frames = 0

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass

    def frames_at(self, ts: float) -> list[can.Message]:
        """The frames the sensor and the switch send at script time ``ts``."""
        w, clamped = self.script.at(ts)
        out = []
        ls = self._last_switch
        if ls is None or ls[1] != clamped or ts - ls[0] >= self.switch_period - 1e-9:
            out.append(self.switch.encode(clamped, ts))
            self._last_switch = (ts, clamped)
        return out + self.encoder.encode(w, ts)

    def samples_until(self, t: float) -> list[Sample]:
        if self._t0 is None:
            self._t0 = t
        out: list[Sample] = []
        while True:
            ts = self._k / self.rate_hz
            if ts > self.script.duration or self._t0 + ts > t:
                break
            for m in self.frames_at(ts):
                self.frames += 1
                s = self.decoder.feed(m)
                if s is not None:
                    out.append(_restamp(s, self._t0 + ts))
            self._k += 1
        return out

    @property
    def finished(self) -> bool:
        return self._k / self.rate_hz > self.script.duration
