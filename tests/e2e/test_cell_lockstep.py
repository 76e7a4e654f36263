"""The whole cell end to end, as `binpick demo --lockstep` runs it: launcher, recorder, controller,
vision and emulator as separate processes on loopback. It picks what the camera can grasp (one
blank in the default check, a small pile in the long one); two runs with the same seed give
identical cycle events; every commanded motion stays within the arm's limits and the emulator
refused no command (all read back from the run's MCAP recording)."""
from __future__ import annotations

import json
import subprocess
from collections import Counter

import numpy as np
import pytest

from binpick import keys
from binpick.cell.cell import load_cell
from binpick.msgs.convert import pose_X
from binpick.msgs.v1 import cycle_pb2
from binpick.robot.parameters import RX60
from services.estimation.motion import JointLimits, limit_violations
from services.recorder.samples import iter_samples
from tests.conftest import binpick_cmd, free_port

SCENARIO, SEED = "mixed_metal", 3
PILE = 3      # three metal blanks; two stand out of the floor, one is a thin plate
ONE_PART = 1  # a pile of one: a blank standing out of the floor, picked in one attempt


def run_demos(parts: int, *run_dirs) -> list[dict]:
    """The same seeded lockstep demo in each folder, all at once (lockstep: the machine's load
    changes how long a run takes, not what it does)."""
    logs = [open(d.parent / f"{d.name}.log", "w") for d in run_dirs]
    procs = [subprocess.Popen(binpick_cmd("demo", "--lockstep", "--scenario", SCENARIO, "--seed", str(SEED), "--parts", str(parts),
                                          "--run-dir", str(d), "--port", str(free_port()), "--max-wall-s", "400", "--max-sim-s", "120"),
                              stdout=log, stderr=subprocess.STDOUT) for d, log in zip(run_dirs, logs)]
    try:
        codes = [p.wait(timeout=500) for p in procs]
    finally:
        for p, log in zip(procs, logs):
            if p.poll() is None:
                p.kill()
            log.close()
    for d, code in zip(run_dirs, codes):
        assert code == 0, (d.parent / f"{d.name}.log").read_text()
    return [json.loads((d / "summary.json").read_text()) for d in run_dirs]


def recorded(run_dir, topic: keys.Topic) -> list:
    out = []
    for s in iter_samples(run_dir / "demo.mcap"):
        if s.key.endswith("/" + topic.suffix):
            msg = topic.msg_type()
            msg.ParseFromString(s.payload)
            out.append(msg)
    return out


def events(run_dir) -> list[tuple]:
    return [(m.header.stamp_ns, m.cycle, m.attempt, m.phase, m.edge, m.detail, m.dead_time_s) for m in recorded(run_dir, keys.CYCLE_EVENTS)]


def check_runs(a, b, summary: dict, min_placed: int) -> None:
    """Run ``a`` cleared its pile as far as the camera can tell, within the arm's limits, and run
    ``b`` of the same seed gave the same cycle events."""
    cell = load_cell()
    truth = recorded(a, keys.TRUTH_PARTS)
    in_bin = lambda m: {p.name for p in m.parts if cell.bin.contains_xy(pose_X(p.X_WO)[:3, 3])}
    in_dropoff = lambda m: {p.name for p in m.parts if cell.dropoff.contains_xy(pose_X(p.X_WO)[:3, 3])}
    start = in_bin(truth[0])
    placed = start & in_dropoff(truth[-1])
    # Cleared as far as the camera can tell: every attempt placed a part, and what is left (if
    # anything) lies flat on the floor, its centre within 8 mm of it (a plate thinner than the
    # gripper's minimum approach depth, which vision rightly refuses).
    assert summary["attempts"] == summary["successes"] == len(placed) >= min_placed, summary
    # per kind, from the truth: each placed part counted under its own kind
    kinds = {p.name: p.kind for p in truth[0].parts}
    assert summary["by_kind"] == {k: {"attempts": n, "successes": n}
                                  for k, n in Counter(kinds[name] for name in placed).items()}, summary
    z_floor = cell.bin.floor_centre_W[2]
    left = [p for p in truth[-1].parts if p.name in start - placed]
    assert all(pose_X(p.X_WO)[2, 3] - z_floor < 0.008 for p in left), [(p.name, pose_X(p.X_WO)[2, 3]) for p in left]
    assert summary["finished"] == "bin empty" or summary["finished"].startswith("no graspable part (no valid pose: no hypothesis passed)"), summary

    commands = recorded(a, keys.ROBOT_COMMAND)
    q = np.array([list(c.position_rad) for c in commands])
    steps = np.array([c.header.step for c in commands])
    assert np.all(np.diff(steps) == 1), "one command per step, none missing"
    assert limit_violations(q, 0.002, JointLimits.of(RX60), tolerance=1e-2) == []
    states = recorded(a, keys.ROBOT_STATE)
    assert states[-1].commands_refused == 0 and states[-1].fault.code == 0

    ea, eb = events(a), events(b)
    assert len(ea) > 10
    assert ea == eb


@pytest.mark.slow
def test_lockstep_cell_picks_a_part_deterministically_within_limits(tmp_path):
    # the whole cell on a pile of one: the first vision wait, the attempt, the vision request
    # pipelined during the transfer (its "bin empty" reply ready when the release ends)
    a, b = tmp_path / "a", tmp_path / "b"
    summary, _ = run_demos(ONE_PART, a, b)
    check_runs(a, b, summary, min_placed=ONE_PART)
    assert summary["finished"] == "bin empty", summary
    ea = events(a)
    END = cycle_pb2.CycleEvent.END
    transfer = [e[0] for e in ea if e[3] == "transfer"]
    asked = [e[0] for e in ea if e[3] == "vision_request"]
    assert len(transfer) == 2 and len(asked) == 1 and transfer[0] < asked[0] < transfer[1], ea  # asked while carrying
    release_end = [e[0] for e in ea if e[3] == "release" and e[4] == END]
    last_wait = [e for e in ea if e[3] == "wait_vision" and e[4] == END][-1]
    assert last_wait[5] == "bin empty" and last_wait[0] == release_end[-1], ea  # the reply was in when the release ended


@pytest.mark.slow
@pytest.mark.long  # 95-145 s: two runs of the 3-part pile at once; the one-part test above is the default suite's
def test_lockstep_cell_clears_a_pile_deterministically_within_limits(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    summary, _ = run_demos(PILE, a, b)
    check_runs(a, b, summary, min_placed=2)
