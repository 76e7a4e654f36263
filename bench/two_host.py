"""``binpick bench two-host``: the two-host layout for real, on two network stacks, and its link.

Runs ``deploy/two_host/vision_host.json`` in one network namespace and
``deploy/two_host/realtime_host.json`` in another, joined by a veth pair (192.168.10.1 and .2, the
addresses the files name), each host's ``binpick router`` enforcing the cell's access control, the
two linked over mutual TLS. ``binpick watch`` judges each pile from the emulator's truth on the
real-time host. Cases, each over the same piles (``--seeds``):

  single    the same cell on one host (``binpick demo``, real time, one router): the reference figure
  two-host  the two-host layout, nothing done to the link
  cut       the link cut for ``--cut-s`` (both veth ends down) after the pile's second attempt, then
            restored; ``recovered_s``: from the restore to the first part placed after it
  latency   ``--latency-ms`` added each way by a delaying TCP relay between the routers (this kernel
            has no netem)

Writes JSON with, per case, ``attempts``, ``placed``, ``drive_faults``, ``dead_time_ms_median``
(pooled over the cycles), ``link_cut_s``, ``recovered_s`` and ``latency_ms``, and the runs' folders.
Needs root (or CAP_SYS_ADMIN and CAP_NET_ADMIN) to make the namespaces; says so and exits 2 without.
The figures depend on the machine's load: run it on a quiet machine.
"""
from __future__ import annotations

import argparse
import json
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from bench._netns import NamespaceError, TwoHosts, unique_tag
from bench.host_stalls import HostStallWatch
from bench.realtime import (DRIVE_HOLD_LINE, JUDGE_NICE, faults_after_host_stall, parse_seeds, pooled, recording_check,
                            run_pile, sim_log_figures)
from binpick.security.certs import init_keystore

REPO = Path(__file__).resolve().parents[1]
DEPLOY = REPO / "deploy" / "two_host"
ROUTER_PORT = 7447
RELAY_PORT = 7450
CASES = ("single", "two-host", "cut", "latency")


def _binpick(*args: str) -> list[str]:
    return [sys.executable, "-m", "binpick.cli.main", *args]


def _router_flags(argv: list[str], flag: str) -> tuple[str, ...]:
    return tuple(argv[i + 1] for i, a in enumerate(argv) if a == flag)


def host_files(folder: Path, seed: int, scenario: str, parts: int, realtime_connect: str | None,
               zenohd: Path | None = None) -> tuple[Path, Path]:
    """Copies of the two deployment files in ``folder/two_host`` (their keystore: ``folder/keystore``),
    with the pile's seed and, for the real-time host's router, another endpoint of the vision host.
    ``zenohd``: each host's router is that binary, with the config ``binpick certs router-config``
    writes (the same mutual TLS and access control), instead of ``binpick router``."""
    from binpick.security.session import router_config

    out = folder / "two_host"
    out.mkdir(parents=True, exist_ok=True)
    specs = {name: json.loads((DEPLOY / f"{name}_host.json").read_text()) for name in ("vision", "realtime")}
    for host, spec in specs.items():
        for service in spec["services"]:
            argv = service["argv"]
            if service["name"] == "sim":
                argv[argv.index("--seed") + 1] = str(seed)
                argv += ["--scenario", scenario, "--parts", str(parts)]
            if service["name"] == "router" and realtime_connect is not None and "--connect" in argv:
                argv[argv.index("--connect") + 1] = realtime_connect
            if service["name"] == "router" and zenohd is not None:
                config = out / f"{host}_router.json5"
                config.write_text(json.dumps(router_config(folder / "keystore", _router_flags(argv, "--listen"),
                                                           _router_flags(argv, "--connect")), indent=2))
                service["argv"] = [str(zenohd), "-c", str(config)]
    paths = out / "vision_host.json", out / "realtime_host.json"
    for path, host in zip(paths, ("vision", "realtime")):
        path.write_text(json.dumps(specs[host], indent=2))
    return paths


