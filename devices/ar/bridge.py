"""The AR bridge: one asyncio server, two transports speaking the same messages.

* **UDP** (the HoloLens app, thesis Fig. 4.8): one message per datagram on ``udp_port``.
  Feedback goes to every UDP peer that sent a valid datagram in the last ``peer_timeout`` s
  (at the address it came from), plus any fixed ``feedback_to`` addresses.
* **WebSocket** (the browser panel, ``hitl ar panel``): one message per text frame on
  ``ws://host:http_port/ws``; the same port serves the panel's static files (``/``,
  ``/panel.js``, ``/panel.css``) from the package, with no CDN.

Both feed one :class:`~devices.ar.intake.DatagramIntake` (in the bridge's thread, so an ack
goes back at once) and both get the same feedback from one
:class:`~devices.ar.feedback.FeedbackOutbox`, checked every ``tick`` s. The bridge's clock is
``time.monotonic()`` since :meth:`ARBridge.start` (``now()``); intents carry it as their stamp
and the device converts it to the operator's clock. Every datagram in and out can go to a
:class:`~devices.ar.datalog.DatagramLogWriter`. Uses the ``websockets`` package (its asyncio
server, with ``process_request`` serving the static files).
"""

from __future__ import annotations

import asyncio
import itertools
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from http import HTTPStatus
from importlib import resources
from typing import Any

from websockets.asyncio.server import Server, ServerConnection, broadcast, serve
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from devices.ar import protocol as p
from devices.ar.datalog import DatagramLogWriter
from devices.ar.feedback import FeedbackOutbox
from devices.ar.intake import DatagramIntake, Fed
from hitl.commands import IntentCommand
from hitl.device import DeviceError

PANEL_FILES: dict[str, tuple[str, str]] = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/panel.js": ("panel.js", "text/javascript; charset=utf-8"),
    "/panel.css": ("panel.css", "text/css; charset=utf-8"),
}
WS_PATH = "/ws"


@dataclass(frozen=True, kw_only=True)
class BridgeConfig:
    """host: address to bind (127.0.0.1; 0.0.0.0 for a headset on WiFi). udp_port /
    http_port: ports (0: any free one; None: that transport off). peer_timeout: s a UDP peer
    keeps getting feedback after its last valid datagram. feedback_to: fixed (host, port)
    UDP destinations. tick: s between feedback checks (0.002 ≤ · ≤ 0.05). ws_max_size: bytes
    of one WebSocket frame accepted by the transport (larger ones are counted oversized by the
    intake, up to this; beyond it the connection closes)."""

    host: str = "127.0.0.1"
    udp_port: int | None = 9871
    http_port: int | None = None
    peer_timeout: float = 5.0
    feedback_to: tuple[tuple[str, int], ...] = ()
    tick: float = 0.005
    ws_max_size: int = 1 << 16

    def __post_init__(self) -> None:
        for name, port in (("udp_port", self.udp_port), ("http_port", self.http_port)):
            if port is not None and not 0 <= port <= 65535:
                raise ValueError(f"AR bridge: {name} {port} outside 0..65535")
        if self.udp_port is None and self.http_port is None:
            raise ValueError("AR bridge: neither UDP nor WebSocket enabled")
        if not 0.002 <= self.tick <= 0.05:
            raise ValueError("AR bridge: tick in [0.002, 0.05] s")
        if not self.peer_timeout > 0:
            raise ValueError("AR bridge: peer_timeout > 0 s")


@dataclass(slots=True)
class BridgeStats:
    received: dict[str, int] = field(default_factory=dict)
    """Datagrams received per transport."""
    sent: dict[str, int] = field(default_factory=dict)
    """Feedback messages sent per type (each counted once, whatever the number of peers)."""
    send_errors: int = 0
    ws_connections: int = 0


class _Udp(asyncio.DatagramProtocol):
    def __init__(self, bridge: ARBridge) -> None:
        self.bridge = bridge
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        host, port = addr[0], addr[1]
        tr = self.transport

        def reply(b: bytes) -> None:
            if tr is not None:
                tr.sendto(b, (host, port))

        fed = self.bridge._on_datagram(data, "udp", f"{host}:{port}", reply)
        if fed.message is not None:
            if (host, port) not in self.bridge._udp_peers:
                self.bridge.outbox.resync()  # a new headset gets the whole picture at once
            self.bridge._udp_peers[(host, port)] = self.bridge.now()

    def error_received(self, exc: Exception) -> None:  # e.g. ICMP port unreachable
        self.bridge.stats.send_errors += 1


