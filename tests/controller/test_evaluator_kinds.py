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


def test_arrival_is_judged_by_the_centre_of_mass_not_the_part_frame():
    """A part whose frame O lies off the part (a YCB mesh origin, a rod's big-end bore) counts where
    its mass is: here O lies below the drop-off floor while the part rests on it."""
    cell = load_cell()
    ev = GraspEvaluator(cell.bin, cell.dropoff)
    b0, d0 = cell.bin.floor_centre_W, cell.dropoff.floor_centre_W
    in_bin = {"a": _X(b0[0], b0[1], b0[2] + 0.02)}
    com = {"a": np.array([b0[0], b0[1], b0[2] + 0.02])}
    ev.observe_parts(0, in_bin, com)
    ev.observe_events(0, [("attempt", "start", "")])
    dropped = {"a": _X(d0[0], d0[1], d0[2] - 0.036)}
    ev.observe_events(10**9, [("attempt", "end", "placed")])
    ev.observe_parts(3 * 10**9, dropped, {"a": np.array([d0[0], d0[1], d0[2] + 0.015])})
    assert [a.success for a in ev.attempts] == [True]
    # without the centre the same frame would be judged outside (below the floor)
    ev2 = GraspEvaluator(cell.bin, cell.dropoff)
    ev2.observe_parts(0, in_bin)
    ev2.observe_events(0, [("attempt", "start", "")])
    ev2.observe_events(10**9, [("attempt", "end", "placed")])
    ev2.observe_parts(3 * 10**9, dropped)
    assert [a.success for a in ev2.attempts] == [False]
