"""``binpick experiment unknown-objects``: the paper's Section IV-A. Piles of unknown parts cleared
with outer grasps, pipelined (vision hidden behind the transfer) and sequential (the robot waits
for vision after each place), on the same seeded piles in one run, judged from ground truth.

Besides grasp success and the times, every complete pile is judged for how far it was cleared
(:mod:`experiments.clearing`: declutter rate, parts that fit the jaws, spills). The cell runner
here (:func:`run_pile`, :class:`Tally`) is also ``binpick experiment clutter-removal``'s.

Paper: 261 attempts, 95.4% success, cycle time equal to the robot's motion time.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from binpick.cell.cell import load_cell
from binpick.cell.gripper import load_gripper
from experiments.clearing import RoundClearing, finish_category, jaw_opening_m, part_widths_m, pool_rounds
from experiments.evaluator import GraspEvaluator, wilson_interval
from binpick.viz.run_plots import write_plots
from experiments.frozen import code_version, freeze, service_models, unknown_object_controller
from experiments.inproc_cell import InProcessCell, RunLog
from experiments.progress import Progress
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.controller import Controller
from services.estimation.programs.unknown_objects import unknown_objects
from services.vision.engine import VisionEngine
from sim import scenarios
from sim.config import EmulatorConfig
from sim.errors import SceneError
from sim.piles import check_user_objects, heldout_blobs

MODES = ("pipelined", "sequential")


@dataclass(frozen=True)
class PileSpec:
    """What a pile is made of and how it lies (as :func:`sim.scenarios.build` takes it)."""

    pile: str = "all_mixed"
    parts: int = 12
    arrangement: str = "pile"          # or "packed": upright side by side
    blob_set: str = "tuning"           # random meshes from the tuning two thirds, or the held-out third
    objects_dir: str | None = None     # pile "user": a folder of meshes
    objects_scale: float = 1.0         # metres per unit of those meshes

    def describe(self) -> str:
        what = "held-out random meshes" if self.pile == "blobs" and self.blob_set == "holdout" else (
            f"meshes of {self.objects_dir}" if self.pile == "user" else self.pile)
        return f"{what}, {self.parts} parts {'packed upright' if self.arrangement == 'packed' else 'poured as a pile'}"


@dataclass
class PileRun:
    """One pile cleared in the in-process cell, judged by the evaluator."""

    seed: int
    log: RunLog
    evaluator: GraspEvaluator
    clearing: RoundClearing
    sim_s: float


def run_pile(spec: PileSpec, seed: int, emulator: EmulatorConfig, controller: ControllerConfig) -> PileRun:
    """Build the seeded pile, run the unknown-object program on it in lockstep until it ends, and
    judge it from ground truth (grasp attempts, dead time, where every part ended up)."""
    cell = load_cell()
    gripper = load_gripper()
    emu = scenarios.build(spec.pile, seed, replace(emulator, seed=seed), n_parts=spec.parts, depth="off",
                          objects_dir=spec.objects_dir, objects_scale=spec.objects_scale,
                          blob_set=spec.blob_set, arrangement=spec.arrangement)
    widths = part_widths_m(emu.parts)
    ctl = Controller(ArmModel(cell), controller, unknown_objects, lockstep=True)
    evaluator = GraspEvaluator(cell.bin, cell.dropoff)
    cell_run = InProcessCell(emu, ctl, VisionEngine(cell, gripper, n_frames=controller.vision_frames, seed=seed),
                             on_step=evaluator.on_step)
    log = cell_run.run(max_sim_s=60.0 * spec.parts)
    cell_run.close()
    return PileRun(seed, log, evaluator, evaluator.clearing(widths, jaw_opening_m(gripper)), log.steps * emu.cycle_s)


@dataclass
class Tally:
    """The figures of a run of piles: attempts over every pile, clearing over the complete ones
    (a pile cut short by the attempt count says nothing of how far it would have been cleared)."""

    per_attempt: list = field(default_factory=list)
    by_kind: dict = field(default_factory=dict)
    dead: list = field(default_factory=list)
    cycle: list = field(default_factory=list)
    vision_ms: list = field(default_factory=list)
    vision_corr: list = field(default_factory=list)
    vision_eval: list = field(default_factory=list)
    refused: int = 0
    held: int = 0
    piles: int = 0
    sim_s: float = 0.0
    finish: list = field(default_factory=list)
    rounds: list = field(default_factory=list)       # RoundClearing of the complete piles
    round_rows: list = field(default_factory=list)   # per complete pile: seed, attempts, clearing
    left_per_pile: list = field(default_factory=list)
    phase_logs: list = field(default_factory=list)   # each pile's (stamp_ns, phase, edge) events, for the timeline plot

    def add(self, run: PileRun, complete: bool) -> None:
        ev, log = run.evaluator, run.log
        self.piles += 1
        self.phase_logs.append(ev.phase_log)
        self.sim_s += run.sim_s
        self.finish.append(log.finish_reason)
        judged = [a for a in ev.attempts if a.success is not None]
        self.per_attempt.extend(bool(a.success) for a in judged)
        for kind, counts in ev.by_kind().items():
            total = self.by_kind.setdefault(kind, {"attempts": 0, "successes": 0})
            total["attempts"] += counts["attempts"]
            total["successes"] += counts["successes"]
        self.dead.extend(ev.dead_times_s)
        self.cycle.extend((np.diff([a.start_ns for a in ev.attempts]) * 1e-9).tolist())
        self.vision_ms.extend(log.vision_ms)
        self.vision_corr.extend(log.vision_correlation_ms)
        self.vision_eval.extend(log.vision_evaluation_ms)
        self.refused += log.commands_refused
        self.held += log.commands_held
        if complete:
            c = run.clearing
            self.rounds.append(c)
            self.left_per_pile.append(len(c.left))
            self.round_rows.append({"seed": run.seed, "attempts": len(judged), "successes": int(sum(a.success for a in judged)),
                                    "finish": finish_category(log.finish_reason, not c.left), "controller_says": log.finish_reason,
                                    **c.to_dict()})

    def figures(self, opening_m: float) -> dict:
        ok, n = int(sum(self.per_attempt)), len(self.per_attempt)
        lo, hi = wilson_interval(ok, n)
        cyc = np.array(self.cycle)
        dead = self.dead
        return {
            "attempts": n,
            "successes": ok,
            "success_rate": ok / n if n else float("nan"),
            "success_rate_ci95": [lo, hi],
            **pool_rounds(self.rounds, opening_m),
            "finish_reasons": dict(Counter(r["finish"] for r in self.round_rows).most_common()),
            "piles": self.piles,
            "pile_finish_reasons": self.finish,
            "parts_left_per_pile": self.left_per_pile,
            "parts_left_median": float(np.median(self.left_per_pile)) if self.left_per_pile else float("nan"),
            "cycle_time_s_median": float(np.median(cyc)) if cyc.size else float("nan"),
            "cycle_time_s_mean": float(np.mean(cyc)) if cyc.size else float("nan"),
            "dead_time_s_median": float(np.median(dead)) if dead else float("nan"),
            "dead_time_s_mean": float(np.mean(dead)) if dead else float("nan"),
            "motion_time_s_median": float(np.median(cyc) - (np.median(dead) if dead else 0.0)) if cyc.size else float("nan"),
            "vision_ms_median": float(np.median(self.vision_ms)) if self.vision_ms else float("nan"),
            "vision_ms_p99": float(np.percentile(self.vision_ms, 99)) if self.vision_ms else float("nan"),
            "vision_correlation_ms_median": float(np.median(self.vision_corr)) if self.vision_corr else float("nan"),
            "vision_evaluation_ms_median": float(np.median(self.vision_eval)) if self.vision_eval else float("nan"),
            "by_kind": {k: {**v, "success_rate": v["successes"] / v["attempts"] if v["attempts"] else float("nan")}
                        for k, v in sorted(self.by_kind.items())},
            "commands_refused": self.refused,
            "commands_held": self.held,
            "sim_time_s": self.sim_s,
            "per_round": self.round_rows,
        }


CLEARING_KEYS = ("success_rate", "success_rate_ci95", "declutter_rate", "declutter_rate_ci95", "declutter_rate_graspable",
                 "declutter_rate_graspable_ci95", "spills", "rounds", "attempts", "parts_left_by_kind", "finish_reasons")


def clearing_lines(r: dict) -> list[str]:
    """The clearing figures of one run, as printed by both experiments."""
    pct = lambda x: f"{100 * x:.1f}%"  # noqa: E731
    ci = lambda k: f"[{100 * r[k][0]:.1f}, {100 * r[k][1]:.1f}]"  # noqa: E731
    return [
        f"grasp success {pct(r['success_rate'])} {ci('success_rate_ci95')} ({r['successes']} of {r['attempts']} attempts)",
        f"declutter rate {pct(r['declutter_rate'])} {ci('declutter_rate_ci95')} ({r['parts_removed']} of {r['parts_at_start']} parts "
        f"removed over {r['rounds']} complete rounds; {r['rounds_cleared']} rounds cleared)",
        f"declutter rate, parts that fit the jaws (narrowest width <= {r['jaw_opening_mm']:.0f} mm) {pct(r['declutter_rate_graspable'])} "
        f"{ci('declutter_rate_graspable_ci95')} ({r['parts_removed_that_fit']} of {r['parts_fit_the_jaws']})",
        f"spills {r['spills']}; left in the bin {r['parts_left']}: " + (", ".join(f"{k} {n}" for k, n in r["parts_left_by_kind"].items()) or "none"),
        "rounds ended: " + (", ".join(f"{k} {n}" for k, n in r["finish_reasons"].items()) or "-"),
    ]


def run_mode(mode: str, attempts: int, spec: PileSpec, seed: int, emulator: EmulatorConfig,
             controller: ControllerConfig, progress: Progress, offset: int, on_pile=None, trace: dict | None = None) -> dict:
    """``on_pile(result so far)`` after every pile (to keep what an interrupted run measured);
    ``trace`` (if given) receives each pile's event log ("phase_logs") and every cycle's dead time
    ("dead_times_s"), for the plots."""
    tally = Tally()
    opening_m = jaw_opening_m(load_gripper())
    while len(tally.per_attempt) < attempts:
        pile_seed = seed + tally.piles
        cfg = replace(controller, sequential=mode == "sequential", max_attempts=attempts - len(tally.per_attempt))
        run = run_pile(spec, pile_seed, emulator, cfg)
        tally.add(run, complete=run.log.finish_reason != "attempts used up")
        s = run.evaluator.summary()
        progress.update(offset + len(tally.per_attempt), f"{mode}: pile {tally.piles} ({spec.pile}, seed {pile_seed}) "
                        f"{s['successes']}/{s['attempts']}, {len(run.clearing.removed)} of {len(run.clearing.start)} removed: {run.log.finish_reason}")
        if on_pile is not None and len(tally.per_attempt) < attempts:
            on_pile({"mode": mode, **tally.figures(opening_m), "parts_per_pile": spec.parts})
    if trace is not None:
        trace["phase_logs"], trace["dead_times_s"] = tally.phase_logs, list(tally.dead)
    return {"mode": mode, **tally.figures(opening_m), "parts_per_pile": spec.parts}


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


def add_pile_arguments(parser: argparse.ArgumentParser, default_parts: int) -> None:
    """The pile options both experiments take: pile type, parts, the user's meshes, the held-out set."""
    parser.add_argument("--pile", "--pile-type", dest="pile", default=None, choices=[s for s in scenarios.SCENARIOS if s != "empty"],
                        help="pile type: Fig. 8's, 'blobs' (random meshes) or 'user' (--objects) (default: all_mixed)")
    parser.add_argument("--parts", type=int, default=default_parts, help="parts per pile (default: %(default)s)")
    parser.add_argument("--objects", type=Path, help="piles of the .obj/.stl meshes of this folder: each pile a seeded sample of --parts of them")
    parser.add_argument("--scale", type=float, default=1.0, help="metres per unit of the --objects meshes (default: %(default)s; 0.001 for millimetres)")
    parser.add_argument("--holdout", action="store_true",
                        help="piles of the held-out random meshes only (sim/parts/heldout_blobs.txt), which no other pile takes")


