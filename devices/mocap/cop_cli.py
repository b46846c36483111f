"""``hitl cop FILE [--format c3d|trc|bvh|mvnx] [--markers MAP.toml] [--out cop.csv]``: CoP analysis.

C3D and TRC markers are named through a marker set (:mod:`devices.mocap.marker_sets`),
detected from the labels or given as a TOML map (``--markers``).

Per frame (CSV, the file's Z-up ground frame, metres, N): time, CoM (x, y, z), CoP estimate
(x, y), support polygon area (m²), ΔC_P (x, y), τ_v^vir (x, y) and, when the file has force
plates, the measured CoP (x, y) (Fz-weighted over the plates) and total Fz.

The CoP estimate of a file is the dynamic one, p = c_xy − (c_z/g) c̈_xy, with c̈ from a
zero-phase Savitzky–Golay second derivative (scipy.signal.savgol_filter, cubic, window
≈ 0.11 s): a file is analysed offline, so no filter delay. The causal online estimate (what
the live pipeline sees, :class:`~devices.mocap.cop.CopPipeline` with ``dynamic=True``) and
the static CoM projection are evaluated too.

RMSE (m, per axis) between estimate and measurement over **stance frames**: total Fz over
20 % of body weight (one or both feet on the plates) and a measured CoP. Body weight: the
file's PROCESSING:Bodymass × g, else the median total Fz over frames above half its maximum
(double-support and single-support frames on the plates average to about body weight).
Baseline: the pelvis centre's ground projection.
"""

from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.signal import savgol_filter

from devices.mocap.cop import CopPipeline, G
from devices.mocap.marker_sets import MarkerSet
from devices.mocap.sources import FORMATS, Format, load_trial
from devices.mocap.trial import FloatArray, MocapFileError

STANCE_FRACTION = 0.2
MIN_FRAMES = 5
"""The cubic Savitzky–Golay window of the offline c̈ needs at least 5 frames."""


def _fill_gaps(x: FloatArray) -> FloatArray:
    """Linear interpolation over NaN rows (edges held), per column."""
    out = x.copy()
    idx = np.arange(len(x))
    for j in range(x.shape[1]):
        ok = np.isfinite(x[:, j])
        if ok.any():
            out[:, j] = np.interp(idx, idx[ok], x[ok, j])
    return out


def offline_dynamic_cop(com: FloatArray, rate: float, window_s: float = 0.11) -> FloatArray:
    """p = c_xy − (c_z/g) c̈_xy with a zero-phase Savitzky–Golay c̈ (cubic), (T, 2) m."""
    win = max(MIN_FRAMES, int(round(window_s * rate)) | 1)
    win = min(win, len(com) if len(com) % 2 else len(com) - 1)
    filled = _fill_gaps(com)
    acc = savgol_filter(filled, win, 3, deriv=2, delta=1.0 / rate, axis=0)
    cop = com[:, :2] - (com[:, 2:3] / G) * acc[:, :2]
    cop[~np.isfinite(com[:, 0])] = np.nan
    return cop


def _rmse(err: FloatArray, mask: np.ndarray) -> list[float]:
    e = err[mask]
    return [float(np.sqrt(np.mean(e[:, k] ** 2))) for k in range(2)]


