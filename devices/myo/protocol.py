"""The Myo armband's Bluetooth LE protocol (``myohw.h``, Thalmic Labs myo-bluetooth, Apache-2.0):
UUIDs, commands, and the parsing of EMG and classifier-event notifications.

The one place for these facts: the raw-EMG link of the tele-impedance device
(:mod:`devices.emg.myo_ble`) and the gesture device (:mod:`devices.myo`) both use it.

* 128-bit UUIDs ``d506XXXX-a904-deb9-4748-2c7f4a124842``, XXXX the 16-bit short id.
* Control service 0x0001: command characteristic 0x0401 (write), firmware info 0x0101 (read).
  Every command is ``myohw_command_header_t`` {command, payload_size} and a payload:
  set mode 0x01 {emg_mode, imu_mode, classifier_mode}; vibrate 0x03 {type}; set sleep mode
  0x09 {sleep_mode}; unlock 0x0a {type: 0 lock, 1 timed, 2 hold}; user action 0x0b {type}.
* EMG data service 0x0005: four notify characteristics 0x0105..0x0405; each notification is
  ``myohw_emg_data_t`` = int8 sample1[8], int8 sample2[8] (two sequential samples), 4 x 50 Hz
  x 2 = 200 Hz (``MYOHW_EMG_DEFAULT_STREAMING_RATE``); counts, no unit.
* Classifier service 0x0003: classifier-event characteristic 0x0103 (indicate). The event is
  ``myohw_classifier_event_t``: uint8 type (1 arm synced, 2 arm unsynced, 3 pose, 4 unlocked,
  5 locked, 6 sync failed), then a union: {uint8 arm (1 right, 2 left, 0xff unknown), uint8
  x_direction (1 toward wrist, 2 toward elbow, 0xff unknown)} for arm synced, uint16 pose
  (``myohw_pose_t``: rest 0, fist 1, wave_in 2, wave_out 3, fingers_spread 4, double_tap 5,
  unknown 0xffff) for pose events, uint8 sync_result (1 too hard) for sync failed.

Byte order: myohw.h's comment says "big-endian", but multi-byte values travel in Bluetooth's
little-endian order (the pose is the low byte first; every open Myo implementation reads it so,
and the enum fits in the low byte either way). The struct is 3 bytes; firmware 1.x indicates 6
(the rest: warm-up state and reserved bytes), so any length >= 3 is accepted and bytes past the
third are ignored; a shorter one is rejected.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

MYO_UUID_TEMPLATE = "d506{:04x}-a904-deb9-4748-2c7f4a124842"


def myo_uuid(short: int) -> str:
    """The full 128-bit UUID string of a Myo short id (e.g. 0x0401)."""
    return MYO_UUID_TEMPLATE.format(short)


CONTROL_SERVICE = myo_uuid(0x0001)
FIRMWARE_INFO_CHAR = myo_uuid(0x0101)
COMMAND_CHAR = myo_uuid(0x0401)
CLASSIFIER_SERVICE = myo_uuid(0x0003)
CLASSIFIER_EVENT_CHAR = myo_uuid(0x0103)
EMG_SERVICE = myo_uuid(0x0005)
EMG_CHARS = tuple(myo_uuid(s) for s in (0x0105, 0x0205, 0x0305, 0x0405))
EMG_RATE_HZ = 200.0
N_CHANNELS = 8
NOTIFICATION_BYTES = 16

COMMAND_SET_MODE = 0x01
COMMAND_VIBRATE = 0x03
COMMAND_SET_SLEEP_MODE = 0x09
COMMAND_UNLOCK = 0x0A
EMG_MODE_NONE, EMG_MODE_FILTERED, EMG_MODE_RAW = 0x00, 0x02, 0x03
IMU_MODE_NONE = 0x00
CLASSIFIER_DISABLED, CLASSIFIER_ENABLED = 0x00, 0x01
SLEEP_NORMAL, SLEEP_NEVER = 0x00, 0x01
UNLOCK_LOCK, UNLOCK_TIMED, UNLOCK_HOLD = 0x00, 0x01, 0x02


class Pose(IntEnum):
    """``myohw_pose_t``."""

    REST = 0x0000
    FIST = 0x0001
    WAVE_IN = 0x0002
    WAVE_OUT = 0x0003
    FINGERS_SPREAD = 0x0004
    DOUBLE_TAP = 0x0005
    UNKNOWN = 0xFFFF

    @property
    def label(self) -> str:
        """The pose name used on the bus (``hitl.commands.GESTURE_POSES``)."""
        return self.name.lower()


class ClassifierEventType(IntEnum):
    """``myohw_classifier_event_type_t``."""

    ARM_SYNCED = 0x01
    ARM_UNSYNCED = 0x02
    POSE = 0x03
    UNLOCKED = 0x04
    LOCKED = 0x05
    SYNC_FAILED = 0x06


class Arm(IntEnum):
    RIGHT = 0x01
    LEFT = 0x02
    UNKNOWN = 0xFF


class XDirection(IntEnum):
    TOWARD_WRIST = 0x01
    TOWARD_ELBOW = 0x02
    UNKNOWN = 0xFF


# ------------------------------------------------------------------ commands
def command(kind: int, payload: bytes = b"") -> bytes:
    """``myohw_command_header_t`` {command, payload_size} followed by the payload."""
    return bytes([kind, len(payload)]) + payload


def set_mode_command(
    emg_mode: int = EMG_MODE_RAW,
    imu_mode: int = IMU_MODE_NONE,
    classifier_mode: int = CLASSIFIER_DISABLED,
) -> bytes:
    """Bytes of ``myohw_command_set_mode_t`` (5 bytes)."""
    return command(COMMAND_SET_MODE, bytes([emg_mode, imu_mode, classifier_mode]))


def unlock_command(kind: int = UNLOCK_HOLD) -> bytes:
    """``myohw_command_unlock_t`` (3 bytes): 0 lock now, 1 timed unlock, 2 unlock and hold."""
    return command(COMMAND_UNLOCK, bytes([kind]))


def sleep_mode_command(mode: int = SLEEP_NEVER) -> bytes:
    """``myohw_command_set_sleep_mode_t`` (3 bytes): 0 normal, 1 never sleep."""
    return command(COMMAND_SET_SLEEP_MODE, bytes([mode]))


def vibrate_command(kind: int = 1) -> bytes:
    """``myohw_command_vibrate_t`` (3 bytes): 1 short, 2 medium, 3 long."""
    return command(COMMAND_VIBRATE, bytes([kind]))


# ----------------------------------------------------------------------- EMG
def parse_emg_notification(data: bytes | bytearray | memoryview) -> NDArray[np.int8]:
    """(2, 8) int8 samples of one EMG notification; ValueError if not 16 bytes."""
    b = bytes(data)
    if len(b) != NOTIFICATION_BYTES:
        raise ValueError(f"EMG notification must be {NOTIFICATION_BYTES} bytes, got {len(b)}")
    return np.frombuffer(b, dtype=np.int8).reshape(2, N_CHANNELS).copy()


def encode_emg_notification(samples: NDArray[np.integer]) -> bytes:
    """Inverse of :func:`parse_emg_notification` (what a Myo sends for two samples)."""
    s = np.asarray(samples)
    if s.shape != (2, N_CHANNELS) or s.min() < -128 or s.max() > 127:
        raise ValueError("need (2, 8) values in [-128, 127]")
    return s.astype(np.int8).tobytes()


# ---------------------------------------------------------- classifier events
@dataclass(frozen=True, slots=True)
class ClassifierEvent:
    """One parsed ``myohw_classifier_event_t``. ``pose`` is set for pose events, ``arm`` and
    ``x_direction`` for arm-synced events, ``sync_result`` for sync-failed events."""

    type: ClassifierEventType
    pose: Pose | None = None
    arm: Arm | None = None
    x_direction: XDirection | None = None
    sync_result: int | None = None


def parse_classifier_event(data: bytes | bytearray | memoryview) -> ClassifierEvent:
    """Parse a classifier-event indication; ValueError on a short or unknown event."""
    b = bytes(data)
    if len(b) < 3:
        raise ValueError(f"classifier event must be at least 3 bytes, got {len(b)}")
    try:
        kind = ClassifierEventType(b[0])
    except ValueError:
        raise ValueError(f"unknown classifier event type 0x{b[0]:02x}") from None
    if kind is ClassifierEventType.POSE:
        (raw,) = struct.unpack_from("<H", b, 1)
        try:
            return ClassifierEvent(kind, pose=Pose(raw))
        except ValueError:
            raise ValueError(f"unknown pose 0x{raw:04x}") from None
    if kind is ClassifierEventType.ARM_SYNCED:
        arm = Arm(b[1]) if b[1] in Arm._value2member_map_ else Arm.UNKNOWN
        xd = XDirection(b[2]) if b[2] in XDirection._value2member_map_ else XDirection.UNKNOWN
        return ClassifierEvent(kind, arm=arm, x_direction=xd)
    if kind is ClassifierEventType.SYNC_FAILED:
        return ClassifierEvent(kind, sync_result=b[1])
    return ClassifierEvent(kind)


def encode_classifier_event(event: ClassifierEvent, length: int = 6) -> bytes:
    """What a Myo indicates for ``event`` (``length`` bytes: 3 per myohw.h, 6 as firmware 1.x
    sends, zero-padded)."""
    if length < 3:
        raise ValueError("a classifier event has at least 3 bytes")
    head = bytes([int(event.type)])
    if event.type is ClassifierEventType.POSE:
        body = struct.pack("<H", int(event.pose if event.pose is not None else Pose.UNKNOWN))
    elif event.type is ClassifierEventType.ARM_SYNCED:
        body = bytes(
            [
                int(event.arm if event.arm is not None else Arm.UNKNOWN),
                int(event.x_direction if event.x_direction is not None else XDirection.UNKNOWN),
            ]
        )
    elif event.type is ClassifierEventType.SYNC_FAILED:
        body = bytes([event.sync_result or 1, 0])
    else:
        body = b"\x00\x00"
    return (head + body).ljust(length, b"\x00")