def pile_spec_of(parser: argparse.ArgumentParser, args, arrangement: str = "pile") -> PileSpec:
    """The pile the arguments ask for; a folder of meshes is checked, file by file, before any run."""
    if args.parts < 1:
        parser.error("--parts must be at least 1")
    if args.holdout and (args.objects or args.pile not in (None, "blobs")):
        parser.error("--holdout runs piles of the held-out random meshes: it takes no --objects and no other --pile")
    if args.objects or args.pile == "user":
        if not args.objects:
            parser.error("--pile user needs --objects DIR")
        if args.pile not in (None, "user"):
            parser.error("--objects makes the piles of the folder's meshes: it takes no other --pile")
        try:
            check_user_objects(args.objects, args.scale, float(min(load_cell().bin.inner_size_m)))
        except SceneError as e:
            parser.exit(2, f"{parser.prog}: {e}\n")
        return PileSpec("user", args.parts, arrangement, objects_dir=str(args.objects.resolve()), objects_scale=args.scale)
    if args.holdout:
        return PileSpec("blobs", args.parts, arrangement, blob_set="holdout")
    return PileSpec(args.pile or "all_mixed", args.parts, arrangement)


def mesh_set_record(spec: PileSpec) -> dict:
    """Which meshes the piles could take, for summary.json."""
    held = heldout_blobs()
    if spec.pile == "user":
        return {"mesh_set": "user", "objects_dir": spec.objects_dir, "objects_scale": spec.objects_scale}
    return {"mesh_set": "held-out random meshes only" if spec.blob_set == "holdout" else "tuning (held-out random meshes excluded)",
            "blob_set": spec.blob_set, "heldout_list": "sim/parts/heldout_blobs.txt", "heldout_count": len(held),
            "heldout_sha256": hashlib.sha256(",".join(map(str, held)).encode()).hexdigest()[:16]}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="binpick experiment unknown-objects", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--attempts", type=int, default=261, help="grasp attempts per mode (default: %(default)s, the paper's count)")
    add_pile_arguments(parser, default_parts=12)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first pile; pile k uses seed + k (default: %(default)s)")
    parser.add_argument("--modes", default=",".join(MODES), help="comma-separated: pipelined, sequential (default: both)")
    parser.add_argument("--out", type=Path, default=Path("out/experiments/unknown_objects"), help="output folder (default: %(default)s)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a controller setting")
    parser.add_argument("--ideal-cell", action="store_true", help="the emulator without its calibration-sized errors (truth = the cell file)")
    return parser


def config_parts(args: argparse.Namespace, spec: PileSpec | None = None) -> dict:
    """What the run's figures depend on, as ``freeze`` hashes it (``binpick report`` hashes the same, without a run)."""
    spec = spec if spec is not None else pile_spec_of(build_parser(), args)
    return dict(experiment="unknown-objects", pile=spec.pile, parts=spec.parts, seed=args.seed, pile_spec=asdict(spec),
                meshes=mesh_set_record(spec), attempts=args.attempts,
                emulator=EmulatorConfig(perfect_calibration=bool(getattr(args, "ideal_cell", False))).to_dict(),
                controller=unknown_object_controller(ControllerConfig.load(None, args.set)), **service_models(inner_grasps=False))


def main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    bad = [m for m in modes if m not in MODES]
    if bad:
        parser.error(f"unknown mode(s) {bad}; choose from {MODES}")
    spec = pile_spec_of(parser, args)
    emulator = EmulatorConfig(perfect_calibration=args.ideal_cell)
    controller = ControllerConfig.load(None, args.set)
    meshes = mesh_set_record(spec)
    frozen, digest = freeze(**config_parts(args, spec))
    print(f"unknown-objects: {args.attempts} attempts per mode on piles of {spec.describe()}, config hash {digest}"
          f"{'' if emulator.perturbed else ', ideal cell (no perturbation)'}", flush=True)
    progress = Progress("attempts", args.attempts * len(modes))
    t0 = time.monotonic()
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "summary.json"

    def write(results: list[dict], done: bool) -> dict:
        """summary.json after every pile: an interrupted run keeps the piles it finished."""
        report = {"config_hash": digest, "code_version": code_version(), "emulator_perturbed": emulator.perturbed,
                  "wall_time_s": time.monotonic() - t0, "finished": done, "attempts_asked": args.attempts, **meshes,
                  "headline_mode": results[0]["mode"], **{k: results[0][k] for k in CLEARING_KEYS},
                  "results": results, "config": frozen}
        by_mode = {r["mode"]: r for r in results}
        if "pipelined" in by_mode and "sequential" in by_mode:
            p, s = by_mode["pipelined"], by_mode["sequential"]
            report["cycle_time_ratio_pipelined_over_sequential"] = p["cycle_time_s_median"] / s["cycle_time_s_median"]
            report["cycle_time_gain"] = 1.0 - report["cycle_time_ratio_pipelined_over_sequential"]
        for r in results:
            r["cycle_over_motion_time"] = r["cycle_time_s_median"] / r["motion_time_s_median"] if r["motion_time_s_median"] else float("nan")
        path.write_text(json.dumps(report, indent=2))
        return report

    results: list[dict] = []
    traces = {mode: {} for mode in modes}
    for i, mode in enumerate(modes):
        results.append(run_mode(mode, args.attempts, spec, args.seed, emulator, controller, progress, i * args.attempts,
                                on_pile=lambda r: write(results + [r], False), trace=traces[mode]))
    progress.close()
    report = write(results, True)
    plots = [f for r in results for f in write_plots(args.out, traces[r["mode"]]["phase_logs"],
                                                     {**r, "dead_times_s": traces[r["mode"]]["dead_times_s"]}, name=r["mode"])]
    wall = report["wall_time_s"]
    print(table(results))
    for r in results:
        print(f"{r['mode']} by part kind: " + ", ".join(f"{k} {v['successes']}/{v['attempts']}" for k, v in r["by_kind"].items()))
        print(f"{r['mode']} left in the bin when a pile ended: {r['parts_left_per_pile']} of {r['parts_per_pile']}; by kind "
              + ", ".join(f"{k} {n}" for k, n in r["parts_left_by_kind"].items()))
        for line in clearing_lines(r):
            print(f"{r['mode']} {line}")
    if "cycle_time_gain" in report:
        print(f"cycle time pipelined / sequential: {report['cycle_time_ratio_pipelined_over_sequential']:.3f} "
              f"(gain {100 * report['cycle_time_gain']:.1f}%)")
    print(f"meshes: {meshes['mesh_set']}")
    print(f"config hash {digest}, code {report['code_version']}, {wall:.0f} s wall; written to {path}, plots {', '.join(plots)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
