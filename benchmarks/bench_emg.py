"""EMG pipeline benchmark: cost per raw sample at 2 kHz and the stiffness update rate.

Run: .venv/bin/python benchmarks/bench_emg.py
"""

from __future__ import annotations

import time

import numpy as np

from devices.emg.calibration import EmgCalibration
from devices.emg.device import EmgDevice
from devices.emg.processing import CausalEnvelope, EnvelopeConfig
from devices.emg.sources import SyntheticEmgSource
from devices.emg.stiffness import FullStiffnessModel, StiffnessShaper, simple_stiffness


def main() -> None:
    fs = 2000.0
    src = SyntheticEmgSource(fs=fs)
    _, x = src.all_samples()
    cfg = EnvelopeConfig(fs=fs)
    for block in (20, 1):
        env = CausalEnvelope(cfg, 2)
        n = min(len(x), 20000 if block > 1 else 4000)
        t0 = time.perf_counter()
        for i in range(0, n, block):
            env.process(x[i : i + block])
        dt = time.perf_counter() - t0
        print(f"envelope (2 ch), block {block:3d}: {dt / n * 1e6:7.2f} us/sample")
    # whole device at 100 Hz polls (20 samples/poll): envelope + a_cc + stiffness + shaping
    cal = EmgCalibration(("b", "t"), (3e-6, 3e-6), (4e-4, 4.5e-4))
    src.rewind()
    dev = EmgDevice(src, fs, cal)
    polls = int(src.duration * 100)
    t0 = time.perf_counter()
    for k in range(polls):
        dev.poll(k / 100)
    dt = time.perf_counter() - t0
    print(
        f"device poll @100 Hz (simple mode): {dt / polls * 1e6:7.1f} us/poll, "
        f"{dt / len(x) * 1e6:6.2f} us/raw sample, max rate {polls / dt:8.0f} updates/s"
    )
    model = FullStiffnessModel()
    q = np.radians([40, 20, 10, 80, 20, 10, 5])
    n = 300
    t0 = time.perf_counter()
    for _ in range(n):
        model.endpoint_stiffness(q, 0.5)
    dt = time.perf_counter() - t0
    print(f"full model Eq. 4.4 (20 muscles): {dt / n * 1e6:7.1f} us/update -> max {n / dt:6.0f} Hz")
    sh = StiffnessShaper()
    t0 = time.perf_counter()
    for k in range(2000):
        sh(simple_stiffness(0.5), k * 0.01)
    dt = time.perf_counter() - t0
    print(f"shaper (clip + rate limit): {dt / 2000 * 1e6:7.1f} us/update")
    print(f"causal envelope delay (reported): {dev.delay_s * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
