"""``binpick bench realtime``: the real-time cell over several piles, the robot's dead time pooled.

Runs ``binpick demo`` (real time: the emulator, vision, controller and recorder as processes under
SCHED_FIFO where allowed) once per seed, and pools what the ground-truth evaluator measured: the
dead time of every cycle (the robot standing still waiting for a pose, from the recorded joint
states), attempts and placements, cycle time, vision's time per pose, the emulator's real-time
factor and the drive faults. With ``--with-sequential`` every pile also runs as the sequential
baseline, so the two modes are compared on the same piles in one run.

One run's median over a pile's 3-6 cycles says little; the pooled figures are the ones to quote.
The figures depend on the machine's load: run it on a quiet machine (with autogroups, a job in
another terminal competes as a group whatever its niceness; ``echo 19 > /proc/self/autogroup`` in
that terminal makes it yield).

``--busy-loops N`` measures the opposite: N busy loops (``python3 -c 'while True: pass'``, niceness
0, each in a session of its own, as a second terminal would start them) compete for the cores for
the whole run. Every pile's recording is read through with ``mcap``'s own reader either way (is it
finalised, does every message come out).

Beside every pile a watch thread per CPU (``bench/host_stalls.py``) records the time the host took
away from the machine (a virtual machine's vCPU stopped for 100 ms at a time when both are busy):
each drive fault that came within a second of such a gap is counted as ``drive_faults_after_host_stall``;
``drive_holds_resumed`` counts the drives' holds for want of commands that the controller resumed
from without a fault.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from bench.host_stalls import HostStalls, HostStallWatch

_SIM_DONE = re.compile(r"done: (\d+) steps, real-time factor ([\d.]+), late ticks (\d+)")
_LOG_TIME = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}) ")
DRIVE_FAULT_LINE = "drive fault at step"
DRIVE_HOLD_LINE = "for want of commands"


def parse_seeds(text: str) -> list[int]:
    """'0-4' or '0,2,5' or '3' -> seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            lo, hi = part.split("-", 1)
            seeds.extend(range(int(lo), int(hi) + 1))
        elif part:
            seeds.append(int(part))
    if not seeds:
        raise argparse.ArgumentTypeError(f"no seeds in {text!r}")
    return seeds


def sim_log_figures(path: Path) -> tuple[float | None, int | None]:
    """The emulator's real-time factor and late ticks, from the last "done:" line of its log."""
    done = _SIM_DONE.findall(path.read_text()) if path.exists() else []
    return (float(done[-1][1]), int(done[-1][2])) if done else (None, None)


BUSY_LOOP = "while True: pass"
# The demo process launches the cell, watches its progress and judges every attempt from the
# emulator's truth: at niceness 0 beside two busy loops it fell tens of seconds behind the cell
# and missed a run's every attempt.
JUDGE_NICE = -10


