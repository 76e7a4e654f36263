"""``binpick demo``: the whole cell on loopback. The launcher starts the recorder, the controller,
the vision service and the MuJoCo emulator as separate processes (Zenoh peers of the launcher's
embedded router); the controller clears a pile (default: the mixed pile of Fig. 8(d)); this command
shows progress, judges each attempt from the emulator's ground truth (as an evaluator, apart from
the services), prints a summary table and writes the recording and ``summary.json`` to the run folder.
"""
from __future__ import annotations

import argparse
import json
import queue
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from binpick import keys
from binpick.cell.cell import load_cell
from binpick.launch.deployment import parse_deployment
from binpick.launch.errors import LaunchError
from binpick.launch.launcher import Launcher, new_run_dir
from binpick.msgs.convert import pose_X, vec3
from binpick.msgs.v1 import cycle_pb2
from binpick.service.frame import apply_niceness
from binpick.transport import TypedSubscriber, ZenohSettings, close_session, open_session
from binpick.security.session import client_settings, secure_deployment, with_direct_link
from binpick.transport.session import DEFAULT_ROUTER_ENDPOINT
from experiments.evaluator import GraspEvaluator
from binpick.viz.run_plots import write_plots
from services.estimation.controller import DRIVE_FAULT_DETAIL
from sim.config import EmulatorConfig

DEFAULT_ROUTER_PORT = int(DEFAULT_ROUTER_ENDPOINT.rsplit(":", 1)[1])
_EDGE = {cycle_pb2.CycleEvent.START: "start", cycle_pb2.CycleEvent.END: "end", cycle_pb2.CycleEvent.INSTANT: "instant"}


def free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def port_is_free(port: int) -> bool:
    import socket

    with socket.socket() as sock:
        try:
            sock.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def router_port(requested: int) -> int:
    """``requested``, or (0) the default router port when it is free, so that ``binpick status``
    finds the demo from anywhere, else a free one (the tools find that through runs/latest)."""
    if requested:
        return requested
    return DEFAULT_ROUTER_PORT if port_is_free(DEFAULT_ROUTER_PORT) else free_port()


def exit_status(finished: str, last_attempt_detail: str, drive_faults: int) -> tuple[int, str | None]:
    """The demo's exit status and, when it is not 0, the one line that says why."""
    if finished == "interrupted":
        return 130, "interrupted"
    if finished == "time limit":
        return 1, "the run did not end within the time limit (--max-sim-s, --max-wall-s)"
    if last_attempt_detail == DRIVE_FAULT_DETAIL:
        return 1, f"the run ended after a drive fault ({drive_faults} in all): the drives refused the commands"
    return 0, None


# Real time on a busy machine: the 2 ms loop first, then the emulated drives (both SCHED_FIFO, as
# a real-time controller and the robot's own hardware would be), then vision, ahead of the emulated
# Kinect's renderer (-10): vision's bursts are on the robot's path, a frame dropped meanwhile is not.
# The recorder at the renderer's level: at 0, beside two busy loops, it got a tenth of the 0.36 of a
# core it needs and dropped 45% of the run's messages at its stop. The router carries the depth
# frames to vision: at 0, beside two busy loops, they reached vision 10 s late.
REALTIME_SCHEDULING = {
    "controller": ["--rt-priority", "20"],
    "sim": ["--rt-priority", "10"],
    "vision": ["--nice", "-15"],
    "recorder": ["--nice", "-10"],
}
# A recorder behind the cell (a loaded machine: 80k samples at the end of a run beside two busy
# loops) drops at its stop what it could not write within this; the launcher's grace covers it.
RECORDER_DRAIN_S = 20
ROUTER_NICE = -10  # as the two-host files run theirs


