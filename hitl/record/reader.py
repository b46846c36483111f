"""Reading sessions back: every message in file order, with the session's metadata.

:func:`load` reads the file with :func:`hitl.record.mcap_scan.scan` — linearly, in the order
the recorder wrote it (which keeps each source's order), every chunk checked against its CRC,
every length checked against the file — and refuses a file that is not sound with
:class:`DamagedRecording` (a ``ValueError`` whose message is one line: what is wrong, how much
is readable, and what to do). ``salvage=True`` returns what can be read instead, with the
damage and the loss in :attr:`Session.report`. A recording whose recorder was killed is sound
(the recorder keeps the file complete after every chunk), only not *finished*
(:attr:`Session.finished`: no ``hitl.stats``). Only the ``mcap`` package is needed to read;
decoding uses :mod:`hitl.messages`.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.records import Channel, Message, Metadata, Schema

from hitl.record import schema as sc
from hitl.record.mcap_scan import ScanReport, scan


class DamagedRecording(ValueError):
    """A session file that cannot be used as it is (the message is one line and says why)."""


def recover_hint(path: str | Path) -> str:
    p = Path(path)
    return f"`hitl record recover {p} {p.with_name(p.stem + '.recovered.mcap')}`"


@dataclass(frozen=True, slots=True)
class Record:
    """One recorded message. Times in ns: ``log_time`` receive time (Unix epoch),
    ``publish_time`` the message's own stamp (robot clock), ``sequence`` the source's."""

    key: str
    kind: str
    stream: str
    source: str
    msgtype: str | None
    log_time: int
    publish_time: int
    sequence: int
    data: bytes

    def decode(self) -> Any:
        from hitl import messages as m

        if self.msgtype is None:
            raise ValueError(f"{self.key}: no schema recorded")
        return m.decode(self.data, self.msgtype)


@dataclass(slots=True)
class Session:
    """A loaded recording."""

    path: Path
    records: list[Record] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    schemas: dict[int, Schema] = field(default_factory=dict)
    chunks: list[tuple[int, int, int]] = field(default_factory=list)
    """(message_start_time, message_end_time, uncompressed_size) per sound chunk."""
    complete: bool = False
    """Sound from start to footer (also a killed recording: the recorder keeps it so)."""
    error: str = ""
    """What is wrong with the file (one line), empty if nothing is."""
    report: ScanReport | None = None
    """The scan's findings: damage, loss, index."""

    @property
    def finished(self) -> bool:
        """The recorder closed the file (it wrote ``hitl.stats``): nothing at the end is
        missing. False after a kill: up to the last chunk's span (<= 1 s) may be missing."""
        return sc.META_STATS in self.metadata

    @property
    def config(self) -> dict[str, Any]:
        """The session description the recorder was given (``hitl.session``)."""
        raw = self.metadata.get(sc.META_SESSION, {}).get("config")
        return json.loads(raw) if raw else {}

    @property
    def stats(self) -> dict[str, Any]:
        s = self.metadata.get(sc.META_STATS, {})
        return json.loads(s["config"]) if "config" in s else {}

    def model_mismatch(self) -> str:
        """Empty if the recording's robot model (sha256 of sim/models/moca.xml) is the one here
        now, else a warning to show (a replay then drives a different robot)."""
        rec = self.metadata.get(sc.META_MODEL, {}).get("sha256")
        if rec is None or not sc.MODEL_FILE.is_file():
            return ""
        now = sc.sha256_file(sc.MODEL_FILE)
        if rec == now:
            return ""
        return (
            f"{self.path} was recorded with another robot model "
            f"(sha256 {rec[:12]}..., now {now[:12]}...)"
        )

    def select(
        self,
        kind: str | None = None,
        streams: Iterable[str] | None = None,
        source: str | None = None,
    ) -> Iterator[Record]:
        wanted = set(streams) if streams is not None else None
        for r in self.records:
            if kind is not None and r.kind != kind:
                continue
            if wanted is not None and r.stream not in wanted:
                continue
            if source is not None and r.source != source:
                continue
            yield r

    def count(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.records:
            out[r.key] = out.get(r.key, 0) + 1
        return out

    @property
    def receive_span_s(self) -> float:
        if not self.records:
            return 0.0
        return (self.records[-1].log_time - self.records[0].log_time) * 1e-9


def load(
    path: str | Path, topics: Iterable[str] | None = None, *, salvage: bool = False
) -> Session:
    """Read a session file. ``topics``: keep only these keys. Raises FileNotFoundError for a
    missing file and :class:`DamagedRecording` for one that is not sound — unless ``salvage``,
    which keeps what can be read (``Session.error`` and ``Session.report`` say what was
    lost). A file that is not MCAP at all raises even with ``salvage``."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"session file not found: {path}")
    keep = set(topics) if topics is not None else None
    s = Session(path=path)
    rep = ScanReport(path=path)
    for rec in scan(path, rep):
        _take(s, rec, keep)
    s.report = rep
    s.chunks = list(rep.chunks)
    s.complete = rep.complete
    s.error = rep.problem()
    if rep.fatal:
        raise DamagedRecording(s.error)
    if s.error and not salvage:
        raise DamagedRecording(
            f"{s.error} (repair it with {recover_hint(path)}, or replay what is readable "
            "with --salvage)"
        )
    return s


def _take(s: Session, rec: Any, keep: set[str] | None) -> None:
    if isinstance(rec, Schema):
        s.schemas[rec.id] = rec
    elif isinstance(rec, Channel):
        s.channels[rec.id] = rec
    elif isinstance(rec, Metadata):
        s.metadata[rec.name] = dict(rec.metadata)
    elif isinstance(rec, Message):
        ch = s.channels.get(rec.channel_id)
        if ch is None:
            return
        key = ch.metadata.get("key") or sc.key_of(ch.topic)
        if keep is not None and key not in keep:
            return
        schema = s.schemas.get(ch.schema_id)
        s.records.append(
            Record(
                key=key,
                kind=ch.metadata.get("kind", ""),
                stream=ch.metadata.get("stream", key.rsplit("/", 1)[-1]),
                source=ch.metadata.get("source", ""),
                msgtype=schema.name if schema is not None else None,
                log_time=rec.log_time,
                publish_time=rec.publish_time,
                sequence=rec.sequence,
                data=bytes(rec.data),
            )
        )
