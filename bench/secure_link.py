"""``binpick bench secure_link``: what the secure router costs, on the cell's 500 Hz load.

One client (the sim identity) puts six streams at 500 Hz (the emulator's per-step messages,
200 bytes each) through a ``binpick router`` process to another (the controller identity),
in three layouts: plain TCP without rules (the old layout), mutual TLS with the cell's access
control, and the same with the router's refusal audit (every decision read from Zenoh's trace log).
Prints and writes, per layout: the router process's CPU (cores), the one-way latency from put to
callback (p50, p99) and the fraction delivered.
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from binpick.security.certs import init_keystore
from binpick.security.session import client_settings
from binpick.transport import close_session, open_session
from binpick.transport.session import ZenohSettings

STREAMS = ("sensors/jr3/wrench", "sensors/adis/imu", "robot/joint_state", "robot/state", "gripper/state", "sim/truth/grasp")
RATE_HZ = 500
PAYLOAD_BYTES = 200
LAYOUTS = ("plain", "tls_acl", "tls_acl_audit")


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_layout(layout: str, keystore: Path, duration_s: float) -> dict:
    port = _free_port()
    secure = layout != "plain"
    endpoint = f"{'tls' if secure else 'tcp'}/127.0.0.1:{port}"
    argv = [sys.executable, "-m", "binpick.cli.main", "router", "--listen", endpoint]
    if secure:
        argv += ["--keystore", str(keystore)] + ([] if layout == "tls_acl_audit" else ["--no-audit"])
    router = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    settings = (lambda name: client_settings(keystore, name, (endpoint,), wait_ms=20_000)) if secure else \
        (lambda name: ZenohSettings(mode="client", connect=(endpoint,), listen=(), extra={"connect/timeout_ms": 20_000}))
    latencies: list[int] = []
    lock = threading.Lock()

    def on_sample(sample) -> None:
        now = time.perf_counter_ns()
        sent = struct.unpack_from("<q", sample.payload.to_bytes())[0]
        with lock:
            latencies.append(now - sent)

    sub_session = open_session(settings("controller"))
    pub_session = open_session(settings("sim"))
    try:
        sub = sub_session.declare_subscriber("binpick/cell0/**", on_sample)
        pubs = [pub_session.declare_publisher(f"binpick/cell0/{s}") for s in STREAMS if not s.startswith("sim/truth")]
        time.sleep(1.0)
        body = bytearray(PAYLOAD_BYTES)
        period_ns = 1_000_000_000 // RATE_HZ
        t0 = time.perf_counter_ns()
        cpu0 = _cpu_s(router.pid)
        n_sent = 0
        tick = 0
        while time.perf_counter_ns() - t0 < duration_s * 1e9:
            for pub in pubs:
                struct.pack_into("<q", body, 0, time.perf_counter_ns())
                pub.put(bytes(body))
                n_sent += 1
            tick += 1
            delay = t0 + tick * period_ns - time.perf_counter_ns()
            if delay > 0:
                time.sleep(delay / 1e9)
        elapsed = (time.perf_counter_ns() - t0) / 1e9
        time.sleep(0.5)
        cpu = _cpu_s(router.pid) - cpu0
        sub.undeclare()
    finally:
        close_session(pub_session)
        close_session(sub_session)
        router.terminate()
        router.wait(10)
    lat_ms = np.asarray(latencies, dtype=float) / 1e6
    return {"layout": layout, "router_cpu_cores": cpu / elapsed, "messages_per_s": n_sent / elapsed,
            "delivered": len(latencies) / max(n_sent, 1),
            "latency_ms_p50": float(np.percentile(lat_ms, 50)) if len(lat_ms) else float("nan"),
            "latency_ms_p99": float(np.percentile(lat_ms, 99)) if len(lat_ms) else float("nan")}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench secure_link", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0, help="seconds of traffic per layout (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=Path("bench_secure_link.json"))
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        keystore = init_keystore(Path(tmp) / "keystore").root
        results = [run_layout(layout, keystore, args.duration) for layout in LAYOUTS]
    for r in results:
        print(f"{r['layout']:<14} router {r['router_cpu_cores']:.3f} cores at {r['messages_per_s']:.0f} msg/s; "
              f"latency p50 {r['latency_ms_p50']:.3f} ms, p99 {r['latency_ms_p99']:.3f} ms; delivered {100 * r['delivered']:.1f}%")
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0
