"""Encode and decode force/torque sensors' CAN frames (python-can messages, cantools DBCs).

Shared by the operator-side handle device (decoding a real bus, a log or a synthetic stream)
and the robot side (encoding its simulated sensor into the same frames), so that one decoder
runs in simulation and on a real bus.

Decoders are stateful (a sample spans two frames) and never raise: :meth:`FtCanDecoder.feed`
returns the samples a frame completes and counts every refused frame in ``rejected``:

* ``error_frame``, ``remote_frame``, ``extended_id``: not a data frame of these 11-bit protocols;
* ``length``: a data frame of a known id with the wrong length (truncated or padded);
* ``decode``: cantools could not decode it;
* ``incomplete``: the first frame of a set replaced by the next set's before its second frame;
* ``orphan``: a second frame with no first frame (JR3: no force frame with its counter);
* ``status_error``: ATI status bit 15 (any error) set: the gauges are not trusted;
* ``saturated``: a gauge or count at the int16 limit (the sensor is beyond its range);
* ``unknown_opcode``: an ATI id whose opcode the NETCANOEM does not use (0xA, 0xB).

Frames of other ids are ``ignored`` (counted apart: a shared bus carries other nodes).

JR3 (``jr3.dbc``, node n): forces on 0x600+n, moments on 0x680+n, int16 counts
value = count · full_scale / 16384, a uint16 frame counter; one sample per force frame and the
moment frame with its counter. ATI NETCANOEM (``ati_netcanoem.dbc``, base b): SG_DATA_A on
b<<4 | 0 (status, sg0, sg2, sg4), SG_DATA_B on b<<4 | 1 (sg1, sg3, sg5), big-endian; one sample
per A then B, wrench = calibration. The push switch (``handle.dbc``): id 0x050.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import can
import numpy as np
from numpy.typing import NDArray

from hitl.commands import RejectionCounter
from hitl.ftcan.calibration import AtiCalibration
from hitl.ftcan.dbc import database

F = NDArray[np.float64]
INT16_MAX = 32767
JR3_SCALE = 16384.0
SWITCH_ID = 0x050


@dataclass(frozen=True, slots=True)
class WrenchSample:
    """t: s (the frame that completed the sample); wrench (6,): force N, torque N m, sensor
    frame, about the sensor's origin; counter: the frame counter (JR3) or a running count."""

    t: float
    wrench: F
    counter: int


@dataclass(frozen=True, slots=True)
class SwitchSample:
    """t: s; clamped: the push switch is pressed; counter: the frame's rolling counter."""

    t: float
    clamped: bool
    counter: int


Sample = WrenchSample | SwitchSample


def _msg(arbitration_id: int, data: bytes, t: float) -> can.Message:
    return can.Message(
        arbitration_id=arbitration_id, data=data, is_extended_id=False, timestamp=float(t)
    )


def _int16(values: F) -> tuple[list[int], bool]:
    r = np.round(np.asarray(values, dtype=np.float64))
    sat = bool(np.any(np.abs(r) > INT16_MAX))
    return [int(v) for v in np.clip(r, -INT16_MAX, INT16_MAX)], sat


# ------------------------------------------------------------------------ JR3
@dataclass(frozen=True, kw_only=True)
class Jr3Config:
    """node: CAN node id (1..127). force_fs (N) and moment_fs (N m): full scales per axis
    (> 0; from GET_FS_FORCES / GET_FS_MOMENTS or the data sheet). Defaults: a 200 N / 20 N m
    sensor."""

    node: int = 1
    force_fs: tuple[float, float, float] = (200.0, 200.0, 200.0)
    moment_fs: tuple[float, float, float] = (20.0, 20.0, 20.0)

    def __post_init__(self) -> None:
        if not 1 <= self.node <= 127:
            raise ValueError(f"JR3 node id {self.node} outside 1..127")
        if min(self.force_fs + self.moment_fs) <= 0:
            raise ValueError("JR3 full scales must be > 0")

    @property
    def forces_id(self) -> int:
        return 0x600 + self.node

    @property
    def moments_id(self) -> int:
        return 0x680 + self.node

    @property
    def scale(self) -> F:
        """(6,) N or N m per count."""
        return np.array(self.force_fs + self.moment_fs) / JR3_SCALE


