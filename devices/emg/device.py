"""EMG tele-impedance devices: raw EMG -> envelopes -> a_cc -> stiffness command.

``poll(t)`` processes the raw samples that arrived up to operator time t (causal filters,
state carried), and returns one ``DeviceOutput("stiffness", StiffnessCommand)`` per elapsed
stiffness-update tick (default 100 Hz), computed from the newest envelope sample at that tick.
The stiffness is the full Eq. 4.4 model when a posture provider (t -> q (7,) rad or None) is
given, the simple mode otherwise; then shaped by :class:`~devices.emg.stiffness.StiffnessShaper`.
Bad samples are replaced and counted in ``rejected`` (keys ``emg_nonfinite``, ``emg_saturated``,
``emg_flat``, ``myo_malformed``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from devices.base import Device, DeviceError, DeviceOutput
from devices.emg.calibration import EmgCalibration, calibrate_emg
from devices.emg.cocontraction import cocontraction_index
from devices.emg.myo_ble import EMG_RATE_HZ, MyoBleakLink, MyoEmgReceiver
from devices.emg.processing import CausalEnvelope, EnvelopeConfig, SanitizeConfig
from devices.emg.sources import C3dEmgSource, CsvEmgSource, EmgSource, SyntheticEmgSource
from devices.emg.stiffness import FullStiffnessModel, StiffnessShaper, simple_stiffness

FloatArray = NDArray[np.float64]
PostureProvider = Callable[[float], FloatArray | None]


def self_calibration(source: EmgSource, config: EnvelopeConfig | None = None) -> EmgCalibration:
    """Fallback calibration from a whole record without MVC trials: rest = 5th percentile and
    'MVC' = 99.5th percentile of the causal envelope (documented approximation: the record's
    own maximum stands in for the MVC)."""
    t, x = source.all_samples()
    env = CausalEnvelope(config or EnvelopeConfig(fs=source.fs), x.shape[1]).process(x)
    rest = np.percentile(env, 5, axis=0)
    mvc = np.maximum(np.percentile(env, 99.5, axis=0), rest + 1e-12)
    return EmgCalibration(
        source.channels, tuple(map(float, rest)), tuple(map(float, mvc)), source.units
    )


class EmgDevice(Device):
    """Common pipeline over a reader with ``read_until(t)`` (see module docstring).

    reader: object with ``read_until(t) -> (times, (n, 2) samples)`` (biceps, triceps).
    fs: raw rate (Hz). calibration: rest/MVC (channel order biceps, triceps).
    rate_hz: stiffness update rate. posture: optional t -> q provider (full model).
    """

    name = "emg"
    output_streams = {"stiffness": "StiffnessCommand"}

    def __init__(
        self,
        reader: Any,
        fs: float,
        calibration: EmgCalibration,
        *,
        rate_hz: float = 100.0,
        envelope: EnvelopeConfig | None = None,
        sanitize: SanitizeConfig | None = None,
        shaper: StiffnessShaper | None = None,
        posture: PostureProvider | None = None,
        model: FullStiffnessModel | None = None,
    ) -> None:
        super().__init__()
        self.reader = reader
        self.fs = fs
        self.calibration = calibration
        self.rate_hz = rate_hz
        self.envelope = CausalEnvelope(envelope or EnvelopeConfig(fs=fs), 2, sanitize)
        self.shaper = shaper or StiffnessShaper()
        self.posture = posture
        self.model = model if model is not None or posture is None else FullStiffnessModel()
        self._next_tick: float | None = None
        self.last_envelope = np.zeros(2)
        self.last_activation = np.zeros(2)
        self.last_a_cc = 0.0
        self.last_raw: FloatArray | None = None
        self.last_stiffness = self.shaper.k_bounds[0] * np.eye(3)
        self._last_sample_t = -np.inf

    @property
    def delay_s(self) -> float:
        """Reported causal-envelope delay (s)."""
        return self.envelope.delay.total_s

    def set_world_frame(self, R_ws: FloatArray) -> None:
        """The rotation world ← Σ_S (3x3) the stiffness is expressed in from the next update
        on (the shaper's R_ws). A composing device (``devices.teleop``) sets it at every poll
        to the frame its motion planner maps the hand with, so target and stiffness share
        one frame; the shaper's rate limit smooths a change of frame."""
        R = np.asarray(R_ws, dtype=float)
        if R.shape != (3, 3) or not np.all(np.isfinite(R)):
            self._reject("bad_frame")
            return
        self.shaper.R_ws = R.copy()

    def _sync_rejections(self) -> None:
        for k, v in self.envelope.stats.counts.items():
            self.rejected[f"emg_{k}"] = v

    def _target(self, a_cc: float, t: float) -> FloatArray:
        if self.posture is not None and self.model is not None:
            q = self.posture(t)
            if q is not None and np.all(np.isfinite(q)):
                return self.model.endpoint_stiffness(np.asarray(q, float), a_cc)
            self._reject("posture_missing")
        return simple_stiffness(a_cc)

    def poll(self, t: float) -> list[DeviceOutput]:
        ts, x = self.reader.read_until(t)
        out: list[DeviceOutput] = []
        if self._next_tick is None:
            self._next_tick = t
        if len(ts):
            env = self.envelope.process(np.asarray(x, float))
            self._sync_rejections()
            act = self.calibration.normalize(env)
            acc = cocontraction_index(act[:, 0], act[:, 1])
        else:
            env = act = np.zeros((0, 2))
            acc = np.zeros(0)
        dt = 1.0 / self.rate_hz
        while self._next_tick <= t:
            tick = self._next_tick
            if len(ts):
                k = int(np.searchsorted(ts, tick, side="right")) - 1
                if k >= 0:
                    self.last_envelope, self.last_activation = env[k], act[k]
                    self.last_a_cc = float(acc[k])
            K = self.shaper(self._target(self.last_a_cc, tick), tick)
            self.last_stiffness = K
            out.append(DeviceOutput("stiffness", self.shaper.command(K, tick)))
            self._next_tick = tick + dt
        if len(ts):
            self.last_raw = np.asarray(x, float)[-1].copy()
            self.last_envelope, self.last_activation = env[-1], act[-1]
            self.last_a_cc = float(acc[-1])
            self._last_sample_t = float(ts[-1])
        return out


class EmgReplay(EmgDevice):
    """Replay a C3D (analog channels) or CSV file; t = 0 is the record's first sample.

    channels: biceps then triceps names (C3D default ``("EMG4", "EMG5")``). For CSV give
    the column names (time column ``Time``). Without a calibration, :func:`self_calibration`.
    """

    def __init__(
        self,
        path: str,
        channels: Sequence[str] = ("EMG4", "EMG5"),
        calibration: EmgCalibration | None = None,
        **kw: Any,
    ) -> None:
        src: EmgSource
        if str(path).lower().endswith(".c3d"):
            src = C3dEmgSource(path, channels)
        else:
            src = CsvEmgSource(path, channels)
        if len(src.channels) != 2:
            raise DeviceError("tele-impedance needs exactly two channels (biceps, triceps)")
        self.source = src
        super().__init__(src, src.fs, calibration or self_calibration(src), **kw)

    @property
    def finished(self) -> bool:
        return self.source.finished


class EmgSynthetic(EmgDevice):
    """Synthetic biceps/triceps (see :class:`~devices.emg.sources.SyntheticEmgSource`); the
    calibration is recorded from its own scripted rest and MVC phases with
    :func:`~devices.emg.calibration.calibrate_emg`, like a user would."""

    def __init__(self, source: SyntheticEmgSource | None = None, **kw: Any) -> None:
        self.source = src = source or SyntheticEmgSource()
        cal_src = SyntheticEmgSource.__new__(SyntheticEmgSource)
        cal_src.__dict__.update(src.__dict__)
        cal_src.rewind()
        rest = src.phase_windows("rest")[0]
        mvc = [src.phase_windows("mvc_biceps")[0], src.phase_windows("mvc_triceps")[0]]
        # skip the ramps at the window edges
        pad = src.ramp_s + 0.3
        cal = calibrate_emg(
            cal_src,
            (rest[0] + 0.5, rest[1]),
            [(w[0] + pad, w[1]) for w in mvc],
        )
        super().__init__(src, src.fs, cal, **kw)

    @property
    def finished(self) -> bool:
        return self.source.finished


class EmgLiveMyo(EmgDevice):
    """Live raw EMG from a Myo armband over BLE (:mod:`devices.emg.myo_ble`).

    address: BLE address. channels: the two Myo pods (0..7) over biceps and triceps.
    clock: operator clock (s) used to stamp the first notification. calibration: required
    (int8 counts; record it with ``calibrate_emg`` on a :class:`MyoEmgReceiver`).
    client_factory: bleak.BleakClient by default (tests pass a stand-in).
    """

    def __init__(
        self,
        address: str,
        calibration: EmgCalibration,
        clock: Callable[[], float],
        channels: tuple[int, int] = (0, 4),
        client_factory: Callable[[str], Any] | None = None,
        **kw: Any,
    ) -> None:
        self.receiver = MyoEmgReceiver(clock)
        self.channels = channels
        self._factory = client_factory
        self.address = address
        self.link: MyoBleakLink | None = None

        chans = list(channels)

        class _Reader:
            def __init__(self, rx: MyoEmgReceiver) -> None:
                self.rx = rx

            def read_until(self, t: float) -> tuple[FloatArray, FloatArray]:
                ts, x = self.rx.read_until(t)
                return ts, x[:, chans]

        super().__init__(_Reader(self.receiver), EMG_RATE_HZ, calibration, **kw)

    def connect(self) -> None:
        try:
            self.link = MyoBleakLink(self.address, self.receiver, self._factory)
            self.link.open()
        except Exception as e:  # noqa: BLE001 - any BLE failure is a connect failure
            raise DeviceError(f"Myo at {self.address}: {e}") from e
        super().connect()

    def disconnect(self) -> None:
        if self.link is not None:
            self.link.close()
            self.link = None
        super().disconnect()

    def poll(self, t: float) -> list[DeviceOutput]:
        out = super().poll(t)
        if self.receiver.rejected:
            self.rejected["myo_malformed"] = self.receiver.rejected.get("malformed", 0)
        return out
