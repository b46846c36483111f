"""Fixed-layout CDR encoding for the robot's 100 Hz state streams.

A message whose strings and sequence lengths never change (a PoseStamped in frame "world", a
JointState of the same 10 joints, a 6×6 Stiffness) has a byte layout that never changes
either: only its stamp and its float64 fields do. :class:`FixedCdr` serializes one sample
with rosbags (the reference encoder, :func:`hitl.messages.encode`), finds where each float64
field sits in those bytes, and from then on encodes by copying the template and writing the
stamp and the values in place: about 2 µs instead of 10–40 µs per message, and no message
objects allocated. The output is byte-for-byte what rosbags would produce (tested).

The offsets are found with sentinels: the builder is called once with distinct, improbable
float64 values, and each must occur exactly once in the serialized bytes, at an offset aligned
for float64; anything else (a builder that transforms its inputs, a variable-length field
that moved) is refused at construction.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import Any

import numpy as np

from hitl import messages as m

CDR_HEADER = 4
"""Bytes of the CDR encapsulation header before the message."""
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec (little-endian)


def _sentinels(n: int) -> np.ndarray:
    """n distinct float64 values that no real field holds by accident."""
    return -1.0e-300 * (1.0 + np.arange(n) / 1024.0) - np.pi * 1e-305


class FixedCdr:
    """Encoder for one fixed-layout message shape.

    ``build(t, values)`` returns the rosbags message for stamp ``t`` (s) and the (n,) float64
    ``values``, which it must copy into float64 fields unchanged (any order). The message must
    start with a std_msgs/Header (or be stamped at the first field, like Clock).
    """

    def __init__(self, build: Callable[[float, np.ndarray], Any], n: int) -> None:
        self.n = n
        probe = _sentinels(n)
        template = bytearray(m.encode(build(0.0, probe)))
        if template[:2] != b"\x00\x01":
            raise ValueError("FixedCdr: expected little-endian CDR (encapsulation 0x0001)")
        offsets = np.empty(n, dtype=np.int64)
        for k, value in enumerate(probe):
            pattern = struct.pack("<d", float(value))
            at = template.find(pattern)
            if at < 0 or template.find(pattern, at + 1) >= 0:
                raise ValueError(f"FixedCdr: value {k} is not copied exactly once into the message")
            if (at - CDR_HEADER) % 8:
                raise ValueError(f"FixedCdr: value {k} is not at a float64-aligned offset")
            offsets[k] = at
        self._template = bytes(template)
        # float64 slots of the message body, in order of ``values``
        self._index = (offsets - CDR_HEADER) // 8
        self._body_words = (len(template) - CDR_HEADER) // 8
        self._contiguous = bool(np.all(np.diff(offsets) == 8))
        self._first = int(offsets[0])

    def encode(self, t: float, values: np.ndarray) -> bytes:
        """The CDR bytes of the message with stamp ``t`` (s) and ``values`` (n,)."""
        buf = bytearray(self._template)
        sec = math.floor(t)  # as hitl.messages.stamp_to_time
        nsec = round((t - sec) * 1e9)
        if nsec >= 1_000_000_000:
            sec, nsec = sec + 1, nsec - 1_000_000_000
        _STAMP.pack_into(buf, CDR_HEADER, sec, nsec)
        v = np.asarray(values, dtype="<f8")
        if self._contiguous:
            np.frombuffer(buf, dtype="<f8", count=self.n, offset=self._first)[:] = v
        else:
            body = np.frombuffer(buf, dtype="<f8", count=self._body_words, offset=CDR_HEADER)
            body[self._index] = v
        return bytes(buf)


# ------------------------------------------------------------------ the state streams
def pose_stamped(frame_id: str) -> FixedCdr:
    """geometry_msgs/PoseStamped; values: position (3) then quaternion x, y, z, w (4)."""
    return FixedCdr(lambda t, v: m.pose_stamped(t, frame_id, v[:3], v[3:7]), 7)


def twist_stamped(frame_id: str) -> FixedCdr:
    """geometry_msgs/TwistStamped; values: linear (3) then angular (3)."""
    return FixedCdr(lambda t, v: m.twist_stamped(t, frame_id, v[:3], v[3:6]), 6)


def wrench_stamped(frame_id: str) -> FixedCdr:
    """geometry_msgs/WrenchStamped; values: force (3) then torque (3)."""
    return FixedCdr(lambda t, v: m.wrench_stamped(t, frame_id, v[:3], v[3:6]), 6)


def stiffness(frame_id: str) -> FixedCdr:
    """hitl_msgs/Stiffness; values: the 6×6 matrix, row-major (36)."""
    return FixedCdr(lambda t, v: m.stiffness(t, frame_id, v.reshape(6, 6)), 36)


def joint_state(names: list[str]) -> FixedCdr:
    """sensor_msgs/JointState of the joints ``names``; values: position, velocity, effort."""
    n = len(names)
    return FixedCdr(
        lambda t, v: m.joint_state(t, list(names), v[:n], v[n : 2 * n], v[2 * n :]), 3 * n
    )
