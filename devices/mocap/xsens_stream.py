"""Xsens MVN real-time network streaming (UDP): datagram parser and non-blocking receiver.

Implemented from Xsens' "MVN real-time network streaming Protocol Specification" (document
MV0305P, revision N, September 2018), found with the project's search tool in the public code
corpus. Facts used (all big-endian, "network byte order"):

Header, 24 bytes: 6-byte ASCII ID ``"MXTP"`` + 2-digit message type (e.g. ``"MXTP02"``);
uint32 sample counter; uint8 datagram counter (bit 7 set on the last datagram of a sample,
0x80 when one datagram carries it all); uint8 number of items; uint32 time code (ms since the
start of the recording); uint8 character ID; uint8 number of body segments (23, from MVN
2019); uint8 number of props; uint8 number of finger-tracking segments; 2 reserved bytes;
uint16 payload size (datagram size without the header).

Type 02, pose data (quaternion), 32 bytes per item: int32 segment ID (= segment index + 1;
Pelvis 1 … Left Toe 23, the spec's Table 1), float32 x, y, z position, float32 q1 (re), q2, q3,
q4 (i, j, k) rotation; Z-up, right-handed. Type 24, centre of mass: float32 x, y, z. The spec
gives positions in **cm** (§2.5.6) — ``position_scale`` (default 0.01) converts to metres;
set it to 1.0 for senders that stream metres.

Rejected (counted by reason, never raised): shorter than the header, wrong ID, unsupported
type, payload size ≠ bytes received, items × item size ≠ payload, segment ID out of range,
non-finite values, non-unit quaternion (|‖q‖ − 1| > 1e-3).
"""

from __future__ import annotations

import math
import socket
import struct
from dataclasses import dataclass, field

import numpy as np

from devices.mocap.trial import FloatArray

HEADER = struct.Struct(">6sIBBIBBBB2sH")
assert HEADER.size == 24
POSE_ITEM = struct.Struct(">i3f4f")
assert POSE_ITEM.size == 32
COM_ITEM = struct.Struct(">3f")
DEFAULT_PORT = 9763

SEGMENTS = (
    "Pelvis",
    "L5",
    "L3",
    "T12",
    "T8",
    "Neck",
    "Head",
    "RightShoulder",
    "RightUpperArm",
    "RightForeArm",
    "RightHand",
    "LeftShoulder",
    "LeftUpperArm",
    "LeftForeArm",
    "LeftHand",
    "RightUpperLeg",
    "RightLowerLeg",
    "RightFoot",
    "RightToe",
    "LeftUpperLeg",
    "LeftLowerLeg",
    "LeftFoot",
    "LeftToe",
)
"""Body segments by index (ID = index + 1), spec Table 1."""


@dataclass(frozen=True, slots=True)
class MvnHeader:
    message_type: str
    sample_counter: int
    datagram_counter: int
    n_items: int
    time_code_ms: int
    character_id: int
    n_body_segments: int
    n_props: int
    n_finger_segments: int
    payload_size: int

    @property
    def last_datagram(self) -> bool:
        return bool(self.datagram_counter & 0x80)


@dataclass(frozen=True, slots=True)
class MvnPose:
    """Type 02 content: segment name -> position (3,) m and quaternion (w, x, y, z), Z-up."""

    header: MvnHeader
    positions: dict[str, FloatArray]
    quaternions: dict[str, FloatArray]


@dataclass(frozen=True, slots=True)
class MvnCom:
    """Type 24 content: whole-body centre of mass (3,) m, Z-up."""

    header: MvnHeader
    com: FloatArray


class MvnParseError(ValueError):
    """A datagram that does not follow the specification (``reason`` is the counter key)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def parse_header(data: bytes) -> MvnHeader:
    if len(data) < HEADER.size:
        raise MvnParseError("truncated header")
    ident, sc, dc, n, tc, cid, nb, npr, nf, _res, size = HEADER.unpack_from(data)
    if ident[:4] != b"MXTP" or not ident[4:].isdigit():
        raise MvnParseError("bad id string")
    if size != len(data) - HEADER.size:
        raise MvnParseError("payload size mismatch")
    return MvnHeader(ident[4:].decode(), sc, dc, n, tc, cid, nb, npr, nf, size)


def parse_datagram(data: bytes, position_scale: float = 0.01) -> MvnPose | MvnCom:
    """Parse one datagram (types 02 and 24); raises MvnParseError with a reason."""
    h = parse_header(data)
    body = memoryview(data)[HEADER.size :]
    if h.message_type == "02":
        if h.n_items * POSE_ITEM.size != len(body):
            raise MvnParseError("item count mismatch")
        positions: dict[str, FloatArray] = {}
        quats: dict[str, FloatArray] = {}
        for sid, x, y, z, q0, q1, q2, q3 in POSE_ITEM.iter_unpack(body):
            if not 1 <= sid <= len(SEGMENTS):
                continue  # props / finger segments: not used here, skipped per spec order
            vals = (x, y, z, q0, q1, q2, q3)
            if not all(math.isfinite(v) for v in vals):
                raise MvnParseError("non-finite value")
            q = np.array([q0, q1, q2, q3])
            if abs(float(np.linalg.norm(q)) - 1.0) > 1e-3:
                raise MvnParseError("non-unit quaternion")
            name = SEGMENTS[sid - 1]
            positions[name] = np.array([x, y, z]) * position_scale
            quats[name] = q
        if not positions:
            raise MvnParseError("no body segment")
        return MvnPose(h, positions, quats)
    if h.message_type == "24":
        if len(body) != COM_ITEM.size:
            raise MvnParseError("item count mismatch")
        com = np.array(COM_ITEM.unpack_from(body))
        if not np.all(np.isfinite(com)):
            raise MvnParseError("non-finite value")
        return MvnCom(h, com * position_scale)
    raise MvnParseError(f"unsupported type {h.message_type}")


@dataclass
class MvnReceiver:
    """Non-blocking UDP receiver of MVN datagrams; bad datagrams are counted in ``rejected``.

    ``bind`` opens the socket (port 0 picks a free port; ``port`` then holds it). ``poll``
    drains what has arrived without blocking; ``wait`` blocks up to ``timeout`` s (select) for
    the next datagram — for tests and loops that must not spin.
    """

    port: int = DEFAULT_PORT
    host: str = "127.0.0.1"
    position_scale: float = 0.01
    max_datagram: int = 65535
    rejected: dict[str, int] = field(default_factory=dict)
    received: int = 0
    sock: socket.socket | None = None

    def bind(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((self.host, self.port))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def wait(self, timeout: float) -> bool:
        """Block up to ``timeout`` s until a datagram is readable (select)."""
        import select

        if self.sock is None:
            return False
        ready, _, _ = select.select([self.sock], [], [], timeout)
        return bool(ready)

    def poll(self) -> list[MvnPose | MvnCom]:
        """All datagrams received since the last call, parsed; bad ones counted and dropped."""
        out: list[MvnPose | MvnCom] = []
        if self.sock is None:
            return out
        while True:
            try:
                data = self.sock.recv(self.max_datagram)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self._reject("socket error")
                break
            self.received += 1
            try:
                out.append(parse_datagram(data, self.position_scale))
            except MvnParseError as e:
                self._reject(e.reason)
            except struct.error:
                self._reject("malformed")
        return out

    def _reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
