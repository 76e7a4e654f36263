"""``binpick bench transport``: publish-to-receive latency between two processes over Zenoh.

The bench process runs the cell's router session and the publishers; a second process subscribes
with :class:`binpick.transport.TypedSubscriber`, as services do. Latency = the subscriber's receive
time (taken after decoding, so it is what a service sees) minus the send time the publisher put in
the attachment; both processes read the same host clock. Phases, each ``--duration`` s after a
short warm-up: 640x480 16UC1 depth frames (foxglove.RawImage, 614 kB) at 30 Hz; JR3 wrench
messages at 500 Hz; and 500 Hz wrench while depth frames share the link. Prints p50/p90/p99/max
per phase and writes them to a JSON file.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from binpick import codec, keys

CELL = "bench"
WIDTH, HEIGHT = 640, 480
DEPTH_HZ = 30.0
WRENCH_HZ = 500.0


def _depth_message(frame: int, stamp_ns: int):
    from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

    depth_mm = np.full((HEIGHT, WIDTH), 1090, dtype=np.uint16)
    depth_mm[frame % HEIGHT] = 0
    msg = RawImage(width=WIDTH, height=HEIGHT, encoding="16UC1", step=2 * WIDTH, frame_id="C", data=depth_mm.tobytes())
    codec.set_stamp_ns(msg, stamp_ns)
    return msg


def _wrench_message(step: int, stamp_ns: int):
    msg = keys.JR3_WRENCH.msg_type()
    msg.header.stamp_ns, msg.header.step, msg.header.frame_id = stamp_ns, step, "S"
    # every field set, as the JR3 emulation sends it (force, torque, 6D acceleration)
    for i, vec in enumerate((msg.force_n, msg.torque_nm, msg.linear_acceleration_mps2, msg.angular_acceleration_radps2)):
        vec.x, vec.y, vec.z = 0.1 + i, -0.2 - i, 9.81 + i
    return msg


# --- the receiving process ------------------------------------------------------------------------

def _receive(endpoint: str) -> int:
    """Subscribes to the bench cell; on each stdin line prints and clears the latencies (ms) per key."""
    import threading

    from binpick.transport import TypedSubscriber, ZenohSettings, close_session, open_session

    session = open_session(ZenohSettings(connect=(endpoint,)))
    lock = threading.Lock()
    latencies: dict[str, list[float]] = {}

    def on_message(r) -> None:
        if r.send_wall_ns:
            with lock:
                latencies.setdefault(r.key, []).append((r.receive_wall_ns - r.send_wall_ns) / 1e6)

    sub = TypedSubscriber(session, keys.all_keys(CELL), on_message=on_message)
    print(json.dumps({"ready": True, "zid": str(session.info.zid())}), flush=True)
    for line in sys.stdin:
        if line.strip() == "quit":
            break
        with lock:
            out, latencies = latencies, {}
        peers = [str(z) for z in session.info.peers_zid()]
        routers = [str(z) for z in session.info.routers_zid()]
        print(json.dumps({"latencies_ms": out, "malformed": sub.drops.total, "peers": peers, "routers": routers}), flush=True)
    sub.undeclare()
    close_session(session)
    return 0


# --- the publishing (bench) process ---------------------------------------------------------------

def _summary(values_ms: list[float], sent: int, payload_bytes: int, rate_hz: float) -> dict:
    v = np.asarray(values_ms)
    out = {"rate_hz": rate_hz, "payload_bytes": payload_bytes, "sent": sent, "received": int(v.size)}
    if v.size:
        out["latency_ms"] = {"p50": float(np.percentile(v, 50)), "p90": float(np.percentile(v, 90)),
                             "p99": float(np.percentile(v, 99)), "max": float(v.max()), "mean": float(v.mean())}
    return out


def _run_phase(session, pubs: dict, duration_s: float, with_depth: bool, with_wrench: bool) -> dict[str, int]:
    """Publishes at the phase's rates for ``duration_s`` (wall-clock paced); returns the count sent per key."""
    sent = {key: 0 for key in pubs}
    tick_s = 1.0 / WRENCH_HZ
    ticks = int(round(duration_s * WRENCH_HZ))
    next_depth_s = 0.0
    start = time.monotonic()
    for step in range(ticks):
        t_s = step * tick_s
        delay = start + t_s - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        stamp_ns = int(round(t_s * 1e9))
        if with_wrench:
            pubs[keys.JR3_WRENCH].put(_wrench_message(step, stamp_ns))
            sent[keys.JR3_WRENCH] += 1
        if with_depth and t_s >= next_depth_s:
            pubs[keys.KINECT_DEPTH].put(_depth_message(sent[keys.KINECT_DEPTH], stamp_ns))
            sent[keys.KINECT_DEPTH] += 1
            next_depth_s += 1.0 / DEPTH_HZ
    return sent


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def run(duration_s: float, warmup_s: float = 1.0, linger_s: float = 0.5) -> dict:
    from binpick.transport import TypedPublisher, ZenohSettings, close_session, open_session, router_settings
    from services.recorder.replay import wait_for_subscribers

    load_before = os.getloadavg()
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    router = open_session(router_settings(endpoint))
    session = open_session(ZenohSettings(connect=(endpoint,)))
    receiver = subprocess.Popen([sys.executable, "-m", "bench.transport", "--receive", endpoint],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        json.loads(receiver.stdout.readline())  # ready
        pubs = {t: TypedPublisher(session, t, CELL) for t in (keys.JR3_WRENCH, keys.KINECT_DEPTH)}
        if not wait_for_subscribers(session, [p.key for p in pubs.values()], 10.0):
            raise RuntimeError("the receiving process did not subscribe within 10 s")

        def collect() -> dict:
            receiver.stdin.write("dump\n")
            receiver.stdin.flush()
            return json.loads(receiver.stdout.readline())

        depth_bytes = len(codec.encode(_depth_message(0, 0)))
        wrench_bytes = len(codec.encode(_wrench_message(0, 0)))
        phases = {}
        for name, with_depth, with_wrench in (("depth_30hz", True, False), ("wrench_500hz", False, True),
                                              ("wrench_500hz_with_depth_30hz", True, True)):
            _run_phase(session, pubs, warmup_s, with_depth, with_wrench)
            time.sleep(linger_s)
            collect()  # discard the warm-up
            sent = _run_phase(session, pubs, duration_s, with_depth, with_wrench)
            time.sleep(linger_s)
            got = collect()
            phase = {}
            for topic, rate_hz, size in ((keys.KINECT_DEPTH, DEPTH_HZ, depth_bytes), (keys.JR3_WRENCH, WRENCH_HZ, wrench_bytes)):
                if sent[topic]:
                    phase[topic.suffix] = _summary(got["latencies_ms"].get(topic.key(CELL), []), sent[topic], size, rate_hz)
            phases[name] = phase
            topology = {"receiver_peers": len(got["peers"]), "receiver_routers": len(got["routers"])}
        receiver.stdin.write("quit\n")
        receiver.stdin.flush()
        receiver.wait(timeout=10)
    finally:
        if receiver.poll() is None:
            receiver.kill()
        close_session(session)
        close_session(router)
    from importlib.metadata import version

    return {
        "bench": "transport",
        "duration_s_per_phase": duration_s,
        "method": "receive wall time after decode in a second process minus the attachment's send wall time",
        "topology": {"layout": "peers connected to a router session on loopback (the cell's default)", **topology},
        "host": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(),
                 "eclipse-zenoh": version("eclipse-zenoh"),
                 "loadavg_1min_before_after": [load_before[0], os.getloadavg()[0]]},  # other work on the host skews the tails
        "phases": phases,
    }


def _print(result: dict) -> None:
    print(f"transport latency, publish -> receive in a second process ({result['duration_s_per_phase']:g} s per phase)")
    for name, phase in result["phases"].items():
        for stream, s in phase.items():
            lat = s.get("latency_ms", {})
            print(f"  {name:<30} {stream:<22} {s['payload_bytes']:>7} B  {s['received']:>5}/{s['sent']:<5} received  "
                  f"p50 {lat.get('p50', float('nan')):7.3f} ms  p99 {lat.get('p99', float('nan')):7.3f} ms  "
                  f"max {lat.get('max', float('nan')):7.3f} ms")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench transport", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per phase (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=Path("out/bench_transport.json"), help="JSON file to write (default: %(default)s)")
    parser.add_argument("--receive", metavar="ENDPOINT", help=argparse.SUPPRESS)  # the second process
    args = parser.parse_args(argv)
    if args.receive:
        return _receive(args.receive)
    result = run(args.duration)
    result["command"] = "binpick bench transport " + " ".join(argv)
    _print(result)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
