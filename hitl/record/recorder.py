"""The session recorder: every message on ``hitl/<robot>/**`` into one MCAP file.

:class:`SessionWriter` is the file side (no bus): it checks the path and the free space at
start, writes the ROS 2 profile header and the session metadata, and then each message as the
bus carried it (the CDR bytes unchanged) on a channel per (key, source) — see
:mod:`hitl.record.schema`. The file goes through :class:`hitl.record.mcap_writer.CrashSafeWriter`,
so it is a complete, indexed MCAP file after every chunk. A chunk holds at most
``chunk_seconds`` (default 0.5 s) of data by receive time and is written as soon as its oldest
message is that old, even when nothing new arrives: a recorder killed with SIGKILL loses at
most the open chunk (plus what was still queued).

**Nothing a peer sends stops it.** Every field that reaches the MCAP writer is checked first:
the key (UTF-8, at most :data:`MAX_KEY_BYTES`), the payload (bytes, at most
``max_message_bytes``), the attachment (sequence, source id of at most
:data:`MAX_SOURCE_BYTES`), the stamp read from the payload (a negative one is written as
``publish_time`` 0), the number of channels (``max_channels``). A message that cannot be
written is skipped and counted under its reason (:attr:`RecorderStats.not_written`); one
written with a field made representable is counted under :attr:`RecorderStats.adjusted`.

:class:`Recorder` is the bus side: a Zenoh callback subscriber that only timestamps and queues
each sample (bounded in samples and bytes: what does not fit is counted ``queue_full``); a
writer thread does the MCAP work. A write error (disk full) ends the recording: the file keeps
its last complete write, :meth:`Recorder.stop` raises :class:`RecordingError`, and every sample
not written is counted. Anything else that would end the writer thread — a bug — ends the
*process* (``os._exit(70)``) with one line on stderr naming the cause, so a recorder can never
go on running without recording.
"""

from __future__ import annotations

import dataclasses
import errno
import json
import os
import queue
import shutil
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hitl import keys
from hitl.messages import decode_attachment
from hitl.record import schema as sc
from hitl.record.mcap_writer import COMPRESSIONS, U32, U64, CrashSafeWriter, FieldError

MAX_KEY_BYTES = 1024
"""Longest key recorded (UTF-8 bytes); a longer one is counted ``key_too_long``."""
MAX_SOURCE_BYTES = 256
"""Longest source id kept from an attachment; a longer one is recorded as source ""."""
MAX_GAP = 1_000_000
"""A forward jump in a source's sequence numbers larger than this is counted as a jump
(``adjusted["sequence_jump"]``), not as that many lost messages."""
EXIT_WRITER_DIED = 70
"""Exit code of a process whose recorder's writer thread died (EX_SOFTWARE)."""


class RecordingError(RuntimeError):
    """The recording cannot start or could not be written (the message says why)."""


@dataclass(kw_only=True)
class RecorderConfig:
    """chunk_seconds: most receive time (s) spanned by one chunk, and the age (s) at which the
    open chunk is written even without new data (≤ 1 s: the most a kill loses, plus what is
    queued). chunk_bytes: a chunk is also closed past this uncompressed size. compression:
    zstd | lz4 | none. min_free_bytes: free space needed on the target file system at start.
    fsync: fsync after every chunk (survives power loss, not only a killed process).
    queue_limit, queue_bytes: samples (and their bytes) waiting for the writer thread before
    new ones are dropped (counted ``queue_full``). max_message_bytes: larger payloads are
    not written (``too_large``). max_channels: (key, source) pairs with a channel; messages
    of further pairs are not written (``too_many_channels``)."""

    chunk_seconds: float = 0.5
    chunk_bytes: int = 4 * 1024 * 1024
    compression: str = "zstd"
    min_free_bytes: int = 64 * 1024 * 1024
    fsync: bool = False
    queue_limit: int = 1_000_000
    queue_bytes: int = 512 * 1024 * 1024
    max_message_bytes: int = 64 * 1024 * 1024
    max_channels: int = 1024

    def __post_init__(self) -> None:
        if not 0 < self.chunk_seconds <= 1.0:
            raise ValueError("chunk_seconds must be in (0, 1] s")
        if self.compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {list(COMPRESSIONS)}")
        if not 1 <= self.max_channels <= 0xFFFE:
            raise ValueError("max_channels must be in [1, 65534] (MCAP channel ids are uint16)")
        if self.max_message_bytes <= 0 or self.queue_limit <= 0 or self.queue_bytes <= 0:
            raise ValueError("max_message_bytes, queue_limit and queue_bytes must be > 0")