class ARBridge:
    """The bridge's server thread (module docstring). ``sink`` receives the intents of every
    datagram (called in the bridge's thread; it must not block)."""

    def __init__(
        self,
        config: BridgeConfig,
        intake: DatagramIntake,
        outbox: FeedbackOutbox,
        sink: Callable[[list[IntentCommand]], None],
        log: DatagramLogWriter | None = None,
    ) -> None:
        self.cfg = config
        self.intake = intake
        self.outbox = outbox
        self.sink = sink
        self.log = log
        self.stats = BridgeStats()
        self.sender = p.Sender(f"bridge-{int(time.time() * 1000) % 10**9:09d}")
        self._t0 = time.monotonic()
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ready = threading.Event()
        self._stop: asyncio.Event | None = None
        self._error: str | None = None
        self._udp: _Udp | None = None
        self._server: Server | None = None
        self._udp_peers: dict[tuple[str, int], float] = {}
        self._ws: set[ServerConnection] = set()
        self._ids = itertools.count(1)
        self.udp_address: tuple[str, int] | None = None
        self.http_address: tuple[str, int] | None = None
        self._panel = resources.files("devices.ar") / "panel"

    # ---------------------------------------------------------------- life cycle
    def now(self) -> float:
        """The bridge's clock: s since start (monotonic)."""
        return time.monotonic() - self._t0

    @property
    def url(self) -> str | None:
        """The panel's address, when the WebSocket transport is on."""
        if self.http_address is None:
            return None
        return f"http://{self.http_address[0]}:{self.http_address[1]}/"

    def start(self) -> None:
        """Bind and serve; raises :class:`DeviceError` (one line) if a port cannot be bound."""
        self._t0 = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="ar-bridge", daemon=True)
        self._thread.start()
        if not self._ready.wait(10.0):
            raise DeviceError("AR bridge: the server did not start within 10 s")
        if self._error is not None:
            self._thread.join(5.0)
            raise DeviceError(self._error)

    def stop(self) -> None:
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(stop.set)
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._main())
        finally:
            loop.close()

    async def _main(self) -> None:
        loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        c = self.cfg
        try:
            if c.udp_port is not None:
                tr, proto = await loop.create_datagram_endpoint(
                    lambda: _Udp(self), local_addr=(c.host, c.udp_port)
                )
                self._udp = proto
                self.udp_address = tr.get_extra_info("sockname")[:2]
            if c.http_port is not None:
                self._server = await serve(
                    self._ws_handler,
                    c.host,
                    c.http_port,
                    process_request=self._http,
                    max_size=c.ws_max_size,
                    compression=None,
                )
                sock = next(iter(self._server.sockets))
                self.http_address = sock.getsockname()[:2]
        except OSError as exc:
            self._error = (
                f"AR bridge: cannot bind {c.host} (UDP {c.udp_port}, HTTP {c.http_port}): "
                f"{exc.strerror or exc} (is another bridge running? choose other ports)"
            )
            self._close_transports()
            self._ready.set()
            return
        self._ready.set()
        stop = self._stop
        while not stop.is_set():
            try:
                await asyncio.wait_for(stop.wait(), timeout=c.tick)
            except TimeoutError:
                pass
            self._tick()
        self._close_transports()
        if self._server is not None:
            await self._server.wait_closed()

    def _close_transports(self) -> None:
        if self._udp is not None and self._udp.transport is not None:
            self._udp.transport.close()
        if self._server is not None:
            self._server.close()

    # ----------------------------------------------------------------- receive
    def _on_datagram(
        self, data: bytes | str, via: str, peer: str, reply: Callable[[bytes], None]
    ) -> Fed:
        now = self.now()
        raw = data.encode("utf-8") if isinstance(data, str) else data
        self.stats.received[via] = self.stats.received.get(via, 0) + 1
        if self.log is not None:
            self.log.record(now, "in", via, peer, raw)
        fed = self.intake.feed(raw, now, peer)
        if fed.intents:
            self.sink(list(fed.intents))
        if fed.ack is not None:
            out = self.sender.encode(fed.ack, now)
            self._count("ack")
            if self.log is not None:
                self.log.record(now, "out", via, peer, out)
            try:
                reply(out)
            except Exception:  # noqa: BLE001 - a peer gone mid-reply is not our failure
                self.stats.send_errors += 1
        return fed

    async def _ws_handler(self, ws: ServerConnection) -> None:
        if ws.request is None or ws.request.path != WS_PATH:
            await ws.close(1008, "use /ws")
            return
        peer = f"ws{next(self._ids)}"
        self._ws.add(ws)
        self.outbox.resync()
        self.stats.ws_connections += 1
        loop = asyncio.get_running_loop()

        def reply(b: bytes) -> None:
            loop.create_task(_send_quietly(ws, b.decode("utf-8")))

        try:
            async for message in ws:
                self._on_datagram(message, "ws", peer, reply)
        except ConnectionClosed:
            pass
        finally:
            self._ws.discard(ws)

    def _http(self, connection: ServerConnection, request: Request) -> Response | None:
        path = request.path.split("?", 1)[0]
        if path == WS_PATH:
            return None  # go on with the WebSocket handshake
        entry = PANEL_FILES.get(path)
        if entry is None:
            return connection.respond(HTTPStatus.NOT_FOUND, f"not found: {path[:80]}\n")
        name, ctype = entry
        resp = connection.respond(HTTPStatus.OK, (self._panel / name).read_text("utf-8"))
        del resp.headers["Content-Type"]  # a multi-dict: replace, not add
        resp.headers["Content-Type"] = ctype
        resp.headers["Cache-Control"] = "no-store"
        return resp

    # -------------------------------------------------------------------- send
    def _count(self, kind: str) -> None:
        self.stats.sent[kind] = self.stats.sent.get(kind, 0) + 1

    def _tick(self) -> None:
        now = self.now()
        lost = self.intake.check(now)
        if lost:
            self.sink(lost)
        bodies = self.outbox.due(now)
        if not bodies:
            return
        live = [a for a, seen in self._udp_peers.items() if now - seen <= self.cfg.peer_timeout]
        for a in [a for a in self._udp_peers if a not in live]:
            del self._udp_peers[a]
        dests = list(dict.fromkeys([*live, *self.cfg.feedback_to]))
        tr = self._udp.transport if self._udp is not None else None
        for body in bodies:
            try:
                data = self.sender.encode(body, now)
            except ValueError:
                self.stats.send_errors += 1
                continue
            self._count(p.body_type(body))
            if self.log is not None:
                self.log.record(now, "out", "all", "*", data)
            if tr is not None:
                for a in dests:
                    tr.sendto(data, a)
            if self._ws:
                broadcast(self._ws, data.decode("utf-8"))


async def _send_quietly(ws: ServerConnection, text: str) -> None:
    try:
        await ws.send(text)
    except ConnectionClosed:
        pass