def _jr3_message(name: str, node: int) -> tuple[Any, int]:
    m = database("jr3").get_message_by_name(name)
    return m, m.frame_id - 1 + (0 if name == "SYNC" else node)


class Jr3Encoder:
    """Wrench (sensor frame, N / N m) -> the JR3's FORCES and MOMENTS frames."""

    def __init__(self, config: Jr3Config | None = None) -> None:
        self.config = config or Jr3Config()
        self._forces, self._fid = _jr3_message("FORCES", self.config.node)
        self._moments, self._mid = _jr3_message("MOMENTS", self.config.node)
        self.counter = 0
        self.saturated = 0

    def encode(self, wrench: F, t: float = 0.0) -> list[can.Message]:
        counts, sat = _int16(np.asarray(wrench, dtype=np.float64) / self.config.scale)
        self.saturated += sat
        c = self.counter
        self.counter = (self.counter + 1) & 0xFFFF
        f = self._forces.encode({"fx": counts[0], "fy": counts[1], "fz": counts[2], "counter": c})
        m = self._moments.encode({"mx": counts[3], "my": counts[4], "mz": counts[5], "counter": c})
        return [_msg(self._fid, f, t), _msg(self._mid, m, t)]

    def command(self, name: str, t: float = 0.0, **signals: float) -> can.Message:
        """A host -> sensor command (``START_ASYNC`` with cutoff Hz and period us,
        ``ZERO_OFFSETS``, ``STOP``, ...)."""
        msg, fid = _jr3_message(name, self.config.node)
        return _msg(fid, msg.encode(signals) if msg.signals else b"", t)


class _Jr3Decoder:
    def __init__(self, config: Jr3Config, rejected: RejectionCounter) -> None:
        self.config = config
        self.rejected = rejected
        self._forces, self._fid = _jr3_message("FORCES", config.node)
        self._moments, self._mid = _jr3_message("MOMENTS", config.node)
        self._ack, self._ack_id = _jr3_message("ACK", config.node)
        self._boot_id = _jr3_message("BOOTUP", config.node)[1]
        self._pending: tuple[int, list[int]] | None = None
        self.acks: list[dict[str, int]] = []
        self.bootups = 0

    def ids(self) -> set[int]:
        return {self._fid, self._mid, self._ack_id, self._boot_id}

    def feed(self, msg: can.Message) -> Sample | None:
        i, data = msg.arbitration_id, bytes(msg.data)
        if i == self._boot_id:
            self.bootups += 1
            self._pending = None
            return None
        if i == self._ack_id:
            if not 1 <= len(data) <= 7:
                self.rejected.add("length")
                return None
            self.acks.append(self._ack.decode(data, allow_truncated=True))
            return None
        if len(data) != 8:
            self.rejected.add("length")
            return None
        if i == self._fid:
            d = self._forces.decode(data)
            if self._pending is not None:
                self.rejected.add("incomplete")
            self._pending = (int(d["counter"]), [int(d["fx"]), int(d["fy"]), int(d["fz"])])
            return None
        d = self._moments.decode(data)
        counter = int(d["counter"])
        if self._pending is None or self._pending[0] != counter:
            self.rejected.add("orphan")
            return None
        counts = self._pending[1] + [int(d["mx"]), int(d["my"]), int(d["mz"])]
        self._pending = None
        if max(abs(c) for c in counts) >= INT16_MAX:
            self.rejected.add("saturated")
            return None
        return WrenchSample(float(msg.timestamp), np.array(counts) * self.config.scale, counter)