def run_cop(
    path: str | Path,
    fmt: Format | None = None,
    out: str | Path | None = "cop.csv",
    markers: MarkerSet | str | Path | None = None,
) -> dict:
    """Analyse a trial (module doc); writes ``out`` (CSV) unless None, prints and returns RMSEs.

    ``markers``: the marker set of a C3D/TRC file (a MarkerSet or a TOML map's path; None:
    detected from the labels)."""
    trial, kp, cfg = load_trial(path, fmt, markers=markers)
    n = trial.n_frames
    if n < MIN_FRAMES:
        raise MocapFileError(
            f"{path}: {n} frames, too short for the offline CoP (at least {MIN_FRAMES})"
        )
    pipeline = CopPipeline(cfg)
    online = CopPipeline(replace(cfg, dynamic=True))
    frames = [{k: v[i] for k, v in kp.items()} for i in range(n)]
    com = np.full((n, 3), np.nan)
    for i, f in enumerate(frames):  # CoM pass (same model as the pipeline)
        try:
            r = online.update(float(trial.time[i]), f)
        except ValueError:
            continue
        if r.valid:
            com[i] = r.com
    cop_est = offline_dynamic_cop(com, trial.rate)
    online = CopPipeline(replace(cfg, dynamic=True))
    rows: list[Any] = []
    cop_online = np.full((n, 2), np.nan)
    for i, f in enumerate(frames):
        t = float(trial.time[i])
        try:
            on = online.update(t, f)
            r = pipeline.update(t, f, cop=cop_est[i] if np.isfinite(cop_est[i]).all() else None)
        except ValueError:
            rows.append(None)
            continue
        if on.valid:
            cop_online[i] = on.cop
        rows.append(r if r.valid else None)
    fz, measured = (
        trial.plate_force_at_frames() if trial.plates else (np.zeros(n), np.full((n, 2), np.nan))
    )
    result: dict = {"file": str(path), "frames": n, "rate": trial.rate}
    if trial.marker_set is not None:
        result.update(marker_set=trial.marker_set, up_axis=trial.up_axis)
    if trial.plates:
        if trial.body_mass:
            bw = trial.body_mass * G
        else:
            bw = float(np.median(fz[fz > 0.5 * fz.max()]))
        valid = np.array([r is not None for r in rows]) & np.isfinite(cop_est).all(axis=1)
        stance = (fz > STANCE_FRACTION * bw) & np.isfinite(measured).all(axis=1) & valid
        pelvis = kp["pelvis"][:, :2]
        ok_online = stance & np.isfinite(cop_online).all(axis=1)
        result.update(
            body_weight=bw,
            stance_frames=int(stance.sum()),
            rmse=_rmse(cop_est - measured, stance),
            rmse_online=_rmse(cop_online - measured, ok_online),
            rmse_static=_rmse(com[:, :2] - measured, stance),
            rmse_baseline=_rmse(pelvis - measured, stance),
        )
    if out is not None:
        _write_csv(Path(out), trial.time, rows, fz, measured, bool(trial.plates))
        result["out"] = str(out)
    _print(result)
    return result


def _write_csv(path: Path, time, rows, fz, measured, plates: bool) -> None:  # noqa: ANN001
    header = ["time", "com_x", "com_y", "com_z", "cop_x", "cop_y", "polygon_area"]
    header += ["delta_cop_x", "delta_cop_y", "tau_x", "tau_y"]
    if plates:
        header += ["measured_cop_x", "measured_cop_y", "fz_total"]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for i, r in enumerate(rows):
            if r is None:
                vals = [float(time[i])] + [float("nan")] * (len(header) - 1 - 3 * plates)
            else:
                vals = [float(time[i]), *r.com, *r.cop, r.area, *r.delta, *r.tau]
            if plates:
                vals += [*measured[i], fz[i]]
            w.writerow([f"{v:.6g}" for v in vals])


def _print(result: dict) -> None:
    if "marker_set" in result:
        turned = "" if result["up_axis"] == "+z" else f", vertical {result['up_axis']} turned to +z"
        print(f"{result['file']}: marker set {result['marker_set']}{turned}")
    if "rmse" not in result:
        print(f"{result['file']}: {result['frames']} frames (no force plates: no RMSE)")
        return
    mm = lambda v: f"x {1000 * v[0]:.1f} mm, y {1000 * v[1]:.1f} mm"  # noqa: E731
    print(f"{result['file']}: {result['stance_frames']} stance frames")
    print(f"  CoP estimate (dynamic, zero-phase) RMSE: {mm(result['rmse'])}")
    print(f"  CoP estimate (dynamic, causal)     RMSE: {mm(result['rmse_online'])}")
    print(f"  CoM projection (static)            RMSE: {mm(result['rmse_static'])}")
    print(f"  baseline pelvis projection         RMSE: {mm(result['rmse_baseline'])}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hitl cop", description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--format", choices=FORMATS, default=None)
    ap.add_argument("--markers", default=None, help="TOML map: landmarks -> marker labels")
    ap.add_argument("--out", default="cop.csv")
    args = ap.parse_args(argv)
    run_cop(args.file, args.format, args.out, args.markers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
