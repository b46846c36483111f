"""Labelled raw Myo EMG records: the CSV layout ``e1,…,e8,label`` at 200 Hz.

One row per sample, 8 EMG values (counts) and an optional label: a Myo pose name
(``rest, fist, wave_in, wave_out, fingers_spread, double_tap``) or a number mapped to a pose by
a label map (the myo-readings dataset: ``0=rest,1=wave_in,2=wave_out,7=fist``). A header row is
optional (``e1,…,e8,label``, and an optional ``time`` column in s; without it sample k is at
k / fs). Numbers the map leaves out mark their rows unlabelled: they are classified but never
trained on nor scored.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hitl.commands import GESTURE_POSES

F = NDArray[np.float64]
N_CHANNELS = 8
UNLABELLED = ""


@dataclass(frozen=True)
class EmgRecording:
    """t (n,) s; x (n, 8) counts; labels (n,) pose names, "" where unlabelled (None: the file
    has no label column). name: where it came from."""

    t: F
    x: F
    labels: NDArray[np.str_] | None
    name: str = ""

    @property
    def fs(self) -> float:
        if len(self.t) < 2:
            return 200.0
        return float((len(self.t) - 1) / (self.t[-1] - self.t[0]))


def parse_label_map(text: str | None) -> dict[str, str]:
    """``"0=rest,1=wave_in"`` -> {"0": "rest", "1": "wave_in"}; ValueError on a bad entry."""
    if not text:
        return {}
    out: dict[str, str] = {}
    for part in text.split(","):
        key, sep, pose = part.partition("=")
        key, pose = key.strip(), pose.strip()
        if not sep or not key:
            raise ValueError(f"label map entry {part!r} is not NUMBER=POSE")
        if pose not in GESTURE_POSES:
            raise ValueError(f"label map: {pose!r} is not a Myo pose ({', '.join(GESTURE_POSES)})")
        out[key] = pose
    return out


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def read_emg_csv(
    path: str | Path, label_map: dict[str, str] | None = None, fs: float = 200.0
) -> EmgRecording:
    """Read one record (see the module docstring). Raises FileNotFoundError or ValueError with
    the file and line on malformed input (wrong column count, a non-number, NaN/Inf, a numeric
    label without a map, an unknown pose name)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"EMG file not found: {p}")
    label_map = label_map or {}
    with p.open(newline="") as fh:
        rows = list(csv.reader(fh))
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise ValueError(f"{p}: no rows")
    header = [c.strip().lower() for c in rows[0]]
    time_col: int | None = None
    label_col: int | None = None
    if not all(_is_number(c) for c in header[:N_CHANNELS]):
        emg_cols = [header.index(f"e{k}") for k in range(1, 9) if f"e{k}" in header]
        if len(emg_cols) != N_CHANNELS:
            raise ValueError(f"{p}: header needs columns e1..e8 (got {','.join(header)})")
        label_col = header.index("label") if "label" in header else None
        time_col = header.index("time") if "time" in header else None
        body, first_line = rows[1:], 2
    else:
        ncol = len(rows[0])
        if ncol not in (N_CHANNELS, N_CHANNELS + 1):
            raise ValueError(f"{p}: line 1 has {ncol} columns, expected 8 EMG (+ label)")
        emg_cols = list(range(N_CHANNELS))
        label_col = N_CHANNELS if ncol == N_CHANNELS + 1 else None
        body, first_line = rows, 1
    ncols = len(header)
    x = np.empty((len(body), N_CHANNELS))
    t = np.empty(len(body))
    labels: list[str] = []
    for i, row in enumerate(body):
        line = first_line + i
        if len(row) != ncols:
            raise ValueError(f"{p}: line {line} has {len(row)} columns, expected {ncols}")
        try:
            x[i] = [float(row[c]) for c in emg_cols]
            t[i] = float(row[time_col]) if time_col is not None else i / fs
        except ValueError:
            raise ValueError(f"{p}: line {line}: not a number") from None
        if not (np.all(np.isfinite(x[i])) and np.isfinite(t[i])):
            raise ValueError(f"{p}: line {line}: NaN or Inf")
        if label_col is not None:
            raw = row[label_col].strip()
            if raw in GESTURE_POSES:
                labels.append(raw)
            elif _is_number(raw):
                if not label_map:
                    raise ValueError(
                        f"{p}: line {line}: numeric label {raw!r} needs a label map "
                        "(--labels 0=rest,1=wave_in,2=wave_out,7=fist)"
                    )
                key = str(int(float(raw))) if float(raw).is_integer() else raw
                labels.append(label_map.get(key, UNLABELLED))
            else:
                raise ValueError(
                    f"{p}: line {line}: label {raw!r} is neither a Myo pose nor a number"
                )
    if time_col is not None and len(t) > 1 and np.any(np.diff(t) <= 0):
        raise ValueError(f"{p}: the time column is not strictly increasing")
    lab = np.array(labels, dtype=np.str_) if label_col is not None else None
    return EmgRecording(t, x, lab, p.name)
