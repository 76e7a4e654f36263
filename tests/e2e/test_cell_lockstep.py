"""The whole cell end to end, as `binpick demo --lockstep` runs it: launcher, recorder, controller,
vision and emulator as separate processes on loopback. It clears a small pile; two runs with the
same seed give identical cycle events; every commanded motion stays within the arm's limits and the
emulator refused no command (all read back from the run's MCAP recording)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from binpick import keys
from binpick.cell.cell import load_cell
from binpick.msgs.convert import pose_X
from binpick.robot.parameters import RX60
from services.estimation.motion import JointLimits, limit_violations
from services.recorder.samples import iter_samples
from tests.conftest import run_binpick

SCENARIO, SEED, PARTS = "toys", 1, 3   # a pile the emulator settles with parts in the bin


def run_demo(run_dir) -> dict:
    run_binpick("demo", "--lockstep", "--scenario", SCENARIO, "--seed", str(SEED), "--parts", str(PARTS),
                "--run-dir", str(run_dir), "--max-wall-s", "400", "--max-sim-s", "120", timeout=500)
    return json.loads((run_dir / "summary.json").read_text())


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


@pytest.mark.slow
def test_lockstep_cell_clears_a_pile_deterministically_within_limits(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    summary = run_demo(a)
    cell = load_cell()
    truth = recorded(a, keys.TRUTH_PARTS)
    in_bin = lambda m: {p.name for p in m.parts if cell.bin.contains_xy(pose_X(p.X_WO)[:3, 3])}
    in_dropoff = lambda m: {p.name for p in m.parts if cell.dropoff.contains_xy(pose_X(p.X_WO)[:3, 3])}
    start = in_bin(truth[0])
    assert start, "the scene has no part in the bin"
    assert start <= in_dropoff(truth[-1]), f"not cleared: {start - in_dropoff(truth[-1])} left (demo said {summary})"
    assert summary["finished"] == "bin empty"
    assert summary["successes"] == len(start)

    commands = recorded(a, keys.ROBOT_COMMAND)
    q = np.array([list(c.position_rad) for c in commands])
    steps = np.array([c.header.step for c in commands])
    assert np.all(np.diff(steps) == 1), "one command per step, none missing"
    assert limit_violations(q, 0.002, JointLimits.of(RX60), tolerance=1e-2) == []
    states = recorded(a, keys.ROBOT_STATE)
    assert states[-1].commands_refused == 0 and states[-1].fault.code == 0

    run_demo(b)
    ea, eb = events(a), events(b)
    assert len(ea) > 10
    assert ea == eb
