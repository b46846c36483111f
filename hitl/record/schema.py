"""The recording format: how bus keys map to MCAP topics, schemas and channels.

One MCAP file per session (see ``hitl/record/README.md``):

* **topic** = ``/`` + the Zenoh key (``hitl/moca/cmd/pose`` -> ``/hitl/moca/cmd/pose``), the
  name zenoh-bridge-ros2dds gives the same data on a ROS 2 graph;
* **schema** = the stream's ROS 2 type (:data:`hitl.streams.STREAMS`), encoding ``ros2msg``,
  text from :func:`hitl.messages.msg_definition` (the type with its dependencies);
* **channel** = one per (key, source id), message encoding ``cdr``, channel metadata
  ``source``, ``key``, ``kind``, ``stream``; a key outside the stream table gets a schemaless
  channel (encoding ``application/octet-stream``) so nothing on the bus is lost;
* **message** = the bus bytes unchanged (the bus carries CDR), ``log_time`` = receive time
  (ns since the Unix epoch, monotonic within a file), ``publish_time`` = the message's own
  stamp (its header stamp, or the ``clock`` field of ``rosgraph_msgs/msg/Clock``; ns on the
  robot's clock), ``sequence`` = the attachment's sequence number (truncated to 32 bits).
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from hitl import keys
from hitl import messages as m
from hitl.streams import STREAMS

SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
RAW_ENCODING = "application/octet-stream"
PROFILE = "ros2"
"""MCAP profile: the ROS 2 profile (ros2msg schemas, CDR messages)."""

META_SESSION = "hitl.session"
META_MODEL = "hitl.model"
META_SOFTWARE = "hitl.software"
META_STATS = "hitl.stats"

MODEL_FILE = Path(__file__).resolve().parents[2] / "sim" / "models" / "moca.xml"
"""MOCA's MJCF (found by path: ``hitl`` does not import ``sim``)."""

_STAMP = struct.Struct("<iI")
_STAMP_BE = struct.Struct(">iI")
CDR_HEADER_SIZE = 4
"""The CDR encapsulation header (2 bytes kind, 2 bytes options) before the first field."""


def topic_of(key: str) -> str:
    """MCAP/ROS 2 topic of a Zenoh key: ``hitl/moca/cmd/pose`` -> ``/hitl/moca/cmd/pose``."""
    return "/" + key.lstrip("/")


def key_of(topic: str) -> str:
    """Inverse of :func:`topic_of`."""
    return topic.lstrip("/")


@dataclass(frozen=True, slots=True)
class KeyInfo:
    """What a bus key carries: kind (cmd|state|feedback), stream name, ROS 2 type or None."""

    key: str
    robot: str
    kind: str
    stream: str
    msgtype: str | None


@cache
def _stream_types() -> dict[tuple[str, str], str]:
    return {(s.kind, s.name): s.msgtype for s in STREAMS}


def key_info(key: str) -> KeyInfo:
    """Stream table lookup for a concrete key; ``msgtype`` is None for an unknown stream."""
    try:
        robot, kind, stream = keys.parse(key)
    except ValueError:
        return KeyInfo(key, "", "", key, None)
    return KeyInfo(key, robot, kind, stream, _stream_types().get((kind, stream)))


@cache
def schema_text(msgtype: str) -> bytes:
    """The ``ros2msg`` schema of a type (with its dependencies), UTF-8."""
    return m.msg_definition(msgtype).encode()


@cache
def has_leading_stamp(msgtype: str) -> bool:
    """Whether the type's first field is a ``std_msgs/Header`` or a ``builtin_interfaces/Time``
    (then the stamp is the first 8 bytes after the CDR header: int32 sec, uint32 nanosec)."""
    fields = m.typestore().fielddefs[msgtype][1]
    if not fields:
        return False
    _, (_, ref) = fields[0]
    return ref in ("std_msgs/msg/Header", "builtin_interfaces/msg/Time")


def stamp_ns(data: bytes | bytearray | memoryview, msgtype: str | None) -> int | None:
    """The message's own stamp (ns) read from its CDR bytes, without decoding; None if the type
    has no leading stamp or the bytes are too short."""
    if msgtype is None or not has_leading_stamp(msgtype) or len(data) < CDR_HEADER_SIZE + 8:
        return None
    st = _STAMP if data[1] & 1 else _STAMP_BE  # encapsulation kind: 0x0001 CDR_LE, 0x0000 BE
    sec, nsec = st.unpack_from(data, CDR_HEADER_SIZE)
    return sec * 1_000_000_000 + nsec


def with_stamp(data: bytes, msgtype: str | None, t_ns: int) -> bytes:
    """A copy of the CDR bytes with the leading stamp replaced by ``t_ns`` (ns, >= 0); the bytes
    unchanged if the type has no leading stamp."""
    if msgtype is None or not has_leading_stamp(msgtype) or len(data) < CDR_HEADER_SIZE + 8:
        return data
    buf = bytearray(data)
    st = _STAMP if buf[1] & 1 else _STAMP_BE
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    st.pack_into(buf, CDR_HEADER_SIZE, sec, nsec)
    return bytes(buf)


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def software_versions() -> dict[str, str]:
    """Versions recorded in ``hitl.software``: hitl (+ git commit when in a work tree), Python,
    and the libraries the data path depends on."""
    import platform
    import subprocess
    from importlib.metadata import PackageNotFoundError, version

    out: dict[str, str] = {"python": platform.python_version()}
    for dist in ("hitl", "mcap", "mcap-ros2-support", "eclipse-zenoh", "mujoco", "pin", "rosbags"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    root = MODEL_FILE.parents[2]
    try:
        rev = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        if rev.returncode == 0:
            out["git_commit"] = rev.stdout.strip()
            dirty = subprocess.run(
                ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                capture_output=True,
                text=True,
                timeout=5,
            )
            out["git_dirty"] = "true" if dirty.stdout.strip() else "false"
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def model_metadata(scene: str | None = None) -> dict[str, str]:
    """``hitl.model``: the robot model file and its sha256 (and the scene file's, if known)."""
    out = {"file": "sim/models/moca.xml", "sha256": sha256_file(MODEL_FILE)}
    if scene:
        named = MODEL_FILE.parents[1] / "scenes" / f"{scene}.xml"
        path = named if named.is_file() else Path(scene)
        if path.is_file():
            out["scene"] = str(scene)
            out["scene_sha256"] = sha256_file(path)
    return out
