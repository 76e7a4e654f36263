"""``binpick bench realtime`` pools every cycle of every pile (a run's median over 3-6 cycles says little)."""
import math

import pytest

from bench.realtime import busy_loops, parse_seeds, pooled, recording_check


def _run(seed, dead_s, attempts=3, successes=3, rtf=1.0, faults=0, finalised=True):
    return {"seed": seed, "attempts": attempts, "successes": successes, "dead_times_s": dead_s,
            "dead_time_s_median": sorted(dead_s)[len(dead_s) // 2] if dead_s else float("nan"),
            "cycle_time_s_median": 5.0, "vision_ms_median": 90.0, "real_time_factor": rtf, "drive_faults": faults,
            "recording": {"finalised": finalised, "messages": 10, "error": None}}


def test_seeds_read_as_ranges_and_lists():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("0,2,7") == [0, 2, 7]
    assert parse_seeds("3, 5-6") == [3, 5, 6]


def test_pooled_figures_are_over_all_cycles_of_all_runs():
    runs = [_run(0, [0.0, 0.0, 0.3]), _run(1, [0.0, 0.5], attempts=2, successes=1, rtf=0.9, faults=1), _run(2, []),
            {"seed": 3, "error": "no summary"}]
    p = pooled(runs)
    assert (p["runs"], p["runs_failed"], p["cycles"]) == (4, 1, 5)
    assert (p["attempts"], p["successes"]) == (8, 7)
    assert p["dead_time_ms_median"] == 0.0  # 0, 0, 0, 300, 500: the pooled median, where run 1's own is 500
    assert p["dead_time_ms_mean"] == pytest.approx(160.0)
    assert p["cycles_without_wait"] == 3
    assert p["dead_time_ms_median_per_run"] == [0.0, 500.0, None]
    assert (p["real_time_factor_min"], p["drive_faults"]) == (0.9, 1)
    assert p["recordings_read_through"] == 3
    assert pooled([_run(0, [0.0]), _run(1, [0.0], finalised=False)])["recordings_read_through"] == 1


def test_no_cycles_gives_nan_not_an_error():
    p = pooled([_run(0, [])])
    assert p["cycles"] == 0 and math.isnan(p["dead_time_ms_median"])


def _mcap(path, finalise: bool, messages: int = 5) -> None:
    from mcap.writer import Writer
    f = open(path, "wb")
    w = Writer(f)
    w.start()
    schema = w.register_schema("s", "jsonschema", b"{}")
    channel = w.register_channel("/k", "json", schema)
    for i in range(messages):
        w.add_message(channel, log_time=i, publish_time=i, data=b"{}")
    if finalise:
        w.finish()
    f.close()


def test_a_recording_is_read_through_with_mcaps_reader(tmp_path):
    _mcap(tmp_path / "done.mcap", finalise=True)
    assert recording_check(tmp_path / "done.mcap") == {"finalised": True, "messages": 5, "error": None}
    _mcap(tmp_path / "cut.mcap", finalise=False)
    cut = recording_check(tmp_path / "cut.mcap")
    assert not cut["finalised"]
    assert recording_check(tmp_path / "none.mcap")["error"] == "no recording"


def test_busy_loops_run_in_sessions_of_their_own_and_stop_with_the_block():
    import os
    with busy_loops(2) as pids:
        assert len(pids) == 2
        assert all(os.getsid(pid) == pid for pid in pids)  # each leads its own session (its own autogroup)
    for pid in pids:
        try:
            os.kill(pid, 0)
            alive = True
        except ProcessLookupError:
            alive = False
        assert not alive
