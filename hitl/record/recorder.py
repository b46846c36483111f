"""The session recorder: every message on ``hitl/<robot>/**`` into one MCAP file.

:class:`SessionWriter` is the file side (no bus): it checks the path and the free space at
start, writes the ROS 2 profile header and the session metadata, and then each message as the
bus carried it (the CDR bytes unchanged) on a channel per (key, source) — see
:mod:`hitl.record.schema`. Chunks hold at most ``chunk_seconds`` (default 1 s) of data by
receive time, and a chunk is closed and handed to the OS as soon as its data is that old, even
when no new message arrives, so a recorder killed with SIGKILL leaves a file that reads back
(in recover mode) up to its last complete chunk.

:class:`Recorder` is the bus side: a Zenoh callback subscriber that only timestamps and queues
each sample; a writer thread does the MCAP work. It counts what it could not keep
(``dropped``: queue over its limit) and what the publishers lost before it (``sequence_gaps``:
holes in a (key, source)'s sequence numbers).
"""

from __future__ import annotations

import json
import os
import queue
import shutil
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from hitl import keys
from hitl.messages import decode_attachment
from hitl.record import schema as sc

_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


class RecordingError(RuntimeError):
    """The recording cannot start or could not be written (the message says why)."""


@dataclass(kw_only=True)
class RecorderConfig:
    """chunk_seconds: most receive time (s) spanned by one chunk, and the oldest unwritten data
    (s) the recorder keeps in memory (≤ 1 s). chunk_bytes: a chunk is also closed past this
    uncompressed size. compression: zstd | lz4 | none. min_free_bytes: free space needed on
    the target file system at start. fsync: fsync after every chunk (survives power loss, not
    only a killed process). queue_limit: samples waiting for the writer thread before new ones
    are dropped (and counted)."""

    chunk_seconds: float = 1.0
    chunk_bytes: int = 4 * 1024 * 1024
    compression: str = "zstd"
    min_free_bytes: int = 64 * 1024 * 1024
    fsync: bool = False
    queue_limit: int = 1_000_000

    def __post_init__(self) -> None:
        if not 0 < self.chunk_seconds <= 1.0:
            raise ValueError("chunk_seconds must be in (0, 1] s")
        if self.compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}")


@dataclass(slots=True)
class RecorderStats:
    """What a recording holds. Times are receive times (ns since the Unix epoch)."""

    messages: int = 0
    bytes: int = 0
    chunks: int = 0
    dropped: int = 0
    sequence_gaps: int = 0
    unknown_keys: int = 0
    first_log_ns: int | None = None
    last_log_ns: int | None = None
    per_topic: dict[str, int] = field(default_factory=dict)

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
            self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise RecordingError(f"cannot record to {self.path}: {exc.strerror or exc}") from exc
        self._writer = Writer(
            self._file,
            chunk_size=self.cfg.chunk_bytes,
            compression=_COMPRESSION[self.cfg.compression],
        )
        self.stats = RecorderStats()
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self._last_seq: dict[int, int] = {}
        self._chunk_start_ns: int | None = None
        self._chunk_ns = int(self.cfg.chunk_seconds * 1e9)
        self._last_log_ns = 0
        self.closed = False
        session = dict(session or {})
        try:
            self._writer.start(profile=sc.PROFILE, library="hitl.record")
            self._writer.add_metadata(sc.META_SESSION, _string_map(session))
            self._writer.add_metadata(sc.META_MODEL, sc.model_metadata(session.get("scene")))
            self._writer.add_metadata(sc.META_SOFTWARE, sc.software_versions())
            self._file.flush()
        except OSError as exc:
            try:
                self._file.close()
            except OSError:
                pass
            raise RecordingError(f"cannot write {self.path}: {exc.strerror or exc}") from exc

    # ------------------------------------------------------------ channels
    def _channel(self, key: str, source: str) -> int:
        cid = self._channels.get((key, source))
        if cid is not None:
            return cid
        info = sc.key_info(key)
        meta = {"key": key, "source": source, "kind": info.kind, "stream": info.stream}
        if info.msgtype is None:
            self.stats.unknown_keys += 1
            cid = self._writer.register_channel(sc.topic_of(key), sc.RAW_ENCODING, 0, meta)
        else:
            sid = self._schemas.get(info.msgtype)
            if sid is None:
                sid = self._writer.register_schema(
                    info.msgtype, sc.SCHEMA_ENCODING, sc.schema_text(info.msgtype)
                )
                self._schemas[info.msgtype] = sid
            cid = self._writer.register_channel(sc.topic_of(key), sc.MESSAGE_ENCODING, sid, meta)
        self._channels[(key, source)] = cid
        return cid

    # ------------------------------------------------------------- writing
    def write(self, key: str, payload: bytes, attachment: bytes | None, recv_ns: int) -> None:
        """Add one bus sample received at ``recv_ns`` (ns since the Unix epoch)."""
        try:
            seq, source = decode_attachment(attachment)
        except (ValueError, UnicodeDecodeError):
            seq, source = 0, ""
        log_ns = max(recv_ns, self._last_log_ns + 1)  # strictly increasing: file order
        self._last_log_ns = log_ns
        if self._chunk_start_ns is not None and log_ns - self._chunk_start_ns >= self._chunk_ns:
            self.flush_chunk()
        cid = self._channel(key, source)
        msgtype = sc.key_info(key).msgtype
        stamp = sc.stamp_ns(payload, msgtype)
        self._writer.add_message(
            cid,
            log_time=log_ns,
            data=payload,
            publish_time=stamp if stamp is not None else log_ns,
            sequence=seq & 0xFFFFFFFF,
        )
        if self._chunk_start_ns is None:
            self._chunk_start_ns = log_ns
        st = self.stats
        last = self._last_seq.get(cid)
        if last is not None and seq > last + 1:
            st.sequence_gaps += seq - last - 1
        self._last_seq[cid] = seq
        st.messages += 1
        st.bytes += len(payload)
        topic = sc.topic_of(key)
        st.per_topic[topic] = st.per_topic.get(topic, 0) + 1
        if st.first_log_ns is None:
            st.first_log_ns = log_ns
        st.last_log_ns = log_ns

    def chunk_age_ns(self, now_ns: int) -> int:
        """How old the oldest data of the open chunk is (0 without one)."""
        return 0 if self._chunk_start_ns is None else now_ns - self._chunk_start_ns

    def flush_chunk(self) -> None:
        """Close the open chunk (if any) and hand the bytes to the OS (fsync if configured)."""
        if self._chunk_start_ns is None:
            return
        self._writer.flush()
        self._chunk_start_ns = None
        self.stats.chunks += 1
        if self.cfg.fsync:
            os.fsync(self._file.fileno())

    def abandon(self) -> None:
        """Close the file as it is (after a write error): what reached the disk stays readable
        up to its last complete chunk."""
        if not self.closed:
            try:
                self._file.close()
            except OSError:
                pass
            self.closed = True

    def close(self, extra_stats: dict[str, Any] | None = None) -> RecorderStats:
        """Write the last chunk, the ``hitl.stats`` metadata and the summary; close the file."""
        if self.closed:
            return self.stats
        self.flush_chunk()
        stats = self.stats.as_dict() | (extra_stats or {})
        self._writer.add_metadata(sc.META_STATS, _string_map(stats))
        self._writer.finish()
        self._file.close()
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


