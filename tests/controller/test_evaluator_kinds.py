"""Per-kind figures of the ground-truth evaluator: an attempt counts for the part it held, else the
part nearest the jaws' lowest point; success still means arrival in the drop-off."""
import numpy as np

from binpick.cell.cell import load_cell
from experiments.evaluator import GraspEvaluator


def _X(x, y, z):
    X = np.eye(4)
    X[:3, 3] = [x, y, z]
    return X


def test_attempts_are_counted_per_kind_of_the_part_attempted():
    cell = load_cell()
    ev = GraspEvaluator(cell.bin, cell.dropoff)
    ev.kinds = {"a": "ycb", "b": "toy_wood"}
    b0, d0 = cell.bin.floor_centre_W, cell.dropoff.floor_centre_W
    parts = {"a": _X(b0[0] - 0.05, b0[1], b0[2] + 0.02), "b": _X(b0[0] + 0.05, b0[1], b0[2] + 0.02)}
    t = 0
    ev.observe_parts(t, parts)
    # attempt 1: descends next to b, never holds anything: a failure on a toy
    ev.observe_events(t, [("attempt", "start", "")])
    ev.observe_target("", _X(b0[0] + 0.049, b0[1], b0[2] + 0.10))
    ev.observe_target("", _X(b0[0] + 0.049, b0[1], b0[2] + 0.03))
    t += 10**9
    ev.observe_events(t, [("attempt", "end", "failed: collision")])
    t += 10**9
    ev.observe_parts(t, parts)  # judged after the settle time: nothing arrived
    # attempt 2: holds a and brings it to the drop-off
    ev.observe_events(t, [("attempt", "start", "")])
    ev.observe_target("a", _X(b0[0] - 0.05, b0[1], b0[2] + 0.03))
    parts = dict(parts, a=_X(d0[0], d0[1], d0[2] + 0.02))
    t += 10**9
    ev.observe_events(t, [("attempt", "end", "placed")])
    ev.observe_parts(t + 10**9, parts)
    assert [a.success for a in ev.attempts] == [False, True]
    assert ev.by_kind() == {"toy_wood": {"attempts": 1, "successes": 0}, "ycb": {"attempts": 1, "successes": 1}}