@contextlib.contextmanager
def busy_loops(n: int) -> Iterator[list[int]]:
    """``n`` busy-loop processes at niceness 0, each in a session (and autogroup) of its own, for
    the block's duration; their pids."""
    procs = [subprocess.Popen([sys.executable, "-c", BUSY_LOOP], start_new_session=True,
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(n)]
    # a SIGTERM of the benchmark must not leave them running (in sessions of their own, nothing else stops them)
    previous = signal.signal(signal.SIGTERM, _exit_on_sigterm) if procs else None
    try:
        yield [p.pid for p in procs]
    finally:
        if procs:
            signal.signal(signal.SIGTERM, previous)
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()


def _exit_on_sigterm(signum, frame) -> None:
    raise SystemExit(128 + signum)


def recording_check(path: Path) -> dict:
    """Read a recording through with ``mcap``'s reader: finalised (its summary is there), messages
    read, and the error that stopped the reader, if one did."""
    if not path.exists():
        return {"finalised": False, "messages": 0, "error": "no recording"}
    out = {"finalised": False, "messages": 0, "error": None}
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            out["finalised"] = reader.get_summary() is not None
            for _ in reader.iter_messages():
                out["messages"] += 1
    except Exception as exc:  # what a reader of the file would meet
        out["error"] = f"{type(exc).__name__}: {exc}"
    return out


def run_pile(seed: int, run_dir: Path, args: argparse.Namespace, sequential: bool) -> dict:
    argv = [sys.executable, "-m", "binpick.cli.main", "demo", "--seed", str(seed), "--scenario", args.scenario,
            "--parts", str(args.parts), "--run-dir", str(run_dir), "--max-wall-s", str(args.max_wall_s),
            "--nice", str(JUDGE_NICE)]
    if sequential:
        argv.append("--sequential")
    run_dir.mkdir(parents=True, exist_ok=True)
    with open(run_dir.parent / f"{run_dir.name}.log", "w") as log:
        # a session of its own, so the judge's niceness (its autogroup's) is not this one's
        with HostStallWatch() as watch:
            code = subprocess.run(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True).returncode
    summary_path = run_dir / "summary.json"
    if not summary_path.exists():
        return {"seed": seed, "error": f"binpick demo exited {code} without a summary (see {run_dir}.log)"}
    s = json.loads(summary_path.read_text())
    real_time_factor, late_ticks = sim_log_figures(run_dir / "sim.log")
    controller_log = (run_dir / "controller.log").read_text() if (run_dir / "controller.log").exists() else ""
    return {
        "seed": seed, "exit_code": code, "attempts": s["attempts"], "successes": s["successes"],
        "dead_times_s": s.get("dead_times_s", []), "dead_time_s_median": s["dead_time_s_median"],
        "cycle_time_s_median": s["cycle_time_s_median"], "vision_ms_median": s["vision_ms_median"],
        "parts_in_bin_at_end": s.get("parts_in_bin_at_end"), "parts_in_pile": s.get("parts_in_pile"),
        "finished": s["finished"], "real_time_factor": real_time_factor, "late_ticks": late_ticks,
        "drive_faults": controller_log.count(DRIVE_FAULT_LINE),
        "drive_faults_after_host_stall": faults_after_host_stall(controller_log, watch.result),
        "drive_holds_resumed": controller_log.count(DRIVE_HOLD_LINE),
        **watch.result.summary(),
        "recording": recording_check(run_dir / "demo.mcap"),
    }


def faults_after_host_stall(controller_log: str, stalls: HostStalls, within_s: float = 1.0) -> int:
    """Drive faults the controller logged within ``within_s`` of the end of a gap the host took."""
    n = 0
    for line in controller_log.splitlines():
        if DRIVE_FAULT_LINE in line and (m := _LOG_TIME.match(line)):
            t = datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S,%f").timestamp()  # the log's local time
            n += stalls.ended_within(t, within_s)
    return n


def pooled(runs: list[dict]) -> dict:
    ok = [r for r in runs if "error" not in r]
    dead = np.array([t for r in ok for t in r["dead_times_s"]])
    cycles = [r["cycle_time_s_median"] for r in ok if np.isfinite(r["cycle_time_s_median"])]
    return {
        "runs": len(runs), "runs_failed": len(runs) - len(ok),
        "attempts": sum(r["attempts"] for r in ok), "successes": sum(r["successes"] for r in ok),
        "cycles": int(dead.size),
        "dead_time_ms_median": float(1e3 * np.median(dead)) if dead.size else float("nan"),
        "dead_time_ms_mean": float(1e3 * dead.mean()) if dead.size else float("nan"),
        "dead_time_ms_p90": float(1e3 * np.percentile(dead, 90)) if dead.size else float("nan"),
        "cycles_without_wait": int((dead < 1e-3).sum()),
        "dead_time_ms_median_per_run": [round(1e3 * r["dead_time_s_median"], 1) if r["dead_times_s"] else None for r in ok],
        "cycle_time_s_median_of_runs": float(np.median(cycles)) if cycles else float("nan"),
        "vision_ms_median_per_run": [round(r["vision_ms_median"], 1) for r in ok],
        "real_time_factor_min": min((r["real_time_factor"] for r in ok if r["real_time_factor"] is not None), default=None),
        "drive_faults": sum(r["drive_faults"] for r in ok),
        "drive_faults_after_host_stall": sum(r["drive_faults_after_host_stall"] for r in ok),
        "drive_holds_resumed": sum(r["drive_holds_resumed"] for r in ok),
        "host_stalls": sum(r["host_stalls"] for r in ok),
        "host_stall_ms_max": max((r["host_stall_ms_max"] for r in ok), default=0.0),
        "host_stalled_s": round(sum(r["host_stalled_s"] for r in ok), 3),
        "steal_s": round(sum(r["steal_s"] or 0.0 for r in ok), 2),
        "recordings_read_through": sum(1 for r in ok if r["recording"]["finalised"] and r["recording"]["error"] is None),
    }


def _line(name: str, p: dict) -> str:
    return (f"{name:10s} {p['attempts']:3d} attempts, {p['successes']:3d} placed; {p['cycles']:3d} cycles: dead time median "
            f"{p['dead_time_ms_median']:.1f} ms, mean {p['dead_time_ms_mean']:.1f} ms, p90 {p['dead_time_ms_p90']:.1f} ms, "
            f"{p['cycles_without_wait']} without a wait; cycle {p['cycle_time_s_median_of_runs']:.3f} s; "
            f"drive faults {p['drive_faults']} ({p['drive_faults_after_host_stall']} within 1 s after the host stopped a CPU), "
            f"holds resumed from {p['drive_holds_resumed']}; host stopped a CPU {p['host_stalls']} times "
            f"(longest {p['host_stall_ms_max']} ms, steal {p['steal_s']} s); slowest real-time factor {p['real_time_factor_min']}; "
            f"recordings finalised and read through {p['recordings_read_through']} of {p['runs'] - p['runs_failed']}")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench realtime", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=parse_seeds, default=parse_seeds("0-4"), help="piles, e.g. 0-4 or 0,2,7 (default: 0-4)")
    parser.add_argument("--scenario", default="all_mixed", help="(default: %(default)s)")
    parser.add_argument("--parts", type=int, default=12, help="(default: %(default)s)")
    parser.add_argument("--with-sequential", action="store_true", help="also run every pile as the sequential baseline")
    parser.add_argument("--max-wall-s", type=float, default=300.0, help="wall-time limit per pile (default: %(default)s)")
    parser.add_argument("--busy-loops", type=int, default=0, metavar="N",
                        help="N busy loops compete for the cores during the whole run (default: %(default)s)")
    parser.add_argument("--run-root", type=Path, default=None, help="folder for the runs (default: runs/bench_realtime_<time>)")
    parser.add_argument("--out", type=Path, default=Path("out/bench_realtime.json"), help="(default: %(default)s)")
    args = parser.parse_args(argv)
    root = args.run_root or Path("runs") / time.strftime("bench_realtime_%Y%m%d_%H%M%S")
    modes = [("pipelined", False)] + ([("sequential", True)] if args.with_sequential else [])
    result: dict = {"seeds": args.seeds, "scenario": args.scenario, "parts": args.parts, "run_root": str(root),
                    "busy_loops": args.busy_loops}
    with busy_loops(args.busy_loops) as pids:
        if pids:
            print(f"{len(pids)} busy loops running (pids {', '.join(map(str, pids))})", flush=True)
        _run_modes(args, root, modes, result)
    print()
    for name, _ in modes:
        print(_line(name, result[name]["pooled"]))
    if args.with_sequential:
        ratio = result["pipelined"]["pooled"]["cycle_time_s_median_of_runs"] / result["sequential"]["pooled"]["cycle_time_s_median_of_runs"]
        result["cycle_time_ratio_pipelined_over_sequential"] = ratio
        print(f"cycle time pipelined / sequential: {ratio:.3f} (gain {100 * (1 - ratio):.1f}%)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"\nwritten to {args.out}; runs in {root}")
    return 0 if all(result[name]["pooled"]["runs_failed"] == 0 for name, _ in modes) else 1


def _run_modes(args: argparse.Namespace, root: Path, modes: list[tuple[str, bool]], result: dict) -> None:
    t0 = time.monotonic()
    for name, sequential in modes:
        runs = []
        for seed in args.seeds:
            r = run_pile(seed, root / f"{name}_seed{seed}", args, sequential)
            runs.append(r)
            if "error" in r:
                print(f"  {name} seed {seed}: {r['error']}", flush=True)
            else:
                print(f"  {name} seed {seed}: {r['successes']}/{r['attempts']} placed, dead time per cycle "
                      f"{[round(1e3 * t) for t in r['dead_times_s']]} ms, vision {r['vision_ms_median']:.0f} ms, "
                      f"real-time factor {r['real_time_factor']}, {r['parts_in_bin_at_end']} of {r['parts_in_pile']} left, "
                      f"drive faults {r['drive_faults']}, holds resumed from {r['drive_holds_resumed']}, "
                      f"host stopped a CPU {r['host_stalls']} times ({time.monotonic() - t0:.0f} s)", flush=True)
        result[name] = {"pooled": pooled(runs), "runs": runs}


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
