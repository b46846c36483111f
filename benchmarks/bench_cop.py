"""CoP pipeline cost per mocap frame (µs, median / p99): CopPipeline.update on real data.

Runs walk.c3d (lower body, walking: the support polygon changes nearly every frame) and the
MuJoCo synthetic operator (full body, standing/leaning: the polygon is cached while the feet
stay), after a warm-up pass. Usage: ``python benchmarks/bench_cop.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from devices.mocap.cop import CopConfig, CopPipeline  # noqa: E402
from devices.mocap.sources import load_trial  # noqa: E402
from devices.mocap.synthetic import FOOT_HALF_WIDTH, SyntheticOperator  # noqa: E402


def bench(name: str, cfg: CopConfig, frames: list[dict], times: list[float], reps: int = 5) -> None:
    pipe = CopPipeline(cfg)
    cost = []
    span = times[-1] - times[0] + 1.0
    for r in range(reps + 1):
        for t, f in zip(times, frames, strict=True):
            t0 = time.perf_counter_ns()
            pipe.update(t + r * span, f)
            dt = time.perf_counter_ns() - t0
            if r > 0:  # first pass is warm-up
                cost.append(dt / 1000.0)
    c = np.array(cost)
    print(
        f"{name:42s} {np.median(c):7.1f} µs median  {np.percentile(c, 99):7.1f} µs p99"
        f"  ({len(c)} frames)"
    )


def main() -> None:
    trial, kp, cfg = load_trial(ROOT / "tests/data/mocap/kineticstoolkit_walk/walk.c3d")
    frames = [{k: v[i] for k, v in kp.items()} for i in range(trial.n_frames)]
    bench("walk.c3d (lower body + HAT, walking)", cfg, frames, list(trial.time))
    cfg_dyn = CopConfig(rate=cfg.rate, stature=cfg.stature, dynamic=True)
    bench("walk.c3d, dynamic correction on", cfg_dyn, frames, list(trial.time))
    op = SyntheticOperator()
    syn = list(op.frames())
    cfg_syn = CopConfig(toe_extension=0.0, foot_half_width=FOOT_HALF_WIDTH)
    bench(
        "synthetic operator (full body, leaning)",
        cfg_syn,
        [f.keypoints for f in syn],
        [f.t for f in syn],
        reps=2,
    )


if __name__ == "__main__":
    main()
