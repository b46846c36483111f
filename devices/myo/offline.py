"""The offline Myo tools behind ``hitl calibrate myo`` and ``hitl myo``.

``calibrate_myo``: train the gesture classifier on labelled raw EMG CSVs and write the model
(JSON or .npz); the summary carries the segment-grouped cross-validated accuracy.
``classify_myo``: classify a raw EMG CSV with a model, debounce, and write the gesture events
(``time,pose,confidence``; with ``windows=True`` every window's decision instead). With labels
in the file, the summary scores the model's windows against them (the file is held out: the
model never saw it).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from devices.myo.classifier import GestureModel, cross_validate, evaluate, train
from devices.myo.debounce import DebounceConfig, GestureDebouncer
from devices.myo.recording import parse_label_map, read_emg_csv


def calibrate_myo(
    files: Sequence[str | Path],
    out: str | Path,
    labels: str | None = None,
    folds: int = 5,
) -> dict[str, Any]:
    """Train on ``files`` (each its own record), write the model to ``out``; return a summary
    with the cross-validated score (``folds`` segment-grouped folds; 0 skips it)."""
    lmap = parse_label_map(labels)
    records = [read_emg_csv(f, lmap) for f in files]
    missing = [r.name for r in records if r.labels is None]
    if missing:
        raise ValueError(f"training needs a label column ({', '.join(missing)} has none)")
    model = train(records)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    model.save(out)
    summary: dict[str, Any] = {
        "out": str(out),
        "classes": list(model.classes),
        "windows": {"length_s": model.window.window_s, "step_s": model.window.step_s},
        "samples": int(sum(len(r.t) for r in records)),
    }
    if folds:
        summary["cross_validation"] = cross_validate(records, model.window, folds).to_dict()
    return summary


def classify_myo(
    file: str | Path,
    model_path: str | Path,
    out: str | Path,
    labels: str | None = None,
    debounce: DebounceConfig | None = None,
    windows: bool = False,
) -> dict[str, Any]:
    """Classify ``file`` with the model at ``model_path``; write ``out`` (CSV
    ``time,pose,confidence``: the debounced events, or every window with ``windows``)."""
    model = GestureModel.load(model_path)
    rec = read_emg_csv(file, parse_label_map(labels), fs=model.window.fs)
    end, idx, conf = model.classify(rec.x)
    deb = GestureDebouncer(debounce)
    rows: list[tuple[float, str, float]] = []
    for e, i, c in zip(end, idx, conf, strict=True):
        t, pose = float(rec.t[e]), model.classes[int(i)]
        if windows:
            rows.append((t, pose, float(c)))
        else:
            ev = deb.push(t, pose, float(c))
            if ev is not None:
                rows.append((ev.stamp, ev.pose, ev.confidence))
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    with Path(out).open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time", "pose", "confidence"])
        for t, pose, c in rows:
            w.writerow([f"{t:.4f}", pose, f"{c:.4f}"])
    summary: dict[str, Any] = {
        "out": str(out),
        "windows": int(len(idx)),
        "events" if not windows else "rows": len(rows),
        "poses": {p: int(np.sum(np.array([r[1] for r in rows]) == p)) for p in model.classes},
    }
    if rec.labels is not None and np.any(rec.labels != ""):
        summary.update(evaluate(model, rec).to_dict())
    return summary
