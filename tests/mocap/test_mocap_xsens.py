"""Xsens MVN real-time streaming over real UDP on 127.0.0.1.

Datagrams are built here byte by byte from the specification's layout (MVN real-time
network streaming protocol specification, rev. N: 24-byte header "MXTP##", big-endian
fields; type 02 = 23 × (int32 segment ID, 3 float32 position in cm, 4 float32 quaternion
re, i, j, k); type 24 = 3 float32 CoM), independently of the parser's own structs.
"""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np
import pytest

from devices.mocap.devices import MocapLive
from devices.mocap.xsens_stream import MvnParseError, parse_datagram

# segment origins (cm, Z-up, facing +x) of a standing person, in the spec's Table 1 order;
# the body above the ankles is 6 cm forward (quiet stance: CoM in front of the ankles)
SEGMENT_ORIGINS_CM = [
    (6, 0, 93),
    (6, 0, 104),
    (6, 0, 113),
    (6, 0, 122),
    (6, 0, 131),
    (6, 0, 146),
    (6, 0, 155),
    (6, -3, 140),
    (6, -19, 143),
    (6, -20, 114),
    (6, -20, 88),
    (6, 3, 140),
    (6, 19, 143),
    (6, 20, 114),
    (6, 20, 88),
    (6, -10, 93),
    (3, -10, 50),
    (0, -10, 8.5),
    (15, -10, 1.5),
    (6, 10, 93),
    (3, 10, 50),
    (0, 10, 8.5),
    (15, 10, 1.5),
]


def header(msg_type: bytes, n_items: int, payload: int, sample: int = 1, tc_ms: int = 0) -> bytes:
    return (
        b"MXTP"
        + msg_type
        + sample.to_bytes(4, "big")
        + bytes([0x80, n_items])
        + tc_ms.to_bytes(4, "big")
        + bytes([0, 23, 0, 0])  # character ID, body segments, props, finger segments
        + b"\x00\x00"  # reserved
        + payload.to_bytes(2, "big")
    )


def pose_datagram(sample: int = 1, tc_ms: int = 0, quat=(1.0, 0.0, 0.0, 0.0), shift_cm=0.0):
    body = b""
    for i, (x, y, z) in enumerate(SEGMENT_ORIGINS_CM):
        body += (i + 1).to_bytes(4, "big", signed=True)
        for v in (x + shift_cm, y, z, *quat):
            body += struct.pack(">f", v)
    return header(b"02", 23, len(body), sample, tc_ms) + body


def com_datagram() -> bytes:
    body = b"".join(struct.pack(">f", v) for v in (1.0, -2.0, 95.0))
    return header(b"24", 1, len(body)) + body


def test_header_is_24_bytes_and_pose_is_32_bytes_per_segment():
    d = pose_datagram()
    assert len(d) == 24 + 23 * 32
    msg = parse_datagram(d)
    np.testing.assert_allclose(msg.positions["RightHand"], [0.06, -0.20, 0.88], atol=1e-6)
    assert msg.header.last_datagram and msg.header.n_body_segments == 23


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (pose_datagram()[:10], "truncated header"),
        (b"XXXX02" + pose_datagram()[6:], "bad id string"),
        (pose_datagram()[:-5], "payload size mismatch"),
        (header(b"02", 22, 23 * 32) + pose_datagram()[24:], "item count mismatch"),
        (pose_datagram(quat=(0.5, 0.0, 0.0, 0.0)), "non-unit quaternion"),
        (pose_datagram(shift_cm=math.nan), "non-finite value"),
        (header(b"99", 0, 0), "unsupported type 99"),
    ],
)
def test_bad_datagrams_are_rejected_with_a_reason(data, reason):
    with pytest.raises(MvnParseError) as e:
        parse_datagram(data)
    assert e.value.reason == reason


def _drain(dev: MocapLive, expected: int, t: float) -> list:
    """Poll until ``expected`` datagrams were received (select-based waits, no sleeps)."""
    out = []
    deadline = time.monotonic() + 5.0
    while dev.receiver.received < expected and time.monotonic() < deadline:
        if dev.wait(0.5):
            out += dev.poll(t)
    return out


def test_live_device_over_loopback_counts_bad_packets_and_keeps_going():
    dev = MocapLive(port=0)
    with dev, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        addr = ("127.0.0.1", dev.port)
        for k in range(5):  # 5 good frames at 80 Hz sender time
            tx.sendto(pose_datagram(sample=k, tc_ms=k * 12), addr)
        tx.sendto(com_datagram(), addr)
        out = _drain(dev, 6, t=1.0)
        streams = [o.stream for o in out]
        assert streams.count("base_wrench") == 1 and streams.count("mode") == 1
        wrench = next(o.command for o in out if o.stream == "base_wrench")
        np.testing.assert_allclose(wrench.force, [0.0, 0.0])  # standing still: dead-zone
        np.testing.assert_allclose(dev.xsens_com, [0.01, -0.02, 0.95], atol=1e-6)
        bad = [
            pose_datagram()[:10],
            b"XXXX02" + pose_datagram()[6:],
            pose_datagram()[:-5],
            pose_datagram(quat=(0.5, 0.0, 0.0, 0.0)),
            pose_datagram(shift_cm=math.nan),
            b"",
        ]
        for b in bad:
            tx.sendto(b, addr)
        tx.sendto(pose_datagram(sample=9, tc_ms=100), addr)  # a good one after the bad ones
        out = _drain(dev, 6 + len(bad) + 1, t=2.0)
        assert sum(dev.rejected.values()) == len(bad)
        assert dev.rejected["truncated header"] == 2  # the 10-byte and the empty datagram
        assert [o.stream for o in out] == ["base_wrench"]
