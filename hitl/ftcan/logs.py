"""CAN logs in python-can's formats (candump ``.log``, Vector ``.asc``, ``.blf``, and the rest
``can.LogReader`` knows), read without ever crashing on a corrupt file; and the decoding of a
log into wrench rows (``hitl ft decode``).

A candump line that does not parse is skipped and counted (``corrupt_lines``); an ``.asc`` or
``.blf`` file that stops parsing part-way ends there, counted once (``corrupt_tail``), keeping
the frames read so far (a truncated ``.blf`` loses its last, incomplete object).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import numpy as np

from hitl.ftcan.calibration import AtiCalibration
from hitl.ftcan.codec import AtiConfig, FtCanDecoder, Jr3Config, WrenchSample

SUFFIXES = (".log", ".asc", ".blf", ".csv", ".trc", ".mf4")


@dataclass
class CanLog:
    """Iterate ``frames()`` of a log file; ``corrupt_lines`` / ``corrupt_tail`` count what was
    skipped."""

    path: Path
    corrupt_lines: int = 0
    corrupt_tail: int = 0
    errors: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        if not self.path.is_file():
            raise FileNotFoundError(f"CAN log not found: {self.path}")
        if self.path.suffix.lower() not in SUFFIXES:
            raise ValueError(
                f"{self.path.name}: unknown CAN log format (use one of {', '.join(SUFFIXES)})"
            )

    def frames(self) -> Iterator[can.Message]:
        if self.path.suffix.lower() == ".log":
            yield from self._candump()
            return
        try:
            reader: Any = can.LogReader(str(self.path))
        except Exception as exc:  # noqa: BLE001 - an unreadable header is a corrupt file
            self.corrupt_tail += 1
            self.errors.append(f"{self.path.name}: {exc}")
            return
        try:
            yield from reader
        except Exception as exc:  # noqa: BLE001 - python-can's readers raise various errors
            self.corrupt_tail += 1
            self.errors.append(f"{self.path.name}: {exc}")
        finally:
            reader.stop()

    def _candump(self) -> Iterator[can.Message]:
        with self.path.open(errors="replace") as fh:
            for n, line in enumerate(fh, start=1):
                if not line.strip():
                    continue
                try:
                    msgs = list(can.CanutilsLogReader(io.StringIO(line)))
                except Exception as exc:  # noqa: BLE001
                    self.corrupt_lines += 1
                    if len(self.errors) < 10:
                        self.errors.append(f"line {n}: {exc}")
                    continue
                yield from msgs


def make_decoder(
    protocol: str,
    calibration: str | Path | None = None,
    jr3: Jr3Config | None = None,
    ati_base: int = 0x20,
) -> FtCanDecoder:
    """A decoder for ``protocol`` (``jr3`` or ``ati``; ATI needs the calibration XML)."""
    if protocol == "ati":
        if calibration is None:
            raise ValueError(
                "the ATI protocol needs --calibration FILE.xml (F/T = matrix x gauges)"
            )
        cfg = AtiConfig(calibration=AtiCalibration.load(calibration), base=ati_base)
        return FtCanDecoder("ati", ati=cfg)
    if protocol == "jr3":
        return FtCanDecoder("jr3", jr3=jr3 or Jr3Config())
    raise ValueError(f"unknown F/T protocol {protocol!r} (jr3 or ati)")


def decode_log(
    path: str | Path,
    protocol: str,
    out: str | Path,
    calibration: str | Path | None = None,
    tare: bool = False,
    tare_s: float = 0.1,
    jr3: Jr3Config | None = None,
) -> dict[str, Any]:
    """Decode a CAN log to ``time,fx,fy,fz,tx,ty,tz`` (s; N, N m, sensor frame): one row per
    complete sample. ``tare``: subtract the mean of the samples of the first ``tare_s`` s.
    Returns a summary (rows, frames, rejected by reason, ignored ids, corrupt log parts)."""
    log = CanLog(Path(path))
    dec = make_decoder(protocol, calibration, jr3)
    samples = [s for m in log.frames() if isinstance(s := dec.feed(m), WrenchSample)]
    t = np.array([s.t for s in samples])
    w = np.array([s.wrench for s in samples]).reshape(-1, 6)
    offset = np.zeros(6)
    if tare and len(samples):
        offset = w[t - t[0] <= tare_s].mean(axis=0)
        w = w - offset
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    with Path(out).open("w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["time", "fx", "fy", "fz", "tx", "ty", "tz"])
        for ti, wi in zip(t, w, strict=True):
            wr.writerow([f"{ti:.6f}", *(f"{v:.9g}" for v in wi)])
    return {
        "out": str(out),
        "protocol": protocol,
        "rows": len(samples),
        "frames": dec.frames,
        "rejected": dict(dec.rejected.counts),
        "ignored": dec.ignored,
        "corrupt_lines": log.corrupt_lines,
        "corrupt_tail": log.corrupt_tail,
        "tare": offset.tolist() if tare else None,
        "errors": log.errors[:10],
    }
