"""C3D reader (ezc3d): markers to metres, force plates to GRF and centre of pressure.

Force plates (TYPE 2: six channels Fx, Fy, Fz, Mx, My, Mz; TYPE 4: the same six channels through
``FORCE_PLATFORM:CAL_MATRIX``) are computed here from the analog channels, not taken from a
library, because two traps are in real files:

1. **ORIGIN sign** (c3d.org sample 03 readme). ``FORCE_PLATFORM:ORIGIN`` is the position of the
   working surface's centre relative to the transducer origin, in the plate frame. The plate
   frame (from ``CORNERS``: x from corners 2,3 to 1,4, y from corners 3,4 to 1,2, z = x × y)
   points *down* into the plate for these plates, so the surface lies at a *negative* z. Some
   writers (Vicon 370, sample 03) store it positive, which would put the transducer above the
   surface; we always use ``z_s = -|ORIGIN_z|``.
2. **Moment units.** Sample 03 labels its moments "Nm" while the values are N·mm (a 722 N load
   would otherwise sit 117 m away). The unit is taken from ``ANALOG:UNITS`` and overridden to
   N·mm when the median lever arm |M|/Fz of the loaded samples exceeds 2 m.

CoP in the plate frame, relative to the transducer origin (M = r × F + Tz ẑ, r = (x, y, z_s)):
``x = (z_s Fx − My)/Fz``, ``y = (Mx + z_s Fy)/Fz``, ``Tz = Mz − (x Fy − y Fx)``; then moved to
the surface centre (− ORIGIN_xy) and to the lab with the corner axes. The GRF is returned as the
force on the subject (+z up; the CoP formula is invariant to the sign convention of the plate).
``FORCE_PLATFORM:ZERO`` (frame range) is used as a zero baseline when the plate is unloaded then.
"""

from __future__ import annotations

import struct
from pathlib import Path

import ezc3d
import numpy as np

from devices.mocap.trial import FloatArray, ForcePlate, MocapFileError, MocapTrial

LOADED_N = 20.0
"""Vertical force (N) below which a plate is unloaded and its CoP undefined (NaN)."""


def _value(params: dict, group: str, name: str, default=None):  # noqa: ANN001, ANN202
    try:
        return params[group][name]["value"]
    except KeyError:
        return default


def _unit_scale(unit: str) -> float:
    unit = unit.strip().lower()
    return {"mm": 1e-3, "cm": 1e-2, "m": 1.0}.get(unit, 1e-3)


