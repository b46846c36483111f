"""sEMG envelope extraction: band-pass, full-wave rectification, low-pass (scipy.signal).

Pipeline (per channel), the standard linear envelope (De Luca 1997; Merletti & Parker 2004)::

    x  --band-pass 20-450 Hz (Butterworth, sos)-->  |.| (full-wave rectify)  --low-pass f_c-->  e

* The band-pass is used only when the sampling rate allows it: the upper edge is
  ``min(450 Hz, 0.45 fs)``; when that falls below ~2x the lower edge (e.g. the Myo at 200 Hz)
  only a 20 Hz high-pass is applied.
* :class:`CausalEnvelope` runs ``sosfilt`` with carried state (block by block, any block size):
  this is what live devices use. Its delay is reported by :func:`envelope_group_delay`.
* :func:`zero_phase_envelope` runs ``sosfiltfilt`` (forward-backward, zero phase, squared
  magnitude response): offline analysis only, it needs the whole record.

Bad samples (NaN, Inf, saturation, flat dropout) are handled by :func:`sanitize_block` before the
filters: they are replaced by 0 (no EMG power) and counted, so the filter state never becomes
non-finite.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import signal

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True, slots=True)
class EnvelopeConfig:
    """Envelope filter parameters.

    fs: sampling rate (Hz, > 0). band: band-pass edges (Hz), default (20, 450).
    band_order: Butterworth order of each band-pass edge (the sos has 2x this order).
    lowpass_hz: envelope low-pass cut-off f_c (Hz), default 5 Hz (range used for tele-impedance:
    2-6 Hz). lowpass_order: Butterworth order of the envelope low-pass (default 2).
    """

    fs: float
    band: tuple[float, float] = (20.0, 450.0)
    band_order: int = 4
    lowpass_hz: float = 5.0
    lowpass_order: int = 2

    def __post_init__(self) -> None:
        if not self.fs > 0:
            raise ValueError("fs must be > 0 Hz")
        if not 0 < self.lowpass_hz < self.fs / 2:
            raise ValueError("lowpass_hz must be in (0, fs/2)")
        if self.band[0] <= 0 or self.band[1] <= self.band[0]:
            raise ValueError("band must be (low, high) with 0 < low < high")

    @property
    def effective_band(self) -> tuple[float, float | None]:
        """(low, high) Hz actually used; high is None when only a high-pass fits below Nyquist."""
        high = min(self.band[1], 0.45 * self.fs)
        if high < 2.0 * self.band[0]:
            return (self.band[0], None)
        return (self.band[0], high)


@dataclass(frozen=True, slots=True)
class EnvelopeFilters:
    """Second-order sections of the two stages."""

    band_sos: FloatArray
    low_sos: FloatArray
    config: EnvelopeConfig


def design_filters(config: EnvelopeConfig) -> EnvelopeFilters:
    """Butterworth band-pass (or high-pass) and envelope low-pass, as sos."""
    lo, hi = config.effective_band
    if hi is None:
        band = signal.butter(config.band_order, lo, "highpass", fs=config.fs, output="sos")
    else:
        band = signal.butter(config.band_order, [lo, hi], "bandpass", fs=config.fs, output="sos")
    low = signal.butter(
        config.lowpass_order, config.lowpass_hz, "lowpass", fs=config.fs, output="sos"
    )
    return EnvelopeFilters(np.asarray(band), np.asarray(low), config)


def _sos_group_delay(sos: FloatArray, freqs_hz: FloatArray, fs: float) -> FloatArray:
    """Group delay (s) of a cascade of sections at ``freqs_hz``: sum of the sections' delays."""
    total = np.zeros_like(freqs_hz, dtype=float)
    for sec in sos:
        _, gd = signal.group_delay((sec[:3], sec[3:]), w=freqs_hz, fs=fs)
        total += gd
    return total / fs


@dataclass(frozen=True, slots=True)
class DelayReport:
    """Delay of the causal envelope (s).

    lowpass_s: mean group delay of the envelope low-pass over [0, f_c/2] (the envelope band,
    where the activation changes live). bandpass_s: mean group delay of the band-pass over the
    dominant sEMG band 50-150 Hz (it delays the carrier, hence the envelope, too).
    total_s: their sum — the lag of the causal envelope behind the zero-phase one.
    """

    lowpass_s: float
    bandpass_s: float

    @property
    def total_s(self) -> float:
        return self.lowpass_s + self.bandpass_s


def envelope_group_delay(config: EnvelopeConfig) -> DelayReport:
    """Group delay of :class:`CausalEnvelope` computed with ``scipy.signal.group_delay``.

    The delay of a cascade is the sum of the stages' delays. For the default 2nd-order 5 Hz
    low-pass the DC group delay is sqrt(2)/(2 pi f_c) = 45 ms.
    """
    f = design_filters(config)
    f_env = np.linspace(0.0, config.lowpass_hz / 2, 32)
    lo, hi = config.effective_band
    top = 150.0 if hi is None else min(150.0, hi)
    f_carrier = np.linspace(max(50.0, lo * 1.5), max(top, lo * 1.6), 32)
    lp = float(np.mean(_sos_group_delay(f.low_sos, f_env, config.fs)))
    bp = float(np.mean(_sos_group_delay(f.band_sos, f_carrier, config.fs)))
    return DelayReport(lowpass_s=lp, bandpass_s=bp)


@dataclass(frozen=True, kw_only=True, slots=True)
class SanitizeConfig:
    """Bad-sample rules (raw units of the source).

    saturation: |x| >= this is clipped ADC output (None: no check). flat_run: this many
    consecutive identical samples on a channel count as a dropout (0 disables).
    """

    saturation: float | None = None
    flat_run: int = 20