def deployment(args, endpoint: str) -> dict:
    mode = "lockstep" if args.lockstep else "realtime"
    controller = ["binpick", "controller", "--mode", mode, "--program", args.program]
    if args.sequential:
        controller.append("--sequential")
    for item in args.set:
        controller += ["--set", item]
    sim = ["binpick", "sim", "--scenario", args.scenario, "--seed", str(args.seed), "--mode", mode]
    if args.parts:
        sim += ["--parts", str(args.parts)]
    if args.objects:  # the emulator's 'user' pile: a seeded sample of the folder's meshes
        sim += ["--objects", str(Path(args.objects).resolve()), "--scale", repr(args.scale)]
    vision = ["binpick", "vision"]
    if mode == "realtime":
        controller += REALTIME_SCHEDULING["controller"]
        sim += REALTIME_SCHEDULING["sim"]
        vision += REALTIME_SCHEDULING["vision"]
    services = []
    if not args.no_record:
        # stopped last, with the machine to itself: up to RECORDER_DRAIN_S to write what it still holds
        recorder = ["binpick", "record", "-k", "binpick/{cell}/**", "-o", "{run_dir}/demo.mcap", "--stop-drain", str(RECORDER_DRAIN_S)]
        if mode == "realtime":
            recorder += REALTIME_SCHEDULING["recorder"]
        services.append({"name": "recorder", "argv": recorder, "startup_timeout_s": 20})
    if args.foxglove is not None:  # a viewer: not waited for, and its failure never stops the cell
        services.append({"name": "foxglove", "argv": ["binpick", "foxglove", "--port", str(args.foxglove)],
                         "liveliness": None, "critical": False, "identity": "viewer"})
    services += [
        {"name": "controller", "argv": controller, "startup_timeout_s": 30},
        {"name": "vision", "argv": vision, "startup_timeout_s": 30},
        {"name": "sim", "argv": sim, "env": {"MUJOCO_GL": "egl"}, "startup_timeout_s": 90},
    ]
    return {
        "description": "binpick demo",
        "cell": args.cell,
        "router": {"embedded": True, "endpoint": endpoint, **({"nice": ROUTER_NICE} if mode == "realtime" else {})},
        "zenoh": {"mode": "peer"},
        "restart_policy": {"initial_delay_s": 0.5, "max_delay_s": 5, "max_restarts": 2, "window_s": 60},
        "shutdown": {"sigint_grace_s": RECORDER_DRAIN_S + 5, "sigterm_grace_s": 3, "order": "reverse"},
        "services": services,
    }


class DemoWatcher:
    """Listens to the cell as an evaluator: cycle events, truth poses, joint states, vision results."""

    def __init__(self, session, cell: str):
        c = load_cell()
        self.evaluator = GraspEvaluator(c.bin, c.dropoff)
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.subs = [TypedSubscriber(session, t.key(cell), t, on_message=self.inbox.put)
                     for t in (keys.CYCLE_EVENTS, keys.TRUTH_PARTS, keys.TRUTH_GRASP, keys.JOINT_STATE, keys.VISION_RESULT)]
        self.finished: str | None = None
        self.vision_ms: list[float] = []
        self.events = 0
        self.sim_time_s = 0.0
        self.drive_faults = 0
        self.last_attempt_detail = ""
        # wall-clock time of each attempt's end and of each vision reply, in order: for evaluators that
        # time a fault from outside the cell (bench two-host: the first part placed after the link returns)
        self.attempt_end_wall_s: list[float] = []
        self.vision_wall_s: list[float] = []

    def drain(self, report) -> None:
        while True:
            try:
                r = self.inbox.get_nowait()
            except queue.Empty:
                return
            msg = r.msg
            stamp = int(msg.header.stamp_ns)
            self.sim_time_s = max(self.sim_time_s, stamp * 1e-9)
            if r.key.endswith(keys.CYCLE_EVENTS.suffix):
                self.events += 1
                edge = _EDGE[msg.edge]
                self.evaluator.observe_events(stamp, [(msg.phase, edge, msg.detail)])
                if msg.phase == "attempt" and edge == "end":
                    self.last_attempt_detail = msg.detail
                    self.attempt_end_wall_s.append(time.time())
                    report(f"  attempt {msg.attempt} at {stamp * 1e-9:7.2f} s sim time: {msg.detail}")
                if msg.phase == "run" and edge == "instant" and msg.detail.startswith("drive fault"):
                    self.drive_faults += 1
                    report(f"  {stamp * 1e-9:7.2f} s sim time: {msg.detail}")
                if msg.phase == "run" and edge == "end":
                    self.finished = msg.detail
            elif r.key.endswith(keys.TRUTH_PARTS.suffix):
                self.evaluator.kinds = {p.name: p.kind for p in msg.parts}
                self.evaluator.observe_parts(stamp, {p.name: pose_X(p.X_WO) for p in msg.parts},
                                             {p.name: vec3(p.p_W_com) for p in msg.parts if p.HasField("p_W_com")})
            elif r.key.endswith(keys.TRUTH_GRASP.suffix):
                if msg.part:  # the part in the jaws names the attempt's kind; an empty grasp has none
                    self.evaluator.observe_target(msg.part, None)
            elif r.key.endswith(keys.JOINT_STATE.suffix):
                self.evaluator.observe_joints(stamp, np.asarray(msg.velocity_radps))
            else:
                self.vision_ms.append(msg.timings.total_ms)
                self.vision_wall_s.append(time.time())

    def close(self) -> None:
        for s in self.subs:
            s.undeclare()


