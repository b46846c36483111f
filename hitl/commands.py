"""Typed, validated command and state values exchanged between the processes.

These are the NumPy-side forms of the bus messages (``hitl.messages`` converts them to and
from ROS 2 CDR). Devices produce them, the robot loop consumes them; neither sees the wire.

Units are SI; every value names its frame.
"""

from __future__ import annotations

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


Command = (
    PoseCommand | TwistCommand | StiffnessCommand | BaseWrenchCommand | ModeCommand | HandCommand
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
