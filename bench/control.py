"""``binpick bench control``: the real-time loop's cycle compute time and deadline overruns.

Runs the cell in real time (emulator paced by the wall clock, vision, controller clearing piles,
no recorder) until the controller has worked for ``--duration`` seconds. A pile ends when its
program does (bin empty, or no graspable part left); the next pile is a fresh cell on the next
seed, so every measured cycle is one of a program at work, not of an arm held after the end.
The controller logs every such cycle's compute time (``--cycle-log``), so the median, p99 and max
are exact over the whole run. Also reads the controller's and the emulator's stats keys per pile:
late or incomplete sensor samples, drive-fault recoveries, the emulator's real-time factor and late
ticks. Prints the figures and writes JSON.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from binpick import codec, keys
from binpick.launch.deployment import parse_deployment
from binpick.launch.launcher import Launcher, new_run_dir
from binpick.msgs.v1 import stats_pb2
from binpick.transport import ZenohSettings, close_session, get, open_session
from experiments.demo import REALTIME_SCHEDULING, free_port
from services.estimation.config import ControllerConfig

_POLL_S = 2.0


def read_stats(session, service: str, cell: str) -> stats_pb2.ServiceStats | None:
    for reply in get(session, keys.stats_key(service, cell), timeout_s=3.0):
        if reply.ok is not None:
            return codec.decode(stats_pb2.ServiceStats, reply.ok.payload.to_bytes())
    return None


def deployment(scenario: str, parts: int, seed: int, endpoint: str) -> dict:
    controller = ["binpick", "controller", "--mode", "realtime", "--program", "unknown-objects",
                  "--cycle-log", "{run_dir}/cycles.npy", *REALTIME_SCHEDULING["controller"]]
    sim = ["binpick", "sim", "--scenario", scenario, "--seed", str(seed), "--parts", str(parts), "--mode", "realtime",
           *REALTIME_SCHEDULING["sim"]]
    return {
        "cell": keys.DEFAULT_CELL,
        "router": {"embedded": True, "endpoint": endpoint},
        "restart_policy": {"max_restarts": 0},
        "services": [
            {"name": "controller", "argv": controller},
            {"name": "vision", "argv": ["binpick", "vision", "--no-debug-images", *REALTIME_SCHEDULING["vision"]]},
            {"name": "sim", "argv": sim, "env": {"MUJOCO_GL": "egl"}, "startup_timeout_s": 90},
        ],
    }


def run_pile(scenario: str, parts: int, seed: int, budget_s: float, note) -> dict:
    """One fresh cell on pile ``seed``, until its program ends or ``budget_s`` of work has passed."""
    cell = keys.DEFAULT_CELL
    run_dir = new_run_dir("runs")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    launcher = Launcher(parse_deployment(deployment(scenario, parts, seed, endpoint)), run_dir=run_dir, out=lambda line: None)
    launcher.start()
    session = open_session(ZenohSettings(connect=(endpoint,)))
    t0 = time.monotonic()
    ctl = sim = None
    try:
        while time.monotonic() - t0 < budget_s and not launcher.failed:
            launcher.poll()
            time.sleep(min(_POLL_S, max(0.0, budget_s - (time.monotonic() - t0))))
            ctl = read_stats(session, "controller", cell)
            note(time.monotonic() - t0)
            if ctl is not None and ctl.values.get("finished", 0.0) >= 1.0:
                break
        worked_s = time.monotonic() - t0
        ctl = read_stats(session, "controller", cell) or ctl
        sim = read_stats(session, "sim", cell)
    finally:
        close_session(session)
        launcher.stop()  # the controller writes its cycle log as it stops
    log_path = run_dir / "cycles.npy"
    cycles = np.load(log_path) if log_path.exists() else np.empty(0, np.float32)
    return {
        "seed": seed, "worked_s": worked_s, "run_dir": str(run_dir), "failed": bool(launcher.failed),
        "finished": bool(ctl is not None and ctl.values.get("finished", 0.0) >= 1.0),
        "cycles": cycles,
        "controller": {"counters": dict(ctl.counters), "values": dict(ctl.values)} if ctl else None,
        "sim": {"counters": dict(sim.counters), "values": dict(sim.values)} if sim else None,
    }


def _value(pile: dict, service: str, name: str) -> float:
    s = pile[service]
    if s is None:
        return 0.0
    return float(s["values"].get(name, s["counters"].get(name, 0.0)))


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench control", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=600.0, help="wall seconds of the controller at work, over all piles (default: %(default)s)")
    parser.add_argument("--scenario", default="all_mixed")
    parser.add_argument("--parts", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="first pile's seed; the next piles take the next seeds (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=Path("out/bench_control.json"))
    args = parser.parse_args(argv)
    piles: list[dict] = []
    worked = 0.0
    seed = args.seed
    while worked < args.duration:
        before = worked
        last_note = [0.0]

        def note(elapsed_s: float) -> None:
            if elapsed_s - last_note[0] >= 30.0:
                last_note[0] = elapsed_s
                print(f"bench control: {before + elapsed_s:.0f} / {args.duration:.0f} s (pile seed {seed})", file=sys.stderr)

        pile = run_pile(args.scenario, args.parts, seed, args.duration - worked, note)
        piles.append(pile)
        worked += pile["worked_s"]
        print(f"bench control: pile seed {seed}: {pile['worked_s']:.0f} s, {pile['cycles'].size} cycles"
              + (", program ended" if pile["finished"] else "") + (" (a service failed)" if pile["failed"] else ""), file=sys.stderr)
        if pile["failed"] or pile["cycles"].size == 0:
            print(f"bench control: the cell on pile seed {seed} failed or logged no cycle; see {pile['run_dir']}", file=sys.stderr)
            return 1
        seed += 1
    cycles = np.concatenate([p["cycles"] for p in piles]).astype(float)
    compute = {"p50": float(np.percentile(cycles, 50)), "p99": float(np.percentile(cycles, 99)), "max": float(cycles.max())}
    rtf = [_value(p, "sim", "real_time_factor") for p in piles]
    result = {
        "bench": "control",
        "duration_s": args.duration,
        "worked_s": worked,
        "scene": {"scenario": args.scenario, "parts": args.parts, "seeds": [p["seed"] for p in piles]},
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "cycles": int(cycles.size),
        "cycle_compute_ms": compute,
        "deadline_overruns": int(np.count_nonzero(cycles > ControllerConfig().dt_s * 1e3)),
        "late_or_incomplete_samples": sum(_value(p, "controller", "late_or_incomplete_samples") for p in piles),
        "drive_fault_recoveries": sum(_value(p, "controller", "drive_fault_recoveries") for p in piles),
        "emulator": {
            "real_time_factor_min": min(rtf), "real_time_factor_median": float(np.median(rtf)),
            **{name: sum(_value(p, "sim", name) for p in piles)
               for name in ("commands_applied_late", "commands_extrapolated", "late_ticks")},
        },
        "piles": [{k: v for k, v in p.items() if k != "cycles"} | {"cycles": int(p["cycles"].size)} for p in piles],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"cycle compute: median {compute['p50']:.3f} ms, p99 {compute['p99']:.3f} ms, max {compute['max']:.3f} ms "
          f"over {cycles.size} cycles of {len(piles)} piles ({worked:.0f} s of work)")
    print(f"deadline overruns (> 2 ms): {result['deadline_overruns']} ({result['deadline_overruns'] / cycles.size:.3%}); "
          f"late or incomplete samples: {result['late_or_incomplete_samples']:.0f}; drive-fault recoveries: {result['drive_fault_recoveries']:.0f}")
    e = result["emulator"]
    print(f"emulator: real-time factor min {e['real_time_factor_min']:.3f}, median {e['real_time_factor_median']:.3f}; "
          f"commands applied late {e['commands_applied_late']:.0f}, extrapolated {e['commands_extrapolated']:.0f}, late ticks {e['late_ticks']:.0f}")
    print(f"written to {args.out}")
    return 0
