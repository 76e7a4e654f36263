"""``binpick experiment unknown-objects``: the paper's Section IV-A. Piles of unknown parts cleared
with outer grasps, pipelined (vision hidden behind the transfer) and sequential (the robot waits
for vision after each place), on the same seeded piles in one run, judged from ground truth.

Paper: 261 attempts, 95.4% success, cycle time equal to the robot's motion time.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from binpick.cell.cell import load_cell
from binpick.cell.gripper import load_gripper
from experiments.evaluator import GraspEvaluator, wilson_interval
from binpick.viz.run_plots import write_plots
from experiments.frozen import code_version, freeze, service_models
from experiments.inproc_cell import InProcessCell
from experiments.progress import Progress
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.programs.unknown_objects import unknown_objects
from services.vision.engine import VisionEngine
from sim import scenarios
from sim.config import EmulatorConfig

MODES = ("pipelined", "sequential")


def run_mode(mode: str, attempts: int, pile: str, n_parts: int, seed: int, emulator: EmulatorConfig,
             controller: ControllerConfig, progress: Progress, offset: int, trace: dict | None = None) -> dict:
    """One mode's piles until ``attempts`` are made; ``trace`` (if given) collects each pile's event
    log ("phase_logs") and the dead time of every cycle ("dead_times_s"), for the plots."""
    cell = load_cell()
    gripper = load_gripper()
    per_attempt, dead, cycle, vision_ms, vision_corr, vision_eval = [], [], [], [], [], []
    refused = held = 0
    piles = 0
    by_kind: dict = {}
    finish = []
    left_per_pile: list[int] = []  # parts in the bin when a pile's run ended (not cut by the attempt count)
    left_by_kind: dict = {}
    sim_s = 0.0
    while len(per_attempt) < attempts:
        pile_seed = seed + piles
        piles += 1
        emu = scenarios.build(pile, pile_seed, replace(emulator, seed=pile_seed), n_parts=n_parts, depth="off")
        cfg = replace(controller, sequential=mode == "sequential", max_attempts=attempts - len(per_attempt))
        ctl = Controller(ArmModel(cell), cfg, unknown_objects, lockstep=True)
        evaluator = GraspEvaluator(cell.bin, cell.dropoff)
        cell_run = InProcessCell(emu, ctl, VisionEngine(cell, gripper, n_frames=cfg.vision_frames, seed=pile_seed), on_step=evaluator.on_step)
        log = cell_run.run(max_sim_s=60.0 * n_parts)
        cell_run.close()
        sim_s += log.steps * emu.cycle_s
        finish.append(log.finish_reason)
        s = evaluator.summary()
        if log.finish_reason != "attempts used up":
            left_per_pile.append(s["parts_in_bin_at_end"])
            for kind, n in s["parts_in_bin_at_end_by_kind"].items():
                left_by_kind[kind] = left_by_kind.get(kind, 0) + n
        per_attempt.extend(bool(a.success) for a in evaluator.attempts if a.success is not None)
        for kind, counts in evaluator.by_kind().items():
            total = by_kind.setdefault(kind, {"attempts": 0, "successes": 0})
            total["attempts"] += counts["attempts"]
            total["successes"] += counts["successes"]
        dead.extend(evaluator.dead_times_s)
        if trace is not None:
            trace.setdefault("phase_logs", []).append(evaluator.phase_log)
            trace.setdefault("dead_times_s", []).extend(evaluator.dead_times_s)
        starts = [a.start_ns for a in evaluator.attempts]
        cycle.extend((np.diff(starts) * 1e-9).tolist())
        vision_ms.extend(log.vision_ms)
        vision_corr.extend(log.vision_correlation_ms)
        vision_eval.extend(log.vision_evaluation_ms)
        refused += log.commands_refused
        held += log.commands_held
        progress.update(offset + len(per_attempt), f"{mode}: pile {piles} ({pile}, seed {pile_seed}) {s['successes']}/{s['attempts']}: {log.finish_reason}")
    ok = int(sum(per_attempt))
    n = len(per_attempt)
    lo, hi = wilson_interval(ok, n)
    cyc = np.array(cycle)
    return {
        "mode": mode,
        "attempts": n,
        "successes": ok,
        "success_rate": ok / n if n else float("nan"),
        "success_rate_ci95": [lo, hi],
        "piles": piles,
        "pile_finish_reasons": finish,
        "parts_left_per_pile": left_per_pile,
        "parts_left_median": float(np.median(left_per_pile)) if left_per_pile else float("nan"),
        "parts_left_by_kind": dict(sorted(left_by_kind.items())),
        "cycle_time_s_median": float(np.median(cyc)) if cyc.size else float("nan"),
        "cycle_time_s_mean": float(np.mean(cyc)) if cyc.size else float("nan"),
        "dead_time_s_median": float(np.median(dead)) if dead else float("nan"),
        "dead_time_s_mean": float(np.mean(dead)) if dead else float("nan"),
        "motion_time_s_median": float(np.median(cyc) - (np.median(dead) if dead else 0.0)) if cyc.size else float("nan"),
        "vision_ms_median": float(np.median(vision_ms)) if vision_ms else float("nan"),
        "vision_ms_p99": float(np.percentile(vision_ms, 99)) if vision_ms else float("nan"),
        "vision_correlation_ms_median": float(np.median(vision_corr)) if vision_corr else float("nan"),
        "vision_evaluation_ms_median": float(np.median(vision_eval)) if vision_eval else float("nan"),
        "by_kind": {k: {**v, "success_rate": v["successes"] / v["attempts"] if v["attempts"] else float("nan")}
                    for k, v in sorted(by_kind.items())},
        "commands_refused": refused,
        "commands_held": held,
        "sim_time_s": sim_s,
        "parts_per_pile": n_parts,
    }


def table(results: list[dict]) -> str:
    rows = [("", *[r["mode"] for r in results])]
    def add(name, fn):
        rows.append((name, *[fn(r) for r in results]))
    add("attempts", lambda r: str(r["attempts"]))
    add("successes", lambda r: str(r["successes"]))
    add("success rate", lambda r: f"{100 * r['success_rate']:.1f}% [{100 * r['success_rate_ci95'][0]:.1f}, {100 * r['success_rate_ci95'][1]:.1f}]")
    add("cycle time (median)", lambda r: f"{r['cycle_time_s_median']:.3f} s")
    add("dead time (median)", lambda r: f"{1000 * r['dead_time_s_median']:.1f} ms")
    add("motion time (median)", lambda r: f"{r['motion_time_s_median']:.3f} s")
    add("vision time (median / p99)", lambda r: f"{r['vision_ms_median']:.1f} / {r['vision_ms_p99']:.1f} ms")
    add("commands refused / held", lambda r: f"{r['commands_refused']} / {r['commands_held']}")
    add("parts left per pile (median)", lambda r: f"{r['parts_left_median']:.0f} of {r['parts_per_pile']}"
        if r["parts_left_per_pile"] else "- (no pile ended before the attempt count)")
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="binpick experiment unknown-objects", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--attempts", type=int, default=261, help="grasp attempts per mode (default: %(default)s, the paper's count)")
    parser.add_argument("--pile", default="all_mixed", choices=[s for s in scenarios.SCENARIOS if s not in ("empty", "user")],
                        help="pile type of Fig. 8 (default: %(default)s)")
    parser.add_argument("--parts", type=int, default=12, help="parts per pile (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first pile; pile k uses seed + k (default: %(default)s)")
    parser.add_argument("--modes", default=",".join(MODES), help="comma-separated: pipelined, sequential (default: both)")
    parser.add_argument("--out", type=Path, default=Path("out/experiments/unknown_objects"), help="output folder (default: %(default)s)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a controller setting")
    parser.add_argument("--ideal-cell", action="store_true", help="the emulator without its calibration-sized errors (truth = the cell file)")
    return parser


def config_parts(args: argparse.Namespace) -> dict:
    """What the run's figures depend on, as ``freeze`` hashes it (``binpick report`` hashes the same, without a run)."""
    return dict(experiment="unknown-objects", pile=args.pile, parts=args.parts, seed=args.seed, attempts=args.attempts,
                emulator=EmulatorConfig(perfect_calibration=bool(getattr(args, "ideal_cell", False))).to_dict(),
                controller=ControllerConfig.load(None, args.set), **service_models())


