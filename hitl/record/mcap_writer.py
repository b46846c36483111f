"""A crash-safe MCAP writer: after every write the file is a complete, indexed MCAP file.

The ``mcap`` library's :class:`mcap.writer.Writer` writes the summary (schemas, channels,
statistics, chunk indexes) and the footer only in ``finish()``, so a process killed before
that leaves a file whose end is the inside of a chunk: readers that start from the footer (the
``mcap`` reader's ``make_reader`` on a file, Rerun's ``mcap convert``, Foxglove, the ``mcap``
CLI) then fail on the whole file. :class:`CrashSafeWriter` keeps the file's *tail* — the
``DataEnd`` record, the summary section, the summary offsets, the ``Footer`` and the closing
magic — always current:

* every write goes to the end of the data section as **one** ``pwritev`` of the new data
  records (schemas and channels first used by the chunk, the chunk record completed and
  compressed in memory, its message indexes) **followed by the new tail**; the new tail
  overwrites the old one. Between two writes the file is a valid MCAP file whose summary
  indexes every chunk on disk, so a SIGKILL at any moment outside one ``pwritev`` loses only
  what was not yet written (at most the open chunk);
* a kill *during* a ``pwritev`` (a torn write: the kernel copies page by page) can leave the new
  bytes only partly there; the data section before them is untouched, so a linear reader
  (``mcap``'s ``StreamReader``/``NonSeekingReader``, :mod:`hitl.record.mcap_scan`,
  ``rerun mcap convert --recover``) still reads every earlier chunk, and
  ``hitl record recover`` rebuilds an indexed file. The footer's summary CRC lets a reader
  tell that the summary of such a file is not to be trusted;
* a write that fails (no space left, file size limit) puts the previous tail back and cuts the
  file after it, so the file stays the valid file of the last successful write.

Schema and channel records are written in the data section outside the chunks (the MCAP spec
allows both), just before the first chunk that uses them: a damaged chunk then loses only its
own messages, never the definitions later chunks need.

Record layouts are the MCAP specification's; the rarely written records are serialised with
the ``mcap`` library's record classes, the message record (the hot path) with one
``struct`` pack. Every field is range-checked before it reaches the file: a bad field raises
:class:`FieldError` (a ``ValueError`` with a ``reason``), and nothing is written for it.
"""

from __future__ import annotations

import errno
import os
import struct
import zlib
from typing import Any

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
U16 = 0xFFFF
U32 = 0xFFFF_FFFF
U64 = 0xFFFF_FFFF_FFFF_FFFF
MAX_CHANNELS = U16 - 1
"""Channel and schema ids are uint16 and 0 means "none"."""

_MSG = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log, publish
_MSG_FIXED = _MSG.size - 9  # the message record's fixed part after opcode + length
_IDX_ENTRY = struct.Struct("<QQ")  # message index entry: log time, offset in the chunk
_IDX_HEAD = struct.Struct("<BQHI")  # opcode, length, channel id, byte length of the entries
_FOOTER_PREFIX = struct.Struct("<BQQQ")
_DATA_END = b"\x0f" + struct.pack("<QI", 4, 0)  # DataEnd record, data section CRC 0 (not kept)

COMPRESSIONS = ("zstd", "lz4", "none")