def _bump(d: dict[str, int], reason: str, n: int = 1) -> None:
    d[reason] = d.get(reason, 0) + n


@dataclass(slots=True)
class RecorderStats:
    """What a recording holds. Times are receive times (ns since the Unix epoch).

    not_written: messages received and not written, per reason (the writer's: ``too_large``,
    ``key_invalid``, ``key_too_long``, ``payload_invalid``, ``too_many_channels``, a writer
    field reason; the recorder's: ``queue_full``, ``intake_error``, ``writer_failed``).
    adjusted: messages written with a field made representable (``stamp_negative``: its
    header stamp is before 1970, publish_time 0; ``attachment_invalid``: no or a malformed
    attachment, sequence 0 and source ""; ``source_too_long``; ``sequence_jump``).
    """

    messages: int = 0
    bytes: int = 0
    chunks: int = 0
    sequence_gaps: int = 0
    unknown_keys: int = 0
    first_log_ns: int | None = None
    last_log_ns: int | None = None
    per_topic: dict[str, int] = field(default_factory=dict)
    not_written: dict[str, int] = field(default_factory=dict)
    adjusted: dict[str, int] = field(default_factory=dict)

    @property
    def dropped(self) -> int:
        """Every message received and not written, whatever the reason."""
        return sum(self.not_written.values())

    @property
    def duration_s(self) -> float:
        if self.first_log_ns is None or self.last_log_ns is None:
            return 0.0
        return (self.last_log_ns - self.first_log_ns) * 1e-9

    def as_dict(self) -> dict[str, Any]:
        return {
            "messages": self.messages,
            "bytes": self.bytes,
            "chunks": self.chunks,
            "dropped": self.dropped,
            "not_written": dict(sorted(self.not_written.items())),
            "adjusted": dict(sorted(self.adjusted.items())),
            "sequence_gaps": self.sequence_gaps,
            "unknown_keys": self.unknown_keys,
            "duration_s": round(self.duration_s, 6),
            "per_topic": dict(sorted(self.per_topic.items())),
        }


def check_writable(path: Path, min_free_bytes: int) -> None:
    """Raise :class:`RecordingError` if ``path`` cannot be created or its file system has less
    than ``min_free_bytes`` free."""
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(f"cannot record to {path}: {exc.strerror or exc}") from exc
    if not parent.is_dir():
        raise RecordingError(f"cannot record to {path}: {parent} is not a directory")
    free = shutil.disk_usage(parent).free
    if free < min_free_bytes:
        raise RecordingError(
            f"cannot record to {path}: only {free / 2**20:.1f} MiB free on its file system "
            f"(need {min_free_bytes / 2**20:.0f} MiB; the disk is full or nearly so)"
        )


@dataclass(slots=True)
class _Chan:
    cid: int
    msgtype: str | None
    topic: str
    last_seq: int | None = None