# ------------------------------------------------------------------------ ATI
@dataclass(frozen=True, kw_only=True)
class AtiConfig:
    """base: the 7-bit base identifier (default 0x20: ids 0x200..0x20F). calibration: the
    sensor's :class:`AtiCalibration`."""

    calibration: AtiCalibration
    base: int = 0x20

    def __post_init__(self) -> None:
        if not 0 <= self.base <= 0x7F:
            raise ValueError(f"ATI base id {self.base:#x} outside 0..0x7F")

    def frame_id(self, opcode: int) -> int:
        return (self.base << 4) | opcode


_ATI_CONFIG_OPCODES = frozenset({0x2, 0x3, 0x4, 0x5, 0x6, 0x7, 0x8, 0x9, 0xC, 0xD, 0xE, 0xF})


def _ati(name: str) -> Any:
    return database("ati_netcanoem").get_message_by_name(name)


class AtiEncoder:
    """Wrench (sensor frame) -> the NETCANOEM's two gauge frames (gauges = M⁻¹ · wrench ·
    counts, rounded to int16)."""

    def __init__(self, config: AtiConfig) -> None:
        self.config = config
        self._a, self._b = _ati("SG_DATA_A"), _ati("SG_DATA_B")
        self.saturated = 0

    def encode(self, wrench: F, t: float = 0.0, status: int = 0) -> list[can.Message]:
        g, sat = _int16(self.config.calibration.gauges(wrench))
        self.saturated += sat
        a = self._a.encode({"status": status, "sg0": g[0], "sg2": g[2], "sg4": g[4]})
        b = self._b.encode({"sg1": g[1], "sg3": g[3], "sg5": g[5]})
        return [_msg(self.config.frame_id(0), a, t), _msg(self.config.frame_id(1), b, t)]

    def request(self, t: float = 0.0) -> can.Message:
        """The host's 'read SG data' request (opcode 0, zero length)."""
        return _msg(self.config.frame_id(0), b"", t)

    def calibration_frames(self, t: float = 0.0) -> list[can.Message]:
        """What the sensor answers to 'read matrix row' for each axis and 'counts' (for logs
        that carry the calibration)."""
        out = []
        cal = self.config.calibration
        for row in cal.matrix:
            for k, name in enumerate(("MATRIX_A", "MATRIX_B", "MATRIX_C")):
                msg = _ati(name)
                sig = [s.name for s in msg.signals]
                data = msg.encode({sig[0]: row[2 * k], sig[1]: row[2 * k + 1]})
                out.append(_msg(self.config.frame_id(2 + k), data, t))
        counts = _ati("COUNTS").encode(
            {
                "counts_per_force": int(cal.counts_per_force),
                "counts_per_torque": int(cal.counts_per_torque),
            }
        )
        out.append(_msg(self.config.frame_id(7), counts, t))
        return out


class _AtiDecoder:
    def __init__(self, config: AtiConfig, rejected: RejectionCounter) -> None:
        self.config = config
        self.rejected = rejected
        self._a, self._b = _ati("SG_DATA_A"), _ati("SG_DATA_B")
        self._pending: tuple[int, list[int]] | None = None
        self.requests = 0
        self.count = 0
        self.last_status = 0

    def ids(self) -> set[int]:
        return {self.config.frame_id(op) for op in range(16)}

    def feed(self, msg: can.Message) -> Sample | None:
        op = msg.arbitration_id & 0xF
        data = bytes(msg.data)
        if op not in (0, 1):
            if op in _ATI_CONFIG_OPCODES:
                return None  # configuration traffic: not samples
            self.rejected.add("unknown_opcode")  # opcodes 0xA, 0xB: not NETCANOEM's
            return None
        if op == 0 and len(data) == 0:
            self.requests += 1
            return None
        want = 8 if op == 0 else 6
        if len(data) != want:
            self.rejected.add("length")
            return None
        if op == 0:
            d = self._a.decode(data)
            if self._pending is not None:
                self.rejected.add("incomplete")
            self._pending = (int(d["status"]), [int(d["sg0"]), int(d["sg2"]), int(d["sg4"])])
            return None
        d = self._b.decode(data)
        if self._pending is None:
            self.rejected.add("orphan")
            return None
        status, (g0, g2, g4) = self._pending
        self._pending = None
        self.last_status = status
        if status & 0x8000:
            self.rejected.add("status_error")
            return None
        g = [g0, int(d["sg1"]), g2, int(d["sg3"]), g4, int(d["sg5"])]
        if max(abs(v) for v in g) >= INT16_MAX:
            self.rejected.add("saturated")
            return None
        self.count += 1
        wrench = self.config.calibration.wrench(np.array(g, dtype=np.float64))
        return WrenchSample(float(msg.timestamp), wrench, self.count)


