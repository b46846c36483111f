"""The Myo's Bluetooth LE link with bleak, shared by the EMG and the gesture devices.

:class:`MyoBleLink` connects, writes a list of setup commands to the command characteristic,
subscribes the given characteristics, and undoes it all at close. The asyncio loop runs in a
daemon thread; :meth:`MyoBleLink.open` and :meth:`MyoBleLink.close` block until done.
:class:`MyoEmgReceiver` time-stamps and buffers the raw EMG notifications.

Time stamps: the Myo sends none; sample k gets t_0 + k / 200 Hz, t_0 the host time of the
first notification (the host clock is not used afterwards, so BLE jitter does not distort the
sample spacing). Notifications with a length other than 16 bytes are rejected and counted.
"""

from __future__ import annotations

import asyncio
import threading
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from devices.myo.protocol import (
    COMMAND_CHAR,
    EMG_RATE_HZ,
    N_CHANNELS,
    parse_emg_notification,
)

FloatArray = NDArray[np.float64]
NotifyHandler = Callable[[Any, bytearray], None]


class MyoEmgReceiver:
    """Thread-safe buffer fed by the bleak notification handler.

    ``handle_notification(sender, data)`` is the callback given to ``start_notify``; it may run
    on the BLE thread. :meth:`read_until` drains samples (times s, (n, 8) float counts).
    """

    def __init__(self, clock: Callable[[], float], fs: float = EMG_RATE_HZ) -> None:
        self.clock = clock
        self.fs = fs
        self._lock = threading.Lock()
        self._buf: deque[tuple[float, NDArray[np.int8]]] = deque()
        self._n = 0
        self._t0: float | None = None
        self.rejected: dict[str, int] = {}
        self.notifications = 0

    def handle_notification(self, sender: Any, data: bytes | bytearray) -> None:
        """bleak callback: parse, time-stamp and buffer two samples (never raises)."""
        try:
            s = parse_emg_notification(data)
        except (ValueError, TypeError):
            with self._lock:
                self.rejected["malformed"] = self.rejected.get("malformed", 0) + 1
            return
        with self._lock:
            if self._t0 is None:
                self._t0 = float(self.clock())
            for row in s:
                self._buf.append((self._t0 + self._n / self.fs, row))
                self._n += 1
            self.notifications += 1

    def read_until(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Buffered samples with stamp <= t: (times (n,), samples (n, 8))."""
        out_t, out_x = [], []
        with self._lock:
            while self._buf and self._buf[0][0] <= t:
                ts, row = self._buf.popleft()
                out_t.append(ts)
                out_x.append(row)
        if not out_t:
            return np.zeros(0), np.zeros((0, N_CHANNELS))
        return np.array(out_t), np.array(out_x, dtype=float)


class MyoBleLink:
    """bleak connection to one Myo.

    address: BLE address. setup: commands written (with response) after connecting, in order;
    teardown: commands written before disconnecting. subscriptions: characteristic UUID ->
    notification handler ``(sender, data)``. client_factory: ``bleak.BleakClient`` (default) or
    a stand-in with the same coroutine methods (connect, write_gatt_char, start_notify,
    stop_notify, disconnect). timeout: s for open/close.
    """

    def __init__(
        self,
        address: str,
        *,
        setup: Sequence[bytes],
        teardown: Sequence[bytes],
        subscriptions: Mapping[str, NotifyHandler],
        client_factory: Callable[[str], Any] | None = None,
        timeout: float = 20.0,
    ) -> None:
        self.address = address
        self.setup = tuple(setup)
        self.teardown = tuple(teardown)
        self.subscriptions = dict(subscriptions)
        if client_factory is None:
            from bleak import BleakClient

            client_factory = BleakClient
        self._factory = client_factory
        self.timeout = timeout
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True)
        self._client: Any = None

    async def _open(self) -> None:
        self._client = self._factory(self.address)
        await self._client.connect()
        for cmd in self.setup:
            await self._client.write_gatt_char(COMMAND_CHAR, cmd, response=True)
        for uuid, handler in self.subscriptions.items():
            await self._client.start_notify(uuid, handler)

    async def _close(self) -> None:
        if self._client is None:
            return
        for uuid in self.subscriptions:
            await self._client.stop_notify(uuid)
        for cmd in self.teardown:
            await self._client.write_gatt_char(COMMAND_CHAR, cmd, response=True)
        await self._client.disconnect()

    async def _write(self, data: bytes) -> None:
        if self._client is not None:
            await self._client.write_gatt_char(COMMAND_CHAR, data, response=True)

    def open(self) -> None:
        if not self._thread.is_alive():
            self._thread.start()
        asyncio.run_coroutine_threadsafe(self._open(), self._loop).result(self.timeout)

    def send(self, data: bytes) -> None:
        """Write one command. From a notification handler (the loop's own thread) it is
        scheduled and returns at once; from any other thread it blocks until written."""
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is self._loop:
            self._loop.create_task(self._write(data))
        else:
            asyncio.run_coroutine_threadsafe(self._write(data), self._loop).result(self.timeout)

    def close(self) -> None:
        if self._thread.is_alive():
            asyncio.run_coroutine_threadsafe(self._close(), self._loop).result(self.timeout)
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(self.timeout)
