"""The evaluator's summary says how much of the pile a run cleared, and keeps every cycle's dead time."""
import numpy as np

from binpick.cell.cell import load_cell
from binpick.geometry.transforms import make_X
from experiments.evaluator import GraspEvaluator


def _X(x, y, z):
    return make_X(np.eye(3), np.array([x, y, z]))


def test_summary_counts_the_parts_left_in_the_bin_and_lists_dead_times():
    cell = load_cell()
    ev = GraspEvaluator(cell.bin, cell.dropoff)
    ev.kinds = {"a": "ycb", "b": "toy_wood"}
    b0, d0 = cell.bin.floor_centre_W, cell.dropoff.floor_centre_W
    parts = {"a": _X(b0[0] - 0.05, b0[1], b0[2] + 0.02), "b": _X(b0[0] + 0.05, b0[1], b0[2] + 0.02)}
    ev.observe_parts(0, parts)
    ev.observe_events(0, [("attempt", "start", "")])
    ev.observe_target("a", _X(b0[0] - 0.05, b0[1], b0[2] + 0.03))
    parts = dict(parts, a=_X(d0[0], d0[1], d0[2] + 0.02))
    ev.observe_events(10**9, [("attempt", "end", "placed")])
    ev.observe_parts(2 * 10**9, parts)
    ev.dead_times_s.extend([0.0, 0.25])
    s = ev.summary()
    assert (s["attempts"], s["successes"]) == (1, 1)
    assert (s["parts_in_bin_at_end"], s["parts_in_pile"]) == (1, 2)  # b is still in the bin
    assert s["parts_in_bin_at_end_by_kind"] == {"toy_wood": 1}
    assert s["dead_times_s"] == [0.0, 0.25]
    assert s["dead_time_s_median"] == 0.125
