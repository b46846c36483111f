"""The project's gesture classifier: features from their definitions, the NumPy inference
against scikit-learn, plain-data model files, the cross-validated accuracy on the real Myo
dataset, streaming == batch, and the debounce rules."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from _myo_data import DATA, LABELS

from devices.myo.classifier import (
    GestureModel,
    cross_validate,
    fit,
    labelled_windows,
    train,
)
from devices.myo.debounce import DebounceConfig, GestureDebouncer, StreamingClassifier
from devices.myo.features import WindowConfig, extract, window_features
from devices.myo.recording import EmgRecording, parse_label_map, read_emg_csv


def test_features_follow_their_definitions() -> None:
    cfg = WindowConfig(zc_threshold=1.0, ssc_threshold=1.0)
    x = np.array([3, -2, -2, 4, 1, 0, -5, 5], dtype=float)
    f = window_features(x[None, :, None], cfg)[0]
    mav, rms, wl, zc, ssc = f
    assert mav == pytest.approx(np.mean(np.abs(x)))
    assert rms == pytest.approx(np.sqrt(np.mean(x**2)))
    assert wl == pytest.approx(5 + 0 + 6 + 3 + 1 + 5 + 10)
    # sign changes: 3->-2, -2->4, 0 -> -5 is not one (0 is not < 0 product), -5->5
    assert zc == 3
    # local extrema (x_i - x_{i-1})(x_i - x_{i+1}) >= 1: -2 (i=1)? (-5)(0)=0 no; 4 (i=3): 6*3;
    # 1 (i=4)? (-3)(1) no; 0 (i=5)? (-1)(5) no; -5 (i=6): (-5)(-10)
    assert ssc == 2
    # 200 ms windows every 50 ms at 200 Hz: 40 and 10 samples
    assert (cfg.window, cfg.step) == (40, 10)
    starts, feats = extract(np.zeros((100, 8)), cfg)
    assert starts.tolist() == [0, 10, 20, 30, 40, 50, 60] and feats.shape == (7, 40)


def test_numpy_inference_equals_scikit_learn(myo_records) -> None:
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

    cfg = WindowConfig()
    ws = labelled_windows(myo_records, cfg)
    model = fit(ws.features, ws.labels, cfg)
    z = (ws.features - model.mean) / model.scale
    ref = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto").fit(z, ws.labels)
    np.testing.assert_allclose(model.proba(ws.features), ref.predict_proba(z), atol=1e-9)
    # two classes: the stored ±w/2 rows give the logistic posterior
    two = ws.labels != "fist"
    two &= ws.labels != "wave_out"
    m2 = fit(ws.features[two], ws.labels[two], cfg)
    z2 = (ws.features[two] - m2.mean) / m2.scale
    r2 = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto").fit(z2, ws.labels[two])
    np.testing.assert_allclose(m2.proba(ws.features[two]), r2.predict_proba(z2), atol=1e-9)


def test_model_files_are_plain_data(myo_records, tmp_path) -> None:
    model = train(myo_records[:2])
    js, nz = model.save(tmp_path / "m.json"), model.save(tmp_path / "m.npz")
    d = json.loads(js.read_text())
    assert d["format"] == "hitl-myo-lda/1" and d["classes"] == ["rest", "wave_in"]
    with zipfile.ZipFile(nz) as z:
        assert sorted(z.namelist()) == sorted(
            ["header.npy", "mean.npy", "scale.npy", "coef.npy", "intercept.npy"]
        )
    _, feats = extract(myo_records[1].x, model.window)
    for p in (js, nz):
        np.testing.assert_array_equal(GestureModel.load(p).proba(feats), model.proba(feats))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**d, "coef": d["coef"][:1]}))
    with pytest.raises(ValueError, match="coef"):
        GestureModel.load(bad)
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not a readable"):
        GestureModel.load(bad)


# Measured (this test's own computation, 5 segment-grouped stratified folds, seed 0):
# accuracy 0.966 (folds 0.950-0.982, sd 0.011); per class, mean (sd) over the folds:
# fist 0.973 (0.023), rest 0.971 (0.013), wave_in 0.923 (0.039), wave_out 0.981 (0.012).
# Floors: the fold mean minus three fold standard deviations, i.e. what the choice of split
# alone moves the figure by; a regression in the features or the classifier falls below them.
CV_FLOOR = 0.93
CLASS_FLOOR = {"fist": 0.90, "rest": 0.93, "wave_in": 0.80, "wave_out": 0.94}


def test_cross_validated_accuracy_on_the_real_myo_dataset(myo_records) -> None:
    cfg = WindowConfig()
    ws = labelled_windows(myo_records, cfg)
    # every segment is one label and lies in one record: whole segments go to the test side
    for g in np.unique(ws.groups):
        assert len(set(ws.labels[ws.groups == g])) == 1
        assert len(set(ws.record[ws.groups == g])) == 1
    s = cross_validate(myo_records, cfg, n_splits=5, seed=0)
    assert s.classes == ("fist", "rest", "wave_in", "wave_out")
    assert s.n == len(ws.labels) and sum(map(sum, s.confusion)) == s.n
    assert s.accuracy >= CV_FLOOR, s.to_dict()
    for c, floor in CLASS_FLOOR.items():
        assert s.per_class[c] >= floor, (c, s.to_dict())
    # chance is the majority class (rest): the classifier must beat it by far
    assert s.accuracy > np.mean(ws.labels == "rest") + 0.3


def test_windows_never_straddle_a_label_change(myo_records) -> None:
    rec = myo_records[3]  # fist: rest and fist alternate every 5 s
    ws = labelled_windows([rec], WindowConfig())
    w = WindowConfig().window
    for e, lab in zip(ws.end, ws.labels, strict=True):
        assert set(rec.labels[e - w + 1 : e + 1].tolist()) == {lab}


def test_streaming_equals_batch_and_is_causal(myo_records) -> None:
    model = train(myo_records)
    rec = myo_records[3]
    end, idx, conf = model.classify(rec.x)
    sc = StreamingClassifier(model, DebounceConfig(votes=1, min_fraction=1.0, threshold=0.0))
    got: list[tuple[float, str, float]] = []
    rng = np.random.default_rng(0)
    k = 0
    while k < len(rec.t):  # ragged chunks, as BLE delivers them
        n = int(rng.integers(1, 30))
        sc.push(rec.t[k : k + n], rec.x[k : k + n])
        if sc.last is not None and (not got or got[-1] != sc.last):
            got.append(sc.last)
        k += n
    assert sc.windows == len(idx)
    # the last decision of each chunk matches the batch decision of that window
    for t, pose, c in got:
        j = int(np.flatnonzero(rec.t[end] == t)[0])
        assert pose == model.classes[idx[j]] and c == pytest.approx(conf[j])


def test_debounce_one_gesture_one_event() -> None:
    d = GestureDebouncer(DebounceConfig(votes=5, min_fraction=0.6, threshold=0.7, refractory_s=1))
    seq = ["rest"] * 5 + ["fist"] * 60 + ["rest"] * 10 + ["fist"] * 10  # 50 ms windows
    events = [e for k, p in enumerate(seq) if (e := d.push(0.05 * k, p, 0.9)) is not None]
    assert [e.pose for e in events] == ["fist", "fist"]
    assert events[0].stamp == pytest.approx(0.05 * 7)  # 3 of 5 votes: the third fist window
    # a flicker shorter than the vote never becomes a gesture
    d = GestureDebouncer()
    flick = ["rest", "rest", "wave_in", "rest", "rest", "wave_in", "rest"] * 5
    assert all(d.push(0.05 * k, p, 0.99) is None for k, p in enumerate(flick))
    # below the confidence threshold: nothing
    d = GestureDebouncer(DebounceConfig(threshold=0.8))
    assert all(d.push(0.05 * k, "fist", 0.6) is None for k in range(20))
    # a second gesture inside the refractory period is taken silently
    d = GestureDebouncer(DebounceConfig(refractory_s=1.0))
    seq = ["wave_in"] * 8 + ["wave_out"] * 8  # wave_out wins at 0.55 s < 1 s after wave_in
    events = [e for k, p in enumerate(seq) if (e := d.push(0.05 * k, p, 0.9)) is not None]
    assert [e.pose for e in events] == ["wave_in"] and d.suppressed == 1
    with pytest.raises(ValueError):
        DebounceConfig(min_fraction=0.2)


def test_bad_csv_input_is_refused_with_the_line(tmp_path) -> None:
    p = tmp_path / "x.csv"
    p.write_text("1,2,3,4,5,6,7,8,rest\n1,2,3,4,5,6,7,nan,rest\n")
    with pytest.raises(ValueError, match="line 2: NaN"):
        read_emg_csv(p)
    p.write_text("1,2,3,4,5,6,7,8,0\n")
    with pytest.raises(ValueError, match="needs a label map"):
        read_emg_csv(p)
    p.write_text("1,2,3,4,5,6,7,8,jump\n")
    with pytest.raises(ValueError, match="neither a Myo pose"):
        read_emg_csv(p)
    p.write_text("1,2,3,4,5,6,7,8,rest\n1,2,3,rest\n")
    with pytest.raises(ValueError, match="line 2 has 4 columns"):
        read_emg_csv(p)
    with pytest.raises(ValueError, match="not a Myo pose"):
        parse_label_map("0=jump")
    # header form with a time column; unmapped numbers mark rows unlabelled
    p.write_text(
        "time,e1,e2,e3,e4,e5,e6,e7,e8,label\n0.0,1,2,3,4,5,6,7,8,3\n0.005,1,2,3,4,5,6,7,8,0\n"
    )
    r = read_emg_csv(p, parse_label_map("0=rest"))
    assert r.labels is not None and r.labels.tolist() == ["", "rest"] and r.t[1] == 0.005


def test_the_dataset_layout_reads_as_documented() -> None:
    r = read_emg_csv(DATA / "1.txt", parse_label_map(LABELS))
    assert r.x.shape[1] == 8 and r.x.min() >= -128 and r.x.max() <= 127
    assert r.labels is not None and set(r.labels.tolist()) == {"rest", "wave_in"}
    assert r.fs == pytest.approx(200.0)
    # labels alternate every 5 s (1000 samples at 200 Hz)
    changes = np.flatnonzero(r.labels[1:] != r.labels[:-1]) + 1
    assert np.all(np.abs(np.diff(changes) - 1000) < 60)
    assert isinstance(r, EmgRecording)
