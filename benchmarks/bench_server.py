"""Latency of the motion server (issue 8): packet in to command out, over loopback.

The server runs in its own process (``cueing.server.MotionServer``, native input, ``legs-bin``
output), and so does the receiver of its commands: a receiver thread beside the sender would wait
on the sender for the interpreter lock and measure its own queue, not the server. This process
sends native datagrams at a fixed rate (sleep, then a short spin to the send time), all on the
system-wide monotonic clock. Each command carries the sequence number of the last input it incorporated,
so the latency of packet k is ``(arrival of the first command with input_seq >= k) - (send time
of packet k)``, on one monotonic clock: both socket hops, the wait for the server's next filter
step / output tick, and the processing. Also printed: the server's own per-step filter time.

Cases: classical at 1 kHz input, filter and output (target p99 <= 2 ms, no packet dropped);
MPC at 100 Hz (target p99 <= 7 ms), skipped with a note when ``cueing.washout.mpc`` is absent.
At a 100-Hz output rate the wait for the next tick alone is up to 10 ms (uniform over the
sender's phase), so that figure is dominated by the tick, not by the solve.

Default 15 s per case (``CUEING_BENCH_SERVER_S=60`` for the issue's 60 s).
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time

import numpy as np
import timing

SECONDS = float(os.environ.get("CUEING_BENCH_SERVER_S", "15"))

_SERVER = r"""
import json, sys
from cueing.server import MotionServer, ServerConfig
cfg = ServerConfig(**json.loads(sys.argv[1]))
srv = MotionServer(cfg)
print(srv.input_address[1], flush=True)
srv.run(float(sys.argv[2]))
print(json.dumps(srv.stats_summary()), flush=True)
"""


_RECEIVER = r"""
import json, socket, sys, time
from cueing.server import decode_output
rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
rx.bind(("127.0.0.1", 0))
rx.settimeout(0.5)
print(rx.getsockname()[1], flush=True)
end = time.monotonic() + float(sys.argv[1])
arrivals = []
while time.monotonic() < end:
    try:
        data = rx.recv(256)
    except socket.timeout:
        continue
    arrivals.append((time.monotonic(), decode_output(data)["input_seq"]))
print(json.dumps(arrivals), flush=True)
"""


def _case(filter_name: str, rate: float, seconds: float):
    from cueing.server import encode_native
    receiver = subprocess.Popen([sys.executable, "-c", _RECEIVER, str(seconds + 4.0)], stdout=subprocess.PIPE,
                                text=True)
    proc = None
    try:
        rx_port = int(receiver.stdout.readline())
        cfg = dict(input="native://127.0.0.1:0", output=f"udp://127.0.0.1:{rx_port}", format="legs-bin",
                   filter=filter_name, filter_rate_hz=rate, output_rate_hz=rate, ramp_s=0.5, fade_s=0.5)
        proc = subprocess.Popen([sys.executable, "-c", _SERVER, json.dumps(cfg), str(seconds + 1.5)],
                                stdout=subprocess.PIPE, text=True)
        port = int(proc.stdout.readline())
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        n = int(seconds * rate)
        sent = np.empty(n)
        period = 1.0 / rate
        time.sleep(0.3)
        t0 = time.monotonic()
        for k in range(n):
            target = t0 + k * period
            pause = target - time.monotonic() - 3e-4
            if pause > 0:
                time.sleep(pause)  # leave the cores to the server; spin only the last 0.3 ms
            while time.monotonic() < target:
                pass
            t = k * period
            sent[k] = time.monotonic()
            tx.sendto(encode_native(t, (0.5 * np.sin(t), 0.0, -9.80665), (0.0, 0.0, 0.1 * np.sin(2 * t)), k + 1),
                      ("127.0.0.1", port))
        stats = json.loads(proc.stdout.readline() or "{}")
        proc.wait(timeout=30)
        arrivals = json.loads(receiver.stdout.readline() or "[]")
        receiver.wait(timeout=30)
    finally:
        for p in (proc, receiver):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    a = np.array(arrivals)
    seqs = np.maximum.accumulate(a[:, 1])
    idx = np.searchsorted(seqs, np.arange(1, n + 1))  # first command with input_seq >= k
    ok = idx < len(a)
    latency = a[idx[ok], 0] - sent[ok]
    return latency, stats, n


def run() -> list[timing.Result]:
    results = []
    cases = [("classical", 1000.0, 2.0)]
    try:
        from cueing.washout.mpc import MPCWashout  # noqa: F401
        cases.append(("mpc", 100.0, 7.0))
    except ImportError:
        results.append(timing.Result("server mpc @ 100 Hz: packet in -> command out p99", float("nan"), "ms", 7.0,
                                     "skipped: cueing.washout.mpc is not available"))
    for name, rate, target in cases:
        latency, stats, n = _case(name, rate, SECONDS)
        step = stats.get("step_time", {})
        ptc = stats.get("packet_to_command", {})
        results.append(timing.Result(
            f"server {name} @ {rate:g} Hz: packet in -> command out p99", float(np.percentile(latency, 99) * 1e3),
            "ms", target,
            f"p50 {np.percentile(latency, 50) * 1e3:.3f} ms, max {latency.max() * 1e3:.2f} ms over {SECONDS:g} s; "
            f"sent {n}, server valid {stats.get('valid')}, dropped {stats.get('dropped_total')}, late ticks "
            f"{stats.get('late_ticks')}; in-server recv->send p99 {ptc.get('p99_ms', float('nan')):.3f} ms, "
            f"filter step p99 {step.get('p99_ms', float('nan')):.3f} ms"))
    return results


if __name__ == "__main__":
    for r in run():
        print(f"{r.name:<55} {r.value:8.3f} {r.unit} (target {r.target}) {r.detail}")
