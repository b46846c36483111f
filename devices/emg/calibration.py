"""Per-user MVC calibration of EMG envelopes (rest + maximum voluntary contraction).

Normalized activation of muscle m (dimensionless, clipped to [0, 1])::

    a_m = clip((e_m - e_rest,m) / (e_MVC,m - e_rest,m), 0, 1)

with e the envelope (same filter as the live pipeline), e_rest the mean envelope over a rest
window and e_MVC the peak (99th percentile, robust to a single spike) envelope over an MVC
window (Konrad 2005, "The ABC of EMG", amplitude normalization; Merletti & Parker 2004).

The calibration is a small JSON file: ``{"muscles": [...], "rest": [...], "mvc": [...],
"fs": ..., "envelope": {...}, "units": "..."}``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from devices.emg.processing import CausalEnvelope, EnvelopeConfig
from devices.emg.sources import EmgSource

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class EmgCalibration:
    """Rest and MVC envelope levels per muscle (raw units of the source, e.g. V).

    muscles: names in channel order. rest, mvc: envelope levels, mvc > rest.
    """

    muscles: tuple[str, ...]
    rest: tuple[float, ...]
    mvc: tuple[float, ...]
    units: str = "V"

    def __post_init__(self) -> None:
        if not (len(self.muscles) == len(self.rest) == len(self.mvc)):
            raise ValueError("muscles, rest and mvc must have the same length")
        for r, m in zip(self.rest, self.mvc, strict=True):
            if not (np.isfinite(r) and np.isfinite(m) and m > r >= 0):
                raise ValueError("calibration needs finite 0 <= rest < mvc per muscle")

    def normalize(self, envelope: FloatArray) -> FloatArray:
        """a = clip((e - rest)/(mvc - rest), 0, 1); envelope (n, ch) or (ch,). NaN -> 0."""
        e = np.asarray(envelope, dtype=float)
        rest = np.asarray(self.rest)
        span = np.asarray(self.mvc) - rest
        a = (e - rest) / span
        return np.clip(np.nan_to_num(a, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)

    def save(self, path: str | Path) -> Path:
        """Write the calibration as JSON; returns the path."""
        p = Path(path)
        p.write_text(json.dumps(asdict(self), indent=2))
        return p

    @classmethod
    def load(cls, path: str | Path) -> EmgCalibration:
        """Read a calibration written by :meth:`save` (validated)."""
        d = json.loads(Path(path).read_text())
        return cls(
            muscles=tuple(d["muscles"]),
            rest=tuple(float(v) for v in d["rest"]),
            mvc=tuple(float(v) for v in d["mvc"]),
            units=d.get("units", "V"),
        )

    @classmethod
    def from_envelopes(
        cls,
        muscles: Sequence[str],
        rest_env: FloatArray,
        mvc_env: Sequence[FloatArray],
        units: str = "V",
    ) -> EmgCalibration:
        """From envelope windows: rest_env (n, ch); mvc_env[m] is muscle m's MVC window (n_m, ch).

        rest = mean over the rest window; mvc = 99th percentile of muscle m's envelope in its
        own MVC window (each muscle is maximally contracted in its own trial).
        """
        rest = np.mean(np.asarray(rest_env), axis=0)
        mvc = [float(np.percentile(np.asarray(w)[:, i], 99)) for i, w in enumerate(mvc_env)]
        return cls(tuple(muscles), tuple(float(r) for r in rest), tuple(mvc), units)


def calibrate_emg(
    source: EmgSource,
    rest_window: tuple[float, float],
    mvc_windows: Sequence[tuple[float, float]],
    out: str | Path | None = None,
    config: EnvelopeConfig | None = None,
) -> EmgCalibration:
    """Record rest and MVC windows from ``source`` and build (and optionally save) a calibration.

    The backend of ``hitl calibrate emg``. source: any :class:`~devices.emg.sources.EmgSource`
    (live, replay or synthetic); it is read from its start to the end of the last window.
    rest_window: (t0, t1) s of relaxed muscles. mvc_windows: one (t0, t1) s window per muscle,
    in channel order, during that muscle's MVC. The envelope is the live (causal) one, so the
    calibration matches what the device later normalizes. out: JSON path (None: not saved).
    """
    if len(mvc_windows) != len(source.channels):
        raise ValueError("one MVC window per channel is needed")
    cfg = config or EnvelopeConfig(fs=source.fs)
    proc = CausalEnvelope(cfg, len(source.channels))
    t_end = max([rest_window[1], *(w[1] for w in mvc_windows)])
    ts, xs = source.read_until(t_end)
    env = proc.process(xs)

    def win(w: tuple[float, float]) -> FloatArray:
        m = (ts >= w[0]) & (ts < w[1])
        if not m.any():
            raise ValueError(f"window {w} holds no samples")
        return env[m]

    cal = EmgCalibration.from_envelopes(
        source.channels, win(rest_window), [win(w) for w in mvc_windows], source.units
    )
    if out is not None:
        cal.save(out)
    return cal
