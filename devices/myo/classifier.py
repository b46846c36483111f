"""The project's gesture classifier for raw 8-channel Myo EMG.

Windowed time-domain features (:mod:`devices.myo.features`), z-scored with the training
statistics, and a linear discriminant (scikit-learn's ``LinearDiscriminantAnalysis``, solver
``lsqr`` with Ledoit–Wolf shrinkage). The model file is plain data (JSON or ``.npz``, never
pickle): class names, the feature means and scales, the discriminant's coefficients and
intercepts, and the window settings. Inference needs NumPy only:
``d = W z + b``, posterior = softmax(d) (tested equal to scikit-learn's ``predict_proba``).

Training uses only windows whose samples all carry one label; windows across a label change
or touching unlabelled samples are left out. :func:`cross_validate` scores on data never seen
in training: the record is cut into contiguous same-label segments (long runs into chunks of
at most ``chunk_s``, with one window's gap between chunks so no test window overlaps a training
one), and whole segments go to test folds, stratified by class (``StratifiedGroupKFold``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from devices.myo.features import FEATURES, WindowConfig, extract
from devices.myo.recording import UNLABELLED, EmgRecording
from hitl.commands import GESTURE_POSES

F = NDArray[np.float64]
MODEL_FORMAT = "hitl-myo-lda/1"


@dataclass(frozen=True)
class GestureModel:
    """A trained linear gesture classifier (see the module docstring).

    classes: pose names (k). mean, scale: (d,) feature z-scoring. coef (k, d), intercept (k,):
    class scores d = coef z + intercept (a 2-class discriminant is stored as two rows ±w/2 so
    that softmax gives the logistic posterior). window: the feature windows.
    """

    classes: tuple[str, ...]
    mean: F
    scale: F
    coef: F
    intercept: F
    window: WindowConfig = field(default_factory=WindowConfig)
    n_channels: int = 8
    features: tuple[str, ...] = FEATURES

    def __post_init__(self) -> None:
        k, d = len(self.classes), len(self.features) * self.n_channels
        if k < 2:
            raise ValueError("a gesture model needs at least two classes")
        bad = [c for c in self.classes if c not in GESTURE_POSES]
        if bad:
            raise ValueError(f"model classes {bad} are not Myo poses")
        shapes = {
            "mean": (self.mean.shape, (d,)),
            "scale": (self.scale.shape, (d,)),
            "coef": (self.coef.shape, (k, d)),
            "intercept": (self.intercept.shape, (k,)),
        }
        for name, (got, want) in shapes.items():
            if got != want:
                raise ValueError(f"model {name} has shape {got}, expected {want}")
        for a in (self.mean, self.scale, self.coef, self.intercept):
            if not np.all(np.isfinite(a)):
                raise ValueError("model has NaN or Inf values")
        if np.any(self.scale <= 0):
            raise ValueError("model feature scales must be > 0")

    # -------------------------------------------------------------- inference
    def scores(self, feats: F) -> F:
        z = (np.asarray(feats, dtype=np.float64) - self.mean) / self.scale
        return z @ self.coef.T + self.intercept

    def proba(self, feats: F) -> F:
        """Posterior per class (m, k)."""
        s = self.scores(feats)
        s = s - s.max(axis=1, keepdims=True)
        e = np.exp(s)
        return e / e.sum(axis=1, keepdims=True)

    def predict(self, feats: F) -> tuple[NDArray[np.int64], F]:
        """(class index (m,), its posterior (m,))."""
        p = self.proba(feats)
        idx = np.argmax(p, axis=1)
        return idx, p[np.arange(len(p)), idx]

    def classify(self, x: F) -> tuple[NDArray[np.int64], NDArray[np.int64], F]:
        """Classify every window of a record x (n, 8): (window end index (m,), class index,
        posterior)."""
        starts, feats = extract(x, self.window)
        if len(starts) == 0:
            return starts, starts, np.zeros(0)
        idx, conf = self.predict(feats)
        return starts + self.window.window - 1, idx, conf

    # ------------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        return {
            "format": MODEL_FORMAT,
            "classes": list(self.classes),
            "features": list(self.features),
            "n_channels": self.n_channels,
            "window": self.window.to_dict(),
            "mean": self.mean.tolist(),
            "scale": self.scale.tolist(),
            "coef": self.coef.tolist(),
            "intercept": self.intercept.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GestureModel:
        if d.get("format") != MODEL_FORMAT:
            raise ValueError(f"not a gesture model (format {d.get('format')!r})")
        try:
            return cls(
                classes=tuple(str(c) for c in d["classes"]),
                mean=np.asarray(d["mean"], dtype=np.float64),
                scale=np.asarray(d["scale"], dtype=np.float64),
                coef=np.asarray(d["coef"], dtype=np.float64),
                intercept=np.asarray(d["intercept"], dtype=np.float64),
                window=WindowConfig(**d["window"]),
                n_channels=int(d["n_channels"]),
                features=tuple(str(f) for f in d["features"]),
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"gesture model is missing or has a bad field: {exc}") from None

    def save(self, path: str | Path) -> Path:
        """Write JSON (default) or ``.npz`` (arrays plus a JSON header; no pickle)."""
        p = Path(path)
        d = self.to_dict()
        if p.suffix == ".npz":
            arrays = {k: np.asarray(d.pop(k)) for k in ("mean", "scale", "coef", "intercept")}
            np.savez(p, header=np.array(json.dumps(d)), **arrays)  # type: ignore[arg-type]
        else:
            p.write_text(json.dumps(d, indent=1))
        return p

    @classmethod
    def load(cls, path: str | Path) -> GestureModel:
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"gesture model not found: {p}")
        try:
            if p.suffix == ".npz":
                with np.load(p, allow_pickle=False) as z:
                    d = json.loads(str(z["header"]))
                    for k in ("mean", "scale", "coef", "intercept"):
                        d[k] = z[k]
            else:
                d = json.loads(p.read_text())
        except (ValueError, OSError, KeyError) as exc:
            raise ValueError(f"{p}: not a readable gesture model ({exc})") from None
        return cls.from_dict(d)


# ------------------------------------------------------------------ training data
@dataclass(frozen=True)
class WindowSet:
    """Labelled windows: features (m, d), labels (m,) pose names, groups (m,) segment ids,
    end sample index (m,) and record index (m,)."""

    features: F
    labels: NDArray[np.str_]
    groups: NDArray[np.int64]
    end: NDArray[np.int64]
    record: NDArray[np.int64]


def _segments(labels: NDArray[np.str_], chunk: int, gap: int) -> NDArray[np.int64]:
    """Segment id per sample: contiguous same-label runs, long runs cut into chunks of at most
    ``chunk`` samples with ``gap`` samples between chunks (id -1: gap or unlabelled)."""
    seg = np.full(len(labels), -1, dtype=np.int64)
    n, i, sid = len(labels), 0, 0
    while i < n:
        j = i
        while j < n and labels[j] == labels[i]:
            j += 1
        if labels[i] != UNLABELLED:
            k = i
            while k < j:
                e = min(k + chunk, j)
                seg[k:e] = sid
                sid += 1
                k = e + gap
        i = j
    return seg


def labelled_windows(
    records: Sequence[EmgRecording], cfg: WindowConfig, chunk_s: float = 5.0
) -> WindowSet:
    """Windows lying inside one segment of one record (see :func:`_segments`)."""
    feats, labs, groups, ends, recs = [], [], [], [], []
    offset = 0
    for r_i, rec in enumerate(records):
        if rec.labels is None:
            raise ValueError(f"{rec.name}: no label column")
        seg = _segments(rec.labels, max(cfg.window, int(chunk_s * cfg.fs)), cfg.window)
        starts, f = extract(rec.x, cfg)
        if len(starts) == 0:
            continue
        s0, s1 = seg[starts], seg[starts + cfg.window - 1]
        ok = (s0 >= 0) & (s0 == s1)
        feats.append(f[ok])
        labs.append(rec.labels[starts[ok]])
        groups.append(s0[ok] + offset)
        ends.append(starts[ok] + cfg.window - 1)
        recs.append(np.full(int(ok.sum()), r_i))
        offset += int(seg.max()) + 1 if seg.max() >= 0 else 0
    if not feats or sum(len(a) for a in feats) == 0:
        raise ValueError("no labelled windows (records too short or unlabelled)")
    return WindowSet(
        np.concatenate(feats),
        np.concatenate(labs),
        np.concatenate(groups),
        np.concatenate(ends),
        np.concatenate(recs),
    )


def fit(features: F, labels: NDArray[np.str_], cfg: WindowConfig) -> GestureModel:
    """Fit the LDA on labelled windows; the model's classes are the sorted pose names present."""
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

    classes = tuple(sorted(set(labels.tolist())))
    if len(classes) < 2:
        raise ValueError(f"training needs at least two poses, got {list(classes)}")
    mean = features.mean(axis=0)
    scale = features.std(axis=0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    z = (features - mean) / scale
    lda = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto")
    lda.fit(z, labels)
    if tuple(lda.classes_) != classes:
        raise RuntimeError("unexpected class order from scikit-learn")
    coef, intercept = np.asarray(lda.coef_, float), np.asarray(lda.intercept_, float)
    if len(classes) == 2:
        coef = np.vstack([-coef[0] / 2, coef[0] / 2])
        intercept = np.array([-intercept[0] / 2, intercept[0] / 2])
    return GestureModel(
        classes, mean, scale, coef, intercept, cfg, n_channels=features.shape[1] // len(FEATURES)
    )


def train(records: Sequence[EmgRecording], cfg: WindowConfig | None = None) -> GestureModel:
    """Train on every labelled window of the records."""
    cfg = cfg or WindowConfig(fs=round(records[0].fs, 3))
    ws = labelled_windows(records, cfg)
    return fit(ws.features, ws.labels, cfg)


# ----------------------------------------------------------------------- scores
@dataclass(frozen=True)
class Score:
    """accuracy: fraction of windows right; per_class: recall per true pose; confusion:
    counts [true][predicted] in ``classes`` order; n: windows scored."""

    accuracy: float
    per_class: dict[str, float]
    confusion: list[list[int]]
    classes: tuple[str, ...]
    n: int
    folds: tuple[float, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "accuracy": self.accuracy,
            "per_class": self.per_class,
            "confusion": self.confusion,
            "classes": list(self.classes),
            "n_windows": self.n,
        }
        if self.folds:
            d["fold_accuracy"] = list(self.folds)
        return d


def score(
    true: NDArray[np.str_],
    pred: NDArray[np.str_],
    classes: Sequence[str],
    folds: Sequence[float] = (),
) -> Score:
    cls = tuple(classes)
    index = {c: i for i, c in enumerate(cls)}
    conf = np.zeros((len(cls), len(cls)), dtype=np.int64)
    for a, b in zip(true, pred, strict=True):
        if a in index and b in index:
            conf[index[a], index[b]] += 1
    n = int(conf.sum())
    per = {c: float(conf[i, i] / conf[i].sum()) for i, c in enumerate(cls) if conf[i].sum()}
    acc = float(np.trace(conf) / n) if n else float("nan")
    return Score(acc, per, conf.tolist(), cls, n, tuple(folds))


def evaluate(model: GestureModel, record: EmgRecording) -> Score:
    """Window-level score of ``model`` on a labelled record it was not trained on."""
    ws = labelled_windows([record], model.window)
    idx, _ = model.predict(ws.features)
    pred = np.array([model.classes[i] for i in idx], dtype=np.str_)
    classes = sorted(set(model.classes) | set(ws.labels.tolist()))
    return score(ws.labels, pred, classes)


def cross_validate(
    records: Sequence[EmgRecording],
    cfg: WindowConfig | None = None,
    n_splits: int = 5,
    seed: int = 0,
    chunk_s: float = 5.0,
) -> Score:
    """Segment-grouped, class-stratified k-fold CV (see the module docstring): every test
    window comes from a segment no training window touches."""
    from sklearn.model_selection import StratifiedGroupKFold

    cfg = cfg or WindowConfig(fs=round(records[0].fs, 3))
    ws = labelled_windows(records, cfg, chunk_s)
    classes = tuple(sorted(set(ws.labels.tolist())))
    pred = np.empty(len(ws.labels), dtype=ws.labels.dtype)
    folds = []
    splitter = StratifiedGroupKFold(n_splits=n_splits, shuffle=True, random_state=seed)
    for tr, te in splitter.split(ws.features, ws.labels, ws.groups):
        if set(ws.groups[tr]) & set(ws.groups[te]):
            raise RuntimeError("a segment is on both sides of a fold")
        model = fit(ws.features[tr], ws.labels[tr], cfg)
        idx, _ = model.predict(ws.features[te])
        pred[te] = np.array([model.classes[i] for i in idx], dtype=ws.labels.dtype)
        folds.append(float(np.mean(pred[te] == ws.labels[te])))
    return score(ws.labels, pred, classes, folds)