@dataclass(slots=True)
class SanitizeStats:
    """Per-reason counts of replaced samples."""

    counts: dict[str, int] = field(default_factory=dict)

    def add(self, reason: str, n: int) -> None:
        if n:
            self.counts[reason] = self.counts.get(reason, 0) + int(n)


def sanitize_block(
    x: FloatArray,
    cfg: SanitizeConfig,
    stats: SanitizeStats,
    last: FloatArray | None = None,
    run: NDArray[np.int64] | None = None,
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.int64]]:
    """Replace bad samples by 0 and count them.

    x: (n, ch) raw block. last/run: per-channel last value and current identical-run length
    carried between blocks (None at start). Returns (clean block, new last, mask of bad samples
    (n, ch), new run). NaN/Inf -> "nonfinite", |x| >= saturation -> "saturated",
    identical runs longer than ``flat_run`` -> "flat" (only the samples past the run length).
    """
    x = np.array(x, dtype=float, copy=True)
    if x.ndim == 1:
        x = x[:, None]
    n, ch = x.shape
    bad = ~np.isfinite(x)
    stats.add("nonfinite", int(bad.sum()))
    if cfg.saturation is not None:
        with np.errstate(invalid="ignore"):
            sat = np.abs(x) >= cfg.saturation
        sat &= ~bad
        stats.add("saturated", int(sat.sum()))
        bad |= sat
    if last is None:
        last = np.full(ch, np.nan)
    if run is None:
        run = np.zeros(ch, dtype=np.int64)
    run = run.copy()
    new_last = x[-1].copy() if n else last
    if cfg.flat_run > 0 and n:
        eq = np.empty((n, ch), dtype=bool)
        eq[0] = x[0] == last
        eq[1:] = x[1:] == x[:-1]
        c = np.cumsum(eq, axis=0)
        base = np.maximum.accumulate(np.where(~eq, c, 0), axis=0)
        has_reset = np.maximum.accumulate(~eq, axis=0)
        r = np.where(has_reset, c - base, run[None, :] + c)
        run = r[-1].astype(np.int64)
        flat = (r >= cfg.flat_run) & ~bad
        stats.add("flat", int(flat.sum()))
        bad |= flat
    x[bad] = 0.0
    return x, new_last, bad, run


class CausalEnvelope:
    """Streaming (causal) linear envelope, any block size, state carried between calls.

    ``process(block)`` with block (n, ch) in raw units returns the (n, ch) envelope in the same
    units (rectified-and-smoothed amplitude). Causal: output at sample k depends only on
    samples <= k. Delay: :attr:`delay` (see :func:`envelope_group_delay`).
    """

    def __init__(
        self,
        config: EnvelopeConfig,
        n_channels: int,
        sanitize: SanitizeConfig | None = None,
    ) -> None:
        self.config = config
        self.filters = design_filters(config)
        self.n_channels = n_channels
        self.sanitize_config = sanitize or SanitizeConfig()
        self.stats = SanitizeStats()
        self._zb = np.zeros((self.filters.band_sos.shape[0], 2, n_channels))
        self._zl = np.zeros((self.filters.low_sos.shape[0], 2, n_channels))
        self._last: FloatArray | None = None
        self._run: NDArray[np.int64] | None = None
        self.delay = envelope_group_delay(config)
        self.zero_phase = False

    def process(self, block: FloatArray) -> FloatArray:
        """Envelope of the next ``block`` (n, ch) of raw samples."""
        x = np.asarray(block, dtype=float)
        if x.ndim == 1:
            x = x[:, None]
        if x.shape[0] == 0:
            return np.zeros((0, self.n_channels))
        if x.shape[1] != self.n_channels:
            raise ValueError(f"expected {self.n_channels} channels, got {x.shape[1]}")
        x, self._last, _, self._run = sanitize_block(
            x, self.sanitize_config, self.stats, self._last, self._run
        )
        y, self._zb = signal.sosfilt(self.filters.band_sos, x, axis=0, zi=self._zb)
        y, self._zl = signal.sosfilt(self.filters.low_sos, np.abs(y), axis=0, zi=self._zl)
        # The rectified signal is >= 0; the 2nd-order low-pass can undershoot slightly.
        return np.maximum(y, 0.0)


def causal_envelope(x: FloatArray, config: EnvelopeConfig) -> FloatArray:
    """Whole-record causal envelope (same filters as :class:`CausalEnvelope`)."""
    x = np.asarray(x, dtype=float)
    proc = CausalEnvelope(config, 1 if x.ndim == 1 else x.shape[1])
    y = proc.process(x)
    return y[:, 0] if x.ndim == 1 else y


def zero_phase_envelope(x: FloatArray, config: EnvelopeConfig) -> FloatArray:
    """Offline ZERO-PHASE envelope (``sosfiltfilt`` on both stages): no delay, not causal.

    Bad samples are zeroed as in the causal path. x: (n,) or (n, ch).
    """
    x = np.asarray(x, dtype=float)
    one = x.ndim == 1
    xx = x[:, None] if one else x
    xx, *_ = sanitize_block(xx, SanitizeConfig(), SanitizeStats())
    f = design_filters(config)
    y = signal.sosfiltfilt(f.band_sos, xx, axis=0)
    y = np.maximum(signal.sosfiltfilt(f.low_sos, np.abs(y), axis=0), 0.0)
    return y[:, 0] if one else y
