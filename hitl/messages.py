"""ROS 2 messages on the wire: CDR encoding via a rosbags type store, no ROS install needed.

Standard types where they exist (geometry_msgs, sensor_msgs, std_msgs, rosgraph_msgs) and the
toolkit's own ``hitl_msgs`` (``hitl/interfaces/hitl_msgs/msg/*.msg``, also shipped as a ROS 2
interface package). A recording is a copy of these bytes.

Every sample's sequence number and source id travel in the Zenoh attachment
(:func:`encode_attachment`): 8 bytes little-endian unsigned sequence, then the UTF-8 source id.
"""

from __future__ import annotations

import struct
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

HITL_MSGS_DIR = Path(str(resources.files("hitl") / "interfaces" / "hitl_msgs" / "msg"))

_ATT = struct.Struct("<Q")


@cache
def typestore() -> Typestore:
    """The ROS 2 (Humble) type store with ``hitl_msgs`` registered."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for path in sorted(HITL_MSGS_DIR.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"hitl_msgs/msg/{path.stem}"))
    store.register(types)
    return store


def msg_definition(msgtype: str) -> str:
    """The ``ros2msg`` schema text of a type with its dependencies (MCAP convention)."""
    return typestore().generate_msgdef(msgtype, ros_version=2)[0]


def hitl_msg_files() -> dict[str, str]:
    """``hitl_msgs`` type name -> .msg text."""
    return {f"hitl_msgs/msg/{p.stem}": p.read_text() for p in sorted(HITL_MSGS_DIR.glob("*.msg"))}


def encode(msg: Any) -> bytes:
    """CDR-encode a message object of the type store."""
    return bytes(typestore().serialize_cdr(msg, msg.__msgtype__))


def decode(data: bytes | memoryview, msgtype: str) -> Any:
    """CDR-decode; raises on malformed bytes (callers turn that into a rejection)."""
    return typestore().deserialize_cdr(bytes(data), msgtype)


def encode_attachment(seq: int, source: str) -> bytes:
    return _ATT.pack(seq) + source.encode()


def decode_attachment(data: bytes | None) -> tuple[int, str]:
    """(sequence, source id); raises ValueError if absent or malformed."""
    if data is None or len(data) < _ATT.size:
        raise ValueError("missing or short attachment (sequence, source)")
    (seq,) = _ATT.unpack_from(data)
    return seq, bytes(data[_ATT.size :]).decode()


# ---------------------------------------------------------------- constructors
class _T:
    """Lazy access to type-store classes by short name."""

    def __getattr__(self, name: str) -> Any:
        table = {
            "Time": "builtin_interfaces/msg/Time",
            "Header": "std_msgs/msg/Header",
            "Point": "geometry_msgs/msg/Point",
            "Quaternion": "geometry_msgs/msg/Quaternion",
            "Vector3": "geometry_msgs/msg/Vector3",
            "Pose": "geometry_msgs/msg/Pose",
            "PoseStamped": "geometry_msgs/msg/PoseStamped",
            "Twist": "geometry_msgs/msg/Twist",
            "TwistStamped": "geometry_msgs/msg/TwistStamped",
            "Wrench": "geometry_msgs/msg/Wrench",
            "WrenchStamped": "geometry_msgs/msg/WrenchStamped",
            "JointState": "sensor_msgs/msg/JointState",
            "CompressedImage": "sensor_msgs/msg/CompressedImage",
            "Clock": "rosgraph_msgs/msg/Clock",
            "Stiffness": "hitl_msgs/msg/Stiffness",
            "Mode": "hitl_msgs/msg/Mode",
            "HandCommand": "hitl_msgs/msg/HandCommand",
            "Priority": "hitl_msgs/msg/Priority",
            "ClockAck": "hitl_msgs/msg/ClockAck",
            "RobotStatus": "hitl_msgs/msg/RobotStatus",
            "CenterOfPressure": "hitl_msgs/msg/CenterOfPressure",
            "Intent": "hitl_msgs/msg/Intent",
            "Gesture": "hitl_msgs/msg/Gesture",
            "HandleClamp": "hitl_msgs/msg/HandleClamp",
        }
        cls = typestore().types[table[name]]
        setattr(self, name, cls)
        return cls


T = _T()


def stamp_to_time(t: float) -> Any:
    """Seconds (float, >= 0) -> builtin_interfaces/Time."""
    sec = int(np.floor(t))
    nsec = int(round((t - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return T.Time(sec=sec, nanosec=nsec)


def time_to_stamp(time: Any) -> float:
    return float(time.sec) + float(time.nanosec) * 1e-9


def header(t: float, frame_id: str) -> Any:
    return T.Header(stamp=stamp_to_time(t), frame_id=frame_id)


def pose_stamped(t: float, frame_id: str, p: np.ndarray, quat_xyzw: np.ndarray) -> Any:
    return T.PoseStamped(
        header=header(t, frame_id),
        pose=T.Pose(
            position=T.Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
            orientation=T.Quaternion(
                x=float(quat_xyzw[0]),
                y=float(quat_xyzw[1]),
                z=float(quat_xyzw[2]),
                w=float(quat_xyzw[3]),
            ),
        ),
    )


def _vec(v: np.ndarray) -> Any:
    return T.Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def twist_stamped(t: float, frame_id: str, lin: np.ndarray, ang: np.ndarray) -> Any:
    return T.TwistStamped(
        header=header(t, frame_id), twist=T.Twist(linear=_vec(lin), angular=_vec(ang))
    )


def wrench_stamped(t: float, frame_id: str, force: np.ndarray, torque: np.ndarray) -> Any:
    return T.WrenchStamped(
        header=header(t, frame_id), wrench=T.Wrench(force=_vec(force), torque=_vec(torque))
    )


def stiffness(t: float, frame_id: str, k: np.ndarray) -> Any:
    return T.Stiffness(
        header=header(t, frame_id), stiffness=np.asarray(k, dtype=np.float64).reshape(36).copy()
    )


def mode(t: float, mode_name: str, reason: str = "") -> Any:
    return T.Mode(header=header(t, ""), mode=str(mode_name), reason=reason)


def hand(t: float, closure: float) -> Any:
    return T.HandCommand(header=header(t, ""), closure=float(closure))


def intent(
    t: float,
    kind: str,
    value: str = "",
    target: str = "",
    confidence: float = 1.0,
    origin: np.ndarray | None = None,
    direction: np.ndarray | None = None,
    device: str = "",
    device_seq: int = 0,
) -> Any:
    """An AR user intent (``hitl_msgs/msg/Intent``); the ray, when given, in the world frame."""
    has_ray = origin is not None and direction is not None
    o = np.asarray(origin, dtype=np.float64) if has_ray else np.zeros(3)
    d = np.asarray(direction, dtype=np.float64) if has_ray else np.zeros(3)
    return T.Intent(
        header=header(t, "world"),
        kind=str(kind),
        value=value,
        target=target,
        confidence=float(confidence),
        has_ray=bool(has_ray),
        origin=T.Point(x=float(o[0]), y=float(o[1]), z=float(o[2])),
        direction=_vec(d),
        device=device,
        device_seq=int(device_seq),
    )


def gesture(t: float, pose: str, confidence: float) -> Any:
    return T.Gesture(header=header(t, ""), pose=str(pose), confidence=float(confidence))


def handle_clamp(t: float, clamped: bool) -> Any:
    return T.HandleClamp(header=header(t, ""), clamped=bool(clamped))


def priority(t: float, preset: str, eta: np.ndarray) -> Any:
    """hitl_msgs/Priority: a preset name ("" for explicit) and (η_Bx, η_By, η_Byaw, η_A)."""
    e = [float(x) for x in eta]
    return T.Priority(
        header=header(t, ""),
        preset=preset,
        eta_base_x=e[0],
        eta_base_y=e[1],
        eta_base_yaw=e[2],
        eta_arm=e[3],
    )


def clock(t: float) -> Any:
    return T.Clock(clock=stamp_to_time(t))


def clock_ack(t: float, source: str) -> Any:
    return T.ClockAck(header=header(t, ""), source=source)


def joint_state(
    t: float, names: list[str], q: np.ndarray, v: np.ndarray, effort: np.ndarray
) -> Any:
    return T.JointState(
        header=header(t, ""),
        name=list(names),
        position=np.asarray(q, dtype=np.float64).copy(),
        velocity=np.asarray(v, dtype=np.float64).copy(),
        effort=np.asarray(effort, dtype=np.float64).copy(),
    )


#: Codecs of ``sensor_msgs/CompressedImage`` this toolkit reads and writes.
IMAGE_CODECS: tuple[str, ...] = ("jpeg", "png")


def image_codec(fmt: str) -> str:
    """The codec of a CompressedImage ``format``: "jpeg" or "png".

    Accepts the plain form ("jpeg", "png") and ROS image_transport's
    "<pixel format>; <codec> compressed <pixel format>" (e.g. "bgr8; jpeg compressed bgr8");
    ValueError for anything else.
    """
    codec = fmt.strip().lower()
    if ";" in codec:  # "<pixel format>; <codec> compressed <pixel format>"
        words = codec.split(";", 1)[1].split()
        codec = words[0] if words else ""
    if codec not in IMAGE_CODECS:
        raise ValueError(f"unsupported image format {fmt!r}: expected one of {IMAGE_CODECS}")
    return codec


def compressed_image(t: float, frame_id: str, data: bytes, fmt: str = "jpeg") -> Any:
    """``sensor_msgs/CompressedImage`` of encoded image bytes (JPEG or PNG).

    t: the render stamp, s (the simulation time of the state the image shows); frame_id: the
    camera (``camera_wrist``, ``camera_base``: MuJoCo camera frames, x right, y up, looking
    along -z).
    """
    image_codec(fmt)
    if not data:
        raise ValueError("empty image data")
    return T.CompressedImage(
        header=header(t, frame_id), format=fmt, data=np.frombuffer(data, dtype=np.uint8).copy()
    )


def compressed_image_payload(msg: Any) -> tuple[float, str, str, bytes]:
    """(stamp s, frame_id, codec "jpeg"|"png", encoded bytes) of a decoded CompressedImage;
    ValueError for an unsupported format or empty data (the pixels are not decoded here)."""
    codec = image_codec(str(msg.format))
    data = np.asarray(msg.data, dtype=np.uint8).tobytes()
    if not data:
        raise ValueError("empty image data")
    return time_to_stamp(msg.header.stamp), str(msg.header.frame_id), codec, data


def vec3(v: Any) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=np.float64)


def quat_xyzw(q: Any) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w], dtype=np.float64)