class FieldError(ValueError):
    """A field that cannot be written as it is (out of its MCAP range, not UTF-8, ...).
    ``reason`` is a short, stable tag for counters."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


def _rec(record: McapRecord) -> bytes:
    b = RecordBuilder()
    record.write(b)
    return b.end()


def _check_text(value: Any, what: str, limit: int = 1 << 20) -> str:
    """A str that encodes to UTF-8 within ``limit`` bytes, else :class:`FieldError`."""
    if not isinstance(value, str):
        raise FieldError(f"{what}_invalid", f"{what} must be a str, not {type(value).__name__}")
    try:
        n = len(value.encode("utf-8"))
    except UnicodeEncodeError as exc:
        raise FieldError(f"{what}_invalid", f"{what} is not valid UTF-8 ({exc.reason})") from exc
    if n > limit:
        raise FieldError(f"{what}_too_long", f"{what} is {n} bytes (at most {limit})")
    return value


def _check_map(d: dict[str, str], what: str) -> dict[str, str]:
    if not isinstance(d, dict):
        raise FieldError(f"{what}_invalid", f"{what} must be a dict of str")
    for k, v in d.items():
        _check_text(k, what)
        _check_text(v, what)
    return d


def _compressor(kind: str) -> tuple[str, Any]:
    if kind == "zstd":
        import zstandard

        c = zstandard.ZstdCompressor(level=3)
        return "zstd", c.compress
    if kind == "lz4":
        import lz4.frame

        return "lz4", lz4.frame.compress
    if kind == "none":
        return "", None
    raise ValueError(f"compression must be one of {COMPRESSIONS}")


class CrashSafeWriter:
    """Writes one MCAP file at ``path`` (created or truncated) so that it is a complete,
    indexed MCAP file after every :meth:`flush` (see the module docstring).

    Usage: :meth:`start` once, then :meth:`register_schema`, :meth:`register_channel`,
    :meth:`add_message`, :meth:`add_metadata`, :meth:`flush` (closes the open chunk and writes
    it), and :meth:`close`. Times are ns (uint64), sequences uint32. ``fsync``: fsync after
    every write (survives a power loss, not only a killed process). Raises ``OSError`` when
    the file cannot be written (the file then still holds the last successful write).
    """

    def __init__(
        self, path: str | os.PathLike[str], *, compression: str = "zstd", fsync: bool = False
    ) -> None:
        self._compression, self._compress = _compressor(compression)
        self.path = os.fspath(path)
        self.fsync = fsync
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self.closed = False
        self._end = 0  # where the next data record goes (the start of the tail)
        self._size = 0  # the file's size after the last write
        self._pending = bytearray()  # data records (schemas, channels, metadata) not written
        self._pending_meta: list[tuple[int, int, str]] = []  # (offset in pending, length, name)
        self._pending_att: list[tuple[int, Attachment]] = []
        # the summary, as serialised records (each record written once, kept as bytes)
        self._schemas = bytearray()
        self._channels = bytearray()
        self._chunk_indexes = bytearray()
        self._metadata_indexes = bytearray()
        self._attachment_indexes = bytearray()
        self._schema_ids: dict[int, int] = {}
        self._channel_ids: set[int] = set()
        self._stats = Statistics(
            attachment_count=0,
            channel_count=0,
            channel_message_counts={},
            chunk_count=0,
            message_count=0,
            message_end_time=0,
            message_start_time=0,
            metadata_count=0,
            schema_count=0,
        )
        # the open chunk
        self._chunk = bytearray()
        self._chunk_index: dict[int, bytearray] = {}
        self._chunk_counts: dict[int, int] = {}
        self._chunk_start = 0
        self._chunk_end = 0
        self._chunk_messages = 0
        self.written_messages = 0
        """Messages in the file (in chunks already written)."""

    # ------------------------------------------------------------ records
    def start(self, profile: str = "", library: str = "hitl.record") -> None:
        """Magic and Header, then the first tail (an empty, valid file)."""
        head = MAGIC + _rec(
            Header(_check_text(profile, "profile"), _check_text(library, "library"))
        )
        self._write(head)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A new schema id (>= 1); its record goes out with the next write."""
        sid = len(self._schema_ids) + 1
        if sid > MAX_CHANNELS:
            raise FieldError("too_many_schemas", f"at most {MAX_CHANNELS} schemas")
        rec = _rec(
            Schema(
                id=sid,
                data=bytes(data),
                encoding=_check_text(encoding, "encoding"),
                name=_check_text(name, "schema_name"),
            )
        )
        self._pending += rec
        self._schemas += rec
        self._schema_ids[sid] = sid
        self._stats.schema_count += 1
        return sid

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]
    ) -> int:
        """A new channel id (>= 1); its record goes out with the next write."""
        cid = len(self._channel_ids) + 1
        if cid > MAX_CHANNELS:
            raise FieldError("too_many_channels", f"at most {MAX_CHANNELS} channels")
        if schema_id != 0 and schema_id not in self._schema_ids:
            raise FieldError("schema_unknown", f"schema id {schema_id} was not registered")
        rec = _rec(
            Channel(
                id=cid,
                topic=_check_text(topic, "topic", 1 << 16),
                message_encoding=_check_text(message_encoding, "encoding"),
                metadata=_check_map(metadata, "channel_metadata"),
                schema_id=schema_id,
            )
        )
        self._pending += rec
        self._channels += rec
        self._channel_ids.add(cid)
        self._stats.channel_count += 1
        return cid

    def add_message(
        self,
        channel_id: int,
        log_time: int,
        publish_time: int,
        sequence: int,
        data: bytes | bytearray | memoryview,
    ) -> None:
        """Append a message to the open chunk (nothing is written before :meth:`flush`)."""
        if channel_id not in self._channel_ids:
            raise FieldError("channel_unknown", f"channel id {channel_id} was not registered")
        if not 0 <= log_time <= U64:
            raise FieldError("log_time_out_of_range", f"log_time {log_time} is not a uint64")
        if not 0 <= publish_time <= U64:
            raise FieldError("publish_time_out_of_range", f"publish_time {publish_time}")
        if not 0 <= sequence <= U32:
            raise FieldError("sequence_out_of_range", f"sequence {sequence} is not a uint32")
        head = _MSG.pack(
            Opcode.MESSAGE, _MSG_FIXED + len(data), channel_id, sequence, log_time, publish_time
        )
        off = len(self._chunk)
        self._chunk += head
        self._chunk += data
        idx = self._chunk_index.get(channel_id)
        if idx is None:
            idx = self._chunk_index[channel_id] = bytearray()
            self._chunk_counts[channel_id] = 0
        idx += _IDX_ENTRY.pack(log_time, off)
        self._chunk_counts[channel_id] += 1
        if self._chunk_messages == 0:
            self._chunk_start = self._chunk_end = log_time
        else:
            self._chunk_start = min(self._chunk_start, log_time)
            self._chunk_end = max(self._chunk_end, log_time)
        self._chunk_messages += 1

    def add_metadata(self, name: str, metadata: dict[str, str]) -> None:
        """A Metadata record, written with the next write (and indexed in the summary)."""
        rec = _rec(
            Metadata(
                name=_check_text(name, "metadata_name"), metadata=_check_map(metadata, "metadata")
            )
        )
        self._pending_meta.append((len(self._pending), len(rec), name))
        self._pending += rec

    def add_attachment(
        self, log_time: int, create_time: int, name: str, media_type: str, data: bytes
    ) -> None:
        """An Attachment record (outside chunks), written with the next write."""
        if not (0 <= log_time <= U64 and 0 <= create_time <= U64):
            raise FieldError("attachment_time_out_of_range", "attachment times are uint64")
        att = Attachment(
            create_time=create_time,
            log_time=log_time,
            name=_check_text(name, "attachment_name"),
            media_type=_check_text(media_type, "media_type"),
            data=bytes(data),
        )
        self._pending_att.append((len(self._pending), att))
        self._pending += _rec(att)

    # ------------------------------------------------------------ writing
    @property
    def data_end(self) -> int:
        """Where the data section ends in the file (the next write starts here)."""
        return self._end

    @property
    def chunk_bytes(self) -> int:
        """Uncompressed bytes in the open chunk."""
        return len(self._chunk)

    @property
    def chunk_messages(self) -> int:
        return self._chunk_messages

    def flush(self) -> None:
        """Close the open chunk (if any) and write it with everything pending and a new tail."""
        if self._chunk_messages == 0 and not self._pending:
            return
        self._write(b"")

    def _chunk_records(self, at: int) -> tuple[bytes, bytes | None, dict[int, int]]:
        """The open chunk as a Chunk record plus its message indexes, placed at file offset
        ``at``; its ChunkIndex record; per-channel message counts."""
        if self._chunk_messages == 0:
            return b"", None, {}
        raw = bytes(self._chunk)
        data = self._compress(raw) if self._compress is not None else raw
        chunk = _rec(
            Chunk(
                compression=self._compression,
                data=data,
                message_end_time=self._chunk_end,
                message_start_time=self._chunk_start,
                uncompressed_crc=zlib.crc32(raw),
                uncompressed_size=len(raw),
            )
        )
        out = bytearray(chunk)
        offsets: dict[int, int] = {}
        for cid in sorted(self._chunk_index):
            entries = self._chunk_index[cid]
            offsets[cid] = at + len(out)
            out += _IDX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + len(entries), cid, len(entries))
            out += entries
        index = _rec(
            ChunkIndex(
                chunk_length=len(chunk),
                chunk_start_offset=at,
                compression=self._compression,
                compressed_size=len(data),
                message_end_time=self._chunk_end,
                message_index_length=len(out) - len(chunk),
                message_index_offsets=offsets,
                message_start_time=self._chunk_start,
                uncompressed_size=len(raw),
            )
        )
        return bytes(out), index, dict(self._chunk_counts)

    def _tail(
        self, data_end: int, stats: Statistics, new_chunk_index: bytes, meta: bytes, atts: bytes
    ) -> list[bytes | bytearray]:
        """DataEnd + summary + summary offsets + Footer + magic for a data section ending at
        ``data_end``, as buffers to write in order (the summary's groups are the writer's own
        buffers: nothing is copied). ``new_chunk_index``: a ChunkIndex record not yet in the
        committed summary."""
        start = data_end + len(_DATA_END)
        groups: list[tuple[int, list[bytes | bytearray]]] = [
            (Opcode.SCHEMA, [self._schemas]),
            (Opcode.CHANNEL, [self._channels]),
            (Opcode.STATISTICS, [_rec(stats)]),
            (Opcode.CHUNK_INDEX, [self._chunk_indexes, new_chunk_index]),
            (Opcode.ATTACHMENT_INDEX, [atts]),
            (Opcode.METADATA_INDEX, [meta]),
        ]
        pieces: list[bytes | bytearray] = [_DATA_END]
        offsets = bytearray()
        crc = 0
        pos = start
        for opcode, bufs in groups:
            n = sum(len(b) for b in bufs)
            if n == 0:
                continue
            offsets += _rec(SummaryOffset(group_opcode=opcode, group_start=pos, group_length=n))
            for buf in bufs:
                if buf:
                    pieces.append(buf)
                    crc = zlib.crc32(buf, crc)
            pos += n
        offsets_start = pos
        pieces.append(bytes(offsets))
        crc = zlib.crc32(offsets, crc)
        crc = zlib.crc32(_FOOTER_PREFIX.pack(Opcode.FOOTER, 20, start, offsets_start), crc)
        footer = Footer(summary_start=start, summary_offset_start=offsets_start, summary_crc=crc)
        pieces.append(_rec(footer) + MAGIC)
        return pieces

    def _write(self, head: bytes) -> None:
        """One pwritev at the end of the data section: ``head`` (magic + header at start),
        pending records, the open chunk and its indexes, and the new tail. On an OSError the
        previous tail is put back; the writer's state is only committed once the write is
        complete."""
        at = self._end
        pending = bytes(self._pending)
        chunk_at = at + len(head) + len(pending)
        chunk, chunk_index, counts = self._chunk_records(chunk_at)
        data_end = chunk_at + len(chunk)
        # the summary as it will be after this write
        st = self._stats
        stats = Statistics(
            attachment_count=st.attachment_count + len(self._pending_att),
            channel_count=st.channel_count,
            channel_message_counts=dict(st.channel_message_counts),
            chunk_count=st.chunk_count + (1 if chunk_index is not None else 0),
            message_count=st.message_count + self._chunk_messages,
            message_end_time=st.message_end_time,
            message_start_time=st.message_start_time,
            metadata_count=st.metadata_count + len(self._pending_meta),
            schema_count=st.schema_count,
        )
        if chunk_index is not None:
            for cid, n in counts.items():
                stats.channel_message_counts[cid] = stats.channel_message_counts.get(cid, 0) + n
            if st.message_count == 0:
                stats.message_start_time = self._chunk_start
                stats.message_end_time = self._chunk_end
            else:
                stats.message_start_time = min(st.message_start_time, self._chunk_start)
                stats.message_end_time = max(st.message_end_time, self._chunk_end)
        base = at + len(head)
        meta = bytes(self._metadata_indexes) + b"".join(
            _rec(MetadataIndex(offset=base + off, length=n, name=name))
            for off, n, name in self._pending_meta
        )
        atts = bytes(self._attachment_indexes) + b"".join(
            _rec(
                AttachmentIndex(
                    offset=base + off,
                    length=len(_rec(a)),
                    log_time=a.log_time,
                    create_time=a.create_time,
                    data_size=len(a.data),
                    name=a.name,
                    media_type=a.media_type,
                )
            )
            for off, a in self._pending_att
        )
        tail = self._tail(data_end, stats, chunk_index or b"", meta, atts)
        new_size = data_end + sum(len(b) for b in tail)
        try:
            self._pwrite_all([head, pending, chunk, *tail], at)
            if new_size < self._size:
                os.ftruncate(self._fd, new_size)
            if self.fsync:
                os.fsync(self._fd)
        except OSError:
            self._restore()
            raise
        # committed
        self._end = data_end
        self._size = new_size
        self._stats = stats
        if chunk_index is not None:
            self._chunk_indexes += chunk_index
        self._metadata_indexes = bytearray(meta)
        self._attachment_indexes = bytearray(atts)
        self._pending.clear()
        self._pending_meta.clear()
        self._pending_att.clear()
        self.written_messages += self._chunk_messages
        self._chunk.clear()
        self._chunk_index.clear()
        self._chunk_counts.clear()
        self._chunk_messages = 0

    def _pwrite_all(self, bufs: list[bytes | bytearray], at: int) -> None:
        """Write ``bufs`` back to back at ``at``: one pwritev (the usual case), continued with
        pwrite if the kernel wrote less."""
        bufs = [b for b in bufs if b]
        total = sum(len(b) for b in bufs)
        n = os.pwritev(self._fd, bufs, at)
        if n == total:
            return
        rest = memoryview(b"".join(bufs))[n:]
        at += n
        while rest:
            k = os.pwrite(self._fd, rest, at)
            if k <= 0:  # pragma: no cover - a regular file returns > 0 or raises
                raise OSError(errno.EIO, "short write")
            rest = rest[k:]
            at += k

    def _restore(self) -> None:
        """After a failed write: the previous tail (rebuilt from the committed state) back at
        the end of the data section and the file cut after it (best effort: the disk may
        refuse this too)."""
        try:
            if self._size:
                tail = self._tail(
                    self._end,
                    self._stats,
                    b"",
                    bytes(self._metadata_indexes),
                    bytes(self._attachment_indexes),
                )
                self._pwrite_all(tail, self._end)
                os.ftruncate(self._fd, self._size)
            else:
                os.ftruncate(self._fd, 0)
        except OSError:
            pass

    def close(self) -> None:
        """Write what is open or pending (the final tail is the same kind as every other) and
        close the file."""
        if self.closed:
            return
        try:
            self.flush()
            if not self.fsync:
                try:
                    os.fsync(self._fd)  # a finished recording is on the disk, not only cached
                except OSError as exc:
                    if exc.errno not in (errno.EINVAL, errno.EROFS):  # not a file that syncs
                        raise
        finally:
            self.abandon()

    def abandon(self) -> None:
        """Close the file as it is (after a failed write: the last successful write)."""
        if not self.closed:
            self.closed = True
            try:
                os.close(self._fd)
            except OSError:
                pass
