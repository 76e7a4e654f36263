"""60 s of synthetic cell traffic (3 x 500 Hz small streams + 30 Hz 640x480 depth), published faster
than real time by a separate process: the recorder loses nothing and ``binpick info`` gets the rates."""
from __future__ import annotations

import json
import signal
from collections import defaultdict

from binpick import keys
from conftest import run_binpick
from services.recorder.samples import iter_samples

from .procs import start_recorder, start_traffic, stats, stop, traffic_counts, wait_alive, wait_recorded
from .traffic import STEP_NS, depth_steps

STEPS = 30_000  # 60 s of sim time in 2 ms steps


def test_sixty_seconds_of_traffic_lose_no_sample_and_info_gets_the_rates(zenoh_router, peer_session, tmp_path):
    path = tmp_path / "traffic.mcap"
    rec = start_recorder(zenoh_router, path, tmp_path / "rec.log")
    assert wait_alive(peer_session, "recorder")
    counts = traffic_counts(start_traffic(zenoh_router, STEPS), timeout_s=120)
    depth_key = keys.KINECT_DEPTH.key()
    expected = {t.key(): STEPS for t in (keys.JR3_WRENCH, keys.ADIS_IMU, keys.JOINT_STATE)} | {depth_key: 1800}
    assert counts == expected  # what the publisher sent
    assert wait_recorded(peer_session, counts, timeout_s=60) == counts  # what the recorder received
    recorder_stats = stats(peer_session)
    assert recorder_stats.counters["dropped_malformed"] == 0 and "malformed" not in recorder_stats.counters
    assert stop(rec, signal.SIGINT, timeout_s=60) == 0

    info = json.loads(run_binpick("info", "--json", str(path)).stdout)
    assert info["finalised"] and info["complete"]
    by_key = {k["key"]: k for k in info["keys"]}
    assert {k: v["count"] for k, v in by_key.items()} == expected  # what the file holds
    for key in expected:
        true_rate_hz = 30.0 if key == depth_key else 500.0
        assert abs(by_key[key]["rate_hz"] - true_rate_hz) <= 0.01 * true_rate_hz, key
    assert abs(info["duration_s"] - (STEPS - 1) * STEP_NS / 1e9) < 1e-9

    # no gap and no reordering within any key: the publisher's sequence numbers, 0..n-1, and its stamps
    seqs, stamps = defaultdict(list), defaultdict(list)
    for sample in iter_samples(path):  # payloads are not kept: 1 GiB of depth
        seqs[sample.key].append(sample.attachment.seq)
        stamps[sample.key].append(sample.publish_time_ns)
    depth_stamps = sorted(depth_steps(STEPS))
    for key in expected:
        assert seqs[key] == list(range(expected[key])), key
        steps = depth_stamps if key == depth_key else range(STEPS)
        assert stamps[key] == [s * STEP_NS for s in steps], key
