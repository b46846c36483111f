"""Reading sessions back: every message in file order, with the session's metadata.

:func:`load` reads the file linearly (the order the recorder wrote it, which keeps each
source's order), validates chunk CRCs, and stops cleanly at a truncated tail: a recording whose
recorder was killed reads back up to its last complete chunk (``Session.complete`` is False
then). Only the ``mcap`` package is needed to read; decoding uses :mod:`hitl.messages`.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from hitl.record import schema as sc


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
    """(message_start_time, message_end_time, uncompressed_size) per complete chunk."""
    complete: bool = False
    """True when the file ended with its footer (the recorder finished it)."""
    error: str = ""
    """Why reading stopped early (a truncated or damaged tail), empty if it did not."""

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


def load(path: str | Path, topics: Iterable[str] | None = None) -> Session:
    """Read a session file (complete or truncated). ``topics``: keep only these keys."""
    path = Path(path)
    keep = set(topics) if topics is not None else None
    s = Session(path=path)
    with open(path, "rb") as f:
        reader = StreamReader(f, emit_chunks=True, validate_crcs=True)
        try:
            for rec in reader.records:
                if isinstance(rec, Chunk):
                    inner = breakup_chunk(rec, validate_crc=True)
                    s.chunks.append(
                        (rec.message_start_time, rec.message_end_time, rec.uncompressed_size)
                    )
                    for r in inner:
                        _take(s, r, keep)
                elif isinstance(rec, Footer):
                    s.complete = True
                else:
                    _take(s, rec, keep)
        except (McapError, EOFError, ValueError, OSError, Exception) as exc:  # noqa: BLE001
            # a truncated or damaged tail: keep everything up to the last complete record
            s.error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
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
