"""Live raw EMG from a Thalmic Myo armband over Bluetooth LE (bleak), for tele-impedance.

The protocol (UUIDs, set-mode command, EMG notification layout) lives in
:mod:`devices.myo.protocol` and the bleak link in :mod:`devices.myo.ble`, shared with the
gesture device; this module configures the link for raw EMG only: set mode {emg raw 0x03, imu
none, classifier off} at connect, the four EMG characteristics subscribed, EMG off at close.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from devices.myo.ble import FloatArray, MyoBleLink, MyoEmgReceiver
from devices.myo.protocol import (
    COMMAND_CHAR,
    CONTROL_SERVICE,
    EMG_CHARS,
    EMG_MODE_FILTERED,
    EMG_MODE_NONE,
    EMG_MODE_RAW,
    EMG_RATE_HZ,
    EMG_SERVICE,
    MYO_UUID_TEMPLATE,
    N_CHANNELS,
    NOTIFICATION_BYTES,
    encode_emg_notification,
    parse_emg_notification,
    set_mode_command,
)

__all__ = [
    "COMMAND_CHAR",
    "CONTROL_SERVICE",
    "EMG_CHARS",
    "EMG_MODE_FILTERED",
    "EMG_MODE_NONE",
    "EMG_MODE_RAW",
    "EMG_RATE_HZ",
    "EMG_SERVICE",
    "MYO_UUID_TEMPLATE",
    "N_CHANNELS",
    "NOTIFICATION_BYTES",
    "MyoBleakLink",
    "MyoEmgReceiver",
    "encode_emg_notification",
    "parse_emg_notification",
    "select_channels",
    "set_mode_command",
]


class MyoBleakLink(MyoBleLink):
    """The raw-EMG configuration of :class:`~devices.myo.ble.MyoBleLink`: switches the Myo to
    raw EMG, subscribes the 4 EMG characteristics into ``receiver``, EMG off at close."""

    def __init__(
        self,
        address: str,
        receiver: MyoEmgReceiver,
        client_factory: Callable[[str], Any] | None = None,
        timeout: float = 20.0,
    ) -> None:
        self.receiver = receiver
        super().__init__(
            address,
            setup=[set_mode_command(EMG_MODE_RAW)],
            teardown=[set_mode_command(EMG_MODE_NONE)],
            subscriptions={u: receiver.handle_notification for u in EMG_CHARS},
            client_factory=client_factory,
            timeout=timeout,
        )


def select_channels(x: FloatArray, channels: Sequence[int]) -> FloatArray:
    """Columns of a (n, 8) Myo block (the pods over biceps/triceps, chosen at donning)."""
    return np.asarray(x)[:, list(channels)]
