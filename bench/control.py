"""``binpick bench control``: the real-time loop's cycle compute time and deadline overruns.

Runs the cell in real time (emulator paced by the wall clock, vision, controller clearing piles,
no recorder) for ``--duration`` seconds, then reads the controller's and the emulator's stats keys:
cycle compute time (median, p99, max), overruns of the 2 ms cycle, late or incomplete sensor
samples, the emulator's real-time factor and late ticks. Prints them and writes JSON.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

from binpick import codec, keys
from binpick.launch.deployment import parse_deployment
from binpick.launch.launcher import Launcher, new_run_dir
from binpick.msgs.v1 import stats_pb2
from binpick.transport import ZenohSettings, close_session, get, open_session
from experiments.demo import REALTIME_SCHEDULING, free_port


def read_stats(session, service: str, cell: str) -> stats_pb2.ServiceStats | None:
    for reply in get(session, keys.stats_key(service, cell), timeout_s=3.0):
        if reply.ok is not None:
            return codec.decode(stats_pb2.ServiceStats, reply.ok.payload.to_bytes())
    return None


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench control", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=600.0, help="wall seconds of real-time running (default: %(default)s)")
    parser.add_argument("--scenario", default="all_mixed")
    parser.add_argument("--parts", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("out/bench_control.json"))
    args = parser.parse_args(argv)
    cell = keys.DEFAULT_CELL
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    deployment = {
        "cell": cell,
        "router": {"embedded": True, "endpoint": endpoint},
        "restart_policy": {"max_restarts": 0},
        "services": [
            {"name": "controller", "argv": ["binpick", "controller", "--mode", "realtime", "--program", "unknown-objects",
                                            *REALTIME_SCHEDULING["controller"]]},
            {"name": "vision", "argv": ["binpick", "vision", "--no-debug-images", *REALTIME_SCHEDULING["vision"]]},
            {"name": "sim", "argv": ["binpick", "sim", "--scenario", args.scenario, "--seed", str(args.seed), "--parts", str(args.parts),
                                     "--mode", "realtime", *REALTIME_SCHEDULING["sim"]], "env": {"MUJOCO_GL": "egl"}, "startup_timeout_s": 90},
        ],
    }
    run_dir = new_run_dir("runs")
    launcher = Launcher(parse_deployment(deployment), run_dir=run_dir, out=lambda line: print(line, file=sys.stderr))
    launcher.start()
    session = open_session(ZenohSettings(connect=(endpoint,)))
    try:
        t_end = time.monotonic() + args.duration
        next_note = time.monotonic() + 30
        while time.monotonic() < t_end and not launcher.failed:
            launcher.poll()
            time.sleep(0.1)
            if time.monotonic() >= next_note:
                next_note += 30
                print(f"bench control: {args.duration - (t_end - time.monotonic()):.0f} / {args.duration:.0f} s", file=sys.stderr)
        ctl = read_stats(session, "controller", cell)
        sim = read_stats(session, "sim", cell)
    finally:
        close_session(session)
        launcher.stop()
    if ctl is None:
        print("bench control: the controller did not answer its stats key", file=sys.stderr)
        return 1
    lat = {l.name: l for l in ctl.latencies}
    cycle = lat.get("cycle_compute")
    result = {
        "bench": "control",
        "duration_s": args.duration,
        "scene": {"scenario": args.scenario, "parts": args.parts, "seed": args.seed},
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "cycles": cycle.count if cycle else 0,
        "cycle_compute_ms": {"p50": cycle.p50_ms, "p99": cycle.p99_ms, "max": cycle.max_ms} if cycle else None,
        "deadline_overruns": int(ctl.counters.get("deadline_overruns", 0)),
        "late_or_incomplete_samples": ctl.values.get("late_or_incomplete_samples", 0.0),
        "controller_counters": dict(ctl.counters),
        "sim": {"counters": dict(sim.counters), "values": dict(sim.values)} if sim else None,
        "run_dir": str(run_dir),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    if cycle:
        print(f"cycle compute: median {cycle.p50_ms:.3f} ms, p99 {cycle.p99_ms:.3f} ms, max {cycle.max_ms:.3f} ms over {cycle.count} cycles")
    print(f"deadline overruns (> 2 ms): {result['deadline_overruns']}; late or incomplete samples: {result['late_or_incomplete_samples']:.0f}")
    if sim:
        print("emulator: " + ", ".join(f"{k} {v:g}" for k, v in sim.values.items()))
    print(f"written to {args.out}")
    return 0
