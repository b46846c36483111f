"""Operator-side device interface (in the spirit of LeRobot's teleoperator class).

A device turns human signals into commands. Each device family has three interchangeable
sources: ``live`` (the real protocol), ``replay`` (a recorded file) and ``synthetic`` (a
generator). Devices never see the robot, the simulator or the bus: the operator process polls
them and publishes what they return.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from types import TracebackType
from typing import Literal, Self

from hitl.commands import Command

SourceKind = Literal["live", "replay", "synthetic"]


@dataclass(frozen=True, slots=True)
class DeviceOutput:
    """One command for one stream (the stream name is the last key segment, e.g. ``pose``)."""

    stream: str
    command: Command


class DeviceError(RuntimeError):
    """A device could not connect or its input is unusable (the message says why)."""


class Device(ABC):
    """Base class of every operator-side device.

    Subclasses declare ``output_streams`` (stream name -> message kind), implement
    ``connect``/``disconnect`` and ``poll``. ``poll(t)`` is called at the operator loop's rate
    with the operator clock's time ``t`` (s); it returns the commands produced since the last
    call (possibly none). It must never block for long and never raise on bad input samples:
    it drops and counts them (``rejected``) instead.
    """

    name: str = "device"
    output_streams: dict[str, str] = {}

    def __init__(self) -> None:
        self._connected = False
        self.rejected: dict[str, int] = {}

    @property
    def is_connected(self) -> bool:
        return self._connected

    def connect(self) -> None:
        self._connected = True

    def disconnect(self) -> None:
        self._connected = False

    @abstractmethod
    def poll(self, t: float) -> list[DeviceOutput]:
        """Commands produced up to operator time ``t`` (s)."""

    @property
    def finished(self) -> bool:
        """True when a finite source (a replay, a scripted scenario) has nothing more to say."""
        return False

    def _reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1

    def __enter__(self) -> Self:
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.disconnect()
