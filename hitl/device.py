"""The operator-side device contract (in the spirit of LeRobot's teleoperator class).

A *device* turns human signals into commands (:mod:`hitl.commands`). Each device family has
three interchangeable sources: ``live`` (the real protocol), ``replay`` (a recorded file) and
``synthetic`` (a generator with parameters). Devices never see the robot, the simulator or the
bus: the operator process polls them, publishes what they return, and hands them what the robot
sends back as a :class:`RobotFeedback`.

The contract, tested for every device:

* ``connect()`` / ``disconnect()`` (also as a context manager); ``connect`` checks that every
  declared output type in ``output_types`` is a command type the bus knows how to carry.
* ``poll(t)`` returns the commands produced up to operator time ``t`` (s), possibly none. It
  never blocks for long and never raises on bad input samples.
* **An invalid or missing sample produces no output.** A device never re-publishes an old value
  with a fresh stamp: when its input drops out, its output drops out, so the robot's watchdog
  sees the dropout. Rejected samples are counted per reason in ``rejected``.
* ``observe(feedback)`` receives the robot's latest state as the operator sees it.
* ``finished`` is true when a finite source (a replay, a script) has nothing more to say.

Configuration: every device family has a kw-only, validated config dataclass, registered by name
with :func:`register_device`; :func:`make_device` builds a device from its config.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import Any, ClassVar, Literal, Self, TypeVar, get_args

import numpy as np
from numpy.typing import NDArray

from hitl.commands import Command, RejectionCounter

SourceKind = Literal["live", "replay", "synthetic"]
SOURCE_KINDS: tuple[str, ...] = get_args(SourceKind)

F = NDArray[np.float64]


class DeviceError(RuntimeError):
    """A device could not connect or its input is unusable (the message says why, in one line,
    with a hint where one helps: a CLI prints it as ``hitl: <message>`` and exits 2)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class RobotFeedback:
    """What the robot sends back, as the operator process last received it.

    t: the robot's clock (s) at the state sample. ee_pos (3,) m and ee_quat_xyzw (4,) unit
    quaternion: the EE pose in the world frame. base_pose: (x m, y m, yaw rad) of the base frame
    in the world. wrench: (6,) measured external wrench F_ext at the EE, world frame (N, N m).
    mode: the robot's current mode name. Any field the operator has not received yet is None.
    """

    t: float
    ee_pos: F | None = None
    ee_quat_xyzw: F | None = None
    base_pose: tuple[float, float, float] | None = None
    wrench: F | None = None
    mode: str | None = None


class Device(ABC):
    """Base class of every operator-side device (see the module docstring for the contract).

    Subclasses set ``name`` and ``output_types`` (the command classes they may return), and
    implement :meth:`poll`; they override :meth:`_open`/:meth:`_close` to acquire and release
    their source (socket, file, radio) and :meth:`observe` if they use the robot's feedback.
    """

    name: ClassVar[str] = "device"
    output_types: ClassVar[tuple[type, ...]] = ()

    def __init__(self) -> None:
        self._connected = False
        self.rejected = RejectionCounter()

    # ------------------------------------------------------------ lifecycle
    @property
    def is_connected(self) -> bool:
        return self._connected

    def connect(self) -> None:
        """Check the declared outputs, then open the source. Raises :class:`DeviceError`."""
        if self._connected:
            return
        check_output_types(type(self).__name__, self.output_types)
        self._open()
        self._connected = True

    def disconnect(self) -> None:
        if not self._connected:
            return
        try:
            self._close()
        finally:
            self._connected = False

    def _open(self) -> None:  # noqa: B027 - optional hook
        """Acquire the source (default: nothing to do)."""

    def _close(self) -> None:  # noqa: B027 - optional hook
        """Release the source (default: nothing to do)."""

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

    # ------------------------------------------------------------- the loop
    @abstractmethod
    def poll(self, t: float) -> list[Command]:
        """Commands produced up to operator time ``t`` (s); [] when there is nothing new."""

    def observe(self, feedback: RobotFeedback) -> None:  # noqa: B027 - optional hook
        """The robot's latest feedback (default: ignored)."""

    @property
    def finished(self) -> bool:
        """True when a finite source has nothing more to say."""
        return False

    def _reject(self, reason: str) -> None:
        """Count one dropped input sample (it produces no output)."""
        self.rejected.add(reason)


def check_output_types(owner: str, types: tuple[type, ...]) -> None:
    """Raise :class:`DeviceError` unless every type is a command type with a bus stream."""
    from hitl import streams  # the stream registry knows which command types travel

    known = streams.command_classes()
    unknown = [t.__name__ for t in types if t not in known]
    if not types:
        raise DeviceError(f"{owner} declares no output types")
    if unknown:
        raise DeviceError(
            f"{owner} declares outputs with no bus stream: {', '.join(unknown)} "
            "(add the stream to hitl/streams.py)"
        )


# ---------------------------------------------------------------- registry
@dataclass(kw_only=True, frozen=True)
class DeviceConfig:
    """Base of every device family's config: which source to read (validated on
    construction). Subclasses add their own kw-only fields, each with its unit and bounds in
    the docstring, and validate them in ``__post_init__`` (call ``super().__post_init__()``)."""

    source: str = "synthetic"

    def __post_init__(self) -> None:
        if self.source not in SOURCE_KINDS:
            raise ValueError(f"source {self.source!r} is not one of {', '.join(SOURCE_KINDS)}")


C = TypeVar("C", bound=DeviceConfig)
_REGISTRY: dict[str, tuple[type[DeviceConfig], Callable[[Any], Device]]] = {}


def register_device(
    name: str, config_type: type[C]
) -> Callable[[Callable[[C], Device]], Callable[[C], Device]]:
    """Register the factory that builds device family ``name`` from a ``config_type``.

    Used as a decorator on the factory (a function or the device class itself)."""

    def deco(factory: Callable[[C], Device]) -> Callable[[C], Device]:
        if name in _REGISTRY and _REGISTRY[name][1] is not factory:
            raise ValueError(f"device {name!r} registered twice")
        _REGISTRY[name] = (config_type, factory)
        return factory

    return deco


def device_names() -> list[str]:
    """Registered device family names, sorted."""
    return sorted(_REGISTRY)


def config_type(name: str) -> type[DeviceConfig]:
    try:
        return _REGISTRY[name][0]
    except KeyError:
        raise DeviceError(
            f"unknown device {name!r} (choose one of: {', '.join(device_names())})"
        ) from None


def make_device(name: str, config: DeviceConfig) -> Device:
    """Build device family ``name`` from its config (type-checked against the registry)."""
    ctype = config_type(name)
    if not isinstance(config, ctype):
        raise DeviceError(f"device {name!r} needs a {ctype.__name__}, got {type(config).__name__}")
    return _REGISTRY[name][1](config)