def main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    bad = [m for m in modes if m not in MODES]
    if bad:
        parser.error(f"unknown mode(s) {bad}; choose from {MODES}")
    emulator = EmulatorConfig(perfect_calibration=args.ideal_cell)
    controller = ControllerConfig.load(None, args.set)
    frozen, digest = freeze(**config_parts(args))
    print(f"unknown-objects: {args.attempts} attempts per mode on '{args.pile}' piles of {args.parts}, config hash {digest}"
          f"{'' if emulator.perturbed else ', ideal cell (no perturbation)'}", flush=True)
    progress = Progress("attempts", args.attempts * len(modes))
    t0 = time.monotonic()
    results = []
    traces = {mode: {} for mode in modes}
    for i, mode in enumerate(modes):
        results.append(run_mode(mode, args.attempts, args.pile, args.parts, args.seed, emulator, controller, progress, i * args.attempts,
                                traces[mode]))
    progress.close()
    wall = time.monotonic() - t0
    report = {"config_hash": digest, "code_version": code_version(), "emulator_perturbed": emulator.perturbed,
              "wall_time_s": wall, "results": results, "config": frozen}
    by_mode = {r["mode"]: r for r in results}
    if "pipelined" in by_mode and "sequential" in by_mode:
        p, s = by_mode["pipelined"], by_mode["sequential"]
        report["cycle_time_ratio_pipelined_over_sequential"] = p["cycle_time_s_median"] / s["cycle_time_s_median"]
        report["cycle_time_gain"] = 1.0 - report["cycle_time_ratio_pipelined_over_sequential"]
    for r in results:
        r["cycle_over_motion_time"] = r["cycle_time_s_median"] / r["motion_time_s_median"]
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "summary.json"
    path.write_text(json.dumps(report, indent=2))
    plots = [f for r in results for f in write_plots(args.out, traces[r["mode"]]["phase_logs"],
                                                     {**r, "dead_times_s": traces[r["mode"]]["dead_times_s"]}, name=r["mode"])]
    print(table(results))
    for r in results:
        print(f"{r['mode']} by part kind: " + ", ".join(f"{k} {v['successes']}/{v['attempts']}" for k, v in r["by_kind"].items()))
        print(f"{r['mode']} left in the bin when a pile ended: {r['parts_left_per_pile']} of {r['parts_per_pile']}; by kind "
              + ", ".join(f"{k} {n}" for k, n in r["parts_left_by_kind"].items()))
    if "cycle_time_gain" in report:
        print(f"cycle time pipelined / sequential: {report['cycle_time_ratio_pipelined_over_sequential']:.3f} "
              f"(gain {100 * report['cycle_time_gain']:.1f}%)")
    print(f"config hash {digest}, code {report['code_version']}, {wall:.0f} s wall; written to {path}, plots {', '.join(plots)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
