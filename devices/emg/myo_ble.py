"""Live raw EMG from a Thalmic Myo armband over Bluetooth LE (bleak).

Protocol facts (``myohw.h``, Thalmic Labs myo-bluetooth, Apache-2.0):

* 128-bit UUIDs: ``d506XXXX-a904-deb9-4748-2c7f4a124842`` with XXXX the 16-bit short id.
* Control service 0x0001, command characteristic 0x0401 (write). The set-mode command is
  ``myohw_command_set_mode_t`` = {command = 0x01, payload_size = 3, emg_mode, imu_mode,
  classifier_mode}; raw EMG = emg_mode 0x03 (``myohw_emg_mode_send_emg_raw``).
* EMG data service 0x0005 with four notify-only characteristics 0x0105, 0x0205, 0x0305,
  0x0405. Each notification is ``myohw_emg_data_t`` = int8 sample1[8], int8 sample2[8]
  (16 bytes): two sequential 8-channel samples; 4 characteristics x 50 Hz x 2 = 200 Hz
  (``MYOHW_EMG_DEFAULT_STREAMING_RATE``). Values are signed 8-bit counts (no unit).

Time stamps: the Myo sends none; sample k gets t_0 + k / 200 Hz, t_0 the host time of the
first notification (the host clock is not used afterwards, so BLE jitter does not distort the
sample spacing). Notifications with a length other than 16 bytes are rejected and counted.
"""

from __future__ import annotations

import asyncio
import threading
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

MYO_UUID_TEMPLATE = "d506{:04x}-a904-deb9-4748-2c7f4a124842"
CONTROL_SERVICE = MYO_UUID_TEMPLATE.format(0x0001)
COMMAND_CHAR = MYO_UUID_TEMPLATE.format(0x0401)
EMG_SERVICE = MYO_UUID_TEMPLATE.format(0x0005)
EMG_CHARS = tuple(MYO_UUID_TEMPLATE.format(s) for s in (0x0105, 0x0205, 0x0305, 0x0405))
EMG_RATE_HZ = 200.0
N_CHANNELS = 8
NOTIFICATION_BYTES = 16

COMMAND_SET_MODE = 0x01
EMG_MODE_NONE, EMG_MODE_FILTERED, EMG_MODE_RAW = 0x00, 0x02, 0x03


def set_mode_command(
    emg_mode: int = EMG_MODE_RAW, imu_mode: int = 0, classifier_mode: int = 0
) -> bytes:
    """Bytes of ``myohw_command_set_mode_t`` (5 bytes)."""
    return bytes([COMMAND_SET_MODE, 3, emg_mode, imu_mode, classifier_mode])


def parse_emg_notification(data: bytes | bytearray | memoryview) -> NDArray[np.int8]:
    """(2, 8) int8 samples of one EMG notification; ValueError if not 16 bytes."""
    b = bytes(data)
    if len(b) != NOTIFICATION_BYTES:
        raise ValueError(f"EMG notification must be {NOTIFICATION_BYTES} bytes, got {len(b)}")
    return np.frombuffer(b, dtype=np.int8).reshape(2, N_CHANNELS).copy()


def encode_emg_notification(samples: NDArray[np.integer]) -> bytes:
    """Inverse of :func:`parse_emg_notification` (what a Myo sends for two samples)."""
    s = np.asarray(samples)
    if s.shape != (2, N_CHANNELS) or s.min() < -128 or s.max() > 127:
        raise ValueError("need (2, 8) values in [-128, 127]")
    return s.astype(np.int8).tobytes()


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


class MyoBleakLink:
    """Connects with bleak, switches the Myo to raw EMG and subscribes the 4 EMG characteristics.

    client_factory: ``bleak.BleakClient`` (default) or a stand-in with the same coroutine
    methods (connect, write_gatt_char, start_notify, stop_notify, disconnect). The asyncio loop
    runs in a daemon thread; :meth:`open`/:meth:`close` block until done (timeout s).
    """

    def __init__(
        self,
        address: str,
        receiver: MyoEmgReceiver,
        client_factory: Callable[[str], Any] | None = None,
        timeout: float = 20.0,
    ) -> None:
        self.address = address
        self.receiver = receiver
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
        await self._client.write_gatt_char(COMMAND_CHAR, set_mode_command(), response=True)
        for uuid in EMG_CHARS:
            await self._client.start_notify(uuid, self.receiver.handle_notification)

    async def _close(self) -> None:
        if self._client is None:
            return
        for uuid in EMG_CHARS:
            await self._client.stop_notify(uuid)
        await self._client.write_gatt_char(
            COMMAND_CHAR, set_mode_command(EMG_MODE_NONE), response=True
        )
        await self._client.disconnect()

    def open(self) -> None:
        if not self._thread.is_alive():
            self._thread.start()
        asyncio.run_coroutine_threadsafe(self._open(), self._loop).result(self.timeout)

    def close(self) -> None:
        if self._thread.is_alive():
            asyncio.run_coroutine_threadsafe(self._close(), self._loop).result(self.timeout)
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(self.timeout)


def select_channels(x: FloatArray, channels: Sequence[int]) -> FloatArray:
    """Columns of a (n, 8) Myo block (the pods over biceps/triceps, chosen at donning)."""
    return np.asarray(x)[:, list(channels)]
