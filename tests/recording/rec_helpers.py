"""Shared by the recording tests: a recorder process whose output lines can be awaited with a
timeout, the publisher-matching wait, and a reader of MCAP files that runs in a process where
hitl cannot be imported (the plain ``mcap`` + ``mcap-ros2-support`` packages only)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from queue import Empty, Queue
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
RERUN = str(Path(sys.executable).parent / "rerun")


def wait_until(cond: Any, timeout: float, what: str) -> None:
    """Wait for ``cond()`` to hold (re-checked every 20 ms), failing loudly after ``timeout``."""
    deadline = time.monotonic() + timeout
    tick = threading.Event()
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        tick.wait(0.02)


def wait_matching(pub: Any, timeout: float = 30.0) -> None:
    """Wait until a hitl.bus.Publisher's key has a subscriber (zenoh matching status)."""
    ev = threading.Event()
    listener = pub._pub.declare_matching_listener(lambda s: ev.set() if s.matching else None)
    try:
        assert ev.wait(timeout), f"no subscriber matched within {timeout} s"
    finally:
        listener.undeclare()


def wait_unmatched(pub: Any, timeout: float = 60.0) -> None:
    """Wait until a hitl.bus.Publisher's key has no subscriber left (a killed peer's
    subscription lingers until the router notices the closed connection)."""
    gone = threading.Event()
    listener = pub._pub.declare_matching_listener(lambda s: gone.set() if not s.matching else None)
    try:
        if pub._pub.matching_status.matching:
            assert gone.wait(timeout), f"a subscriber still matched after {timeout} s"
    finally:
        listener.undeclare()


class RecorderProc:
    """``python -m hitl.record.cli record ...`` with stdout and stderr read by threads."""

    def __init__(self, *args: str, preexec_fn: Any = None, argv: list[str] | None = None) -> None:
        self.p = subprocess.Popen(
            argv or [sys.executable, "-m", "hitl.record.cli", "record", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
            preexec_fn=preexec_fn,
        )
        self.out: list[str] = []
        self.err: list[str] = []
        self._lines: Queue[str] = Queue()
        self._threads = [
            threading.Thread(target=self._read, args=(self.p.stdout, self.out, True), daemon=True),
            threading.Thread(target=self._read, args=(self.p.stderr, self.err, False), daemon=True),
        ]
        for t in self._threads:
            t.start()

    def _read(self, stream: Any, into: list[str], queue_it: bool) -> None:
        for line in stream:
            into.append(line)
            if queue_it:
                self._lines.put(line)

    def expect(self, text: str, timeout: float = 120.0) -> None:
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self._lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except Empty:
                raise AssertionError(
                    f"no {text!r} from the recorder in {timeout} s: {self.out} {self.err}"
                ) from None
            if text in line:
                return

    def wait(self, timeout: float = 120.0) -> int:
        rc = self.p.wait(timeout=timeout)
        for t in self._threads:
            t.join(timeout=30)
        return rc

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait(timeout=60)


STANDALONE_READER = r"""
import sys
for name in ("hitl", "robot_side", "devices", "sim", "rosbags"):
    sys.modules[name] = None  # any import of them raises ImportError
try:
    import hitl  # noqa: F401
except ImportError:
    pass
else:
    raise SystemExit("hitl is importable")
import json
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory


def streaming(path):
    # the plain streaming reader, decoding every message with mcap-ros2-support; it reports
    # how it ended (a torn file ends with an error after its readable messages)
    seqs, stamps, logs, n, error = {}, {}, {}, 0, ""
    with open(path, "rb") as f:
        r = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        try:
            for schema, channel, message, ros in r.iter_decoded_messages(log_time_order=False):
                key = channel.topic + "|" + channel.metadata.get("source", "")
                seqs.setdefault(key, []).append(message.sequence)
                logs.setdefault(key, []).append(message.log_time)
                if hasattr(ros, "header"):
                    st = ros.header.stamp
                    stamps.setdefault(key, []).append(st.sec * 1_000_000_000 + st.nanosec)
                n += 1
        except Exception as exc:  # reported to the test, which asserts on it
            error = f"{type(exc).__name__}: {exc}"
    return {"n": n, "seqs": seqs, "stamps": stamps, "logs": logs, "error": error}


def indexed(path):
    # the default reader (seeking: footer, summary, chunk indexes)
    try:
        with open(path, "rb") as f:
            r = make_reader(f)
            summary = r.get_summary()
            n = sum(1 for _ in r.iter_messages())
            return {"n": n, "stats": summary.statistics.message_count, "error": ""}
    except Exception as exc:
        return {"n": 0, "stats": None, "error": f"{type(exc).__name__}: {exc}"}


out = {p: {"streaming": streaming(p), "indexed": indexed(p)} for p in sys.argv[1:]}
print(json.dumps(out))
"""


def read_without_hitl(paths: list[Path], tmp: Path, timeout: float = 600.0) -> dict[str, Any]:
    """Read MCAP files in a process that cannot import hitl; per path (str): {"streaming":
    {n, seqs: {topic|source: [seq...]}, stamps, logs (log times), error}, "indexed": {n, stats,
    error}}."""
    script = tmp / "standalone_reader.py"
    script.write_text(STANDALONE_READER)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    p = subprocess.run(
        [sys.executable, str(script), *map(str, paths)],
        capture_output=True,
        text=True,
        cwd=tmp,
        env=env,
        timeout=timeout,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    return json.loads(p.stdout)


def rerun_convert(mcap: Path, rrd: Path, timeout: float = 300.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [RERUN, "mcap", "convert", str(mcap), "-o", str(rrd)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
