"""The force/torque admittance handle device (thesis §4.1.1): F/T samples and the push switch
-> the EE target (``PoseCommand``) with its twist (``TwistCommand``) while clamped, and the
clamp state as events (``HandleCommand``) (:mod:`hitl.device` contract).

Per poll, in time order: a switch sample that closes the switch emits ``HandleCommand(True)``
and clamps the model (tare, target = measured EE); one that opens it emits
``HandleCommand(False)`` and releases: **from a release on, no pose or twist leaves the device,
not even those of earlier samples in the same poll**. While clamped, the last sample's target
and twist go out once per poll (none when no new sample arrived: a sensor dropout is a command
dropout, and the robot's watchdog sees it). If the switch was expected (a bus or a script that
sends it) and is silent for ``switch_timeout`` s while clamped, the handle releases
(``switch_timeout``). The EE pose comes from the robot's feedback (:meth:`observe`); a clamp
before any feedback waits for it (``no_feedback`` per sample).

The ``HandleCommand`` stream exists because the robot must tell a human letting go (the
conjoined mode ends; 3 s later autonomous) from a lost operator (the watchdog's hold): a
stopped pose stream alone cannot say which, and a clamp must start the conjoined mode, which
is the robot's mode machine's to enter.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from devices.ft_handle.model import (
    HandleConfig,
    HandleModel,
    HandleOutput,
    handle_weight_on_sensor,
    quat_to_matrix,
)
from devices.ft_handle.sources import (
    BusSamples,
    LogSamples,
    MatSamples,
    SampleSource,
    ScriptedSamples,
    default_script,
    open_bus,
)
from hitl.commands import Command, HandleCommand, PoseCommand, TwistCommand
from hitl.device import Device, DeviceConfig, DeviceError, RobotFeedback, register_device
from hitl.ftcan import (
    AtiCalibration,
    AtiConfig,
    AtiEncoder,
    FtCanDecoder,
    Jr3Config,
    Jr3Encoder,
    SwitchSample,
    WrenchSample,
)


class FtHandleDevice(Device):
    """See the module docstring."""

    name = "ft_handle"
    output_types = (PoseCommand, TwistCommand, HandleCommand)

    def __init__(
        self,
        source: SampleSource,
        model: HandleModel | None = None,
        switch_timeout: float | None = 0.1,
    ) -> None:
        super().__init__()
        self.source = source
        self.rejected = source.rejected
        self.model = model or HandleModel()
        self.switch_timeout = switch_timeout if source.has_switch else None
        self._ee: tuple[np.ndarray, np.ndarray] | None = None
        self._switch_closed = False
        self._pending_clamp: float | None = None
        self._last_switch_t: float | None = None
        self.last: HandleOutput | None = None
        self.clamp_events: list[HandleCommand] = []

    def _open(self) -> None:
        try:
            self.source.open()
        except OSError as exc:
            raise DeviceError(f"F/T handle: {exc} (check --can-interface/--channel)") from None

    def _close(self) -> None:
        self.source.close()

    def observe(self, feedback: RobotFeedback) -> None:
        if feedback.ee_pos is None or feedback.ee_quat_xyzw is None:
            return
        p, q = np.asarray(feedback.ee_pos, float), np.asarray(feedback.ee_quat_xyzw, float)
        if p.shape != (3,) or q.shape != (4,) or not np.all(np.isfinite(np.r_[p, q])):
            self._reject("bad_feedback")
            return
        if abs(np.linalg.norm(q) - 1.0) > 1e-3:
            self._reject("bad_feedback")
            return
        self._ee = (p, quat_to_matrix(q))

    @property
    def clamped(self) -> bool:
        return self._switch_closed

    def _set_switch(self, closed: bool, t: float, out: list[Command], why: str = "") -> None:
        if closed == self._switch_closed:
            return
        self._switch_closed = closed
        ev = HandleCommand(closed, t)
        out.append(ev)
        self.clamp_events.append(ev)
        if closed:
            self._pending_clamp = t
        else:
            self._pending_clamp = None
            self.model.release()
            if why:
                self._reject(why)

    def poll(self, t: float) -> list[Command]:
        out: list[Command] = []
        released = False
        latest: HandleOutput | None = None
        for s in self.source.samples_until(t):
            if isinstance(s, SwitchSample):
                self._last_switch_t = s.t
                was = self._switch_closed
                self._set_switch(s.clamped, s.t, out)
                released |= was and not s.clamped
                continue
            assert isinstance(s, WrenchSample)
            if self._timed_out(s.t):
                self._set_switch(False, s.t, out, "switch_timeout")
                released = True
            if self._ee is None:
                if self._switch_closed:
                    self._reject("no_feedback")
                continue
            ee_pos, r_w_ee = self._ee
            if self._pending_clamp is not None:  # tare from the samples before the switch closed
                self.model.clamp(min(self._pending_clamp, s.t), ee_pos, r_w_ee)
                self._pending_clamp = None
            o = self.model.update(s.t, s.wrench, ee_pos, r_w_ee)
            if o is not None:
                latest = o
        if self._timed_out(t):
            self._set_switch(False, t, out, "switch_timeout")
            released = True
        if latest is not None and not released and self._switch_closed:
            self.last = latest
            out.append(PoseCommand(latest.position, latest.quaternion, latest.t))
            out.append(TwistCommand(latest.linear, latest.angular, latest.t))
        return out

    def _timed_out(self, t: float) -> bool:
        if self.switch_timeout is None or not self._switch_closed or self._last_switch_t is None:
            return False
        return t - self._last_switch_t > self.switch_timeout

    @property
    def finished(self) -> bool:
        return self.source.finished


# ---------------------------------------------------------------- config
@dataclass(kw_only=True, frozen=True)
class FtHandleConfig(DeviceConfig):
    """source: live | replay | synthetic. protocol: ``jr3`` | ``ati``. calibration: ATI XML
    (ati). jr3: node and full scales. can_interface, channel, bitrate: the live python-can bus.
    file: replay (a CAN log ``.log/.asc/.blf`` or a Panda co-manipulation ``.mat``);
    mat_index: which recording of the .mat; speed: replay speed factor (> 0).
    rate_hz: synthetic sensor rate (Hz). switch_timeout: s of switch silence that releases
    (None: never). handle: geometry, mass and admittance (:class:`HandleConfig`)."""

    protocol: str = "jr3"
    calibration: str | None = None
    jr3: Jr3Config = field(default_factory=Jr3Config)
    can_interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int | None = None
    file: str | None = None
    mat_index: int = 0
    speed: float = 1.0
    rate_hz: float = 500.0
    switch_timeout: float | None = 0.1
    handle: HandleConfig = field(default_factory=HandleConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.protocol not in ("jr3", "ati"):
            raise ValueError(f"F/T protocol {self.protocol!r} is not jr3 or ati")
        if self.protocol == "ati" and not self.calibration:
            raise ValueError("the ATI protocol needs --calibration FILE.xml")
        if self.source == "replay" and not self.file:
            raise ValueError("an F/T replay needs --file (CAN log or .mat)")
        if not (np.isfinite(self.speed) and self.speed > 0):
            raise ValueError("speed must be > 0")
        if not 10.0 <= self.rate_hz <= 10000.0:
            raise ValueError(f"rate_hz {self.rate_hz} outside [10, 10000]")
        if self.switch_timeout is not None and not self.switch_timeout > 0:
            raise ValueError("switch_timeout must be > 0 (or None)")


def make_decoder(cfg: FtHandleConfig) -> FtCanDecoder:
    if cfg.protocol == "ati":
        assert cfg.calibration is not None
        return FtCanDecoder("ati", ati=AtiConfig(calibration=AtiCalibration.load(cfg.calibration)))
    return FtCanDecoder("jr3", jr3=cfg.jr3)


def make_source(cfg: FtHandleConfig, clock: Callable[[], float] = time.monotonic) -> SampleSource:
    if cfg.source == "replay":
        assert cfg.file is not None
        if cfg.file.lower().endswith(".mat"):
            return MatSamples(cfg.file, cfg.mat_index, speed=cfg.speed)
        return LogSamples(cfg.file, make_decoder(cfg), cfg.speed)
    dec = make_decoder(cfg)
    if cfg.source == "live":
        return BusSamples(open_bus(cfg.can_interface, cfg.channel, cfg.bitrate), dec, clock)
    enc: Jr3Encoder | AtiEncoder
    enc = AtiEncoder(dec.ati) if dec.ati is not None else Jr3Encoder(cfg.jr3)
    h = cfg.handle  # the scripted sensor measures the handle's weight, EE level (identity)
    weight = handle_weight_on_sensor(h.ee_to_sensor.rotation, h.mass, np.array(h.com), h.gravity)
    return ScriptedSamples(default_script(weight), enc, dec, cfg.rate_hz)


@register_device("ft_handle", FtHandleConfig)
def make_ft_handle(cfg: FtHandleConfig) -> Device:
    return FtHandleDevice(make_source(cfg), HandleModel(cfg.handle), cfg.switch_timeout)
