"""The run plots: phases per attempt from an event log (the wait for vision counted before the
attempt it served), and the three PNGs written."""
from __future__ import annotations

from binpick.viz.run_plots import phase_spans, write_plots

MS = 1_000_000
LOG = [(0, "run", "start"), (100 * MS, "wait_vision", "start"), (250 * MS, "wait_vision", "end"),
       (250 * MS, "attempt", "start"), (250 * MS, "approach", "start"), (2250 * MS, "approach", "end"),
       (2250 * MS, "grasp", "start"), (2300 * MS, "grasp", "end"), (2400 * MS, "vision_request", "instant"),
       (2300 * MS, "transfer", "start"), (3300 * MS, "transfer", "end"), (3300 * MS, "attempt", "end"),
       (3300 * MS, "attempt", "start"), (3300 * MS, "approach", "start"), (5000 * MS, "approach", "end"),
       (5000 * MS, "run", "end")]


def test_phase_spans_per_attempt():
    a1, a2 = phase_spans(LOG)
    assert a1["start_s"] == 0.25
    assert [(p, round(t0, 3), round(t1, 3)) for p, t0, t1 in a1["spans"]] == [
        ("wait_vision", -0.15, 0.0), ("approach", 0.0, 2.0), ("grasp", 2.0, 2.05), ("transfer", 2.05, 3.05)]
    assert [(p, round(t0, 3), round(t1, 3)) for p, t0, t1 in a2["spans"]] == [("approach", 0.0, 1.7)]


def test_write_plots(tmp_path):
    summary = {"by_kind": {"blob": {"attempts": 2, "successes": 1}}, "parts_in_bin_at_end_by_kind": {"ycb": 3},
               "dead_times_s": [0.0, 0.15]}
    files = write_plots(tmp_path, [LOG], summary, name="pipelined")
    assert [f.rsplit("/", 1)[-1] for f in files] == ["pipelined_timeline.png", "pipelined_outcomes.png", "pipelined_dead_time.png"]
    for f in files:
        assert open(f, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
