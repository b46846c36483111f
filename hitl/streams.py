"""The stream table: every stream's key kind, ROS 2 message type, rate and frame.

The README's stream table is generated from (and tested against) this table.
"""

from __future__ import annotations

from dataclasses import dataclass

from hitl import commands as c


@dataclass(frozen=True, slots=True)
class Stream:
    name: str
    kind: str  # cmd | state | feedback
    msgtype: str
    rate: str
    frame: str
    units: str
    event: bool = False  # events are never latest-only: none may be lost
    doc: str = ""
    command: type | None = None  # the hitl.commands class a cmd stream carries


STREAMS: tuple[Stream, ...] = (
    # operator -> robot
    Stream(
        "pose",
        "cmd",
        "geometry_msgs/msg/PoseStamped",
        "100 Hz",
        "world",
        "m, unit quaternion",
        doc="EE target pose",
        command=c.PoseCommand,
    ),
    Stream(
        "twist",
        "cmd",
        "geometry_msgs/msg/TwistStamped",
        "100 Hz",
        "world",
        "m/s, rad/s",
        doc="EE target velocity (feed-forward, optional)",
        command=c.TwistCommand,
    ),
    Stream(
        "stiffness",
        "cmd",
        "hitl_msgs/msg/Stiffness",
        "100 Hz",
        "world",
        "N/m, Nm/rad",
        doc="Cartesian stiffness K_d (6x6)",
        command=c.StiffnessCommand,
    ),
    Stream(
        "base_wrench",
        "cmd",
        "geometry_msgs/msg/WrenchStamped",
        "80-100 Hz",
        "base",
        "N, N m",
        doc="direct base virtual torque tau_v^vir (force x, y; torque z)",
        command=c.BaseWrenchCommand,
    ),
    Stream(
        "hand",
        "cmd",
        "hitl_msgs/msg/HandCommand",
        "10-100 Hz",
        "-",
        "0..1",
        doc="hand closure",
        command=c.HandCommand,
    ),
    Stream(
        "mode",
        "cmd",
        "hitl_msgs/msg/Mode",
        "event",
        "-",
        "-",
        event=True,
        doc="mode request",
        command=c.ModeCommand,
    ),
    Stream(
        "intent",
        "cmd",
        "hitl_msgs/msg/Intent",
        "event",
        "world",
        "m, unit vector (gaze ray)",
        event=True,
        doc="AR user intent: voice keyword, gesture, gazed target, headset presence",
        command=c.IntentCommand,
    ),
    Stream(
        "gesture",
        "cmd",
        "hitl_msgs/msg/Gesture",
        "event (<= 10 Hz)",
        "-",
        "pose name, confidence 0..1",
        event=True,
        doc="hand gesture (Myo)",
        command=c.GestureCommand,
    ),
    Stream(
        "handle",
        "cmd",
        "hitl_msgs/msg/HandleClamp",
        "event",
        "-",
        "-",
        event=True,
        doc="force/torque handle clamped or released (push switch)",
        command=c.HandleCommand,
    ),
    Stream(
        "priority",
        "cmd",
        "hitl_msgs/msg/Priority",
        "event",
        "-",
        "η in [0.1, 10]",
        event=True,
        doc="arm/base priority: preset arm, base, balanced, pallet_jack or weights η (A.10, 3.53)",
        command=c.PriorityCommand,
    ),
    Stream(
        "ack",
        "cmd",
        "hitl_msgs/msg/ClockAck",
        "per clock tick",
        "-",
        "s (sim time)",
        event=True,
        doc="lockstep: inputs published up to stamp",
    ),
    # robot -> all
    Stream(
        "joints",
        "state",
        "sensor_msgs/msg/JointState",
        "100 Hz",
        "joint space",
        "m, rad, m/s, rad/s, N, N m",
        doc="q, q_dot and torques of base x, y, yaw, 7 arm joints",
    ),
    Stream(
        "base_pose",
        "state",
        "geometry_msgs/msg/PoseStamped",
        "100 Hz",
        "world",
        "m",
        doc="base frame pose",
    ),
    Stream(
        "base_twist",
        "state",
        "geometry_msgs/msg/TwistStamped",
        "100 Hz",
        "base",
        "m/s, rad/s",
        doc="base velocity command from the admittance",
    ),
    Stream(
        "ee_pose", "state", "geometry_msgs/msg/PoseStamped", "100 Hz", "world", "m", doc="EE pose"
    ),
    Stream(
        "ee_target",
        "state",
        "geometry_msgs/msg/PoseStamped",
        "100 Hz",
        "world",
        "m",
        doc="EE target the controller tracks (filtered)",
    ),
    Stream(
        "ee_twist",
        "state",
        "geometry_msgs/msg/TwistStamped",
        "100 Hz",
        "world",
        "m/s, rad/s",
        doc="EE twist",
    ),
    Stream(
        "wrench",
        "state",
        "geometry_msgs/msg/WrenchStamped",
        "100 Hz",
        "world (at EE)",
        "N, N m",
        doc="measured external wrench F_ext, hand weight removed",
    ),
    Stream(
        "stiffness_commanded",
        "state",
        "hitl_msgs/msg/Stiffness",
        "100 Hz",
        "world",
        "N/m, Nm/rad",
        doc="last accepted stiffness command (after clipping)",
    ),
    Stream(
        "stiffness_rendered",
        "state",
        "hitl_msgs/msg/Stiffness",
        "100 Hz",
        "world",
        "N/m, Nm/rad",
        doc="stiffness the controller renders now (filtered)",
    ),
    Stream(
        "mode", "state", "hitl_msgs/msg/Mode", "event", "-", "-", event=True, doc="mode entered"
    ),
    Stream(
        "status",
        "state",
        "hitl_msgs/msg/RobotStatus",
        "100 Hz",
        "-",
        "-",
        doc="loop rate, overruns, rejections by reason, watchdog",
    ),
    # one stream per camera (not state/camera/<name>: a key is hitl/<robot>/<kind>/<stream>
    # with no "/" in the stream id, which keys.parse, the recorder and this table rely on)
    Stream(
        "camera_wrist",
        "state",
        "sensor_msgs/msg/CompressedImage",
        "15 Hz",
        "camera_wrist",
        "JPEG, 320x240 px",
        doc="wrist camera image, stamp = sim time of the rendered state (sim/camera.py)",
    ),
    Stream(
        "camera_base",
        "state",
        "sensor_msgs/msg/CompressedImage",
        "15 Hz",
        "camera_base",
        "JPEG, 320x240 px",
        doc="mast camera image, stamp = sim time of the rendered state (sim/camera.py)",
    ),
    Stream(
        "clock",
        "state",
        "rosgraph_msgs/msg/Clock",
        "per tick (lockstep)",
        "-",
        "s (sim time)",
        doc="lockstep: the robot's clock",
    ),
)


def stream(kind: str, name: str) -> Stream:
    for s in STREAMS:
        if s.kind == kind and s.name == name:
            return s
    raise KeyError(f"unknown stream {kind}/{name}")


def command_types(*names: str) -> dict[str, str]:
    """{stream: ROS 2 message type} of the operator streams ``names`` (a device's
    ``output_streams``)."""
    return {n: stream("cmd", n).msgtype for n in names}


def command_classes() -> frozenset[type]:
    """The :mod:`hitl.commands` classes that have a ``cmd`` stream on the bus."""
    return frozenset(s.command for s in STREAMS if s.command is not None)


def markdown_table() -> str:
    rows = ["| stream | key | message type | rate | frame | units |", "|---|---|---|---|---|---|"]
    for s in STREAMS:
        rows.append(
            f"| {s.doc} | `hitl/<robot>/{s.kind}/{s.name}` | `{s.msgtype}` | {s.rate} | "
            f"{s.frame} | {s.units} |"
        )
    return "\n".join(rows)