class _Lines:
    """A child's stdout read on a thread: every line kept, and waitable for a pattern."""

    def __init__(self, proc: subprocess.Popen, log: Path):
        self.proc, self.lines = proc, []
        self._cond = threading.Condition()
        self._log = open(log, "w", buffering=1)
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self._log.write(line)
            with self._cond:
                self.lines.append(line)
                self._cond.notify_all()
        self._log.close()
        self.proc.wait()
        with self._cond:  # the child has ended: a waiter stops waiting for a line that cannot come
            self._cond.notify_all()

    def wait_for(self, pred, timeout_s: float) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: any(pred(l) for l in self.lines) or self.proc.poll() is not None, timeout_s) \
                and any(pred(l) for l in self.lines)

    def count(self, pred) -> int:
        with self._cond:
            return sum(1 for l in self.lines if pred(l))


def _start(hosts: TwoHosts, host: str, argv: list[str], log: Path) -> _Lines:
    proc = subprocess.Popen(hosts.argv(host, argv), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            stdin=subprocess.DEVNULL, cwd=REPO)
    return _Lines(proc, log)


def _stop(children: list[_Lines], grace_s: float = 20.0) -> None:
    for c in reversed(children):
        if c.proc.poll() is None:
            c.proc.send_signal(2)  # SIGINT: a launcher stops its services in order and finalises the recording
        try:
            c.proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            c.proc.kill()
            c.proc.wait()


def _is_attempt(line: str) -> bool:
    return line.startswith("  attempt ")


def run_two_host_pile(hosts: TwoHosts, case: str, seed: int, run_dir: Path, args: argparse.Namespace) -> dict:
    """One pile on the two hosts; ``case``: two-host, cut or latency. Beside it the host-stall watch
    of ``binpick bench realtime``, so that a pile reports what that benchmark's piles do (``pooled``
    reads the same keys)."""
    with HostStallWatch() as watch:
        run = _two_host_pile(hosts, case, seed, run_dir, args)
    if "error" in run:
        return run
    host = run_dir / "realtime_host"
    controller_log = (host / "controller.log").read_text() if (host / "controller.log").exists() else ""
    return {**run, "drive_faults_after_host_stall": faults_after_host_stall(controller_log, watch.result),
            "drive_holds_resumed": controller_log.count(DRIVE_HOLD_LINE), **watch.result.summary(),
            "recording": recording_check(host / "cell.mcap")}


