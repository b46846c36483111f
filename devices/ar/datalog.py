"""The AR datagram log: what the bridge received and sent, byte for byte, for the replay source.

Format (JSON Lines, UTF-8, one JSON object per line; ``.arlog.jsonl`` by convention):

* line 1, the header: ``{"format": "hitl-ar-log", "version": 1, "protocol": 1,
  "registration": {"position": [...], "orientation": [...]}, "targets": [{"name", "position",
  "radius", "label"}, ...], "meta": {...}}`` — the registration (T_W_H) and the named targets
  in force when the log started, so a replay resolves gaze rays as the live bridge did;
* then one record per datagram, in receive/send order: ``{"t": s since the log started
  (the bridge's monotonic clock), "dir": "in" | "out", "via": "udp" | "ws" | "synthetic",
  "peer": "host:port" or a connection id, "data": the datagram as text}``; a datagram that is
  not valid UTF-8 is written as ``"b64": base64`` instead of ``data``. Rejected datagrams are
  logged too, so a replay reproduces the rejection counts.

A reader skips (and counts) a record line it cannot read; a missing or wrong header is an error.
"""

from __future__ import annotations

import base64
import json
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from devices.ar.frames import Registration, Target

LOG_FORMAT = "hitl-ar-log"
LOG_VERSION = 1


@dataclass(frozen=True, slots=True)
class LogRecord:
    t: float
    dir: str
    via: str
    peer: str
    data: bytes


@dataclass(frozen=True, slots=True)
class LogHeader:
    registration: Registration
    targets: tuple[Target, ...]
    meta: dict[str, Any]


class DatagramLogWriter:
    """Appends records to a log file (thread-safe; each line flushed)."""

    def __init__(
        self,
        path: str | Path,
        registration: Registration,
        targets: tuple[Target, ...] = (),
        meta: dict[str, Any] | None = None,
    ) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._f: TextIO = self.path.open("w", encoding="utf-8")
        except OSError as exc:
            raise ValueError(f"cannot write the AR log {self.path}: {exc.strerror}") from None
        self._lock = threading.Lock()
        self.records = 0
        header = {
            "format": LOG_FORMAT,
            "version": LOG_VERSION,
            "protocol": 1,
            "registration": registration.to_json(),
            "targets": [
                {"name": t.name, "position": list(t.position), "radius": t.radius, "label": t.label}
                for t in targets
            ],
            "meta": meta or {},
        }
        self._write(header)

    def _write(self, obj: dict[str, Any]) -> None:
        with self._lock:
            if self._f.closed:
                return
            self._f.write(json.dumps(obj, separators=(",", ":"), ensure_ascii=False) + "\n")
            self._f.flush()

    def record(self, t: float, direction: str, via: str, peer: str, data: bytes) -> None:
        rec: dict[str, Any] = {"t": round(t, 6), "dir": direction, "via": via, "peer": peer}
        try:
            rec["data"] = data.decode("utf-8")
        except UnicodeDecodeError:
            rec["b64"] = base64.b64encode(data).decode("ascii")
        self._write(rec)
        self.records += 1

    def close(self) -> None:
        with self._lock:
            self._f.close()


def read_log(path: str | Path) -> tuple[LogHeader, list[LogRecord], int]:
    """(header, records in file order, number of record lines skipped as unreadable).

    Raises FileNotFoundError or ValueError (with the reason) for a missing file or header."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"AR log not found: {p}")
    records: list[LogRecord] = []
    skipped = 0
    with p.open("r", encoding="utf-8", errors="replace") as f:
        lines: Iterator[str] = iter(f)
        try:
            head = json.loads(next(lines))
            if head.get("format") != LOG_FORMAT or head.get("version") != LOG_VERSION:
                raise ValueError("not a hitl-ar-log version 1 header")
            reg = head["registration"]
            header = LogHeader(
                Registration.from_pose(reg["position"], reg["orientation"]),
                tuple(
                    Target(
                        str(d["name"]),
                        tuple(float(c) for c in d["position"]),  # type: ignore[arg-type]
                        float(d.get("radius", 0.05)),
                        str(d.get("label", "")),
                    )
                    for d in head.get("targets", [])
                ),
                dict(head.get("meta", {})),
            )
        except StopIteration:
            raise ValueError(f"AR log {p} is empty (no header line)") from None
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise ValueError(f"AR log {p}: bad header ({exc})") from None
        for line in lines:
            try:
                d = json.loads(line)
                data = (
                    d["data"].encode("utf-8")
                    if "data" in d
                    else base64.b64decode(d["b64"], validate=True)
                )
                t = float(d["t"])
                if not (t == t and t >= 0.0) or d["dir"] not in ("in", "out"):
                    raise ValueError("bad t or dir")
                records.append(LogRecord(t, d["dir"], str(d["via"]), str(d["peer"]), data))
            except (ValueError, KeyError, TypeError, AttributeError):
                skipped += 1
    return header, records, skipped
