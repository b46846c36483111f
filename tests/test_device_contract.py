"""The device contract in :mod:`hitl.device`: declared outputs, lifecycle, config registry."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from hitl.commands import Command, HandCommand
from hitl.device import (
    Device,
    DeviceConfig,
    DeviceError,
    RobotFeedback,
    device_names,
    make_device,
    register_device,
)


class _Hand(Device):
    name = "test-hand"
    output_types = (HandCommand,)

    def __init__(self, closure: float) -> None:
        super().__init__()
        self.closure = closure
        self.opened = 0
        self.seen: list[RobotFeedback] = []

    def _open(self) -> None:
        self.opened += 1

    def observe(self, feedback: RobotFeedback) -> None:
        self.seen.append(feedback)

    def poll(self, t: float) -> list[Command]:
        if not np.isfinite(self.closure):
            self._reject("non_finite")
            return []
        return [HandCommand(closure=self.closure, stamp=t)]


class _NotACommand:
    pass


class _Bad(_Hand):
    output_types = (_NotACommand,)  # type: ignore[assignment]


def test_connect_opens_once_and_context_manager_disconnects() -> None:
    d = _Hand(0.3)
    with d as dev:
        assert dev.is_connected and d.opened == 1
        dev.connect()
        assert d.opened == 1
    assert not d.is_connected


def test_an_undeclared_bus_type_is_refused_at_connect() -> None:
    with pytest.raises(DeviceError, match="_NotACommand"):
        _Bad(0.1).connect()


def test_an_invalid_sample_produces_no_output_and_is_counted() -> None:
    d = _Hand(float("nan"))
    with d:
        assert d.poll(0.0) == []
        assert d.poll(0.01) == []
    assert d.rejected.counts == {"non_finite": 2}


@dataclass(kw_only=True, frozen=True)
class _HandConfig(DeviceConfig):
    closure: float = 0.5
    """0..1"""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 <= self.closure <= 1.0:
            raise ValueError(f"closure {self.closure} is outside [0, 1]")


@register_device("test-hand", _HandConfig)
def _make_hand(cfg: _HandConfig) -> Device:
    return _Hand(cfg.closure)


def test_registry_builds_from_a_validated_config() -> None:
    assert "test-hand" in device_names()
    d = make_device("test-hand", _HandConfig(closure=0.25))
    with d:
        (cmd,) = d.poll(1.0)
    assert isinstance(cmd, HandCommand) and cmd.closure == 0.25 and cmd.stamp == 1.0
    with pytest.raises(ValueError, match="outside"):
        _HandConfig(closure=2.0)
    with pytest.raises(ValueError, match="source"):
        _HandConfig(source="bogus")
    with pytest.raises(DeviceError, match="unknown device"):
        make_device("no-such-device", _HandConfig())
    with pytest.raises(DeviceError, match="needs a _HandConfig"):
        make_device("test-hand", DeviceConfig())