class SessionWriter:
    """One session's MCAP file (no bus; one thread calls it).

    session: free-form session description stored as ``hitl.session`` metadata (values are
    JSON-encoded unless they are strings; the whole dict is also under ``config``).
    """

    def __init__(
        self,
        path: str | Path,
        session: dict[str, Any] | None = None,
        config: RecorderConfig | None = None,
    ) -> None:
        self.path = Path(path)
        self.cfg = config or RecorderConfig()
        check_writable(self.path, self.cfg.min_free_bytes)
        try:
            self._writer = CrashSafeWriter(
                self.path, compression=self.cfg.compression, fsync=self.cfg.fsync
            )
        except OSError as exc:
            raise RecordingError(f"cannot record to {self.path}: {exc.strerror or exc}") from exc
        self.stats = RecorderStats()
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], _Chan] = {}
        self._chunk_start_ns: int | None = None
        self._open: dict[str, int] = {}  # messages per topic in the open chunk
        self._chunk_ns = int(self.cfg.chunk_seconds * 1e9)
        self._last_log_ns = 0
        self.closed = False
        session = dict(session or {})
        try:
            self._writer.start(profile=sc.PROFILE, library="hitl.record")
            self._writer.add_metadata(sc.META_SESSION, _string_map(session))
            self._writer.add_metadata(sc.META_MODEL, sc.model_metadata(session.get("scene")))
            self._writer.add_metadata(sc.META_SOFTWARE, sc.software_versions())
            self._writer.flush()
        except OSError as exc:
            self._writer.abandon()
            raise RecordingError(f"cannot write {self.path}: {exc.strerror or exc}") from exc
        except FieldError as exc:  # e.g. a session note that is not valid UTF-8
            self._writer.abandon()
            raise RecordingError(f"cannot record to {self.path}: session metadata {exc}") from exc

    # ------------------------------------------------------------ channels
    def _channel(self, key: str, source: str) -> _Chan | None:
        ch = self._channels.get((key, source))
        if ch is not None:
            return ch
        if len(self._channels) >= self.cfg.max_channels:
            return None
        info = sc.key_info(key)
        meta = {"key": key, "source": source, "kind": info.kind, "stream": info.stream}
        topic = sc.topic_of(key)
        if info.msgtype is None:
            cid = self._writer.register_channel(topic, sc.RAW_ENCODING, 0, meta)
            self.stats.unknown_keys += 1
        else:
            sid = self._schemas.get(info.msgtype)
            if sid is None:
                sid = self._writer.register_schema(
                    info.msgtype, sc.SCHEMA_ENCODING, sc.schema_text(info.msgtype)
                )
                self._schemas[info.msgtype] = sid
            cid = self._writer.register_channel(topic, sc.MESSAGE_ENCODING, sid, meta)
        ch = self._channels[(key, source)] = _Chan(cid, info.msgtype, topic)
        return ch

    # ------------------------------------------------------------- writing
    def write(self, key: str, payload: bytes, attachment: bytes | None, recv_ns: int) -> bool:
        """Add one bus sample received at ``recv_ns`` (ns since the Unix epoch). True if it is
        written; False if it was skipped (counted in ``stats.not_written`` under the reason).
        Raises OSError only when the file cannot be written."""
        if self.closed:
            raise OSError(errno.EBADF, f"{self.path} is closed")
        try:
            reason = self._write(key, payload, attachment, recv_ns)
        except FieldError as exc:  # a field the checks below let through: still not fatal
            reason = exc.reason
        if reason:
            _bump(self.stats.not_written, reason)
            return False
        return True

    def _write(self, key: Any, payload: Any, attachment: Any, recv_ns: Any) -> str:
        st = self.stats
        if not isinstance(key, str) or not key:
            return "key_invalid"
        try:
            if len(key.encode("utf-8")) > MAX_KEY_BYTES:
                return "key_too_long"
        except UnicodeEncodeError:
            return "key_invalid"
        if not isinstance(payload, (bytes, bytearray, memoryview)):
            return "payload_invalid"
        if len(payload) > self.cfg.max_message_bytes:
            return "too_large"
        if not isinstance(recv_ns, int):
            return "log_time_invalid"
        log_ns = max(recv_ns, self._last_log_ns + 1)  # strictly increasing: file order
        if log_ns > U64:
            return "log_time_out_of_range"
        try:
            if not isinstance(attachment, (bytes, bytearray, memoryview, type(None))):
                raise ValueError("attachment is not bytes")
            seq, source = decode_attachment(None if attachment is None else bytes(attachment))
        except (ValueError, UnicodeDecodeError):
            seq, source = 0, ""
            _bump(st.adjusted, "attachment_invalid")
        if len(source.encode("utf-8", "replace")) > MAX_SOURCE_BYTES:
            source = ""
            _bump(st.adjusted, "source_too_long")
        ch = self._channel(key, source)
        if ch is None:
            return "too_many_channels"
        if self._chunk_start_ns is not None and log_ns - self._chunk_start_ns >= self._chunk_ns:
            self.flush_chunk()
        stamp = sc.stamp_ns(payload, ch.msgtype)
        if stamp is None:
            publish = log_ns
        elif stamp < 0:
            publish = 0
            _bump(st.adjusted, "stamp_negative")
        else:
            publish = min(stamp, U64)
        self._writer.add_message(ch.cid, log_ns, publish, seq & U32, payload)
        # committed: the message is in the open chunk
        self._last_log_ns = log_ns
        if self._chunk_start_ns is None:
            self._chunk_start_ns = log_ns
        if ch.last_seq is not None and seq > ch.last_seq + 1:
            if seq - ch.last_seq - 1 <= MAX_GAP:
                st.sequence_gaps += seq - ch.last_seq - 1
            else:
                _bump(st.adjusted, "sequence_jump")
        ch.last_seq = seq
        st.messages += 1
        st.bytes += len(payload)
        st.per_topic[ch.topic] = st.per_topic.get(ch.topic, 0) + 1
        self._open[ch.topic] = self._open.get(ch.topic, 0) + 1
        if st.first_log_ns is None:
            st.first_log_ns = log_ns
        st.last_log_ns = log_ns
        if self._writer.chunk_bytes >= self.cfg.chunk_bytes:
            self.flush_chunk()
        return ""

    def chunk_age_ns(self, now_ns: int) -> int:
        """How old the oldest data of the open chunk is (0 without one)."""
        return 0 if self._chunk_start_ns is None else now_ns - self._chunk_start_ns

    def flush_chunk(self) -> None:
        """Write the open chunk (if any) with a new index (fsync if configured). If the write
        fails (OSError, raised), the chunk's messages move from ``messages`` to
        ``not_written["write_failed"]``: the file holds the chunks before it."""
        if self._chunk_start_ns is None:
            return
        try:
            self._writer.flush()
        except OSError:
            st = self.stats
            n = sum(self._open.values())
            st.messages -= n
            _bump(st.not_written, "write_failed", n)
            for topic, k in self._open.items():
                st.per_topic[topic] -= k
            self._open.clear()
            self._chunk_start_ns = None
            self.abandon()  # the file keeps its last complete write; nothing more goes in
            raise
        self._open.clear()
        self._chunk_start_ns = None
        self.stats.chunks += 1

    def abandon(self) -> None:
        """Close the file as it is (after a write error): it holds its last complete write."""
        if not self.closed:
            self._writer.abandon()
            self.closed = True

    def close(self, extra_stats: dict[str, Any] | None = None) -> RecorderStats:
        """Write the last chunk and the ``hitl.stats`` metadata; close the file."""
        if self.closed:
            return self.stats
        try:
            self.flush_chunk()
            stats = self.stats.as_dict() | (extra_stats or {})
            self._writer.add_metadata(sc.META_STATS, _string_map(stats))
            self._writer.close()
        finally:
            self._writer.abandon()
            self.closed = True
        return self.stats


