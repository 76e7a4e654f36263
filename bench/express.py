"""``binpick bench express``: Zenoh's express flag on the cell's 500 Hz streams, on and off, in one run.

The emulator publishes six small messages per 2 ms step (JR3, ADIS, joints, robot and gripper
state, grasp truth) to two subscriber processes (controller, recorder). Express sends each message
in its own write; without it, Zenoh batches what is queued at the same moment. This bench publishes
that pattern, alternating express on and off in rounds (so drift in machine load hits both), and
reports the publisher's CPU per put (its process, Zenoh threads included) and the publish-to-receive
latency in both subscribers (same host clock). Writes the figures to --out.
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import zenoh

from binpick import keys
from binpick.transport import ZenohSettings, close_session, open_session
from binpick.transport.pubsub import qos
from experiments.demo import free_port

STREAMS = 6
RATE_HZ = 500
PAYLOAD_BYTES = 150  # about a Wrench or JointState message


def _subscriber(endpoint: str, seconds: float) -> None:
    """A second process: record the latency of each sample, print them as JSON."""
    session = open_session(ZenohSettings(connect=(endpoint,)))
    lat: dict[str, list[float]] = {"express": [], "batched": []}

    def on_sample(sample: zenoh.Sample) -> None:
        now = time.time_ns()
        express, sent = struct.unpack("<?q", sample.payload.to_bytes()[:9])
        lat["express" if express else "batched"].append((now - sent) / 1e3)

    sub = session.declare_subscriber("bench/express/**", on_sample)
    time.sleep(seconds)
    sub.undeclare()
    print(json.dumps(lat), flush=True)
    close_session(session)


def run(rounds: int, steps_per_round: int) -> dict:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    session = open_session(ZenohSettings(mode="peer", listen=(endpoint,), connect=()))
    total_s = 2 * rounds * (steps_per_round / RATE_HZ + 0.3) + 3.0
    subs = [subprocess.Popen([sys.executable, "-m", "bench.express", "--subscriber", endpoint, "--seconds", str(total_s)],
                             stdout=subprocess.PIPE, text=True) for _ in range(2)]
    time.sleep(2.0)
    base = qos(keys.Delivery.CONTROL)
    cpu_s = {"express": 0.0, "batched": 0.0}
    try:
        for _ in range(rounds):
            for mode in ("express", "batched"):
                pubs = [session.declare_publisher(f"bench/express/k{i}", **{**base, "express": mode == "express"})
                        for i in range(STREAMS)]
                time.sleep(0.2)
                t_cpu, next_s = time.process_time(), time.perf_counter()
                for _step in range(steps_per_round):
                    for p in pubs:
                        p.put(struct.pack("<?q", mode == "express", time.time_ns()) + bytes(PAYLOAD_BYTES - 9),
                              attachment=bytes(16))
                    next_s += 1.0 / RATE_HZ
                    while (left := next_s - time.perf_counter()) > 0:
                        time.sleep(min(left, 0.0005))
                cpu_s[mode] += time.process_time() - t_cpu
                for p in pubs:
                    p.undeclare()
        outs = [json.loads(p.communicate(timeout=total_s + 30)[0]) for p in subs]
    finally:
        for p in subs:
            if p.poll() is None:
                p.kill()
        close_session(session)
    puts = rounds * steps_per_round * STREAMS
    result = {"streams": STREAMS, "rate_hz": RATE_HZ, "payload_bytes": PAYLOAD_BYTES, "subscribers": 2,
              "rounds": rounds, "steps_per_round": steps_per_round, "load_average_1min": os.getloadavg()[0]}
    for mode in ("express", "batched"):
        lat = np.concatenate([np.asarray(o[mode]) for o in outs])
        result[mode] = {"cpu_us_per_put": cpu_s[mode] / puts * 1e6, "received": int(lat.size), "expected": 2 * puts,
                        "latency_us": {q: float(np.percentile(lat, int(q[1:]))) for q in ("p50", "p90", "p99")}}
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench express", description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=4, help="rounds of express then batched (default: %(default)s)")
    parser.add_argument("--steps", type=int, default=1000, help="2 ms steps per round and mode (default: %(default)s)")
    parser.add_argument("--out", default="out/bench_express.json")
    parser.add_argument("--subscriber", metavar="ENDPOINT", help=argparse.SUPPRESS)
    parser.add_argument("--seconds", type=float, default=0.0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.subscriber:
        _subscriber(args.subscriber, args.seconds)
        return 0
    result = run(args.rounds, args.steps)
    for mode in ("express", "batched"):
        r = result[mode]
        lat = r["latency_us"]
        print(f"{mode:8s} CPU {r['cpu_us_per_put']:.1f} us per put; latency p50 {lat['p50']:.0f} us, p90 {lat['p90']:.0f} us, "
              f"p99 {lat['p99']:.0f} us; received {r['received']} of {r['expected']}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
