"""``binpick bench sim``: real-time factor of the emulator with a 20-part pile, the arm moving and depth
at 30 Hz, and the render and noise time per depth frame.

Runs over the same scene (seeded, so they are comparable):
  sync      depth rendered inside the step (lockstep mode's way), as fast as possible;
  threaded, process
            depth rendered from a snapshot in a thread / in a child process with its own GIL
            (real-time mode's way; the service uses the process), as fast as possible without
            dropping a frame: the throughput real-time mode has to work with;
  realtime_process, realtime_threaded, realtime_sync
            paced by the wall clock (late ticks run back to back to catch up): achieved factor,
            late ticks (a tick started over one cycle late), largest lag, dropped frames;
  service_realtime_with_recorder (--service-seconds)
            the cell as deployed: emulator, controller, vision and recorder as separate processes,
            the factor from the emulator's stats key, and the cores each service used.
The arm follows a transfer-like motion over the bin with the hand-joint excitation superposed.
Prints a JSON document and writes it to --out (default out/bench_sim.json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sim.commands import Command, JointCommand  # noqa: E402
from sim.config import EmulatorConfig  # noqa: E402
from sim.piles import make_pile  # noqa: E402
from sim.emulator import CellEmulator  # noqa: E402
from sim.realtime import RealtimeRunner  # noqa: E402
from sim.scenes import hand_excitation  # noqa: E402


def _trajectory(q_home: np.ndarray):
    """Setpoint generator: joint 1 swings +-0.35 rad at 0.2 Hz, hand joints excited."""
    def at(t_s: float):
        q, qd = hand_excitation(q_home, t_s, amplitude_rad=(0.25, 0.25, 0.25))
        w = 2 * np.pi * 0.2
        q[0] += 0.35 * (1 - np.cos(w * t_s))
        qd[0] += 0.35 * w * np.sin(w * t_s)
        return q, qd
    return at


def _pct(xs, p):
    return float(np.percentile(np.asarray(xs) * 1e3, p)) if len(xs) else float("nan")


def _emulator(parts, seed, depth, sink=None, block=False):
    return CellEmulator(EmulatorConfig(seed=seed), parts=parts, depth=depth, depth_sink=sink, depth_block=block)


def run(n_parts: int, pile: str, seconds: float, seed: int) -> dict:
    t0 = time.perf_counter()
    p = make_pile(pile, seed, n_parts)
    pile_s = time.perf_counter() - t0
    result = {"pile": pile, "parts_requested": n_parts, "parts_in_bin": len(p.parts),
              "pile_build_wall_s": pile_s, "sim_seconds_per_run": seconds,
              "machine": {"cpus": os.cpu_count(), "python": platform.python_version()}}

    # sync
    e = _emulator(p.parts, seed, "sync")
    traj = _trajectory(e.last_output.robot.setpoint_rad.copy())
    n_steps = int(round(seconds / e.cycle_s))
    t0 = time.perf_counter()
    frames = 0
    for n in range(n_steps):
        q, qd = traj((n + 1) * e.cycle_s)
        o = e.step(Command(JointCommand(e.step_index, q, qd)))
        frames += o.depth is not None
    wall = time.perf_counter() - t0
    cam = e.depth_camera
    result["sync"] = {
        "real_time_factor": seconds / wall, "wall_s": wall, "depth_frames": frames,
        "physics_ms_per_step": e.physics_s / n_steps * 1e3,
        "render_ms": {"median": _pct(cam.render_s[1:], 50), "p99": _pct(cam.render_s[1:], 99)},
        "noise_ms": {"median": _pct(cam.noise_s[1:], 50), "p99": _pct(cam.noise_s[1:], 99)},
    }
    e.close()

    # threaded, unpaced, waiting for the render thread rather than dropping frames
    # unpaced, the render in a thread / a child process, stepping waiting for it rather than dropping frames
    for key, mode in (("threaded", "async"), ("process", "process")):
        got = []
        e = _emulator(p.parts, seed, mode, got.append, block=True)
        t0 = time.perf_counter()
        for n in range(n_steps):
            q, qd = traj((n + 1) * e.cycle_s)
            e.step(Command(JointCommand(e.step_index, q, qd)))
        wall_phys = time.perf_counter() - t0
        cam = e.depth_camera
        dropped = e.depth_frames_dropped
        e.close()
        wall = time.perf_counter() - t0
        result[key] = {
            "real_time_factor": seconds / wall, "physics_thread_rtf": seconds / wall_phys,
            "depth_frames": len(got), "dropped_frames": dropped,
            "render_ms": {"median": _pct(cam.render_s[1:], 50), "p99": _pct(cam.render_s[1:], 99)},
            "noise_ms": {"median": _pct(cam.noise_s[1:], 50), "p99": _pct(cam.noise_s[1:], 99)},
        }

    # realtime, paced: depth in a child process, in a thread, and inside the step
    for key, mode in (("realtime_process", "process"), ("realtime_threaded", "async"), ("realtime_sync", "sync")):
        got = []
        e = _emulator(p.parts, seed, mode, got.append if mode != "sync" else None)
        state = {"n": 0}

        def source(e=e, state=state):
            state["n"] += 1
            q, qd = traj(state["n"] * e.cycle_s)
            return Command(JointCommand(e.step_index, q, qd))

        def sink(o, got=got):
            if o.depth is not None:
                got.append(o.depth)

        stats = RealtimeRunner(e, source, sink).run(seconds)
        dropped = e.depth_frames_dropped
        e.close()
        result[key] = {
            "real_time_factor": stats.real_time_factor, "late_ticks": stats.late_ticks, "steps": stats.steps,
            "max_lag_ms": stats.max_lag_s * 1e3, "depth_frames": len(got), "dropped_frames": dropped,
        }
    result["load_average_1min"] = os.getloadavg()[0]
    return result


def _cpu_s_by_group(groups: dict[str, int]) -> dict[str, float]:
    """CPU seconds (user + system) used so far by every process in each named process group (Linux /proc)."""
    tick = os.sysconf("SC_CLK_TCK")
    by_pgid = {pgid: name for name, pgid in groups.items()}
    out = {name: 0.0 for name in groups}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # the process ended while we looked
        name = by_pgid.get(int(fields[2]))  # fields after the command: state, ppid, pgrp, ...
        if name is not None:
            out[name] += (int(fields[11]) + int(fields[12])) / tick
    return out


def run_service_with_recorder(n_parts: int, pile: str, seconds: float, seed: int) -> dict:
    """The emulator as the cell runs it: `binpick sim --mode realtime` with the controller moving the
    arm and the recorder writing every key (depth included) to MCAP, all separate processes; the
    real-time factor and late ticks come from the emulator's stats key."""
    import tempfile
    import time as _time

    from bench.control import read_stats
    from binpick import keys
    from binpick.launch.deployment import parse_deployment
    from binpick.launch.launcher import Launcher
    from binpick.transport import ZenohSettings, close_session, open_session
    from experiments.demo import free_port

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    run_dir = Path(tempfile.mkdtemp(prefix="bench_sim_"))
    deployment = {
        "router": {"embedded": True, "endpoint": endpoint},
        "restart_policy": {"max_restarts": 0},
        "services": [
            {"name": "recorder", "argv": ["binpick", "record", "-o", "{run_dir}/bench.mcap"]},
            {"name": "controller", "argv": ["binpick", "controller", "--mode", "realtime"]},
            {"name": "vision", "argv": ["binpick", "vision", "--no-debug-images"]},
            {"name": "sim", "argv": ["binpick", "sim", "--mode", "realtime", "--scenario", pile, "--parts", str(n_parts),
                                     "--seed", str(seed)], "env": {"MUJOCO_GL": "egl"}, "startup_timeout_s": 90},
        ],
    }
    launcher = Launcher(parse_deployment(deployment), run_dir=run_dir, out=lambda line: None)
    launcher.start()
    session = open_session(ZenohSettings(connect=(endpoint,)))
    try:
        groups = {name: pids[0] for name, pids in launcher.pids().items() if pids}
        cpu0, t0, own0 = _cpu_s_by_group(groups), _time.monotonic(), _time.process_time()
        t_end = t0 + seconds
        while _time.monotonic() < t_end and not launcher.failed:
            launcher.poll()
            _time.sleep(0.1)
        cpu1, t1, own1 = _cpu_s_by_group(groups), _time.monotonic(), _time.process_time()
        sim = read_stats(session, "sim", keys.DEFAULT_CELL)
        rec = read_stats(session, "recorder", keys.DEFAULT_CELL)
    finally:
        close_session(session)
        launcher.stop()
    out = {"wall_s": seconds, "run_dir": str(run_dir),
           # cores each service used over the window (its process group: the sim's render child included)
           "cores_by_service": {**{n: round((cpu1.get(n, 0.0) - cpu0.get(n, 0.0)) / (t1 - t0), 3) for n in groups},
                                "router_and_launcher": round((own1 - own0) / (t1 - t0), 3)},
           "load_average_1min": os.getloadavg()[0]}
    if sim is not None:
        out["real_time_factor"] = sim.values.get("real_time_factor")
        out["late_ticks"] = sim.values.get("late_ticks")
        out["steps"] = sim.counters.get("steps")
    if rec is not None:
        out["recorded_messages"] = int(sum(v for k, v in rec.counters.items() if k.startswith("recorded/")))
        out["recorded_depth_frames"] = int(rec.counters.get(f"recorded/{keys.KINECT_DEPTH.key()}", 0))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="binpick bench sim", description=__doc__.splitlines()[0])
    ap.add_argument("--parts", type=int, default=20)
    ap.add_argument("--pile", default="all_mixed")
    ap.add_argument("--seconds", type=float, default=4.0, help="sim seconds per run")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="out/bench_sim.json")
    ap.add_argument("--service-seconds", type=float, default=30.0,
                    help="wall seconds of the service phase (sim + controller + vision + recorder processes); 0 skips it")
    a = ap.parse_args(argv)
    res = run(a.parts, a.pile, a.seconds, a.seed)
    if a.service_seconds > 0:
        res["service_realtime_with_recorder"] = run_service_with_recorder(a.parts, a.pile, a.service_seconds, a.seed)
    text = json.dumps(res, indent=2)
    print(text)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
