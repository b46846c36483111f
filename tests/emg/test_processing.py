"""Envelope filters on the real pyomeca biceps/triceps recording (2 kHz)."""

from __future__ import annotations

import numpy as np
import pytest
from _emg_data import C3D, KTK_CSV

from devices.emg.processing import (
    CausalEnvelope,
    EnvelopeConfig,
    causal_envelope,
    envelope_group_delay,
    zero_phase_envelope,
)
from devices.emg.sources import C3dEmgSource, CsvEmgSource


def _lag(a: np.ndarray, b: np.ndarray, fs: float, max_lag_s: float = 0.3) -> float:
    """Lag (s) of a behind b maximizing the cross-correlation."""
    a, b = a - a.mean(), b - b.mean()
    lags = np.arange(int(max_lag_s * fs))
    cc = [np.dot(a[k:], b[: len(b) - k]) for k in lags]
    return lags[int(np.argmax(cc))] / fs


@pytest.mark.parametrize("channel", ["EMG4", "EMG5"])
def test_causal_delay_matches_reported_group_delay(channel: str) -> None:
    """Causal envelope lags the zero-phase one by the group delay computed with
    scipy.signal.group_delay (low-pass over the envelope band + band-pass over 50-150 Hz)."""
    src = C3dEmgSource(C3D, (channel,))
    _, x = src.all_samples()
    cfg = EnvelopeConfig(fs=src.fs)
    reported = envelope_group_delay(cfg).total_s
    measured = _lag(causal_envelope(x[:, 0], cfg), zero_phase_envelope(x[:, 0], cfg), src.fs)
    assert 0.03 < reported < 0.08  # 2nd-order 5 Hz: sqrt(2)/(2 pi 5) = 45 ms + band-pass
    assert measured == pytest.approx(reported, abs=0.01)


def test_lowpass_dc_delay_is_butterworth_formula() -> None:
    """2nd-order Butterworth group delay at DC = sqrt(2) / (2 pi f_c)."""
    cfg = EnvelopeConfig(fs=2000.0, lowpass_hz=5.0)
    rep = envelope_group_delay(cfg)
    assert rep.lowpass_s == pytest.approx(np.sqrt(2) / (2 * np.pi * 5.0), rel=0.1)


def test_streaming_equals_whole_record_for_any_block_size() -> None:
    """State is carried: per-block processing equals one pass (causality contract)."""
    src = C3dEmgSource(C3D)
    _, x = src.all_samples()
    cfg = EnvelopeConfig(fs=src.fs)
    whole = causal_envelope(x, cfg)
    for block in (1, 20, 333):
        p = CausalEnvelope(cfg, 2)
        parts = [p.process(x[i : i + block]) for i in range(0, 2000, block)]
        np.testing.assert_allclose(
            np.concatenate(parts)[:2000], whole[:2000], rtol=1e-9, atol=1e-15
        )


def test_causal_output_does_not_depend_on_the_future() -> None:
    src = C3dEmgSource(C3D)
    _, x = src.all_samples()
    cfg = EnvelopeConfig(fs=src.fs)
    y1 = causal_envelope(x[:3000], cfg)
    x2 = x.copy()
    x2[3000:] *= 50.0
    y2 = causal_envelope(x2, cfg)[:3000]
    np.testing.assert_array_equal(y1, y2)


def test_band_fallback_below_nyquist() -> None:
    """At the Myo's 200 Hz the 450 Hz edge is impossible: 20-90 Hz is used (0.45 fs)."""
    assert EnvelopeConfig(fs=200.0).effective_band == (20.0, 90.0)
    assert EnvelopeConfig(fs=2000.0).effective_band == (20.0, 450.0)
    assert EnvelopeConfig(fs=60.0).effective_band == (20.0, None)


def test_csv_source_rate_and_envelope_nonnegative() -> None:
    src = CsvEmgSource(KTK_CSV, ["BicepsBrachiiR"])
    assert 1800 < src.fs < 2000  # ~1.9 kHz recording
    _, x = src.all_samples()
    e = causal_envelope(x, EnvelopeConfig(fs=src.fs))
    assert np.all(e >= 0) and np.all(np.isfinite(e))
