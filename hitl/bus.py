"""The Zenoh session wrapper: config, publishers with attachments, subscribers, liveliness.

Defaults (documented in the README): every process is a Zenoh ``peer`` with multicast
scouting off, so the default says who listens where: the robot listens on
``tcp/127.0.0.1:7447`` and the other processes connect there. The transport lease is short
(500 ms, keep-alive 4 per lease, i.e. one every 125 ms; Zenoh's own default is 10 s) so that a
dead or frozen peer's liveliness token disappears within half a second; the robot's command
watchdog (100 ms of the robot's clock) fires well before it. A killed process closes its TCP
link, and its token goes at once.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from hitl import keys
from hitl import messages as m

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
DEFAULT_LEASE_MS = 500
"""Transport lease (ms): a peer silent for this long is dropped (its liveliness goes)."""
DEFAULT_KEEP_ALIVE = 4
"""Keep-alive messages per lease."""


@dataclass(slots=True)
class BusConfig:
    """How a process joins the bus (the shared flags ``--mode/--connect/--listen/--config``)."""

    mode: str = "peer"
    connect: list[str] = field(default_factory=list)
    listen: list[str] = field(default_factory=list)
    config_file: str | None = None
    lease_ms: int = DEFAULT_LEASE_MS
    keep_alive: int = DEFAULT_KEEP_ALIVE
    multicast: bool = False

    def to_zenoh(self) -> zenoh.Config:
        conf = zenoh.Config.from_file(self.config_file) if self.config_file else zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        if self.connect:
            conf.insert_json5("connect/endpoints", json.dumps(self.connect))
        if self.listen:
            conf.insert_json5("listen/endpoints", json.dumps(self.listen))
        if not self.config_file:
            conf.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast))
            conf.insert_json5("transport/link/tx/lease", str(int(self.lease_ms)))
            conf.insert_json5("transport/link/tx/keep_alive", str(int(self.keep_alive)))
        return conf

    @staticmethod
    def robot_default(endpoint: str = DEFAULT_ENDPOINT) -> BusConfig:
        return BusConfig(listen=[endpoint])

    @staticmethod
    def client_default(endpoint: str = DEFAULT_ENDPOINT) -> BusConfig:
        return BusConfig(connect=[endpoint])


def add_cli_flags(parser: Any) -> None:
    """Zenoh's shared flags on an argparse parser."""
    g = parser.add_argument_group("zenoh")
    g.add_argument("--mode", choices=["peer", "client", "router"], default="peer")
    g.add_argument("--connect", action="append", default=[], metavar="ENDPOINT")
    g.add_argument("--listen", action="append", default=[], metavar="ENDPOINT")
    g.add_argument("--config", dest="zenoh_config", default=None, metavar="FILE.json5")


def config_from_args(args: Any, *, role: str) -> BusConfig:
    """BusConfig from parsed flags; with none given, the loopback default for ``role``."""
    if args.zenoh_config:
        if not Path(args.zenoh_config).is_file():
            raise FileNotFoundError(f"zenoh config file not found: {args.zenoh_config}")
    cfg = BusConfig(
        mode=args.mode,
        connect=list(args.connect),
        listen=list(args.listen),
        config_file=args.zenoh_config,
    )
    if not cfg.connect and not cfg.listen and not cfg.config_file:
        if role == "robot":
            cfg.listen = [DEFAULT_ENDPOINT]
        else:
            cfg.connect = [DEFAULT_ENDPOINT]
    return cfg


class Publisher:
    """A stream publisher: encodes a message, attaches (sequence, source), puts."""

    def __init__(
        self,
        session: zenoh.Session,
        key: str,
        source: str,
        *,
        express: bool = True,
        reliable: bool = True,
        block: bool = False,
    ) -> None:
        self.key = key
        self.source = source
        self.seq = 0
        self._pub = session.declare_publisher(
            key,
            express=express,
            reliability=zenoh.Reliability.RELIABLE if reliable else zenoh.Reliability.BEST_EFFORT,
            congestion_control=zenoh.CongestionControl.BLOCK
            if block
            else zenoh.CongestionControl.DROP,
        )

    def put_bytes(self, payload: bytes) -> int:
        self.seq += 1
        self._pub.put(payload, attachment=m.encode_attachment(self.seq, self.source))
        return self.seq

    def put(self, msg: Any) -> int:
        return self.put_bytes(m.encode(msg))

    def undeclare(self) -> None:
        self._pub.undeclare()


class Bus:
    """One process's view of the bus for one robot.

    ``node`` names the process (its liveliness token ``hitl/<robot>/alive/<node>``) and is the
    source id in every attachment it sends.
    """

    def __init__(self, config: BusConfig, robot: str = "moca", node: str = "node") -> None:
        self.robot = robot
        self.node = node
        self.session = zenoh.open(config.to_zenoh())
        self._token = self.session.liveliness().declare_token(keys.alive(robot, node))
        self._publishers: dict[str, Publisher] = {}
        self._subscribers: list[Any] = []

    # ----------------------------------------------------------------- publish
    def publisher(self, kind: str, stream: str, **kw: Any) -> Publisher:
        k = keys.key(self.robot, kind, stream)
        if k not in self._publishers:
            self._publishers[k] = Publisher(self.session, k, self.node, **kw)
        return self._publishers[k]

    # --------------------------------------------------------------- subscribe
    def subscribe_latest(self, kind: str, stream: str) -> Any:
        """Latest-only intake (a ring of one): for setpoint streams."""
        sub = self.session.declare_subscriber(
            keys.key(self.robot, kind, stream), zenoh.handlers.RingChannel(1)
        )
        self._subscribers.append(sub)
        return sub

    def subscribe_events(self, kind: str, stream: str, capacity: int = 4096) -> Any:
        """FIFO intake: for event streams, where no sample may be lost."""
        sub = self.session.declare_subscriber(
            keys.key(self.robot, kind, stream), zenoh.handlers.FifoChannel(capacity)
        )
        self._subscribers.append(sub)
        return sub

    def subscribe_callback(self, key_expr: str, callback: Callable[[zenoh.Sample], None]) -> Any:
        sub = self.session.declare_subscriber(key_expr, callback)
        self._subscribers.append(sub)
        return sub

    def subscribe_liveliness(
        self, node: str | None, callback: Callable[[zenoh.Sample], None], *, history: bool = True
    ) -> Any:
        """Calls back with PUT when a node's token appears and DELETE when it goes away."""
        k = keys.alive(self.robot, node) if node else keys.all_of(self.robot, "alive")
        sub = self.session.liveliness().declare_subscriber(k, callback, history=history)
        self._subscribers.append(sub)
        return sub

    def close(self) -> None:
        try:
            self._token.undeclare()
        except Exception:  # noqa: BLE001 - closing a dead session must not raise
            pass
        self.session.close()

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def free_endpoint() -> str:
    """A free loopback TCP endpoint (for tests and the demo)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"tcp/127.0.0.1:{port}"