def watch(watcher: DemoWatcher, stop: threading.Event, max_sim_s: float, max_wall_s: float, t0: float,
          poll=lambda: None, failed=lambda: None) -> str | None:
    """Drain ``watcher`` until the run ends, ``stop`` is set or a time limit passes, printing each
    attempt; ``poll``/``failed``: the launcher's, when the cell is ours. Returns why the cell failed."""
    last_note = 0.0
    while not stop.is_set():
        poll()
        watcher.drain(lambda line: print(line, flush=True))
        if failed():
            return failed()
        if watcher.finished is not None:
            # let the evaluator see where the last part came to rest
            settle_until = time.monotonic() + 3.0
            while time.monotonic() < settle_until and watcher.evaluator.pending():
                watcher.drain(lambda line: print(line, flush=True))
                time.sleep(0.05)
            return None
        if watcher.sim_time_s >= max_sim_s or time.monotonic() - t0 >= max_wall_s:
            watcher.finished = "time limit"
            return None
        if time.monotonic() - last_note > 15.0:
            last_note = time.monotonic()
            print(f"  ... {watcher.sim_time_s:.1f} s sim time, {time.monotonic() - t0:.0f} s wall", flush=True)
        time.sleep(0.02)
    return None


def watched_summary(watcher: DemoWatcher | None, t0: float) -> dict:
    """What an evaluator saw of a run: the evaluator's figures, vision time, how the run ended."""
    return {
        **(watcher.evaluator.summary() if watcher else {}),
        "vision_ms_median": float(np.median(watcher.vision_ms)) if watcher and watcher.vision_ms else float("nan"),
        "finished": watcher.finished if watcher and watcher.finished else "interrupted",
        "drive_faults": watcher.drive_faults if watcher else 0,
        "sim_time_s": watcher.sim_time_s if watcher else 0.0,
        "wall_time_s": time.monotonic() - t0,
    }


