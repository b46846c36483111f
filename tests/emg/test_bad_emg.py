"""Bad EMG (saturation, flat dropout, NaN, Inf) never crashes the device; output stays SPD."""

from __future__ import annotations

import numpy as np
from _emg_data import C3D

from devices.emg.calibration import EmgCalibration
from devices.emg.device import EmgDevice
from devices.emg.processing import SanitizeConfig
from devices.emg.sources import C3dEmgSource


class _ArrayReader:
    def __init__(self, t: np.ndarray, x: np.ndarray) -> None:
        self.t, self.x, self.i = t, x, 0

    def read_until(self, t: float):
        j = int(np.searchsorted(self.t, t, side="right"))
        out = self.t[self.i : j], self.x[self.i : j]
        self.i = j
        return out


def test_corrupted_real_emg_is_counted_and_output_valid() -> None:
    src = C3dEmgSource(C3D)
    t, x = src.all_samples()
    x = x.copy()
    x[1000:1100, 0] = np.nan  # NaN burst
    x[2000:2010, 1] = np.inf  # Inf
    x[3000:3050, 0] = 5e-3  # saturated ADC (|x| >= 5 mV)
    x[4000:4600, :] = 0.0  # cable dropout: flat zeros
    x[5000, 1] = -np.inf
    cal = EmgCalibration(("b", "t"), (3e-6, 3e-6), (1.7e-4, 7e-5))
    dev = EmgDevice(_ArrayReader(t, x), src.fs, cal, sanitize=SanitizeConfig(saturation=5e-3))
    outs = []
    for k in range(int(src.duration * 100) + 1):
        outs += dev.poll(k / 100)
    assert len(outs) >= 580
    assert dev.rejected["emg_nonfinite"] == 100 + 10 + 1
    assert dev.rejected["emg_saturated"] == 50
    assert dev.rejected["emg_flat"] > 1000  # 600 x 2 channels minus the run-length allowance
    for o in outs:
        K = o.command.stiffness
        assert np.all(np.isfinite(K)) and np.allclose(K, K.T)
        assert np.linalg.eigvalsh(K).min() > 0
    assert np.isfinite(dev.last_a_cc) and 0 <= dev.last_a_cc <= 1


def test_all_nan_stream_gives_minimum_stiffness() -> None:
    t = np.arange(2000) / 2000
    x = np.full((2000, 2), np.nan)
    cal = EmgCalibration(("b", "t"), (0.0, 0.0), (1.0, 1.0))
    dev = EmgDevice(_ArrayReader(t, x), 2000.0, cal)
    outs = [o for k in range(100) for o in dev.poll(k / 100)]
    K = outs[-1].command.stiffness[:3, :3]
    np.testing.assert_allclose(K, 100.0 * np.eye(3))  # simple mode, a_cc = 0 -> K_min
