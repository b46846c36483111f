"""Write a copy of a C3D file with its markers renamed or added (ezc3d), for marker-set tests.

ezc3d writes float C3D, so an integer-stored file (c3d.org sample 03) changes by up to one
integer step (0.12 mm there) on the way: tests compare a relabelled copy with a Plug-in Gait
copy written the same way, and with the original where the original is float (walk.c3d).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import ezc3d
import numpy as np

PIG_MODEL_OUTPUTS = ("KJC", "AJC", "FEO", "TIO", "HJC", "FEP", "TIP")
"""Plug-in Gait joint-centre outputs (left and right): dropped to keep markers only."""


def _writable(c3d: ezc3d.c3d) -> None:
    """ezc3d cannot write back a CHAR parameter holding a non-UTF-8 byte (walk.c3d's
    ``mm/s²`` units in Latin-1): decode those as Latin-1."""
    for group in c3d["parameters"].values():
        for name, param in group.items():
            v = (
                param.get("value")
                if isinstance(param, dict) and not name.startswith("__")
                else None
            )
            if isinstance(v, list) and v and isinstance(v[0], str):
                param["value"] = [s.encode("utf-8", "surrogateescape").decode("latin-1") for s in v]


def relabel_c3d(
    src: Path,
    dst: Path,
    rename: Mapping[str, str] | None = None,
    add: Mapping[str, Callable[[dict[str, np.ndarray]], np.ndarray]] | None = None,
    drop_model_outputs: bool = False,
) -> Path:
    """Copy ``src`` to ``dst`` with labels renamed (old → new) and markers added
    (new label → f(points in file units, label → (3, T)) → (3, T)). ``drop_model_outputs``
    renames the Plug-in Gait joint-centre outputs out of the way (``model_LKJC``)."""
    c3d = ezc3d.c3d(str(src))
    _writable(c3d)
    point = c3d["parameters"]["POINT"]
    labels = [s.strip() for s in point["LABELS"]["value"]]
    pts = c3d["data"]["points"]
    by_label = {lab: pts[:3, i] for i, lab in enumerate(labels)}
    if drop_model_outputs:
        model = {f"{s}{m}" for s in "LR" for m in PIG_MODEL_OUTPUTS}
        labels = [f"model_{lab}" if lab in model else lab for lab in labels]
    rename = dict(rename or {})
    missing = [old for old in rename if old not in by_label]
    assert not missing, f"{src.name} has no {missing}"
    labels = [rename.get(lab, lab) for lab in labels]
    extra = []
    for new, fn in (add or {}).items():
        xyz = np.asarray(fn(by_label), dtype=float)
        extra.append(np.vstack([xyz, np.ones((1, xyz.shape[1]))]))
        labels.append(new)
    if extra:
        c3d["data"]["points"] = np.concatenate([pts, np.stack(extra, axis=1)], axis=1)
        meta = c3d["data"]["meta_points"]
        for key in ("residuals", "camera_masks"):
            m = meta[key]
            meta[key] = np.concatenate([m, np.zeros_like(m[:, : len(extra)])], axis=1)
    assert len(set(labels)) == len(labels), "duplicate labels"
    point["LABELS"]["value"] = labels
    c3d.write(str(dst))
    return dst
