"""``binpick bench realtime`` pools every cycle of every pile (a run's median over 3-6 cycles says little)."""
import math
import time

import pytest

from bench.host_stalls import HostStalls
from bench.realtime import busy_loops, faults_after_host_stall, parse_seeds, pooled, recording_check


def _run(seed, dead_s, attempts=3, successes=3, rtf=1.0, faults=0, finalised=True):
    return {"seed": seed, "attempts": attempts, "successes": successes, "dead_times_s": dead_s,
            "dead_time_s_median": sorted(dead_s)[len(dead_s) // 2] if dead_s else float("nan"),
            "cycle_time_s_median": 5.0, "vision_ms_median": 90.0, "real_time_factor": rtf, "drive_faults": faults,
            "drive_faults_after_host_stall": faults, "drive_holds_resumed": 2, "host_stalls": 3, "host_stall_ms_max": 101.0,
            "host_stalled_s": 0.3, "steal_s": 1.5,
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
    assert (p["drive_holds_resumed"], p["host_stalls"], p["host_stall_ms_max"], p["steal_s"]) == (6, 9, 101.0, 4.5)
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


def test_drive_faults_are_attributed_to_the_host_gaps_before_them():
    from datetime import datetime
    t = datetime(2026, 12, 21, 9, 48, 1, 613000).timestamp()
    stalls = HostStalls(gaps=[(0, t - 0.3, 0.1), (1, t + 50.0, 0.1)])
    log = ("2026-12-21 09:48:01,613 controller WARNING binpick.controller: drive fault at step 24268 (joint 1 jump)\n"
           "2026-12-21 09:48:20,000 controller WARNING binpick.controller: drive fault at step 30000 (joint 1 jump)\n"
           "2026-12-21 09:48:30,000 controller INFO binpick.controller: something else\n")
    assert faults_after_host_stall(log, stalls) == 1


def test_the_host_watch_sees_a_gap_it_is_kept_from():
    """A watch thread stopped (SIGSTOP of its process is, as the thread sees it, the host's stop
    of its vCPU) records the gap."""
    import os
    import signal
    import subprocess
    import sys
    import textwrap
    code = textwrap.dedent("""
        import json, time
        from bench.host_stalls import HostStallWatch
        with HostStallWatch(cpus=[0]) as w:
            print("ready", flush=True)
            time.sleep(1.0)
        print(json.dumps(w.result.summary()), flush=True)
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(0.2)
    os.kill(p.pid, signal.SIGSTOP)
    time.sleep(0.15)
    os.kill(p.pid, signal.SIGCONT)
    import json
    out = json.loads(p.stdout.readline())
    p.wait(timeout=10)
    assert out["host_stalls"] >= 1 and out["host_stall_ms_max"] >= 140.0


def test_a_sigterm_of_the_benchmark_stops_its_busy_loops():
    """They run in sessions of their own: a benchmark stopped by SIGTERM must kill them itself
    (before, they went on hogging both cores after it)."""
    import os
    import signal
    import subprocess
    import sys
    code = "import time\nfrom bench.realtime import busy_loops\nwith busy_loops(1) as pids:\n    print(pids[0], flush=True)\n    time.sleep(60)\n"
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    busy = int(p.stdout.readline())
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=20) == 128 + signal.SIGTERM
    for _ in range(100):
        try:
            os.kill(busy, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        raise AssertionError(f"busy loop {busy} still running")
