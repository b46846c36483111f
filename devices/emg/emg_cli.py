"""Backend of ``hitl emg FILE --channels BICEPS,TRICEPS [--out stiffness.csv]``.

Runs the envelope -> a_cc -> stiffness pipeline over a recording and writes one CSV row per
raw sample: ``t, env_biceps, env_triceps, a_biceps, a_triceps, a_cc, K_xx, K_xy, K_xz, K_yy,
K_yz, K_zz`` (envelopes in the file's units, activations dimensionless, K in N/m, Σ_S).
Stiffness: the simple mode, or the full Eq. 4.4 model on the C3D's own markers (IK at the
marker rate, held between marker frames) when ``kinematics=True``. The filter is the causal
one (as live) unless ``zero_phase=True``; the summary says which and the causal delay.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from devices.emg.calibration import EmgCalibration
from devices.emg.cocontraction import cocontraction_index
from devices.emg.device import self_calibration
from devices.emg.processing import (
    EnvelopeConfig,
    causal_envelope,
    envelope_group_delay,
    zero_phase_envelope,
)
from devices.emg.sources import C3dEmgSource, CsvEmgSource, EmgSource
from devices.emg.stiffness import FullStiffnessModel, simple_stiffness


def run_emg(
    path: str | Path,
    channels: Sequence[str] = ("EMG4", "EMG5"),
    out: str | Path | None = "stiffness.csv",
    kinematics: bool = False,
    zero_phase: bool = False,
    calibration: str | Path | EmgCalibration | None = None,
) -> dict[str, Any]:
    """Process a C3D/CSV recording; write the per-sample CSV (unless out is None); return
    summary stats (n_samples, fs, filter, delay_s, a_cc mean/max, stiffness eigenvalue
    range, stiffness_mode)."""
    path = Path(path)
    src: EmgSource = (
        C3dEmgSource(path, channels)
        if path.suffix.lower() == ".c3d"
        else CsvEmgSource(path, channels)
    )
    if len(src.channels) != 2:
        raise ValueError("need two channels: biceps, triceps")
    t, x = src.all_samples()
    cfg = EnvelopeConfig(fs=src.fs)
    env = zero_phase_envelope(x, cfg) if zero_phase else causal_envelope(x, cfg)
    if isinstance(calibration, EmgCalibration):
        cal = calibration
    elif calibration is not None:
        cal = EmgCalibration.load(calibration)
    else:
        cal = self_calibration(src, cfg)
    act = cal.normalize(env)
    acc = cocontraction_index(act[:, 0], act[:, 1])
    K = np.empty((len(t), 3, 3))
    mode = "simple"
    if kinematics:
        if path.suffix.lower() != ".c3d":
            raise ValueError("kinematics=True needs a C3D with upper-limb markers")
        from devices.emg.arm_model import arm_from_markers, load_c3d_markers

        pts, mfs = load_c3d_markers(str(path))
        fit = arm_from_markers(pts, mfs)
        model = FullStiffnessModel(fit.arm)
        frame = np.minimum((t * mfs).astype(int), len(fit.q) - 1)
        K_unit = np.array([model.endpoint_stiffness(q, 1.0) for q in fit.q])
        K[:] = acc[:, None, None] * K_unit[frame]  # Eq. 4.4 is linear in a_cc
        mode = "full (Eq. 4.4, IK on markers)"
    else:
        for i, a in enumerate(acc):
            K[i] = simple_stiffness(float(a))
    if out is not None:
        with open(out, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(
                [
                    "t",
                    "env_biceps",
                    "env_triceps",
                    "a_biceps",
                    "a_triceps",
                    "a_cc",
                    "K_xx",
                    "K_xy",
                    "K_xz",
                    "K_yy",
                    "K_yz",
                    "K_zz",
                ]
            )
            iu = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
            for i in range(len(t)):
                w.writerow(
                    [
                        f"{t[i]:.6f}",
                        f"{env[i, 0]:.6e}",
                        f"{env[i, 1]:.6e}",
                        f"{act[i, 0]:.5f}",
                        f"{act[i, 1]:.5f}",
                        f"{acc[i]:.5f}",
                        *(f"{K[i][a, b]:.3f}" for a, b in iu),
                    ]
                )
    eig = np.linalg.eigvalsh(K)
    delay = envelope_group_delay(cfg).total_s
    return {
        "n_samples": int(len(t)),
        "fs": src.fs,
        "channels": src.channels,
        "filter": "zero-phase (sosfiltfilt)" if zero_phase else "causal (sosfilt)",
        "delay_s": 0.0 if zero_phase else delay,
        "a_cc_mean": float(acc.mean()),
        "a_cc_max": float(acc.max()),
        "stiffness_eig_min": float(eig.min()),
        "stiffness_eig_max": float(eig.max()),
        "stiffness_mode": mode,
        "out": str(out) if out is not None else None,
    }
