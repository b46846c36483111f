"""Causal per-sample filters (pure NumPy in the loop; SciPy only designs the coefficients)."""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import butter

from devices.mocap.trial import FloatArray


class FilteredDerivative:
    """Causal "dirty" derivative y = s / (τ s + 1) · x, τ = 1 / (2π f_c) (backward Euler).

    y_k = (τ y_{k−1} + x_k − x_{k−1}) / (τ + Δt_k): first-order low-pass of the derivative with
    cutoff ``cutoff_hz``; handles an uneven Δt. Units: those of x per second. The first sample
    gives 0.
    """

    def __init__(self, cutoff_hz: float, shape: tuple[int, ...] = (2,)) -> None:
        if cutoff_hz <= 0:
            raise ValueError("cutoff_hz must be > 0")
        self.tau = 1.0 / (2.0 * math.pi * cutoff_hz)
        self._x: FloatArray | None = None
        self._t = 0.0
        self._y = np.zeros(shape)

    def reset(self) -> None:
        self._x = None
        self._y = np.zeros_like(self._y)

    def update(self, t: float, x: FloatArray) -> FloatArray:
        if self._x is None:
            self._x, self._t = np.array(x, dtype=float), t
            return self._y.copy()
        dt = t - self._t
        if dt <= 0:
            return self._y.copy()
        self._y = (self.tau * self._y + (x - self._x)) / (self.tau + dt)
        self._x, self._t = np.array(x, dtype=float), t
        return self._y.copy()


class CausalSecondDerivative:
    """Filtered second derivative of a signal sampled at ``rate`` Hz (m/s² for m).

    A 2nd-order Butterworth low-pass (``cutoff_hz``, designed with scipy.signal.butter,
    run per sample in transposed direct form II) followed by the backward second difference
    (x_k − 2 x_{k−1} + x_{k−2}) / Δt². Group delay ≈ 0.23/f_c + Δt s (≈ 40 ms at 8 Hz, 80 Hz).
    """

    def __init__(self, rate: float, cutoff_hz: float, shape: tuple[int, ...] = (3,)) -> None:
        b, a = butter(2, cutoff_hz, fs=rate)
        self.b = [float(v) for v in b]
        self.a = [float(v) for v in a]
        self.dt = 1.0 / rate
        self._z1: FloatArray | None = None
        self._z2 = np.zeros(shape)
        self._hist: list[FloatArray] = []

    def update(self, x: FloatArray) -> FloatArray:
        x = np.asarray(x, dtype=float)
        b0, b1, b2 = self.b
        _, a1, a2 = self.a
        if self._z1 is None:  # start at rest on the first sample (no start-up transient)
            self._z1 = x * (1.0 - b0)
            self._z2 = x * (b2 - a2)
        y = b0 * x + self._z1
        self._z1 = b1 * x - a1 * y + self._z2
        self._z2 = b2 * x - a2 * y
        self._hist.append(y)
        if len(self._hist) > 3:
            self._hist.pop(0)
        if len(self._hist) < 3:
            return np.zeros_like(x)
        y0, y1, y2 = self._hist
        return (y2 - 2.0 * y1 + y0) / (self.dt * self.dt)
