"""Load a recorded trial and its canonical keypoints, whatever the file format."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Literal

from devices.mocap.bvh_reader import keypoints_from_cmu_bvh, read_bvh
from devices.mocap.c3d_reader import read_c3d
from devices.mocap.cop import CopConfig
from devices.mocap.keypoints import Keypoints, keypoints_from_mvn, keypoints_from_plugin_gait
from devices.mocap.mvnx_reader import read_mvnx
from devices.mocap.trial import MocapTrial

Format = Literal["c3d", "bvh", "mvnx"]


def guess_format(path: str | Path) -> Format:
    ext = Path(path).suffix.lower().lstrip(".")
    if ext not in ("c3d", "bvh", "mvnx"):
        raise ValueError(f"unknown mocap format {ext!r}: use c3d, bvh or mvnx")
    return ext  # type: ignore[return-value]


def load_trial(
    path: str | Path, fmt: Format | None = None, base: CopConfig | None = None
) -> tuple[MocapTrial, Keypoints, CopConfig]:
    """Trial, canonical keypoints (T, 3) and a CopConfig suited to the source.

    The footprint's toe extension is 4 cm for PluginGait toe markers (2nd metatarsal head) and
    0 where the toe point is the toe tip (BVH toe End Site, MVN toe offset).
    """
    fmt = fmt or guess_format(path)
    base = base or CopConfig()
    if fmt == "c3d":
        trial = read_c3d(path)
        kp = keypoints_from_plugin_gait(trial)
        cfg = replace(base, rate=trial.rate, stature=base.stature or trial.stature)
    elif fmt == "bvh":
        trial = read_bvh(path)
        kp = keypoints_from_cmu_bvh(trial)
        cfg = replace(base, rate=trial.rate, toe_extension=0.0)
    elif fmt == "mvnx":
        trial = read_mvnx(path)
        kp = keypoints_from_mvn(trial.points, trial.orientations)
        cfg = replace(base, rate=trial.rate, toe_extension=0.0)
    else:
        raise ValueError(f"unknown mocap format {fmt!r}")
    return trial, kp, cfg
