"""A bounded, damage-aware MCAP reader: every record of a file in file order, and what is wrong
with it.

:func:`scan` reads the footer and the summary first (when the file ends with a footer whose
summary CRC holds), then the data section linearly. It never trusts a length it has not
checked against the bytes left in the file, never decompresses to more than the chunk says
(and never beyond :data:`MAX_CHUNK_BYTES`), and turns every problem into a :class:`Damage`
entry of its :class:`ScanReport` instead of an exception:

* a record whose framing holds (its length fits the file) but whose content is bad — a chunk
  that fails its CRC or does not decompress, a record that does not parse — is skipped whole
  (a chunk's messages are yielded only when the entire chunk is sound) and the scan goes on
  after it;
* a record whose framing is broken (a length beyond the end of the file, a byte that is not a
  record's opcode) ends the linear pass there — unless the file's summary is sound, whose chunk
  indexes then give the next chunk to go on from;
* a file cut off (no ``DataEnd``, no footer) is reported as such: its index is missing.

Schemas and channels of a sound summary are yielded first, so the messages of a file whose
definitions sat in a lost chunk (the ``mcap`` library's writer puts them inside chunks) still
resolve. What cannot be read at all — an empty file, one that is not MCAP, a broken header —
is :attr:`ScanReport.fatal`.

Only the ``mcap`` package (record classes) and its compressors are used; no hitl types.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    ChunkIndex,
    Header,
    McapRecord,
    Message,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)

MAGIC = b"\x89MCAP0\r\n"
MAX_CHUNK_BYTES = 1 << 30
"""The largest uncompressed chunk (and record) this reader allocates: 1 GiB."""
FOOTER_BYTES = 9 + 20
_HEAD = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQQ")
_CHUNK_FIXED = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression len
_KNOWN = {int(op) for op in Opcode}
_PARSE_ERRORS: tuple[type[BaseException], ...] = (
    struct.error,
    ValueError,
    McapError,
    RuntimeError,  # lz4
    OverflowError,
    EOFError,
)
try:  # zstandard raises its own error type
    import zstandard

    _PARSE_ERRORS = (*_PARSE_ERRORS, zstandard.ZstdError)
except ImportError:  # pragma: no cover - a dependency of mcap's zstd support
    zstandard = None  # type: ignore[assignment]


@dataclass(slots=True)
class Damage:
    """Something wrong at ``offset`` (bytes from the file's start). ``lost_messages``: how many
    messages it cost, when known; ``span_ns``: their receive-time span, when known;
    ``lost_bytes``: bytes that could not be read because of it."""

    offset: int
    what: str
    lost_messages: int | None = None
    span_ns: tuple[int, int] | None = None
    lost_bytes: int = 0


@dataclass(slots=True)
class ScanReport:
    """What :func:`scan` found."""

    path: Path
    size: int = 0
    fatal: str = ""
    """Why nothing can be read (empty, not MCAP, broken header); empty otherwise."""
    header: Header | None = None
    footer: bool = False
    """The file ends with a footer and the closing magic."""
    indexed: bool = False
    """The footer points to a summary that parses and passes its CRC."""
    summary_problem: str = ""
    data_end: bool = False
    """The linear pass reached the DataEnd record (the writer finished the data section)."""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)
    statistics: Statistics | None = None
    damage: list[Damage] = field(default_factory=list)
    chunks: list[tuple[int, int, int]] = field(default_factory=list)
    """(message_start_time, message_end_time, uncompressed_size) of every sound chunk."""
    messages: int = 0
    """Messages yielded (with a known channel)."""
    orphans: int = 0
    """Messages skipped because their channel is defined nowhere readable."""
    read_until: int = 0
    """The end of the last record the linear pass read (bytes)."""

    @property
    def torn(self) -> bool:
        """Ends inside a record (cut off, or killed during a write)."""
        return any(d.what.startswith("cut off") for d in self.damage)

    @property
    def complete(self) -> bool:
        """Sound from start to footer: nothing to salvage, nothing to recover."""
        return not self.fatal and self.footer and self.data_end and not self.damage

    @property
    def expected_messages(self) -> int | None:
        """Messages the summary says the file holds (None without a sound summary)."""
        if self.indexed and self.statistics is not None:
            return int(self.statistics.message_count)
        return None

    def lost_messages(self) -> int | None:
        """Messages in the file that could not be read, when that is known."""
        exp = self.expected_messages
        if exp is not None:
            return max(0, exp - self.messages)
        known = [d.lost_messages for d in self.damage]
        if any(n is None for n in known) or self.torn:
            return None
        return sum(n or 0 for n in known)

    def loss_text(self) -> str:
        """How much is lost, in one clause (messages, receive time, bytes)."""
        n = self.lost_messages()
        spans = [d.span_ns for d in self.damage if d.span_ns is not None]
        secs = sum((b - a) * 1e-9 for a, b in spans)
        lost_bytes = sum(d.lost_bytes for d in self.damage)
        parts = []
        if n is not None:
            exp = self.expected_messages
            parts.append(f"{n} of {exp} messages" if exp is not None else f"{n} messages")
        else:
            cut = next((d.offset for d in self.damage if d.what.startswith("cut off")), None)
            where = f" from byte {cut} on" if cut is not None else ""
            parts.append(f"an unknown number of messages{where}")
        if spans:
            parts.append(f"{secs:.2f} s of receive time in damaged chunks")
        if lost_bytes:
            parts.append(f"{lost_bytes} bytes unreadable")
        return ", ".join(parts)

    def problem(self) -> str:
        """One line on what is wrong (empty for a sound file)."""
        name = str(self.path)
        if self.fatal:
            return f"{name}: {self.fatal}"
        if self.complete:
            return ""
        first = self.damage[0] if self.damage else None
        what = first.what if first is not None else "its index is missing"
        more = f" (+{len(self.damage) - 1} more)" if len(self.damage) > 1 else ""
        return (
            f"{name} is damaged: {what}{more}; {self.messages} messages readable, lost "
            f"{self.loss_text()}"
        )


def _preview(head: bytes) -> str:
    text = head[:16].decode("utf-8", "replace")
    readable = sum((c.isprintable() and c != "\ufffd") or c in "\t\r\n" for c in text)
    if text and readable >= 0.8 * len(text):
        return f"it starts with {text!r}"
    return f"it starts with bytes {head[:8].hex(' ')}"


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(body))


def _parse(opcode: int, body: bytes) -> McapRecord:
    """One record from its body (bounded: the body is in memory)."""
    s = _stream(body)
    rec: McapRecord
    if opcode == Opcode.SCHEMA:
        rec = Schema.read(s)
    elif opcode == Opcode.CHANNEL:
        rec = Channel.read(s)
    elif opcode == Opcode.METADATA:
        rec = Metadata.read(s)
    elif opcode == Opcode.ATTACHMENT:
        rec = Attachment.read(s)
    elif opcode == Opcode.HEADER:
        rec = Header.read(s)
    elif opcode == Opcode.STATISTICS:
        rec = Statistics.read(s)
    elif opcode == Opcode.CHUNK_INDEX:
        rec = ChunkIndex.read(s)
    elif opcode == Opcode.METADATA_INDEX:
        rec = MetadataIndex.read(s)
    elif opcode == Opcode.MESSAGE:
        if len(body) < _MSG.size:
            raise ValueError("message record shorter than its fixed fields")
        cid, seq, log, pub = _MSG.unpack_from(body)
        return Message(
            channel_id=cid, log_time=log, data=body[_MSG.size :], publish_time=pub, sequence=seq
        )
    else:
        raise ValueError(f"no parser for opcode {opcode}")
    if s.count > len(body):  # pragma: no cover - BytesIO reads stop at the end
        raise ValueError("record fields run past its length")
    return rec


@dataclass(slots=True)
class _ChunkHead:
    start: int
    end: int
    usize: int


def _chunk_head(body: bytes) -> _ChunkHead | None:
    if len(body) < _CHUNK_FIXED.size:
        return None
    start, end, usize, _crc, _clen = _CHUNK_FIXED.unpack_from(body)
    return _ChunkHead(start, end, usize)


def _open_chunk(body: bytes, max_bytes: int) -> tuple[_ChunkHead, bytes]:
    """The uncompressed records of a chunk; ValueError (with the reason) if it is not sound."""
    if len(body) < _CHUNK_FIXED.size + 8:
        raise ValueError("chunk record too short")
    start, end, usize, crc, clen = _CHUNK_FIXED.unpack_from(body)
    p = _CHUNK_FIXED.size
    if p + clen + 8 > len(body):
        raise ValueError("chunk compression name runs past the record")
    compression = body[p : p + clen].decode("utf-8")
    p += clen
    (dlen,) = struct.unpack_from("<Q", body, p)
    p += 8
    if p + dlen > len(body):
        raise ValueError(f"chunk data claims {dlen} bytes, the record holds {len(body) - p}")
    data = body[p : p + dlen]
    if usize > max_bytes:
        raise ValueError(f"chunk claims {usize} uncompressed bytes (limit {max_bytes})")
    if compression == "":
        raw = data
    elif compression == "zstd":
        if zstandard is None:  # pragma: no cover
            raise ValueError("zstd chunk and no zstandard module")
        fcs = zstandard.frame_content_size(data)
        if fcs not in (-1, usize):
            raise ValueError(f"zstd frame claims {fcs} bytes, the chunk {usize}")
        raw = zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
    elif compression == "lz4":
        import lz4.frame

        d = lz4.frame.LZ4FrameDecompressor()
        raw = d.decompress(data, max_length=usize)
        if not d.eof:
            raise ValueError("lz4 data does not end where the chunk says")
    else:
        raise ValueError(f"unknown chunk compression {compression!r}")
    if len(raw) != usize:
        raise ValueError(f"chunk decompresses to {len(raw)} bytes, not {usize}")
    if crc != 0 and zlib.crc32(raw) != crc:
        raise ValueError("chunk fails its CRC check")
    return _ChunkHead(start, end, usize), raw


def _inner_records(raw: bytes) -> list[McapRecord]:
    """Every record of an uncompressed chunk; ValueError if any is not sound."""
    out: list[McapRecord] = []
    p, n = 0, len(raw)
    while p < n:
        if n - p < 9:
            raise ValueError("chunk ends inside a record header")
        opcode, length = _HEAD.unpack_from(raw, p)
        p += 9
        if length > n - p:
            raise ValueError(f"record in chunk claims {length} bytes, {n - p} left")
        body = raw[p : p + length]
        p += length
        if opcode in (Opcode.MESSAGE, Opcode.SCHEMA, Opcode.CHANNEL):
            out.append(_parse(opcode, body))
        elif opcode not in _KNOWN and opcode < 0x80:
            raise ValueError(f"byte 0x{opcode:02x} in chunk is not a record opcode")
    return out


def _read_at(f: Any, offset: int, n: int) -> bytes:
    f.seek(offset)
    return bytes(f.read(n))


def _read_summary(f: Any, rep: ScanReport) -> None:
    """Footer and summary (sets footer/indexed and the summary fields of ``rep``)."""
    size = rep.size
    if size < len(MAGIC) * 2 + FOOTER_BYTES:
        return
    tail = _read_at(f, size - len(MAGIC) - FOOTER_BYTES, FOOTER_BYTES + len(MAGIC))
    if tail[-8:] != MAGIC:
        return
    opcode, length = _HEAD.unpack_from(tail)
    if opcode != Opcode.FOOTER or length != 20:
        return
    start, offset_start, crc = struct.unpack_from("<QQI", tail, 9)
    rep.footer = True
    footer_at = size - len(MAGIC) - FOOTER_BYTES
    if start == 0:
        return  # a file without summary (allowed)
    if not len(MAGIC) < start <= footer_at or not (
        offset_start == 0 or start <= offset_start <= footer_at
    ):
        rep.summary_problem = "its footer points outside the file"
        return
    if footer_at - start > MAX_CHUNK_BYTES:
        rep.summary_problem = f"its footer claims an index of {footer_at - start} bytes"
        return
    summary = _read_at(f, start, footer_at - start)
    if crc != 0:
        calc = zlib.crc32(summary)
        calc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, start, offset_start), calc)
        if calc != crc:
            rep.summary_problem = "its index (summary) fails its CRC check"
            return
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    chunks: list[ChunkIndex] = []
    metas: list[MetadataIndex] = []
    stats = None
    p, n = 0, len(summary)
    try:
        while p < n:
            if n - p < 9:
                raise ValueError("summary ends inside a record header")
            opcode, length = _HEAD.unpack_from(summary, p)
            p += 9
            if length > n - p:
                raise ValueError("summary record runs past the footer")
            body = summary[p : p + length]
            p += length
            if opcode in (
                Opcode.SCHEMA,
                Opcode.CHANNEL,
                Opcode.STATISTICS,
                Opcode.CHUNK_INDEX,
                Opcode.METADATA_INDEX,
            ):
                rec = _parse(opcode, body)
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Statistics):
                    stats = rec
                elif isinstance(rec, ChunkIndex):
                    chunks.append(rec)
                elif isinstance(rec, MetadataIndex):
                    metas.append(rec)
    except _PARSE_ERRORS as exc:
        rep.summary_problem = f"its index (summary) does not parse ({exc})"
        return
    rep.indexed = True
    rep.schemas, rep.channels, rep.statistics = schemas, channels, stats
    rep.chunk_indexes = sorted(chunks, key=lambda c: c.chunk_start_offset)
    rep.metadata_indexes = metas


def scan(
    path: str | os.PathLike[str],
    report: ScanReport | None = None,
    max_chunk_bytes: int = MAX_CHUNK_BYTES,
) -> Iterator[McapRecord]:
    """Yield the file's Header, Schema, Channel, Metadata, Attachment and Message records in
    file order (summary schemas and channels first), filling ``report`` as it goes; the report
    is complete once the iterator is exhausted. Never raises for the file's content (an
    unreadable path raises OSError)."""
    rep = report if report is not None else ScanReport(path=Path(path))
    rep.path = Path(path)
    with open(path, "rb") as f:
        rep.size = size = os.fstat(f.fileno()).st_size
        if size == 0:
            rep.fatal = "empty file (0 bytes): not a recording"
            return
        head = _read_at(f, 0, 32)
        if head[: len(MAGIC)] != MAGIC:
            if size < len(MAGIC) and MAGIC.startswith(head):
                rep.fatal = f"cut off at byte {size}, inside the MCAP magic: nothing to read"
            else:
                rep.fatal = f"not an MCAP file ({_preview(head)}, not the MCAP magic)"
            return
        _read_summary(f, rep)
        # the header
        if size - len(MAGIC) < 9:
            rep.fatal = f"cut off at byte {size}, before its header: nothing to read"
            return
        opcode, length = _HEAD.unpack_from(_read_at(f, len(MAGIC), 9))
        if opcode != Opcode.HEADER:
            rep.fatal = f"no MCAP header after the magic (byte 0x{opcode:02x})"
            return
        if length > size - len(MAGIC) - 9:
            rep.fatal = f"cut off at byte {size}, inside its header: nothing to read"
            return
        try:
            hdr = _parse(Opcode.HEADER, _read_at(f, len(MAGIC) + 9, length))
        except _PARSE_ERRORS as exc:
            rep.fatal = f"its header does not parse ({exc})"
            return
        assert isinstance(hdr, Header)
        rep.header = hdr
        yield hdr
        yield from rep.schemas.values()
        yield from rep.channels.values()
        yield from _linear(f, rep, len(MAGIC) + 9 + length, max_chunk_bytes)
    if rep.orphans:
        rep.damage.append(
            Damage(
                size, f"{rep.orphans} messages on channels defined nowhere readable", rep.orphans
            )
        )
    if rep.data_end and not rep.footer:
        rep.damage.append(
            Damage(
                rep.read_until, "cut off after its data: the index and the footer are missing", 0
            )
        )
    elif rep.summary_problem:
        rep.damage.append(Damage(rep.size, rep.summary_problem, 0 if rep.data_end else None))


def _resync(rep: ScanReport, pos: int, why: str) -> int | None:
    """After broken framing at ``pos``: the next indexed chunk to go on from (None: stop)."""
    nxt = next(
        (c.chunk_start_offset for c in rep.chunk_indexes if c.chunk_start_offset > pos), None
    )
    end = nxt if nxt is not None else rep.size
    if rep.indexed:
        lost = [c for c in rep.chunk_indexes if pos <= c.chunk_start_offset < end]
        span = None
        if lost:
            span = (min(c.message_start_time for c in lost), max(c.message_end_time for c in lost))
        rep.damage.append(Damage(pos, why, None, span, end - pos))
        return nxt
    rep.damage.append(Damage(pos, why, None, None, end - pos))
    return None


def _linear(f: Any, rep: ScanReport, pos: int, max_chunk: int) -> Iterator[McapRecord]:
    size = limit = rep.size
    known: set[int] = set(rep.channels)
    last_bad: Damage | None = None
    f.seek(pos)
    while True:
        rep.read_until = pos
        if pos >= limit:
            rep.damage.append(
                Damage(
                    pos,
                    f"cut off after byte {pos} (at a record boundary): "
                    "no DataEnd, no index (the writer did not finish it)",
                )
            )
            return
        if size - pos < 9:
            rep.damage.append(
                Damage(
                    pos, f"cut off at byte {size}, inside a record header", lost_bytes=size - pos
                )
            )
            return
        f.seek(pos)
        opcode, length = _HEAD.unpack(f.read(9))
        body_at = pos + 9
        if opcode not in _KNOWN and opcode < 0x80:
            nxt = _resync(rep, pos, f"byte {pos} is not a record (opcode 0x{opcode:02x})")
            if nxt is None:
                return
            pos = nxt
            continue
        if length > size - body_at:
            gb = length / 1e9
            claim = f"{gb:.1f} GB" if gb >= 0.1 else f"{length} bytes"
            if length > 2 * (size - body_at) + (1 << 20):
                why = (
                    f"the record at byte {pos} claims {claim}; only {size - body_at} bytes "
                    "follow (corrupt length)"
                )
            else:
                why = f"cut off at byte {size}, inside a record that starts at byte {pos}"
            nxt = _resync(rep, pos, why)
            if nxt is None:
                return
            pos = nxt
            continue
        if length > max_chunk:
            nxt = _resync(
                rep, pos, f"the record at byte {pos} claims {length} bytes (limit {max_chunk})"
            )
            if nxt is None:
                return
            pos = nxt
            continue
        end = body_at + length
        if opcode == Opcode.FOOTER:  # a footer without DataEnd: the data ends here too
            rep.data_end = True
            return
        if opcode == Opcode.DATA_END:
            rep.data_end = True
            rep.read_until = end
            return
        body = f.read(length) if length else b""
        if len(body) != length:  # pragma: no cover - the file shrank while being read
            rep.damage.append(Damage(pos, f"cut off at byte {pos + 9 + len(body)} while reading"))
            return
        pos = end
        if opcode == Opcode.CHUNK:
            try:
                head, raw = _open_chunk(body, max_chunk)
                inner = _inner_records(raw)
            except _PARSE_ERRORS as exc:
                ch = _chunk_head(body)
                span = (ch.start, ch.end) if ch is not None and ch.end >= ch.start else None
                last_bad = Damage(
                    body_at - 9, f"the chunk at byte {body_at - 9}: {exc}", None, span, length + 9
                )
                rep.damage.append(last_bad)
                continue
            last_bad = None
            rep.chunks.append((head.start, head.end, head.usize))
            for r in inner:
                if isinstance(r, Channel):
                    known.add(r.id)
                elif isinstance(r, Message):
                    if r.channel_id not in known:
                        rep.orphans += 1
                        continue
                    rep.messages += 1
                yield r
            continue
        if opcode == Opcode.MESSAGE_INDEX:
            if last_bad is not None and length >= 6:  # the bad chunk's message count
                (nbytes,) = struct.unpack_from("<I", body, 2)
                last_bad.lost_messages = (last_bad.lost_messages or 0) + nbytes // 16
            continue
        last_bad = None
        if opcode in (
            Opcode.SCHEMA,
            Opcode.CHANNEL,
            Opcode.METADATA,
            Opcode.ATTACHMENT,
            Opcode.MESSAGE,
        ):
            try:
                rec = _parse(opcode, body)
            except _PARSE_ERRORS as exc:
                rep.damage.append(
                    Damage(
                        body_at - 9,
                        f"the {Opcode(opcode).name.lower()} "
                        f"record at byte {body_at - 9} does not parse ({exc})",
                        1 if opcode == Opcode.MESSAGE else 0,
                        lost_bytes=length + 9,
                    )
                )
                continue
            if isinstance(rec, Channel):
                known.add(rec.id)
            elif isinstance(rec, Message):
                if rec.channel_id not in known:
                    rep.orphans += 1
                    continue
                rep.messages += 1
            yield rec
        # other records in the data section (indexes, unknown >= 0x80): skipped
