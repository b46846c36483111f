"""TRC (track row column) marker files: the plain-text format of Motion Analysis and OpenSim.

Layout (tab-separated; OpenSim's ``TRCFileAdapter`` reads and writes the same):

1. ``PathFileType  4  (X/Y/Z)  <file name>``
2. the header keys ``DataRate CameraRate NumFrames NumMarkers Units OrigDataRate
   OrigDataStartFrame OrigNumFrames``
3. their values (``Units``: ``mm``, ``cm`` or ``m``)
4. ``Frame#  Time  <marker 1>  ''  ''  <marker 2> ...`` (each name over its 3 columns)
5. ``''  ''  X1  Y1  Z1  X2 ...``
6. an optional blank line, then one row per frame: frame number, time (s), x y z per marker;
   an empty field (or ``NaN``) is a gap.

Points are returned in metres, in the file's own axes: the vertical may be +y (OpenSim) or +z;
:func:`devices.mocap.sources.load_trial` turns the lab Z-up from the landmarks. A file that does
not follow this layout fails with one line saying where (:class:`MocapFileError`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from devices.mocap.trial import FloatArray, MocapFileError, MocapTrial

UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
HEADER_KEYS = (
    "DataRate",
    "CameraRate",
    "NumFrames",
    "NumMarkers",
    "Units",
    "OrigDataRate",
    "OrigDataStartFrame",
    "OrigNumFrames",
)


def _float(s: str, where: str) -> float:
    s = s.strip()
    if s == "" or s.lower() == "nan":
        return math.nan
    try:
        return float(s)
    except ValueError:
        raise MocapFileError(f"{where}: {s!r} is not a number") from None


def read_trc(path: str | Path) -> MocapTrial:
    """Read a TRC file (module doc) into a MocapTrial: points in m, times from the first frame."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError:
        raise MocapFileError(f"{p}: not a TRC file (binary, not text)") from None
    rows = list(csv.reader(text.splitlines(), delimiter="\t"))
    if len(rows) < 5 or not rows[0] or rows[0][0].strip() != "PathFileType":
        raise MocapFileError(f"{p}: not a TRC file (the first line must start with PathFileType)")
    keys = [k.strip() for k in rows[1]]
    vals = [v.strip() for v in rows[2]]
    header = dict(zip(keys, vals, strict=False))
    absent = [k for k in ("DataRate", "NumFrames", "NumMarkers", "Units") if k not in header]
    if absent:
        raise MocapFileError(f"{p}: TRC header (line 2) lacks {', '.join(absent)}")
    rate = _float(header["DataRate"], f"{p}: DataRate")
    if not rate > 0:
        raise MocapFileError(f"{p}: DataRate must be > 0 Hz, got {header['DataRate']!r}")
    unit = header["Units"].lower()
    if unit not in UNITS:
        raise MocapFileError(f"{p}: unknown Units {header['Units']!r} (mm, cm or m)")
    scale = UNITS[unit]
    try:
        n_frames, n_markers = int(header["NumFrames"]), int(header["NumMarkers"])
    except ValueError:
        raise MocapFileError(f"{p}: NumFrames and NumMarkers must be integers") from None
    names_row = rows[3]
    if len(names_row) < 2 or names_row[0].strip() != "Frame#":
        raise MocapFileError(f"{p}: line 4 must start with Frame# and Time")
    names = [names_row[2 + 3 * i].strip() for i in range((len(names_row) - 2 + 2) // 3)]
    names = [n for n in names if n]
    if len(names) != n_markers:
        raise MocapFileError(
            f"{p}: line 4 names {len(names)} markers, the header says NumMarkers {n_markers}"
        )
    if len(set(names)) != len(names):
        raise MocapFileError(f"{p}: a marker name appears twice on line 4")
    data = [(k + 1, r) for k, r in enumerate(rows) if k >= 5 and any(c.strip() for c in r)]
    if len(data) != n_frames:
        raise MocapFileError(
            f"{p}: {len(data)} frame rows, the header says NumFrames {n_frames} (truncated?)"
        )
    times = np.empty(n_frames)
    xyz = np.full((n_frames, n_markers, 3), np.nan)
    width = 2 + 3 * n_markers
    for i, (line, r) in enumerate(data):
        if len(r) > width and any(c.strip() for c in r[width:]):
            raise MocapFileError(f"{p}: line {line} has more columns than {n_markers} markers")
        times[i] = _float(r[1] if len(r) > 1 else "", f"{p}: line {line}, Time")
        for j, c in enumerate(r[2:width]):
            xyz[i, j // 3, j % 3] = _float(c, f"{p}: line {line}")
    if not np.isfinite(times).all() or np.any(np.diff(times) <= 0):
        raise MocapFileError(f"{p}: the Time column must be finite and increasing")
    xyz *= scale
    points = {n: xyz[:, k].copy() for k, n in enumerate(names)}
    return MocapTrial(time=times - times[0], points=points, rate=rate, source=str(p))


def write_trc(
    path: str | Path,
    points: Mapping[str, FloatArray],
    rate: float,
    *,
    units: str = "m",
    start_time: float = 0.0,
) -> None:
    """Write markers (name → (T, 3) m, NaN gaps) as a TRC file (module doc) in ``units``.

    Values are written with ``repr`` precision, so :func:`read_trc` gives back the same
    floats when ``units`` is ``m``."""
    if units not in UNITS:
        raise ValueError(f"units must be one of {', '.join(UNITS)}")
    names = list(points)
    n = len(next(iter(points.values()))) if names else 0
    scale = 1.0 / UNITS[units]
    p = Path(path)
    with p.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, delimiter="\t", lineterminator="\n")
        w.writerow(["PathFileType", "4", "(X/Y/Z)", p.name])
        w.writerow(HEADER_KEYS)
        w.writerow([repr(rate), repr(rate), n, len(names), units, repr(rate), 1, n])
        w.writerow(["Frame#", "Time", *[c for name in names for c in (name, "", "")]])
        w.writerow(["", "", *[f"{a}{k + 1}" for k in range(len(names)) for a in "XYZ"]])
        w.writerow([])
        for i in range(n):
            row: list[str | int] = [i + 1, repr(start_time + i / rate)]
            for name in names:
                v = points[name][i] * scale
                row += ["" if not math.isfinite(x) else repr(float(x)) for x in v]
            w.writerow(row)
