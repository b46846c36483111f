"""``hitl record recover IN.mcap OUT.mcap``: a complete, indexed, summarised copy of a torn or
damaged MCAP file (what the ``mcap`` CLI's ``recover`` does, with hitl's damage report).

:func:`recover` reads ``IN`` with :func:`hitl.record.mcap_scan.scan` — linearly, every chunk
checked, a damaged chunk skipped whole, the summary's chunk indexes used to go on after broken
framing when the summary is sound — and writes every readable record to ``OUT`` in file order
with :class:`hitl.record.mcap_writer.CrashSafeWriter`: the header's profile, every schema and
channel (renumbered, content unchanged), metadata record and attachment, every message with
its log time, publish time, sequence and bytes unchanged, re-chunked by receive time
(``chunk_seconds``), and a new summary. A ``hitl.recovered`` metadata record says where the
copy came from and what was lost. ``OUT`` is written next to itself under a temporary name
and renamed when complete, so a failed recovery never leaves a half file under ``OUT``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema

from hitl.record.mcap_scan import ScanReport, scan
from hitl.record.mcap_writer import CrashSafeWriter

META_RECOVERED = "hitl.recovered"


class RecoverError(ValueError):
    """Nothing can be recovered (not MCAP, empty, broken header) or IN and OUT are one file."""


@dataclass(slots=True)
class RecoverReport:
    source: Path
    out: Path
    messages: int = 0
    chunks: int = 0
    metadata: int = 0
    attachments: int = 0
    was_complete: bool = False
    lost: str = ""
    damage: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "in": str(self.source),
            "out": str(self.out),
            "messages": self.messages,
            "chunks": self.chunks,
            "metadata": self.metadata,
            "attachments": self.attachments,
            "was_complete": self.was_complete,
            "lost": self.lost,
            "damage": self.damage,
        }


def _same_file(a: Path, b: Path) -> bool:
    try:
        return b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def recover(
    src: str | Path,
    dst: str | Path,
    *,
    chunk_seconds: float = 1.0,
    chunk_bytes: int = 4 * 1024 * 1024,
    compression: str = "zstd",
) -> RecoverReport:
    """Write the readable part of ``src`` to ``dst`` as a complete, indexed MCAP file.
    Raises FileNotFoundError, :class:`RecoverError` (nothing recoverable) or OSError."""
    src, dst = Path(src), Path(dst)
    if not src.is_file():
        raise FileNotFoundError(f"file not found: {src}")
    if _same_file(src, dst) or src.resolve() == dst.resolve():
        raise RecoverError(f"{dst} is the file being recovered; write the copy elsewhere")
    dst.parent.mkdir(parents=True, exist_ok=True)
    part = dst.with_name(f".{dst.name}.part")
    rep = ScanReport(path=src)
    out = RecoverReport(source=src, out=dst)
    w: CrashSafeWriter | None = None
    chunk_ns = int(chunk_seconds * 1e9)
    chunk_start: int | None = None
    schemas: dict[int, int] = {}  # source schema id -> copy's id
    channels: dict[int, int] = {}
    pending_channels: dict[int, Channel] = {}
    try:
        for rec in scan(src, rep):
            if isinstance(rec, Header):
                w = CrashSafeWriter(part, compression=compression)
                w.start(profile=rec.profile, library=rec.library or "hitl.record.recover")
                continue
            assert w is not None  # the header comes first
            if isinstance(rec, Schema):
                if rec.id not in schemas:
                    schemas[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
            elif isinstance(rec, Channel):
                if rec.id not in channels:
                    if rec.schema_id != 0 and rec.schema_id not in schemas:
                        pending_channels[rec.id] = rec  # its schema may still come
                        continue
                    channels[rec.id] = w.register_channel(
                        rec.topic,
                        rec.message_encoding,
                        schemas.get(rec.schema_id, 0),
                        dict(rec.metadata),
                    )
            elif isinstance(rec, Metadata):
                w.add_metadata(rec.name, dict(rec.metadata))
                out.metadata += 1
            elif isinstance(rec, Attachment):
                w.add_attachment(rec.log_time, rec.create_time, rec.name, rec.media_type, rec.data)
                out.attachments += 1
            elif isinstance(rec, Message):
                cid = channels.get(rec.channel_id)
                if cid is None and rec.channel_id in pending_channels:
                    ch = pending_channels.pop(rec.channel_id)
                    cid = channels[ch.id] = w.register_channel(
                        ch.topic, ch.message_encoding, 0, dict(ch.metadata)
                    )  # its schema is lost: the copy keeps the bytes, schemaless
                if cid is None:
                    continue
                if chunk_start is not None and (
                    rec.log_time - chunk_start >= chunk_ns or w.chunk_bytes >= chunk_bytes
                ):
                    w.flush()
                    out.chunks += 1
                    chunk_start = None
                w.add_message(cid, rec.log_time, rec.publish_time, rec.sequence, rec.data)
                if chunk_start is None:
                    chunk_start = rec.log_time
                out.messages += 1
        if rep.fatal or w is None:
            raise RecoverError(f"nothing to recover: {rep.problem()}")
        if w.chunk_messages:
            out.chunks += 1
        out.was_complete = rep.complete
        out.damage = [d.what for d in rep.damage]
        out.lost = "nothing" if rep.complete else rep.loss_text()
        w.add_metadata(
            META_RECOVERED,
            {
                "from": str(src),
                "messages": str(out.messages),
                "was_complete": json.dumps(out.was_complete),
                "lost": out.lost,
                "damage": json.dumps(out.damage),
            },
        )
        w.close()
        os.replace(part, dst)
    finally:
        if w is not None:
            w.abandon()
        if part.exists():
            part.unlink()
    return out