def summary_table(summary: dict) -> str:
    rows = [
        ("attempts", f"{summary['attempts']}"),
        ("successes", f"{summary['successes']}"),
        ("success rate", f"{100 * summary['success_rate']:.1f}% (95% CI {100 * summary['success_rate_ci95'][0]:.1f}-{100 * summary['success_rate_ci95'][1]:.1f}%)"
         if summary["attempts"] else "-"),
        ("cycle time (median, pick to pick)", f"{summary['cycle_time_s_median']:.3f} s"),
        ("dead time (median, robot waiting)", f"{1000 * summary['dead_time_s_median']:.1f} ms"),
        ("vision time per pose (median)", f"{summary['vision_ms_median']:.1f} ms"),
        ("drive faults (recovered from)", f"{summary.get('drive_faults', 0)}"),
        ("finished", summary["finished"]),
        ("left in the bin", f"{summary['parts_in_bin_at_end']} of {summary['parts_in_pile']} parts"
         + (" (" + ", ".join(f"{k} {n}" for k, n in summary.get("parts_in_bin_at_end_by_kind", {}).items()) + ")"
            if summary.get("parts_in_bin_at_end_by_kind") else "") if "parts_in_pile" in summary else "-"),
    ]
    w = max(len(a) for a, _ in rows)
    return "\n".join(f"{a:<{w}}  {b}" for a, b in rows)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick demo", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="all_mixed", help="pile type (identical_metal, mixed_metal, toys, all_mixed; default: %(default)s)")
    parser.add_argument("--parts", type=int, default=12, help="parts in the pile (default: %(default)s, as the experiments)")
    parser.add_argument("--seed", type=int, default=0, help="scene seed (default: %(default)s)")
    parser.add_argument("--objects", type=Path, help="pile the .obj/.stl meshes of this folder instead (a seeded sample of --parts of them)")
    parser.add_argument("--scale", type=float, default=1.0, help="metres per unit of the --objects meshes (default: %(default)s; 0.001 for millimetres)")
    parser.add_argument("--lockstep", action="store_true", help="deterministic lockstep instead of real time")
    parser.add_argument("--sequential", action="store_true", help="the baseline: vision only after each place, the robot waiting")
    parser.add_argument("--max-sim-s", type=float, default=240.0, help="stop after this much sim time (default: %(default)s)")
    parser.add_argument("--max-wall-s", type=float, default=900.0, help="stop after this much wall time (default: %(default)s)")
    parser.add_argument("--run-dir", type=Path, help="run folder (default: runs/<timestamp>)")
    parser.add_argument("--port", type=int, default=0,
                        help=f"router port on 127.0.0.1 (default: {DEFAULT_ROUTER_PORT} if free, else a free one; "
                             "binpick status, get and record find it through runs/latest either way)")
    parser.add_argument("--cell", default=keys.DEFAULT_CELL, help="cell name (default: %(default)s)")
    parser.add_argument("--no-record", action="store_true", help="do not record the run")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a controller setting")
    parser.add_argument("--nice", type=int, default=None, metavar="N",
                        help="niceness of this process (the launcher and the judge of the attempts) and of its session's "
                             "autogroup: on a busy machine a starved judge misses attempts; best in a session of its own, "
                             "as `binpick bench realtime` runs it (default: unchanged)")
    parser.add_argument("--program", choices=("unknown-objects", "known-parts"), default="unknown-objects",
                        help="robot program: unknown objects (Section IV-A) or known piston rods with inertial estimation (IV-B) (default: %(default)s)")
    parser.add_argument("--foxglove", type=int, nargs="?", const=8765, metavar="PORT",
                        help="serve the cell live to Foxglove on ws://127.0.0.1:PORT (default port 8765; binpick foxglove)")
    link = parser.add_mutually_exclusive_group()
    link.add_argument("--secure", dest="secure", action="store_true", default=True,
                      help="a keystore in the run folder, mutual TLS and access control, the drives and the "
                           "controller linked straight to each other (the default)")
    link.add_argument("--insecure", dest="secure", action="store_false",
                      help="plain TCP on loopback, no identities, every service a peer (the old layout)")
    args = parser.parse_args(argv)

    endpoint = f"tcp/127.0.0.1:{router_port(args.port)}"
    run_dir = args.run_dir or new_run_dir()
    # --- security (binpick/security): the cell's own CA in the run folder, every link mutual TLS.
    # The router counts refusals in lockstep; in real time the count (0.06 of a core at 2500 msg/s,
    # bench secure_link) is left off, the rules are enforced all the same.
    keystore = Path(run_dir) / "keystore" if args.secure else None
    spec = deployment(args, endpoint) if keystore is None else \
        secure_deployment(deployment(args, endpoint), keystore, audit=args.lockstep)
    if keystore is not None:
        # the drives and the controller link straight to each other (mutual TLS, each session
        # enforcing the cell's rules): through the router process every command waited for it
        spec = with_direct_link(spec, f"tls/127.0.0.1:{free_port()}")
    endpoint = spec["router"]["endpoint"]
    tool_args = "" if keystore is None else f" --keystore {keystore}"
    # ---
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    print(f"binpick demo: {args.scenario} pile of {args.parts}, seed {args.seed}, {'lockstep' if args.lockstep else 'real time'}"
          f"{', sequential baseline' if args.sequential else ''}; run folder {run_dir}", flush=True)
    apply_niceness(args.nice)
    launcher = Launcher(parse_deployment(spec), run_dir=run_dir)
    t0 = time.monotonic()
    watcher = session = None
    try:
        launcher.start()
        default_port = endpoint.rsplit(":", 1)[1] == str(DEFAULT_ROUTER_PORT)
        elsewhere = "" if default_port and keystore is None else f" (from another folder add --connect {endpoint}{tool_args})"
        print(f"  query the running cell from another shell: binpick status; "
              f"binpick get 'binpick/{args.cell}/**/$*pose'{elsewhere}", flush=True)
        if args.foxglove is not None:
            print(f"  live in Foxglove: open a connection to ws://127.0.0.1:{args.foxglove} (layout deploy/foxglove/binpick.json)", flush=True)
        session = open_session(ZenohSettings(connect=(endpoint,)) if keystore is None
                               else client_settings(keystore, "evaluator", (endpoint,)))
        watcher = DemoWatcher(session, args.cell)
        failed = watch(watcher, stop, args.max_sim_s, args.max_wall_s, t0, poll=launcher.poll, failed=lambda: launcher.failed)
        if failed:
            print(f"binpick demo: the cell failed: {failed}", file=sys.stderr)
    except LaunchError as exc:
        print(f"binpick demo: {exc}", file=sys.stderr)
        launcher.stop()
        return 1
    finally:
        if watcher is not None:
            watcher.drain(lambda line: None)
            watcher.close()
        if session is not None:
            close_session(session)
        launcher.stop()
    summary = {
        **watched_summary(watcher, t0),
        "mode": "lockstep" if args.lockstep else "realtime",
        "sequential": args.sequential,
        "scenario": args.scenario, "parts": args.parts, "seed": args.seed,
        # binpick sim runs the default emulator configuration: the truth perturbed from the cell file
        "emulator_perturbed": EmulatorConfig().perturbed,
        "recording": str(run_dir / "demo.mcap") if not args.no_record else None,
    }
    (Path(run_dir) / "summary.json").write_text(json.dumps(summary, indent=2))
    plots = write_plots(Path(run_dir), [watcher.evaluator.phase_log], summary, title="binpick demo") if watcher else []
    print()
    print(summary_table(summary))
    print(f"\nrecording and logs in {run_dir} (binpick info {run_dir}/demo.mcap); plots {', '.join(Path(p).name for p in plots)}")
    if launcher.failed:
        return 1
    status, why = exit_status(summary["finished"], watcher.last_attempt_detail if watcher else "", summary["drive_faults"])
    if why:
        print(f"binpick demo: {why}", file=sys.stderr)
    return status
