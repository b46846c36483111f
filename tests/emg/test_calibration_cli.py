"""MVC calibration (JSON) and the run_emg backend on the real recording."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from _emg_data import C3D, KTK_CSV

from devices.emg.calibration import EmgCalibration, calibrate_emg
from devices.emg.emg_cli import run_emg
from devices.emg.sources import SyntheticEmgSource


def test_calibrate_emg_on_synthetic_and_json_roundtrip(tmp_path) -> None:
    """Normalized envelope during a scripted 0.5 activation ~ 0.5 (linear envelope model)."""
    src = SyntheticEmgSource()
    cal = calibrate_emg(src, (0.5, 1.0), [(1.4, 2.0), (2.4, 3.0)], out=tmp_path / "cal.json")
    back = EmgCalibration.load(tmp_path / "cal.json")
    assert back == cal
    assert all(m > 10 * r for r, m in zip(cal.rest, cal.mvc, strict=True))
    from devices.emg.processing import EnvelopeConfig, causal_envelope

    _, x = src.all_samples()
    a = cal.normalize(causal_envelope(x, EnvelopeConfig(fs=src.fs)))
    w = src.phase_windows("biceps_alone")[0]
    sel = slice(int((w[0] + 0.4) * src.fs), int(w[1] * src.fs))
    assert float(np.mean(a[sel, 0])) == pytest.approx(0.5, abs=0.1)


def test_calibration_validation() -> None:
    with pytest.raises(ValueError):
        EmgCalibration(("b",), (1.0,), (0.5,))


def test_run_emg_writes_per_sample_rows(tmp_path) -> None:
    out = tmp_path / "stiffness.csv"
    s = run_emg(C3D, ("EMG4", "EMG5"), out=out)
    assert s["filter"] == "causal (sosfilt)" and s["delay_s"] > 0.03
    assert s["n_samples"] == 11600 and s["stiffness_mode"] == "simple"
    rows = list(csv.reader(open(out)))
    assert rows[0][:6] == ["t", "env_biceps", "env_triceps", "a_biceps", "a_triceps", "a_cc"]
    assert len(rows) == 11601
    acc = np.array([float(r[5]) for r in rows[1:]])
    assert np.all((acc >= 0) & (acc <= 1))
    z = run_emg(C3D, ("Biceps", "Triceps"), out=None, zero_phase=True)
    assert z["filter"].startswith("zero-phase") and z["delay_s"] == 0.0


def test_run_emg_full_model_and_csv_source() -> None:
    s = run_emg(C3D, out=None, kinematics=True)
    assert s["stiffness_mode"].startswith("full")
    assert np.isfinite(s["stiffness_eig_max"])
    c = run_emg(KTK_CSV, ("BicepsBrachiiR", "BicepsBrachiiR"), out=None)
    assert c["n_samples"] > 6000
