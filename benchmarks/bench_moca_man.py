"""MOCA-MAN devices: the F/T handle's CAN-frame-to-command latency and the gesture
classifier's cost per window.

* Handle latency: a JR3 force + moment frame pair is written on a python-can ``virtual`` bus;
  the handle device (its own bus, a ``can.Notifier`` thread, the shared decoder, the handle
  model) is polled in a tight loop until the PoseCommand of that sample comes out. Latency =
  that instant minus the instant before the first frame was sent (p50/p99 over ``--n``
  samples). The operator's poll period (10 ms at 100 Hz) comes on top in a running system.
* Classifier: feature extraction and LDA posterior for one 200 ms window (40 x 8 samples), and
  the streaming path (one 50 ms step of 10 samples through the windowing, the classifier and
  the debouncer).

Run: .venv/bin/python benchmarks/bench_moca_man.py [--n 1000] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import can
import numpy as np

from devices.ft_handle.device import FtHandleDevice
from devices.ft_handle.model import HandleModel, handle_weight_on_sensor
from devices.ft_handle.sources import BusSamples
from devices.myo.debounce import StreamingClassifier
from devices.myo.features import extract
from devices.myo.sources import synthetic_model
from devices.myo.synthetic import DEFAULT_SCRIPT, synthetic_emg
from hitl.commands import PoseCommand
from hitl.device import RobotFeedback
from hitl.ftcan import FtCanDecoder, Jr3Encoder, SwitchEncoder


def handle_latency(n: int) -> dict[str, float]:
    chan = "bench-moca-man"
    clock = time.perf_counter
    src = BusSamples(can.Bus(interface="virtual", channel=chan), FtCanDecoder("jr3"), clock)
    dev = FtHandleDevice(src, HandleModel(), switch_timeout=None)
    sender = can.Bus(interface="virtual", channel=chan)
    enc, sw = Jr3Encoder(), SwitchEncoder()
    w = handle_weight_on_sensor(np.eye(3), 0.47, np.array([0.0, -0.06, 0.0]))
    w = w + np.array([0.0, 0.0, 6.0, 0, 0, 0])
    lat = []
    with dev:
        dev.observe(
            RobotFeedback(t=0.0, ee_pos=np.array([0.5, 0, 0.9]), ee_quat_xyzw=np.r_[0, 0, 0, 1.0])
        )
        sender.send(sw.encode(True))
        received = 1
        for k in range(n + 50):
            frames = enc.encode(w)
            t0 = clock()
            for f in frames:
                sender.send(f)
            received += len(frames)
            # wait on the receiver (a condition variable), not a busy loop: spinning here
            # would hold the GIL and starve the notifier thread (5 ms switch interval)
            if not src.wait_received(received, timeout=5.0):
                raise RuntimeError("frames lost on the virtual bus")
            out = dev.poll(clock())
            if not any(isinstance(c, PoseCommand) for c in out):
                raise RuntimeError("no command for a complete sample")
            if k >= 50:  # warm-up
                lat.append(clock() - t0)
    sender.shutdown()
    a = np.array(lat) * 1e6
    return {
        "p50_us": float(np.percentile(a, 50)),
        "p99_us": float(np.percentile(a, 99)),
        "max_us": float(a.max()),
        "n": len(a),
    }


def classifier_cost() -> dict[str, float]:
    model = synthetic_model(seed=1)
    _, x, _ = synthetic_emg(DEFAULT_SCRIPT, seed=2)
    win = x[:40]
    reps = 2000
    t0 = time.perf_counter()
    for _ in range(reps):
        _, f = extract(win, model.window)
        model.predict(f)
    one = (time.perf_counter() - t0) / reps
    sc = StreamingClassifier(model)
    t = np.arange(len(x)) / 200.0
    steps = 0
    t0 = time.perf_counter()
    for k in range(0, len(x) - 10, 10):
        sc.push(t[k : k + 10], x[k : k + 10])
        steps += 1
    stream = (time.perf_counter() - t0) / steps
    _, feats = extract(x, model.window)
    t0 = time.perf_counter()
    model.predict(feats)
    batch = (time.perf_counter() - t0) / len(feats)
    return {
        "window_us": one * 1e6,
        "streaming_step_us": stream * 1e6,
        "batch_per_window_us": batch * 1e6,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, default=1000)
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    res = {"handle_frame_to_command": handle_latency(a.n), "classifier": classifier_cost()}
    if a.json:
        print(json.dumps(res, indent=2))
        return
    h, c = res["handle_frame_to_command"], res["classifier"]
    print(
        f"handle CAN frame -> command: p50 {h['p50_us']:.0f} us, p99 {h['p99_us']:.0f} us, "
        f"max {h['max_us']:.0f} us (n = {h['n']}, virtual bus)"
    )
    print(
        f"classifier: {c['window_us']:.1f} us per window (features + LDA), "
        f"{c['streaming_step_us']:.1f} us per 50 ms streaming step, "
        f"{c['batch_per_window_us']:.2f} us per window in batch"
    )


if __name__ == "__main__":
    main()
