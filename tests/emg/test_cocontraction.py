"""a_cc = min(a_BB, a_TB) on real and synthetic EMG."""

from __future__ import annotations

import numpy as np
from _emg_data import C3D
from hypothesis import given
from hypothesis import strategies as st
from scipy import signal

from devices.emg.cocontraction import cocontraction_index
from devices.emg.device import EmgReplay, EmgSynthetic
from devices.emg.sources import C3dEmgSource


@given(st.floats(-5, 5) | st.just(float("nan")), st.floats(-5, 5) | st.just(float("nan")))
def test_acc_bounded_and_below_each_activation(a: float, b: float) -> None:
    c = float(cocontraction_index(a, b))
    assert 0.0 <= c <= 1.0
    assert c <= np.clip(np.nan_to_num(a), 0, 1) + 1e-12
    assert c <= np.clip(np.nan_to_num(b), 0, 1) + 1e-12


def _rms_activation(x: np.ndarray, fs: float, win_s: float = 0.1) -> np.ndarray:
    """Independent burst detector: moving RMS of the 20-450 Hz signal, rest-subtracted and
    normalized by its 99.5th percentile (not the device's envelope pipeline)."""
    sos = signal.butter(4, [20, 450], "bandpass", fs=fs, output="sos")
    y = signal.sosfiltfilt(sos, x, axis=0)
    n = int(win_s * fs)
    k = np.ones(n) / n
    rms = np.sqrt(np.column_stack([np.convolve(y[:, i] ** 2, k, "same") for i in range(2)]))
    rest = np.percentile(rms, 5, axis=0)
    return np.clip((rms - rest) / (np.percentile(rms, 99.5, axis=0) - rest), 0, 1)


def test_real_recording_acc_rises_in_cocontraction_and_stays_low_alone() -> None:
    """On the pyomeca recording: windows where both muscles burst (RMS detector) show a
    larger a_cc from the causal device pipeline than windows where one muscle works alone."""
    src = C3dEmgSource(C3D)
    t, x = src.all_samples()
    ref = _rms_activation(x, src.fs)
    dev = EmgReplay(str(C3D))
    acc, tt = [], []
    for k in range(int(src.duration * 100) + 1):
        if dev.poll(k / 100):
            acc.append(dev.last_a_cc)
            tt.append(k / 100)
    acc = np.array(acc)
    assert np.all((acc >= 0) & (acc <= 1))
    # reference activation at the tick, shifted by the reported causal delay
    idx = np.clip(((np.array(tt) - dev.delay_s) * src.fs).astype(int), 0, len(t) - 1)
    rb, rt = ref[idx, 0], ref[idx, 1]
    co = (rb > 0.1) & (rt > 0.1)
    alone = ((rb > 0.4) & (rt < 0.05)) | ((rt > 0.4) & (rb < 0.05))
    assert co.sum() >= 20 and alone.sum() >= 20  # >= 0.2 s of each in the record
    assert acc[co].mean() > 2.0 * acc[alone].mean()
    assert np.median(acc[alone]) < 0.1


def test_synthetic_ground_truth_phases() -> None:
    """Scripted phases: co-contraction 0.6/0.6 -> a_cc high; one muscle at 0.5 -> low."""
    dev = EmgSynthetic()
    src = dev.source
    acc = {}
    for k in range(int(src.duration * 100)):
        dev.poll(k / 100)
        acc[k] = dev.last_a_cc

    def mean_in(label: str) -> float:
        w = src.phase_windows(label)[0]
        return float(np.mean([acc[k] for k in range(int((w[0] + 0.4) * 100), int(w[1] * 100))]))

    truth = src.activation(np.array([src.phase_windows("cocontraction")[0][0] + 1.0]))[0]
    assert truth.min() == 0.6
    assert mean_in("cocontraction") > 0.35
    assert mean_in("biceps_alone") < 0.1
    assert mean_in("triceps_alone") < 0.1