class Recorder:
    """Records ``hitl/<robot>/**`` from a :class:`hitl.bus.Bus` into ``path``.

    Usage::

        with Recorder(bus, "session.mcap", session={"scene": "table"}) as rec:
            ...  # run the session
        print(rec.stats.messages)

    The file is opened (and checked) in the constructor: an unwritable path or a full disk
    raises :class:`RecordingError` before anything is subscribed.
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
        self._thread: threading.Thread | None = None
        self._sub: Any = None
        self.dropped = 0
        self.error: BaseException | None = None
        self.received = 0
        self._target = -1
        self._reached = threading.Event()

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
    def stats(self) -> RecorderStats:
        self.file.stats.dropped = self.dropped
        return self.file.stats

    def _on_sample(self, sample: Any) -> None:
        t = time.perf_counter_ns()
        if self.error is not None or self._q.qsize() >= self.cfg.queue_limit:
            self.dropped += 1
            return
        att = sample.attachment
        self._q.put(
            (
                t,
                str(sample.key_expr),
                sample.payload.to_bytes(),
                att.to_bytes() if att is not None else None,
            )
        )
        self.received += 1
        if self.received == self._target:
            self._reached.set()

    def start(self) -> Recorder:
        self._thread = threading.Thread(target=self._run, name="hitl-recorder", daemon=True)
        self._thread.start()
        self._sub = self.bus.subscribe_callback(self.key_expr, self._on_sample)
        return self

    def _run(self) -> None:
        f = self.file
        chunk_ns = f._chunk_ns
        while True:
            try:
                t, key, payload, att = self._q.get(timeout=0.05)
            except queue.Empty:
                if self._stop.is_set():
                    return
                try:
                    now = self._clock.to_epoch(time.perf_counter_ns())
                    if f.chunk_age_ns(now) >= chunk_ns * 0.9:  # close before data is 1 s old
                        f.flush_chunk()
                except OSError as exc:
                    self._fail(exc)
                    return
                continue
            try:
                f.write(key, payload, att, self._clock.to_epoch(t))
                now = self._clock.to_epoch(time.perf_counter_ns())
                if f.chunk_age_ns(now) >= chunk_ns * 0.9:
                    f.flush_chunk()
            except OSError as exc:
                self._fail(exc)
                return

    def _fail(self, exc: BaseException) -> None:
        self.error = exc
        print(f"hitl record: writing {self.path} failed: {exc}", file=sys.stderr, flush=True)

    def stop(self, extra_stats: dict[str, Any] | None = None) -> RecorderStats:
        """Unsubscribe, write what is queued, finish the file. Raises RecordingError if a write
        failed during the session."""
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
                self.file.abandon()
                raise RecordingError(f"recording {self.path} failed: {self.error}") from self.error
            return self.file.close({"dropped": self.dropped, **(extra_stats or {})})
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
