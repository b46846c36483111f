"""Raw EMG sources: C3D and CSV replay, and a synthetic biceps/triceps generator.

Every source yields raw samples in time order through :meth:`EmgSource.read_until`: the samples
with time stamps in (last read time, t], as ``(t (n,), x (n, ch))``. Time is in seconds from
the source's first sample; values in the source's units (C3D/CSV: V; Myo: int8 counts).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy import signal

FloatArray = NDArray[np.float64]


class EmgSource:
    """Base of a sampled EMG stream. Subclasses set channels, fs, units and fill ``_t``/``_x``
    (array-backed sources) or override :meth:`read_until`."""

    channels: tuple[str, ...] = ()
    fs: float = 0.0
    units: str = "V"

    def __init__(self) -> None:
        self._t: FloatArray = np.zeros(0)
        self._x: FloatArray = np.zeros((0, 0))
        self._i = 0

    def read_until(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Samples with stamp <= t (s) not yet read: (times (n,), samples (n, ch))."""
        j = int(np.searchsorted(self._t, t, side="right"))
        j = max(j, self._i)
        out = self._t[self._i : j], self._x[self._i : j]
        self._i = j
        return out

    def rewind(self) -> None:
        """Start again from the first sample."""
        self._i = 0

    @property
    def duration(self) -> float:
        """Time of the last sample (s)."""
        return float(self._t[-1]) if self._t.size else 0.0

    @property
    def finished(self) -> bool:
        return self._i >= self._t.size

    def all_samples(self) -> tuple[FloatArray, FloatArray]:
        """The whole record (times, samples) without moving the read cursor."""
        return self._t, self._x


def match_channel(labels: Sequence[str], name: str) -> int:
    """Index of channel ``name`` in ``labels``: exact label, or the part after / before the last
    '.' (C3D labels like ``Biceps.EMG4`` match ``EMG4`` and ``Biceps``). Case-insensitive."""
    n = name.strip().lower()
    for i, lab in enumerate(labels):
        lab_l = lab.strip().lower()
        if lab_l == n or lab_l.split(".")[-1] == n or lab_l.split(".")[0] == n:
            return i
    raise KeyError(f"channel {name!r} not among {list(labels)}")


class C3dEmgSource(EmgSource):
    """Replay analog channels of a C3D file (ezc3d). Time 0 = first analog frame.

    path: .c3d file. channels: names matched with :func:`match_channel` (default the
    pyomeca recording's biceps/triceps ``("EMG4", "EMG5")``).
    """

    def __init__(self, path: str | Path, channels: Sequence[str] = ("EMG4", "EMG5")) -> None:
        super().__init__()
        import ezc3d

        c = ezc3d.c3d(str(path))
        labels = list(c["parameters"]["ANALOG"]["LABELS"]["value"])
        self.fs = float(c["parameters"]["ANALOG"]["RATE"]["value"][0])
        idx = [match_channel(labels, ch) for ch in channels]
        analogs = np.asarray(c["data"]["analogs"][0], dtype=float)
        self._x = analogs[idx].T.copy()
        self._t = np.arange(self._x.shape[0]) / self.fs
        self.channels = tuple(labels[i] for i in idx)
        units = c["parameters"]["ANALOG"].get("UNITS", {}).get("value", ["V"])
        self.units = str(units[idx[0]]) if len(units) > idx[0] else "V"


class CsvEmgSource(EmgSource):
    """Replay EMG columns of a CSV file with a header row and a time column (s).

    fs is estimated from the median time step. Time is shifted so the first sample is t = 0.
    """

    def __init__(
        self,
        path: str | Path,
        channels: Sequence[str],
        time_column: str = "Time",
        units: str = "V",
    ) -> None:
        super().__init__()
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        header = [h.strip() for h in rows[0]]
        data = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float)
        ti = match_channel(header, time_column)
        idx = [match_channel(header, ch) for ch in channels]
        t = data[:, ti]
        self._t = t - t[0]
        self._x = data[:, idx].copy()
        self.fs = float(1.0 / np.median(np.diff(t)))
        self.channels = tuple(header[i] for i in idx)
        self.units = units


@dataclass(frozen=True, kw_only=True, slots=True)
class Phase:
    """A scripted interval of constant target activations (normalized, 0..1)."""

    duration: float
    biceps: float
    triceps: float
    label: str = ""