def plate_axes(corners: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Plate centre (3,) and rotation plate→lab (3, 3) from the four corners (4, 3), any unit."""
    c1, c2, c3, c4 = corners
    x = (c1 + c4) - (c2 + c3)
    y = (c1 + c2) - (c3 + c4)
    x = x / np.linalg.norm(x)
    z = np.cross(x, y)
    z = z / np.linalg.norm(z)
    y = np.cross(z, x)
    return corners.mean(axis=0), np.column_stack([x, y, z])


def plate_cop(
    force: FloatArray, moment: FloatArray, origin: FloatArray, corners: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """GRF on the subject (N, 3) N, CoP (N, 2) m and free moment (N,) N m, lab frame.

    force (N, 3) N and moment (N, 3) N m in the plate frame about the transducer origin;
    origin (3,) m (ORIGIN, sign of z corrected here); corners (4, 3) m, lab frame.
    """
    centre, rot = plate_axes(corners)
    ox, oy, oz = origin
    zs = -abs(oz)
    fx, fy, fz = force.T
    mx, my, mz = moment.T
    loaded = np.abs(fz) > LOADED_N
    safe_fz = np.where(loaded, fz, np.inf)
    x = (zs * fx - my) / safe_fz
    y = (mx + zs * fy) / safe_fz
    tz = mz - (x * fy - y * fx)
    local = np.column_stack([x - ox, y - oy, np.zeros_like(x)])
    cop = centre + local @ rot.T
    cop_xy = cop[:, :2].copy()
    cop_xy[~loaded] = np.nan
    f_lab = force @ rot.T
    if loaded.any() and np.median(f_lab[loaded, 2]) < 0:
        f_lab = -f_lab
        tz = -tz
    tz[~loaded] = np.nan
    return f_lab, cop_xy, tz


def _header_frames(path: str | Path) -> int | None:
    """Frames the C3D header promises (words 4-5: first and last frame, 1-based words of
    16-bit integers; big-endian when the parameter section's processor type is 86, MIPS), or
    None when the 16-bit last frame saturates (long trials keep the count elsewhere)."""
    with open(path, "rb") as fh:
        head = fh.read(512)
        if len(head) < 10 or head[0] < 2:
            return None
        fh.seek((head[0] - 1) * 512)
        param = fh.read(4)
    order = ">" if len(param) == 4 and param[3] == 86 else "<"
    first, last = struct.unpack(order + "HH", head[6:10])
    if last == 0xFFFF or last < first:
        return None
    return last - first + 1


def _strip_prefix(label: str) -> str:
    return label.split(":")[-1].strip()


def read_c3d(path: str | Path) -> MocapTrial:
    """Read a C3D file: points (m, Z-up ground frame) and force plates (see module doc).

    A file ezc3d cannot parse, or one without a point rate, raises :class:`MocapFileError`."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"mocap file not found: {path}")
    try:
        c3d = ezc3d.c3d(str(path))
    except (OSError, RuntimeError, ValueError, IndexError) as e:
        reason = str(e).split(":")[0].strip() or type(e).__name__
        raise MocapFileError(f"{path}: not a valid C3D file ({reason})") from None
    params = c3d["parameters"]
    rate_v = _value(params, "POINT", "RATE")
    if rate_v is None or len(rate_v) == 0 or not float(rate_v[0]) > 0:
        raise MocapFileError(f"{path}: the C3D file has no POINT:RATE (no marker data)")
    rate = float(rate_v[0])
    labels = [_strip_prefix(s) for s in _value(params, "POINT", "LABELS", [])]
    units = _value(params, "POINT", "UNITS", ["mm"])
    scale = _unit_scale(units[0] if units else "mm")
    raw = c3d["data"]["points"][:3] * scale  # (3, P, T)
    n_frames = raw.shape[2]
    promised = _header_frames(path)
    if promised is not None and n_frames < promised:
        raise MocapFileError(
            f"{path}: truncated C3D file ({n_frames} of the {promised} frames its header states)"
        )
    points: dict[str, FloatArray] = {}
    for i, name in enumerate(labels):
        if name in points:
            continue
        xyz = raw[:, i, :].T.astype(np.float64)
        xyz[np.all(xyz == 0.0, axis=1)] = np.nan  # zeros mark gaps in some writers
        points[name] = xyz
    try:
        plates = _read_plates(c3d, params, scale, rate)
    except (KeyError, IndexError, TypeError, ValueError) as e:
        raise MocapFileError(
            f"{path}: its FORCE_PLATFORM parameters are inconsistent ({type(e).__name__}: {e})"
        ) from None
    body_mass = _value(params, "PROCESSING", "Bodymass")
    height = _value(params, "PROCESSING", "Height")
    return MocapTrial(
        time=np.arange(n_frames) / rate,
        points=points,
        rate=rate,
        plates=plates,
        body_mass=float(body_mass[0]) if body_mass is not None else None,
        stature=float(height[0]) * scale if height is not None else None,
        source=str(path),
    )


def _read_plates(c3d, params: dict, scale: float, point_rate: float) -> list[ForcePlate]:  # noqa: ANN001
    used = _value(params, "FORCE_PLATFORM", "USED")
    if used is None or int(used[0]) == 0:
        return []
    n_plates = int(used[0])
    analogs = c3d["data"]["analogs"][0]  # (channels, samples), scaled by ezc3d
    rate = float(_value(params, "ANALOG", "RATE")[0])
    a_units = list(_value(params, "ANALOG", "UNITS", []))
    types = np.atleast_1d(_value(params, "FORCE_PLATFORM", "TYPE"))
    channels = np.asarray(_value(params, "FORCE_PLATFORM", "CHANNEL")).reshape(6, -1)
    corners_all = np.asarray(_value(params, "FORCE_PLATFORM", "CORNERS")).reshape(3, 4, -1)
    origin_all = np.asarray(_value(params, "FORCE_PLATFORM", "ORIGIN")).reshape(3, -1)
    cal = np.asarray(_value(params, "FORCE_PLATFORM", "CAL_MATRIX", []))
    zero = np.atleast_1d(_value(params, "FORCE_PLATFORM", "ZERO", [0, 0])).astype(int)
    ratio = max(1, round(rate / point_rate))
    plates: list[ForcePlate] = []
    for p in range(n_plates):
        ptype = int(types[p])
        if ptype not in (2, 4):
            continue
        idx = channels[:, p].astype(int) - 1
        sig = analogs[idx].T.astype(np.float64)  # (N, 6)
        if ptype == 4 and cal.size >= 36 * (p + 1):
            mat = cal.reshape(6, 6, -1)[:, :, p]
            sig = sig @ mat.T
        if zero[1] >= max(zero[0], 1):
            a, b = (max(zero[0], 1) - 1) * ratio, zero[1] * ratio
            base = sig[a:b].mean(axis=0)
            if abs(base[2]) < 50.0:
                sig = sig - base
        force, moment = sig[:, :3], sig[:, 3:]
        m_unit = a_units[idx[3]] if len(a_units) > idx[3] else "Nmm"
        m_scale = 1e-3 if m_unit.strip().lower() in ("nmm", "n.mm", "n*mm") else 1.0
        loaded = np.abs(force[:, 2]) > 100.0
        if loaded.any() and m_scale == 1.0:
            lever = np.hypot(moment[loaded, 0], moment[loaded, 1]) / np.abs(force[loaded, 2])
            if np.median(lever) > 2.0:  # trap 2: "Nm" label on N·mm values
                m_scale = 1e-3
        corners = corners_all[:, :, p].T * scale
        origin = origin_all[:, p] * scale
        f_lab, cop, tz = plate_cop(force, moment * m_scale, origin, corners)
        plates.append(ForcePlate(corners=corners, force=f_lab, cop=cop, free_moment=tz, rate=rate))
    return plates