def _two_host_pile(hosts: TwoHosts, case: str, seed: int, run_dir: Path, args: argparse.Namespace) -> dict:
    if run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    keystore = init_keystore(run_dir / "keystore", router_hosts=("127.0.0.1", "localhost", hosts.vision_ip)).root
    via = f"tls/127.0.0.1:{RELAY_PORT}" if case == "latency" else None
    vision_file, realtime_file = host_files(run_dir, seed, args.scenario, args.parts, via, args.zenohd)
    children: list[_Lines] = []
    cut: dict = {}
    try:
        children.append(_start(hosts, "vision", _binpick("launch", str(vision_file), "--run-dir", str(run_dir / "vision_host")),
                               run_dir / "vision_launch.log"))
        if not children[-1].wait_for(lambda l: "services alive" in l, 60):
            return {"seed": seed, "error": f"the vision host did not come up (see {run_dir}/vision_launch.log)"}
        if via is not None:
            children.append(_start(hosts, "realtime", [sys.executable, "-m", "bench._delay_relay", "--listen", f"127.0.0.1:{RELAY_PORT}",
                                                        "--to", f"{hosts.vision_ip}:{ROUTER_PORT}", "--delay-ms", str(args.latency_ms)],
                                   run_dir / "relay.log"))
            children[-1].wait_for(lambda l: l.startswith("ready"), 20)
        realtime = _start(hosts, "realtime", _binpick("launch", str(realtime_file), "--run-dir", str(run_dir / "realtime_host")),
                          run_dir / "realtime_launch.log")
        children.append(realtime)
        # the evaluator joins once the host's router is up, before the emulator (and so the first attempt)
        if not realtime.wait_for(lambda l: "recorder" in l and "alive" in l, 60):
            return {"seed": seed, "error": f"the real-time host's recorder did not come up (see {run_dir}/realtime_launch.log)"}
        watch = _start(hosts, "realtime", _binpick("watch", "--connect", f"tls/127.0.0.1:{ROUTER_PORT}", "--keystore", str(keystore),
                                                   "--nice", str(JUDGE_NICE), "--max-wall-s", str(args.max_wall_s), "--out", str(run_dir / "watch.json")),
                       run_dir / "watch.log")
        children.append(watch)
        if case == "cut":
            if watch.wait_for(lambda l: watch.count(_is_attempt) >= 2, args.max_wall_s):
                cut["down_wall_s"] = time.time()
                hosts.set_link(False)
                time.sleep(args.cut_s)
                hosts.set_link(True)
                cut["up_wall_s"] = time.time()
        watch.proc.wait(timeout=args.max_wall_s + 120)
    finally:
        hosts.set_link(True)
        _stop(children)
    summary_path = run_dir / "watch.json"
    if not summary_path.exists():
        return {"seed": seed, "error": f"binpick watch wrote no summary (see {run_dir}/watch.log)"}
    s = json.loads(summary_path.read_text())
    rtf, late = sim_log_figures(run_dir / "realtime_host" / "sim.log")
    run = {
        "seed": seed, "attempts": s["attempts"], "successes": s["successes"],
        "dead_times_s": s.get("dead_times_s", []), "dead_time_s_median": s["dead_time_s_median"],
        "cycle_time_s_median": s["cycle_time_s_median"], "vision_ms_median": s["vision_ms_median"],
        "parts_in_bin_at_end": s.get("parts_in_bin_at_end"), "parts_in_pile": s.get("parts_in_pile"),
        "finished": s["finished"], "real_time_factor": rtf, "late_ticks": late, "drive_faults": s["drive_faults"],
        "run_dir": str(run_dir),
    }
    if cut:
        up = cut["up_wall_s"]
        run["link_cut_s"] = up - cut["down_wall_s"]
        placed_after = [t for t, ok in zip(s["attempt_end_wall_s"], s["attempt_outcomes"]) if ok and t > up]
        replies_after = [t for t in s["vision_reply_wall_s"] if t > up]
        run["recovered_s"] = placed_after[0] - up if placed_after else None
        run["vision_back_s"] = replies_after[0] - up if replies_after else None
        run["attempts_ended_during_cut"] = sum(1 for t in s["attempt_end_wall_s"] if cut["down_wall_s"] <= t <= up)
    return run


def case_figures(case: str, runs: list[dict], args: argparse.Namespace) -> dict:
    p = pooled(runs)
    ok = [r for r in runs if "error" not in r]
    out = {
        "attempts": p["attempts"], "placed": p["successes"], "drive_faults": p["drive_faults"],
        "dead_time_ms_median": p["dead_time_ms_median"], "dead_time_ms_p90": p["dead_time_ms_p90"],
        "cycles": p["cycles"], "cycle_time_s_median_of_runs": p["cycle_time_s_median_of_runs"],
        "vision_ms_median_per_run": p["vision_ms_median_per_run"], "real_time_factor_min": p["real_time_factor_min"],
        "runs": p["runs"], "runs_failed": p["runs_failed"],
        **{k: p[k] for k in ("drive_faults_after_host_stall", "drive_holds_resumed", "host_stalls", "host_stall_ms_max",
                             "recordings_read_through")},
        "success_rate": p["successes"] / p["attempts"] if p["attempts"] else float("nan"),
        "latency_ms": args.latency_ms if case == "latency" else 0.0,
    }
    if case == "cut":
        cuts = [r["link_cut_s"] for r in ok if "link_cut_s" in r]
        rec = [r["recovered_s"] for r in ok if r.get("recovered_s") is not None]
        out.update(link_cut_s=float(np.median(cuts)) if cuts else None, cuts=len(cuts),
                   recovered_s=float(max(rec)) if rec else None, recovered_s_per_cut=[r.get("recovered_s") for r in ok if "link_cut_s" in r],
                   vision_back_s_per_cut=[r.get("vision_back_s") for r in ok if "link_cut_s" in r])
    return out


