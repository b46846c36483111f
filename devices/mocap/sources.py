"""Load a recorded trial and its canonical keypoints, whatever the file format and marker set."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Literal, get_args

import numpy as np

from devices.mocap.bvh_reader import keypoints_from_cmu_bvh, read_bvh
from devices.mocap.c3d_reader import read_c3d
from devices.mocap.cop import REQUIRED, CopConfig
from devices.mocap.keypoints import Keypoints, keypoints_from_landmarks, keypoints_from_mvn
from devices.mocap.marker_sets import (
    MarkerSet,
    load_marker_map,
    resolve,
    to_z_up,
    vertical_axis,
)
from devices.mocap.mvnx_reader import read_mvnx
from devices.mocap.trc_reader import read_trc
from devices.mocap.trial import MocapFileError, MocapTrial

Format = Literal["c3d", "trc", "bvh", "mvnx"]
FORMATS: tuple[str, ...] = get_args(Format)
MARKER_FORMATS = ("c3d", "trc")
"""Formats of labelled markers, read through a marker set."""


def guess_format(path: str | Path) -> Format:
    ext = Path(path).suffix.lower().lstrip(".")
    if ext not in FORMATS:
        raise MocapFileError(
            f"{path}: unknown mocap format {ext!r} (use {', '.join(FORMATS)}, or --format)"
        )
    return ext  # type: ignore[return-value]


def marker_set_from(markers: MarkerSet | str | Path | None) -> MarkerSet | None:
    """A marker set from an object, a TOML map's path, or None (auto-detect)."""
    if markers is None or isinstance(markers, MarkerSet):
        return markers
    return load_marker_map(markers)


def load_trial(
    path: str | Path,
    fmt: Format | None = None,
    base: CopConfig | None = None,
    markers: MarkerSet | str | Path | None = None,
) -> tuple[MocapTrial, Keypoints, CopConfig]:
    """Trial, canonical keypoints (T, 3) and a CopConfig suited to the source.

    C3D and TRC markers go through a marker set (``markers``: a :class:`MarkerSet`, a TOML
    map's path, or None to detect one from the labels; the chosen set's name is in
    ``trial.marker_set``). Their lab frame is turned Z-up when the landmarks say the vertical
    is another axis (OpenSim's TRC files are Y-up), which a file with force plates refuses.
    The footprint's toe extension is the config's (4 cm, for a metatarsal-head toe marker)
    unless a marker map states its own, and 0 where the toe point is the toe tip (BVH toe End
    Site, MVN toe offset).
    Errors are one line (:class:`MocapFileError`, :class:`FileNotFoundError`).
    """
    if not Path(path).is_file():
        raise FileNotFoundError(f"mocap file not found: {path}")
    fmt = fmt or guess_format(path)
    base = base or CopConfig()
    if fmt in MARKER_FORMATS:
        trial = read_c3d(path) if fmt == "c3d" else read_trc(path)
        mset, landmarks = resolve(trial.points, marker_set_from(markers), str(path))
        axis, sign = vertical_axis(landmarks)
        if (axis, sign) != (2, 1.0):
            up = f"{'-' if sign < 0 else '+'}{'xyz'[axis]}"
            if trial.plates:
                raise MocapFileError(
                    f"{path}: its vertical is {up}, not +z, and it has force plates "
                    "(the CoP comparison needs a Z-up lab frame)"
                )
            rot = to_z_up(axis, sign)
            trial.points = {k: v @ rot.T for k, v in trial.points.items()}
            landmarks = {k: v @ rot.T for k, v in landmarks.items()}
            trial.up_axis = up
        trial.marker_set = mset.name
        kp = keypoints_from_landmarks(landmarks)
        cfg = replace(base, rate=trial.rate, stature=base.stature or trial.stature)
        if mset.toe_extension is not None:
            cfg = replace(cfg, toe_extension=mset.toe_extension)
    elif fmt == "bvh":
        trial = read_bvh(path)
        kp = keypoints_from_cmu_bvh(trial)
        cfg = replace(base, rate=trial.rate, toe_extension=0.0)
    elif fmt == "mvnx":
        trial = read_mvnx(path)
        try:
            kp = keypoints_from_mvn(trial.points, trial.orientations)
        except KeyError as e:
            raise MocapFileError(f"{path}: the MVNX file has no segment {e.args[0]!r}") from None
        cfg = replace(base, rate=trial.rate, toe_extension=0.0)
    else:
        raise MocapFileError(f"{path}: unknown mocap format {fmt!r} (use {', '.join(FORMATS)})")
    if trial.n_frames == 0 or not all(np.isfinite(kp[k]).any() for k in REQUIRED):
        raise MocapFileError(f"{path}: no frame has the body keypoints (empty or untracked)")
    return trial, kp, cfg