def _string_map(d: dict[str, Any]) -> dict[str, str]:
    out = {k: v if isinstance(v, str) else json.dumps(v) for k, v in d.items()}
    if d:
        out["config"] = json.dumps(d, sort_keys=True, default=str)
    return out


class _Clock:
    """Receive times: the monotonic clock, offset once to ns since the Unix epoch."""

    def __init__(self) -> None:
        self.offset = time.time_ns() - time.perf_counter_ns()

    def to_epoch(self, perf_ns: int) -> int:
        return self.offset + perf_ns


def _die(exc: BaseException, path: Path) -> None:
    """The default for a dead writer thread: one line naming the cause, then end the process."""
    print(
        f"hitl record: the recorder's writer thread died ({type(exc).__name__}: {exc}); "
        f"{path} keeps what was written before it",
        file=sys.stderr,
        flush=True,
    )
    os._exit(EXIT_WRITER_DIED)


class Recorder:
    """Records ``hitl/<robot>/**`` from a :class:`hitl.bus.Bus` into ``path``.

    Usage::

        with Recorder(bus, "session.mcap", session={"scene": "table"}) as rec:
            ...  # run the session
        print(rec.stats.messages)

    The file is opened (and checked) in the constructor: an unwritable path or a full disk
    raises :class:`RecordingError` before anything is subscribed. ``finished`` is set when the
    writer thread ends (after :meth:`stop`, or at once after a write error). ``on_fatal``: what
    to do if the writer thread dies of anything but a write error (default: one line on stderr
    and ``os._exit(70)``).
    """

    def __init__(
        self,
        bus: Any,
        path: str | Path,
        *,
        session: dict[str, Any] | None = None,
        config: RecorderConfig | None = None,
        key_expr: str | None = None,
        owns_bus: bool = False,
        on_fatal: Callable[[BaseException], None] | None = None,
    ) -> None:
        self.bus = bus
        self.owns_bus = owns_bus
        self.cfg = config or RecorderConfig()
        session = {"robot": bus.robot, **(session or {})}
        self.file = SessionWriter(path, session, self.cfg)
        self.path = self.file.path
        self.key_expr = key_expr or keys.all_of(bus.robot)
        self._q: queue.SimpleQueue[tuple[int, str, bytes, bytes | None]] = queue.SimpleQueue()
        self._clock = _Clock()
        self._stop = threading.Event()
        self.finished = threading.Event()
        self._thread: threading.Thread | None = None
        self._sub: Any = None
        self._lock = threading.Lock()
        self._queued_bytes = 0
        self._lost: dict[str, int] = {}  # not written, counted on the bus side
        self.error: BaseException | None = None
        self.received = 0
        self._target = -1
        self._reached = threading.Event()
        self._on_fatal = on_fatal or (lambda exc: _die(exc, self.path))

    def wait_for(self, n: int, timeout: float) -> bool:
        """Block until ``n`` samples have been received (True) or ``timeout`` s passed."""
        self._target = n
        if self.received >= n:
            return True
        self._reached.clear()
        if self.received >= n:
            return True
        return self._reached.wait(timeout)

    @property
    def dropped(self) -> int:
        """Samples received and not written (every reason)."""
        return self.stats.dropped

    @property
    def stats(self) -> RecorderStats:
        st = self.file.stats
        with self._lock:
            lost = dict(self._lost)
        merged = dict(st.not_written)
        for k, n in lost.items():
            _bump(merged, k, n)
        return dataclasses.replace(st, not_written=merged)

    def _on_sample(self, sample: Any) -> None:
        t = time.perf_counter_ns()
        try:
            key = str(sample.key_expr)
            payload = sample.payload.to_bytes()
            att = sample.attachment
            att_b = att.to_bytes() if att is not None else None
        except Exception:  # noqa: BLE001 - a sample we cannot read is counted, never raised
            with self._lock:
                _bump(self._lost, "intake_error")
            return
        n = len(payload) + len(key) + (len(att_b) if att_b is not None else 0)
        with self._lock:
            if self.error is not None or self.finished.is_set():
                _bump(self._lost, "writer_failed" if self.error is not None else "after_stop")
                return
            if self._q.qsize() >= self.cfg.queue_limit or (
                self._queued_bytes + n > self.cfg.queue_bytes
            ):
                _bump(self._lost, "queue_full")
                return
            self._queued_bytes += n
            self._q.put((t, key, payload, att_b))
            self.received += 1
        if self.received == self._target:
            self._reached.set()

    def start(self) -> Recorder:
        self.start_writer()
        self.subscribe()
        return self

    def start_writer(self) -> None:
        """Start the writer thread (:meth:`start` does this and :meth:`subscribe`)."""
        self._thread = threading.Thread(target=self._run, name="hitl-recorder", daemon=True)
        self._thread.start()

    def subscribe(self) -> None:
        """Declare the bus subscriber that queues every sample for the writer."""
        self._sub = self.bus.subscribe_callback(self.key_expr, self._on_sample)

    @property
    def seen(self) -> int:
        """Samples the subscriber was handed: queued for writing plus those lost on intake."""
        with self._lock:
            return self.received + sum(self._lost.values())

    def _run(self) -> None:
        try:
            self._loop()
        except OSError as exc:
            self._fail(exc)
        except BaseException as exc:  # noqa: BLE001 - a bug: never keep running unrecorded
            self.error = exc
            self.finished.set()
            self._on_fatal(exc)
        finally:
            self.finished.set()

    def _loop(self) -> None:
        f = self.file
        chunk_ns = f._chunk_ns
        while True:
            try:
                t, key, payload, att = self._q.get(timeout=0.05)
            except queue.Empty:
                if self._stop.is_set():
                    return
                now = self._clock.to_epoch(time.perf_counter_ns())
                if f.chunk_age_ns(now) >= chunk_ns:
                    f.flush_chunk()
                continue
            with self._lock:
                self._queued_bytes -= len(payload) + len(key) + (len(att) if att else 0)
            f.write(key, payload, att, self._clock.to_epoch(t))
            # by age only when caught up: behind a backlog, the chunk's span (receive time)
            # closes it, and writing a chunk per message would only fall further behind
            if self._q.empty():
                now = self._clock.to_epoch(time.perf_counter_ns())
                if f.chunk_age_ns(now) >= chunk_ns:
                    f.flush_chunk()

    def _fail(self, exc: BaseException) -> None:
        with self._lock:
            self.error = exc
        print(
            f"hitl record: writing {self.path} failed: {exc}; the recording ended, the file "
            "keeps its last complete chunk",
            file=sys.stderr,
            flush=True,
        )

    def _count_unwritten_queue(self) -> None:
        n = 0
        while True:
            try:
                self._q.get_nowait()
            except queue.Empty:
                break
            n += 1
        if n:
            with self._lock:
                _bump(self._lost, "writer_failed", n)

    def stop(self, extra_stats: dict[str, Any] | None = None) -> RecorderStats:
        """Unsubscribe, write what is queued, finish the file. Raises RecordingError if a write
        failed during the session (the stats, with every sample not written, are then in
        ``self.stats``)."""
        if self._sub is not None:
            try:
                self._sub.undeclare()
            except Exception:  # noqa: BLE001 - a closed session has no subscriber left
                pass
            self._sub = None
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        try:
            if self.error is not None:
                self._count_unwritten_queue()
                self.file.abandon()
                raise RecordingError(f"recording {self.path} failed: {self.error}") from self.error
            st = self.stats
            extra = {"dropped": st.dropped, "not_written": st.not_written, **(extra_stats or {})}
            self.file.close(extra)
            return self.stats
        finally:
            if self.owns_bus:
                self.bus.close()

    def wait_for_robot(self, timeout: float) -> bool:
        """Block until the robot's liveliness token is on the bus (True) or ``timeout`` s."""
        import zenoh

        seen = threading.Event()
        sub = self.bus.subscribe_liveliness(
            "robot", lambda s: seen.set() if s.kind == zenoh.SampleKind.PUT else None
        )
        try:
            return seen.wait(timeout)
        finally:
            sub.undeclare()

    def __enter__(self) -> Recorder:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        if not self.file.closed:
            self.stop()