def _line(case: str, f: dict) -> str:
    text = (f"{case:9s} {f['placed']:3d}/{f['attempts']:3d} placed ({100 * f['success_rate']:.1f}%), drive faults {f['drive_faults']}, "
            f"dead time median {f['dead_time_ms_median']:.1f} ms (p90 {f['dead_time_ms_p90']:.1f} ms, {f['cycles']} cycles), "
            f"cycle {f['cycle_time_s_median_of_runs']:.3f} s, slowest real-time factor {f['real_time_factor_min']}; "
            f"holds resumed from {f['drive_holds_resumed']}; the host stopped a CPU {f['host_stalls']} times "
            f"(longest {f['host_stall_ms_max']} ms, {f['drive_faults_after_host_stall']} drive faults within 1 s after one); "
            f"recordings read through {f['recordings_read_through']} of {f['runs'] - f['runs_failed']}")
    if case == "cut":
        text += f"; {f['cuts']} cuts of {f['link_cut_s']} s, placing again {f['recovered_s_per_cut']} s after the link returned"
    if case == "latency":
        text += f"; {f['latency_ms']} ms added each way"
    return text


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench two-host", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=parse_seeds, default=parse_seeds("0-2"), help="piles, e.g. 0-2 (default: 0-2)")
    parser.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, of {', '.join(CASES)} (default: all)")
    parser.add_argument("--scenario", default="all_mixed", help="(default: %(default)s)")
    parser.add_argument("--parts", type=int, default=12, help="(default: %(default)s)")
    parser.add_argument("--cut-s", type=float, default=3.0, help="how long the link is cut (default: %(default)s)")
    parser.add_argument("--latency-ms", type=float, default=5.0, help="latency added each way (default: %(default)s)")
    parser.add_argument("--max-wall-s", type=float, default=300.0, help="wall-time limit per pile (default: %(default)s)")
    parser.add_argument("--zenohd", type=Path, help="run each host's router as this zenohd binary (deploy/two_host/zenohd.sh builds it)")
    parser.add_argument("--run-root", type=Path, default=None, help="folder for the runs (default: runs/bench_two_host_<time>)")
    parser.add_argument("--out", type=Path, default=Path("out/bench_two_host.json"), help="(default: %(default)s)")
    args = parser.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        parser.error(f"unknown cases {unknown}; choose from {', '.join(CASES)}")
    root = (args.run_root or Path("runs") / time.strftime("bench_two_host_%Y%m%d_%H%M%S")).resolve()
    if args.zenohd is not None and not args.zenohd.is_file():
        parser.error(f"--zenohd {args.zenohd}: no such file (deploy/two_host/zenohd.sh builds it)")
    result: dict = {"seeds": args.seeds, "scenario": args.scenario, "parts": args.parts, "run_root": str(root),
                    "router": "zenohd" if args.zenohd else "binpick router", "cases": {}}
    hosts = TwoHosts(unique_tag())
    # a SIGTERM ends the run through the finally below: the cells stopped, the namespaces removed
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    t0 = time.monotonic()
    try:
        hosts.make()
    except NamespaceError as exc:
        print(f"binpick bench two-host: {exc}", file=sys.stderr)
        return 2
    try:
        for case in cases:
            runs = []
            for seed in args.seeds:
                run_dir = root / f"{case}_seed{seed}"
                if case == "single":
                    r = run_pile(seed, run_dir, argparse.Namespace(scenario=args.scenario, parts=args.parts, max_wall_s=args.max_wall_s),
                                 sequential=False)
                else:
                    r = run_two_host_pile(hosts, case, seed, run_dir, args)
                runs.append(r)
                if "error" in r:
                    print(f"  {case} seed {seed}: {r['error']}", flush=True)
                else:
                    extra = (f", link cut {r['link_cut_s']:.1f} s, placing again {r['recovered_s']} s after it returned"
                             if "link_cut_s" in r else "")
                    print(f"  {case} seed {seed}: {r['successes']}/{r['attempts']} placed, dead time per cycle "
                          f"{[round(1e3 * t) for t in r['dead_times_s']]} ms, drive faults {r['drive_faults']}, "
                          f"real-time factor {r['real_time_factor']}{extra} ({time.monotonic() - t0:.0f} s)", flush=True)
            result["cases"][case] = {**case_figures(case, runs, args), "per_run": runs}
    finally:
        hosts.remove()
    print()
    for case in cases:
        print(_line(case, result["cases"][case]))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"\nwritten to {args.out}; runs in {root}")
    return 0 if all(result["cases"][c]["runs_failed"] == 0 for c in cases) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
