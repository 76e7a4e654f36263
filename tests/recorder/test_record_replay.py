"""Recorder and replay over real Zenoh sessions, each in its own process, through a loopback router."""
from __future__ import annotations

import signal
import time

from binpick import keys
from binpick.transport import TypedSubscriber
from conftest import run_binpick
from services.recorder.replay import replay_file
from services.recorder.samples import iter_samples

from .procs import per_key, start_recorder, start_traffic, stop, traffic_counts, wait_alive, wait_recorded


def test_record_replay_record_gives_the_same_payloads_per_key(zenoh_router, peer_session, tmp_path):
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    rec = start_recorder(zenoh_router, first, tmp_path / "rec1.log")
    assert wait_alive(peer_session, "recorder"), "the recorder never showed up in binpick status"
    counts = traffic_counts(start_traffic(zenoh_router, 400))  # 0.8 s of sim: 3 x 400 small + 24 depth frames
    assert wait_recorded(peer_session, counts) == counts
    assert stop(rec, signal.SIGINT) == 0  # SIGINT finalises

    rec = start_recorder(zenoh_router, second, tmp_path / "rec2.log")
    assert wait_alive(peer_session, "recorder")
    replay = run_binpick("replay", str(first), "--fast", "--wait-subscribers", "10", "--connect", zenoh_router)
    assert f"replayed {sum(counts.values())} messages on 4 keys" in replay.stdout
    assert wait_recorded(peer_session, counts) == counts
    assert stop(rec, signal.SIGTERM) == 0  # and so does SIGTERM

    a, b = per_key(first), per_key(second)
    assert {k: len(v) for k, v in a.items()} == counts
    assert a == b  # same bytes, same sequence numbers, same stamps, same order per key
    for key, items in a.items():
        assert [seq for _, seq, _ in items] == list(range(counts[key])), key


def test_replay_file_filters_renames_and_paces(zenoh_router, peer_session, peer_settings, tmp_path):
    path = tmp_path / "r.mcap"
    rec = start_recorder(zenoh_router, path, tmp_path / "rec.log")
    assert wait_alive(peer_session, "recorder")
    counts = traffic_counts(start_traffic(zenoh_router, 200, "--no-depth"))
    assert wait_recorded(peer_session, counts) == counts
    assert stop(rec) == 0

    received = []
    sub = TypedSubscriber(peer_session, "binpick/other/**", on_message=received.append)
    try:
        result = replay_file(path, peer_settings, speed=1.0, keys=["binpick/cell0/sensors/jr3/*"], cell="other",
                             wait_for_subscribers_s=10)
        deadline = time.monotonic() + 10
        while len(received) < 200 and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        sub.undeclare()
    assert dict(result.published) == {"binpick/other/sensors/jr3/wrench": 200}
    assert result.wall_s >= 0.95 * 199 * 0.002  # paced by the stamps: 0.398 s of sim time
    recorded = [s.payload for s in iter_samples(path) if s.key == keys.JR3_WRENCH.key()]
    assert [r.payload for r in received] == recorded
    assert [r.seq for r in received] == list(range(200))
    assert {r.key for r in received} == {"binpick/other/sensors/jr3/wrench"}