DEFAULT_SCRIPT: tuple[Phase, ...] = (
    Phase(duration=1.0, biceps=0.0, triceps=0.0, label="rest"),
    Phase(duration=1.0, biceps=1.0, triceps=0.05, label="mvc_biceps"),
    Phase(duration=1.0, biceps=0.05, triceps=1.0, label="mvc_triceps"),
    Phase(duration=1.0, biceps=0.0, triceps=0.0, label="rest"),
    Phase(duration=1.5, biceps=0.5, triceps=0.05, label="biceps_alone"),
    Phase(duration=1.0, biceps=0.0, triceps=0.0, label="rest"),
    Phase(duration=1.5, biceps=0.05, triceps=0.5, label="triceps_alone"),
    Phase(duration=1.0, biceps=0.0, triceps=0.0, label="rest"),
    Phase(duration=2.0, biceps=0.6, triceps=0.6, label="cocontraction"),
    Phase(duration=1.0, biceps=0.0, triceps=0.0, label="rest"),
)
"""Calibration (rest, MVC per muscle) followed by single-muscle and co-contraction tasks."""


class SyntheticEmgSource(EmgSource):
    """Biceps/triceps sEMG with scripted activations and known ground truth.

    Model (band-limited stochastic EMG, amplitude-modulated filtered Gaussian noise; De Luca
    1979, Hogan & Mann 1980): x_m(t) = sigma_mvc * a_m(t) * n_m(t) + sigma_noise * w_m(t)
    [+ hum], where n_m is unit-variance white Gaussian noise band-passed 20-450 Hz (4th-order
    Butterworth; a surface-EMG spectrum), w_m white measurement noise and hum a powerline
    sinusoid (hum_hz, hum_amplitude). a_m(t) is piecewise constant per :class:`Phase` joined by
    raised-cosine ramps of ``ramp_s``; :meth:`activation` returns it (ground truth).
    fs: 1000-2000 Hz typical. Units: V (sigma_mvc default 0.5 mV).
    """

    def __init__(
        self,
        script: Sequence[Phase] = DEFAULT_SCRIPT,
        *,
        fs: float = 2000.0,
        sigma_mvc: float = 5e-4,
        sigma_noise: float = 5e-6,
        hum_hz: float = 50.0,
        hum_amplitude: float = 0.0,
        ramp_s: float = 0.1,
        seed: int = 0,
    ) -> None:
        super().__init__()
        self.fs = fs
        self.channels = ("biceps", "triceps")
        self.units = "V"
        self.script = tuple(script)
        self.ramp_s = ramp_s
        edges = np.cumsum([0.0, *(p.duration for p in self.script)])
        self._edges = edges
        n = int(round(edges[-1] * fs))
        self._t = np.arange(n) / fs
        rng = np.random.default_rng(seed)
        sos = signal.butter(4, [20.0, min(450.0, 0.45 * fs)], "bandpass", fs=fs, output="sos")
        carrier = signal.sosfilt(sos, rng.standard_normal((n + 2000, 2)), axis=0)[2000:]
        carrier /= carrier.std(axis=0)
        a = self.activation(self._t)
        x = sigma_mvc * a * carrier + sigma_noise * rng.standard_normal((n, 2))
        if hum_amplitude:
            x += hum_amplitude * np.sin(2 * np.pi * hum_hz * self._t)[:, None]
        self._x = x

    def activation(self, t: FloatArray | float) -> FloatArray:
        """Ground-truth normalized activations (n, 2) = (biceps, triceps) at times t (s)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        levels = np.array([[p.biceps, p.triceps] for p in self.script])
        k = np.clip(np.searchsorted(self._edges, t, side="right") - 1, 0, len(self.script) - 1)
        out = levels[k].copy()
        # raised-cosine blend from the previous level over ramp_s after each edge
        dt = t - self._edges[k]
        prev = levels[np.maximum(k - 1, 0)]
        w = np.clip(dt / self.ramp_s, 0.0, 1.0) if self.ramp_s > 0 else np.ones_like(dt)
        w = 0.5 - 0.5 * np.cos(np.pi * w)
        blend = (k > 0)[:, None]
        out = np.where(blend, prev + (out - prev) * w[:, None], out)
        return out

    def phase_windows(self, label: str) -> list[tuple[float, float]]:
        """(t0, t1) s of the phases with this label."""
        return [
            (float(self._edges[i]), float(self._edges[i + 1]))
            for i, p in enumerate(self.script)
            if p.label == label
        ]
