"""Typed, validated command and state values exchanged between the processes.

These are the NumPy-side forms of the bus messages (``hitl.messages`` converts them to and
from ROS 2 CDR). Devices produce them, the robot loop consumes them; neither sees the wire.

Units are SI; every value names its frame.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class Mode(StrEnum):
    """Robot control modes (thesis §4.2.1, plus the safety layer's hold)."""

    IDLE = "idle"
    """Holding the start pose; whole-body impedance with the default stiffness."""
    LOCOMOTION = "locomotion"
    """Base driven by the operator's virtual torques; arm in a decoupled soft impedance."""
    MANIPULATION = "manipulation"
    """Whole-body impedance tracking the operator's hand pose and stiffness."""
    HOLD = "hold"
    """Safe hold after a watchdog or liveliness loss: base ramps to 0, arm compliant."""


@dataclass(frozen=True, slots=True)
class PoseCommand:
    """Desired end-effector pose in the world frame.

    position: (3,) metres, world frame. quaternion: (4,) unit quaternion (x, y, z, w), world.
    """

    position: FloatArray
    quaternion: FloatArray
    stamp: float = 0.0


@dataclass(frozen=True, slots=True)
class TwistCommand:
    """Desired end-effector twist (feed-forward), world frame, m/s and rad/s."""

    linear: FloatArray
    angular: FloatArray
    stamp: float = 0.0


@dataclass(frozen=True, slots=True)
class StiffnessCommand:
    """Desired Cartesian stiffness K (6x6, symmetric positive definite), world frame.

    Blocks: [N/m, N/rad; Nm/m, Nm/rad]; rows/cols ordered (x, y, z, rx, ry, rz) at the EE.
    """

    stiffness: FloatArray
    stamp: float = 0.0


@dataclass(frozen=True, slots=True)
class BaseWrenchCommand:
    """Direct virtual torque on the base admittance (thesis Eqs. 2.17, 4.3), base frame.

    force: (2,) N along the base's x (forward) and y (left); torque_z: N m about z.
    """

    force: FloatArray
    torque_z: float = 0.0
    stamp: float = 0.0


@dataclass(frozen=True, slots=True)
class ModeCommand:
    """A request to switch mode (an event: never dropped)."""

    mode: Mode
    reason: str = ""
    stamp: float = 0.0


@dataclass(frozen=True, slots=True)
class HandCommand:
    """Hand closure in [0, 1] (0 open, 1 closed): the single synergy of the hand."""

    closure: float
    stamp: float = 0.0


class IntentKind(StrEnum):
    """What a user intent from the AR device is (thesis §4.1.2, Fig. 4.7)."""

    VOICE = "voice"
    """A keyword the headset's speech recogniser heard (``value``), with its confidence."""
    GESTURE = "gesture"
    """A hand gesture (``value`` tap or hold), on ``target`` if one was gazed at."""
    GAZE = "gaze"
    """The gazed target changed (``target``, empty for none), with the ray."""
    PRESENCE = "presence"
    """The headset went silent (``value`` lost) or came back (present)."""
    HEARTBEAT = "heartbeat"
    """The headset is alive (relayed at a low rate so the task machine can time it out)."""


INTENT_VALUES: dict[IntentKind, frozenset[str] | None] = {
    IntentKind.VOICE: None,  # any keyword matching KEYWORD_RE
    IntentKind.GESTURE: frozenset({"tap", "hold"}),
    IntentKind.GAZE: frozenset({""}),
    IntentKind.PRESENCE: frozenset({"lost", "present"}),
    IntentKind.HEARTBEAT: frozenset({""}),
}
"""The values each intent kind allows (None: a voice keyword, see ``KEYWORD_RE``)."""

KEYWORD_RE = re.compile(r"^[a-z][a-z0-9_]{0,31}$")
"""A voice keyword: lowercase ASCII letter, then up to 31 letters, digits or underscores."""
TARGET_RE = re.compile(r"^[A-Za-z0-9_.\-]{1,64}$")
"""A named target (hologram or scene object) id."""


@dataclass(frozen=True, slots=True)
class IntentCommand:
    """A user intent from the AR device (an event: never dropped; thesis §4.1.2, Fig. 4.7).

    kind/value: see :class:`IntentKind` and ``INTENT_VALUES``. target: the named target gazed
    at or acted on ("" for none). confidence: the voice recogniser's, in [0, 1] (1 otherwise).
    origin (3,) m and direction (3,) unit vector: the gaze ray in the **robot's world frame**
    (the AR bridge applies the headset-world registration), or both None. device: the
    headset's session id; device_seq: its sequence number of this intent. stamp: when the
    bridge received it, on the robot's clock (s).
    """

    kind: IntentKind
    value: str = ""
    target: str = ""
    confidence: float = 1.0
    origin: FloatArray | None = None
    direction: FloatArray | None = None
    device: str = ""
    device_seq: int = 0
    stamp: float = 0.0


GESTURE_POSES: tuple[str, ...] = (
    "rest",
    "fist",
    "wave_in",
    "wave_out",
    "fingers_spread",
    "double_tap",
)
"""The Myo's pose names (``myohw_pose_t``: rest 0, fist 1, wave_in 2, wave_out 3,
fingers_spread 4, double_tap 5)."""


@dataclass(frozen=True, slots=True)
class GestureCommand:
    """A recognised hand gesture (an event: never dropped; one gesture yields one event).

    pose: one of :data:`GESTURE_POSES`. confidence: 0..1 (the classifier's posterior of the
    debounced window vote; 1.0 for the Myo's onboard classifier, which reports none).
    """

    pose: str
    confidence: float = 1.0
    stamp: float = 0.0


@dataclass(frozen=True, slots=True)
class HandleCommand:
    """The force/torque handle's clamp state (an event: never dropped).

    clamped: True when the push switch reports the wearable part clamped (the conjoined mode
    may start), False at release (the handle's pose/twist commands stop at once).
    """

    clamped: bool
    stamp: float = 0.0


PRIORITY_PRESETS: dict[str, tuple[float, float, float, float]] = {
    "balanced": (1.0, 1.0, 1.0, 1.0),
    "arm": (10.0**0.5, 10.0**0.5, 10.0**0.5, 1.0),
    "base": (1.0, 1.0, 1.0, 10.0**0.5),
    "pallet_jack": (1.0, 1.0, 20.0**0.5, 1.0),
}
"""Named arm/base priorities: (η_Bx, η_By, η_Byaw, η_A) of H (thesis Eqs. A.10, 3.53).
``balanced``: H = I, the plain whole-body controller. ``arm``: the base is heavy (η_B = √10,
10× the weight on its torques): the arm moves, the base follows slowly. ``base``: the arm is
heavy (η_A = √10): the base does more of the motion. ``pallet_jack``: the thesis' set for
the pallet jack (§3.3.4), η_A = η_Bx = η_By = 1, η_Byaw = √20: base yaw discouraged."""
PRIORITY_BOUNDS: tuple[float, float] = (0.1, 10.0)
"""Range of an explicit weight η (dimensionless): W weighs torques by η², so this spans a
factor 10⁴ between joint groups, beyond which the weighted problem is numerically one-sided."""


@dataclass(frozen=True, slots=True)
class PriorityCommand:
    """Arm/base priority (an event): weights (4,) = (η_Bx, η_By, η_Byaw, η_A), each > 0, and
    the preset's name (``custom`` for explicit weights)."""

    weights: FloatArray
    preset: str = "custom"
    stamp: float = 0.0


Command = (
    PoseCommand
    | TwistCommand
    | StiffnessCommand
    | BaseWrenchCommand
    | ModeCommand
    | HandCommand
    | IntentCommand
    | GestureCommand
    | HandleCommand
    | PriorityCommand
)


@dataclass(slots=True)
class RejectionCounter:
    """Counts rejected messages per reason; never raises."""

    counts: dict[str, int] = field(default_factory=dict)

    def add(self, reason: str) -> None:
        self.counts[reason] = self.counts.get(reason, 0) + 1

    @property
    def total(self) -> int:
        return sum(self.counts.values())