# --------------------------------------------------------------------- switch
class SwitchEncoder:
    """The push switch's HANDLE_SWITCH frame (``handle.dbc``)."""

    def __init__(self) -> None:
        self._m = database("handle").get_message_by_name("HANDLE_SWITCH")
        self.counter = 0

    def encode(self, clamped: bool, t: float = 0.0) -> can.Message:
        data = self._m.encode({"clamped": int(bool(clamped)), "counter": self.counter})
        self.counter = (self.counter + 1) & 0xFF
        return _msg(SWITCH_ID, data, t)


class _SwitchDecoder:
    def __init__(self, rejected: RejectionCounter) -> None:
        self._m = database("handle").get_message_by_name("HANDLE_SWITCH")
        self.rejected = rejected

    def feed(self, msg: can.Message) -> Sample | None:
        data = bytes(msg.data)
        if len(data) != 2:
            self.rejected.add("length")
            return None
        d = self._m.decode(data)
        return SwitchSample(float(msg.timestamp), bool(d["clamped"]), int(d["counter"]))


# -------------------------------------------------------------------- decoder
@dataclass
class FtCanDecoder:
    """Frames -> samples for one protocol (``jr3`` or ``ati``) and the push switch.

    ``feed(msg)`` returns the sample the frame completes, if any, and never raises."""

    protocol: str
    jr3: Jr3Config = field(default_factory=Jr3Config)
    ati: AtiConfig | None = None
    switch: bool = True
    rejected: RejectionCounter = field(default_factory=RejectionCounter)
    ignored: int = 0
    frames: int = 0

    def __post_init__(self) -> None:
        self._dec: _Jr3Decoder | _AtiDecoder
        if self.protocol == "jr3":
            self._dec = _Jr3Decoder(self.jr3, self.rejected)
        elif self.protocol == "ati":
            if self.ati is None:
                raise ValueError("the ATI protocol needs a calibration (--calibration FILE.xml)")
            self._dec = _AtiDecoder(self.ati, self.rejected)
        else:
            raise ValueError(f"unknown F/T protocol {self.protocol!r} (jr3 or ati)")
        self._ids = self._dec.ids()
        self._switch = _SwitchDecoder(self.rejected) if self.switch else None

    @property
    def decoder(self) -> _Jr3Decoder | _AtiDecoder:
        return self._dec

    def feed(self, msg: can.Message) -> Sample | None:
        self.frames += 1
        try:
            if msg.is_error_frame:
                self.rejected.add("error_frame")
                return None
            if msg.is_remote_frame:
                self.rejected.add("remote_frame")
                return None
            i = msg.arbitration_id
            if msg.is_extended_id:
                if i in self._ids or i == SWITCH_ID:
                    self.rejected.add("extended_id")
                else:
                    self.ignored += 1
                return None
            if self._switch is not None and i == SWITCH_ID:
                return self._switch.feed(msg)
            if i in self._ids:
                return self._dec.feed(msg)
            self.ignored += 1
            return None
        except Exception:  # noqa: BLE001 - a frame cantools cannot decode is refused, not fatal
            self.rejected.add("decode")
            return None

    def feed_all(self, msgs: Sequence[can.Message]) -> list[Sample]:
        return [s for m in msgs if (s := self.feed(m)) is not None]
