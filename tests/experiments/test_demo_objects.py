"""binpick demo --objects DIR --scale S hands the folder and the scale to the emulator's command line."""
import argparse
from pathlib import Path

from experiments.demo import deployment


def _args(**kw) -> argparse.Namespace:
    base = dict(lockstep=True, sequential=False, set=[], scenario="all_mixed", seed=4, parts=6, no_record=True,
                cell="cell0", objects=None, scale=1.0, program="unknown-objects", foxglove=None)
    return argparse.Namespace(**{**base, **kw})


def _sim_argv(args) -> list[str]:
    (sim,) = [s for s in deployment(args, "tcp/127.0.0.1:7447")["services"] if s["name"] == "sim"]
    return sim["argv"]


def test_the_objects_folder_and_scale_reach_the_emulator(tmp_path):
    argv = _sim_argv(_args(objects=Path(tmp_path), scale=0.001))
    i = argv.index("--objects")
    assert argv[i + 1] == str(Path(tmp_path).resolve())
    assert argv[argv.index("--scale") + 1] == "0.001"
    assert argv[argv.index("--seed") + 1] == "4"  # the seed picks the sample of meshes


def test_without_objects_the_emulator_gets_the_scenario_only():
    argv = _sim_argv(_args())
    assert "--objects" not in argv and "--scale" not in argv
    assert argv[argv.index("--scenario") + 1] == "all_mixed"
