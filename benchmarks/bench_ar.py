"""AR intent latency: headset datagram → AR bridge → published on the bus (p50/p99).

``hitl ar panel`` runs as its own process (the bridge with its UDP and WebSocket transports, the
relay onto Zenoh). This process plays the headset (a UDP socket, then a WebSocket client) and the
robot's side of the bus (a subscriber on ``cmd/intent``): it sends voice intents at 50 Hz,
stamps each send with CLOCK_MONOTONIC, and takes the time at which the intent with the same
headset sequence number arrives on the bus. Both ends are in this process, so one clock
measures the whole path: socket, bridge thread, intake, relay wake-up, CDR encoding, Zenoh.

The robot-state-change part of the path (the task machine bound in the robot core) is added when
the robot side exists. ``python benchmarks/bench_ar.py [--n 500] [--json]``
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402


def _start_bridge(endpoint: str) -> tuple[subprocess.Popen[str], tuple[str, int], str]:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hitl.cli",
            "ar",
            "panel",
            "--connect",
            endpoint,
            "--udp-port",
            "0",
            "--http-port",
            "0",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if "headset UDP" not in line:
        proc.kill()
        raise SystemExit(f"bench_ar: the bridge did not start: {line!r}")
    udp = line.split("headset UDP ")[1].split(";")[0].strip()
    host, port = udp.rsplit(":", 1)
    url = line.split("panel ")[1].split(",")[0].strip()
    return proc, (host, int(port)), url


def _run(
    send, n: int, rate: float, arrived: dict[int, float], cond: threading.Condition, seq0: int
) -> np.ndarray:
    from hitl.clock import RateLoop, WallClock

    sent: dict[int, float] = {}
    loop = RateLoop(rate, WallClock())
    for i in range(n):
        loop.wait()
        seq = seq0 + i
        sent[seq] = time.monotonic()
        send(seq)
    with cond:
        cond.wait_for(lambda: all(s in arrived for s in sent), timeout=10.0)
    lost = [s for s in sent if s not in arrived]
    if lost:
        print(f"bench_ar: {len(lost)} intents never arrived", file=sys.stderr)
    return np.array([arrived[s] - sent[s] for s in sent if s in arrived]) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=500, help="intents per transport")
    ap.add_argument("--rate", type=float, default=50.0, help="intents per second")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from websockets.sync.client import connect as ws_connect

    from devices.ar import protocol as p
    from hitl.bus import Bus, BusConfig, free_endpoint
    from hitl.validation import CommandIntake

    endpoint = free_endpoint()
    bus = Bus(BusConfig.robot_default(endpoint), node="robot")
    intake = CommandIntake()
    arrived: dict[int, float] = {}
    cond = threading.Condition()

    def on_intent(sample) -> None:  # noqa: ANN001 - a zenoh sample
        t = time.monotonic()
        c = intake.accept("intent", sample.payload.to_bytes(), sample.attachment.to_bytes())
        if c is not None and c.kind == "voice":
            with cond:
                arrived[c.device_seq] = t
                cond.notify_all()

    bus.subscribe_callback(f"hitl/{bus.robot}/cmd/intent", on_intent)
    proc, udp_addr, url = _start_bridge(endpoint)
    results: dict[str, dict[str, float]] = {}
    try:
        # warm up: the first intents pay for the codecs and the Zenoh route
        udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sender = p.Sender("bench-udp")

        def send_udp(seq: int) -> None:
            sender.seq = seq - 1
            udp.sendto(sender.encode(p.Voice("bench", 1.0), time.monotonic()), udp_addr)

        _run(send_udp, 50, args.rate, arrived, cond, 1)
        lat = _run(send_udp, args.n, args.rate, arrived, cond, 1000)
        results["udp"] = _stats(lat)
        ws_url = url.replace("http://", "ws://") + "ws"
        with ws_connect(ws_url) as ws:
            wsender = p.Sender("bench-ws")

            def send_ws(seq: int) -> None:
                wsender.seq = seq - 1
                ws.send(wsender.encode(p.Voice("bench", 1.0), time.monotonic()).decode())

            threading.Thread(target=_drain, args=(ws,), daemon=True).start()
            _run(send_ws, 50, args.rate, arrived, cond, 100_000)
            lat = _run(send_ws, args.n, args.rate, arrived, cond, 200_000)
            results["websocket"] = _stats(lat)
    finally:
        proc.terminate()
        proc.communicate(timeout=20)
        bus.close()
    results["rejected_at_the_robot"] = dict(intake.rejected.counts)  # type: ignore[assignment]
    results["load_average_1min"] = os.getloadavg()[0]  # type: ignore[assignment]
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(
        f"intent -> bridge -> bus publish, {args.n} voice intents at {args.rate:g}/s each "
        f"(load average {results['load_average_1min']:.1f} on {os.cpu_count()} cores)"
    )
    for k in ("udp", "websocket"):
        r = results[k]
        print(
            f"  {k:9s}  p50 {r['p50_ms']:.2f} ms  p99 {r['p99_ms']:.2f} ms  "
            f"max {r['max_ms']:.2f} ms  (n={int(r['n'])})"
        )


def _drain(ws) -> None:  # noqa: ANN001 - the feedback the bridge sends back (acks, heartbeats)
    try:
        while True:
            ws.recv()
    except Exception:  # noqa: BLE001 - the connection closed at the end
        return


def _stats(lat: np.ndarray) -> dict[str, float]:
    return {
        "n": float(lat.size),
        "p50_ms": float(np.percentile(lat, 50)),
        "p99_ms": float(np.percentile(lat, 99)),
        "max_ms": float(lat.max()),
    }


if __name__ == "__main__":
    main()
