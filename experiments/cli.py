"""``binpick experiment NAME``: the paper's experiments against the emulator, judged from ground truth."""
from __future__ import annotations

import importlib
import sys

EXPERIMENTS = {
    "unknown-objects": ("experiments.unknown_objects", "Section IV-A: grasp success, cycle, dead and vision time, vs the sequential baseline"),
    "clutter-removal": ("experiments.clutter_removal", "is the bin cleared? VGN's clutter-removal rounds (pile or packed), declutter rate"),
    "piston-rods": ("experiments.piston_rods", "Section IV-B: grasp pose from inertial parameters, early switch, feeder placement"),
}


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: binpick experiment NAME [options]   (binpick experiment NAME --help)\n\nexperiments:")
        for name, (_, text) in EXPERIMENTS.items():
            print(f"  {name:<16} {text}")
        return 0
    if argv[0] not in EXPERIMENTS:
        print(f"binpick experiment: unknown experiment {argv[0]!r}; available: {', '.join(EXPERIMENTS)}", file=sys.stderr)
        return 2
    try:
        module = importlib.import_module(EXPERIMENTS[argv[0]][0])
    except ModuleNotFoundError as exc:
        print(f"binpick experiment: {argv[0]} is not available in this build ({exc.name} missing)", file=sys.stderr)
        return 2
    return int(module.main(argv[1:]) or 0)
