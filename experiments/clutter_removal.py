"""``binpick experiment clutter-removal``: is the bin cleared? VGN's simulated clutter-removal
protocol (Breyer et al. 2020) in this cell: rounds of N parts (default 5) poured as a pile or stood
upright side by side ("packed"); the cell picks until the round ends: the bin is empty, two
attempts in a row failed, or vision found no pose (two replies in a row without one: the
controller's one count for both, ``max_consecutive_failures`` = 2). Each round is a fresh seeded
scene (round k uses seed + k), run in the in-process lockstep cell of ``unknown-objects`` and
judged from ground truth by the definitions of :mod:`experiments.clearing`.

VGN reports, for 5 objects: VGN 60.7% grasp success / 44.0% cleared (pile), GIGA 69.3 / 49.8.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

from binpick.cell.gripper import load_gripper
from experiments.clearing import jaw_opening_m
from experiments.frozen import code_version, freeze, service_models, unknown_object_controller
from experiments.unknown_objects import (CLEARING_KEYS, PileSpec, Tally, add_pile_arguments, clearing_lines, mesh_set_record,
                                         pile_spec_of, run_pile)
from services.estimation.config import ControllerConfig
from sim.config import EmulatorConfig
from sim.piles import ARRANGEMENTS

MAX_CONSECUTIVE_FAILURES = 2  # VGN: a round ends after two failed grasps in a row


def table(r: dict) -> str:
    rows = [
        ("rounds (parts at the start)", f"{r['rounds']} ({r['parts_at_start']})"),
        ("grasp success", f"{100 * r['success_rate']:.1f}% [{100 * r['success_rate_ci95'][0]:.1f}, {100 * r['success_rate_ci95'][1]:.1f}] "
                          f"({r['successes']} of {r['attempts']})"),
        ("declutter rate", f"{100 * r['declutter_rate']:.1f}% [{100 * r['declutter_rate_ci95'][0]:.1f}, {100 * r['declutter_rate_ci95'][1]:.1f}] "
                           f"({r['parts_removed']} removed)"),
        (f"declutter rate, fit the jaws (<= {r['jaw_opening_mm']:.0f} mm)",
         f"{100 * r['declutter_rate_graspable']:.1f}% [{100 * r['declutter_rate_graspable_ci95'][0]:.1f}, "
         f"{100 * r['declutter_rate_graspable_ci95'][1]:.1f}] ({r['parts_removed_that_fit']} of {r['parts_fit_the_jaws']})"),
        ("rounds cleared", f"{r['rounds_cleared']} of {r['rounds']}"),
        ("spills", str(r["spills"])),
        ("left in the bin", f"{r['parts_left']}" + (" (" + ", ".join(f"{k} {n}" for k, n in r["parts_left_by_kind"].items()) + ")"
                                                   if r["parts_left_by_kind"] else "")),
        ("rounds ended", ", ".join(f"{k} {n}" for k, n in r["finish_reasons"].items())),
        ("cycle time (median)", f"{r['cycle_time_s_median']:.3f} s"),
    ]
    w = max(len(a) for a, _ in rows)
    return "\n".join(f"{a:<{w}}  {b}" for a, b in rows)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="binpick experiment clutter-removal", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=40, help="rounds, each a fresh scene (default: %(default)s)")
    parser.add_argument("--scene", choices=ARRANGEMENTS, default="pile",
                        help="parts poured as a pile, or stood upright side by side (packed) (default: %(default)s)")
    add_pile_arguments(parser, default_parts=5)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first round; round k uses seed + k (default: %(default)s)")
    parser.add_argument("--sequential", action="store_true", help="the baseline: vision only after each place")
    parser.add_argument("--out", type=Path, default=Path("out/experiments/clutter_removal"), help="output folder (default: %(default)s)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a controller setting")
    parser.add_argument("--ideal-cell", action="store_true", help="the emulator without its calibration-sized errors (truth = the cell file)")
    return parser


def settings(args: argparse.Namespace) -> tuple[EmulatorConfig, ControllerConfig]:
    emulator = EmulatorConfig(perfect_calibration=args.ideal_cell)
    controller = replace(ControllerConfig.load(None, [f"max_consecutive_failures={MAX_CONSECUTIVE_FAILURES}", *args.set]),
                         sequential=args.sequential, max_attempts=0)
    return emulator, controller


def config_parts(args: argparse.Namespace, spec: PileSpec | None = None) -> dict:
    """What determines this experiment's figures (``experiments.frozen.freeze`` hashes it; ``binpick
    report`` calls it to tell a stale figure without rerunning)."""
    spec = spec if spec is not None else pile_spec_of(build_parser(), args, arrangement=args.scene)
    emulator, controller = settings(args)
    return dict(experiment="clutter-removal", pile_spec=asdict(spec), meshes=mesh_set_record(spec), rounds=args.rounds,
                seed=args.seed, emulator=emulator.to_dict(), controller=unknown_object_controller(controller),
                **service_models(inner_grasps=False))


def main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error("--rounds must be at least 1")
    spec = pile_spec_of(parser, args, arrangement=args.scene)
    emulator, controller = settings(args)
    meshes = mesh_set_record(spec)
    frozen, digest = freeze(**config_parts(args, spec))
    print(f"clutter-removal: {args.rounds} rounds of {spec.describe()}, "
          f"{'sequential' if args.sequential else 'pipelined'}, config hash {digest}", flush=True)
    opening_m = jaw_opening_m(load_gripper())
    tally = Tally()
    t0 = time.monotonic()
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "summary.json"

    def write(done: bool) -> dict:
        """summary.json after every round: an interrupted run keeps the rounds it finished."""
        r = {**tally.figures(opening_m), "parts_per_round": spec.parts, "scene": spec.arrangement}
        report = {"config_hash": digest, "code_version": code_version(), "emulator_perturbed": emulator.perturbed,
                  "wall_time_s": time.monotonic() - t0,
                  "finished": done, "rounds_asked": args.rounds, **meshes, **{key: r[key] for key in CLEARING_KEYS},
                  "result": r, "config": frozen}
        path.write_text(json.dumps(report, indent=2))
        return r

    for k in range(args.rounds):
        run = run_pile(spec, args.seed + k, emulator, controller)
        tally.add(run, complete=True)
        row = tally.round_rows[-1]
        print(f"round {k + 1}/{args.rounds} (seed {run.seed}, {time.monotonic() - t0:.0f} s): {row['removed']} of "
              f"{row['parts_at_start']} removed, {row['spilled']} spilled, {row['successes']}/{row['attempts']} grasps; "
              f"{row['finish']}", flush=True)
        if k + 1 < args.rounds:
            write(False)
    r = write(True)
    wall = time.monotonic() - t0
    print(table(r))
    for line in clearing_lines(r):
        print(line)
    print(f"meshes: {meshes['mesh_set']}")
    print(f"config hash {digest}, code {code_version()}, {wall:.0f} s wall; written to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
