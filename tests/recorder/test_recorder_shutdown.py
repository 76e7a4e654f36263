"""How a recorder process ends: SIGINT/SIGTERM finalise, SIGKILL leaves a readable prefix; bad files fail cleanly."""
from __future__ import annotations

import signal
import subprocess
import time

from mcap.reader import make_reader

from binpick import keys
from conftest import binpick_cmd, run_binpick
from services.recorder.mcap_reader import McapReader
from services.recorder.record import next_free_path
from services.recorder.replay import wait_for_subscribers

from .procs import per_key, start_recorder, start_traffic, stats, stop, traffic_counts, wait_alive, wait_recorded


def test_sigint_finalises_the_file_with_summary_and_metadata(zenoh_router, peer_session, tmp_path):
    path = tmp_path / "r.mcap"
    rec = start_recorder(zenoh_router, path, tmp_path / "rec.log", "-k", keys.JR3_WRENCH.key(), "-k", "binpick/cell0/sensors/**")
    assert wait_alive(peer_session, "recorder")
    counts = traffic_counts(start_traffic(zenoh_router, 100, "--no-depth", "--wait-for", "binpick/cell0/sensors/**"))
    # the two key expressions overlap on the wrench key: it must still be recorded once
    expected = {k: n for k, n in counts.items() if "/sensors/" in k}
    assert wait_recorded(peer_session, expected) == expected
    # what the wire may also carry: a payload that is not a Wrench, and a key with no registered type
    unknown = "binpick/cell0/sensors/unknown"
    assert wait_for_subscribers(peer_session, [keys.JR3_WRENCH.key(), unknown], 10)
    peer_session.put(keys.JR3_WRENCH.key(), b"\xff\xfe not protobuf")
    peer_session.put(unknown, b"whatever")
    expected[keys.JR3_WRENCH.key()] += 1
    assert wait_recorded(peer_session, expected) == expected
    counters = stats(peer_session).counters
    assert counters[f"malformed/{keys.JR3_WRENCH.key()}"] == 1 and counters[f"skipped_unknown/{unknown}"] == 1
    assert stop(rec, signal.SIGINT) == 0
    reader = McapReader(path)
    assert reader.finalised
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == sum(expected.values())
    assert {c.topic for c in summary.channels.values()} == set(expected)  # the malformed payload has a channel of its own
    assert len(summary.chunk_indexes) >= 1
    info = run_binpick("info", str(path))
    assert "finalised" in info.stdout and "NOT finalised" not in info.stdout
    assert "(1 malformed, kept verbatim)" in info.stdout and f"{unknown}: 1" in info.stdout
    assert per_key(path)[keys.JR3_WRENCH.key()][-1][0] == b"\xff\xfe not protobuf"  # exactly what the wire carried


def test_sigkill_leaves_a_file_that_reads_up_to_its_last_chunk(zenoh_router, peer_session, tmp_path):
    path = tmp_path / "killed.mcap"
    rec = start_recorder(zenoh_router, path, tmp_path / "rec.log", "--flush-interval", "0.5")
    assert wait_alive(peer_session, "recorder")
    traffic = start_traffic(zenoh_router, 2000, "--realtime-factor", "1.0")  # 4 s of traffic at real-time pace
    wrench = keys.JR3_WRENCH.key()
    assert wait_recorded(peer_session, {wrench: 500}, timeout_s=20)[wrench] >= 500
    recorded_before = stats(peer_session).counters[f"recorded/{wrench}"]
    time.sleep(1.5)  # three flush intervals: everything recorded before now is in a closed chunk
    rec.kill()
    rec.wait(timeout=10)
    traffic_counts(traffic)

    reader = McapReader(path)
    assert not reader.finalised
    got = per_key(reader)
    assert not reader.state.complete and reader.state.stop_reason
    assert len(got[wrench]) >= recorded_before
    for key, items in got.items():
        # a prefix of what was published: contiguous sequence numbers from 0, stamps 2 ms apart
        assert [seq for _, seq, _ in items] == list(range(len(items))), key
    assert [stamp for _, _, stamp in got[wrench]] == [2_000_000 * i for i in range(len(got[wrench]))]

    info = run_binpick("info", str(path))
    assert "NOT finalised" in info.stdout and "not finalised" in info.stderr
    assert f"{len(got[wrench])}" in info.stdout
    replay = run_binpick("replay", str(path), "--fast", "--connect", zenoh_router, "--linger", "0")
    assert "not finalised" in replay.stderr
    assert f"replayed {sum(len(v) for v in got.values())} messages" in replay.stdout


def test_info_and_replay_fail_cleanly_on_missing_and_corrupt_files(tmp_path):
    corrupt = tmp_path / "corrupt.mcap"
    corrupt.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)  # right magic, garbage after it
    text = tmp_path / "text.mcap"
    text.write_text("not a recording\n")
    for args, needle in [
        (("info", str(tmp_path / "missing.mcap")), "no such file"),
        (("replay", str(tmp_path / "missing.mcap")), "no such file"),
        (("info", str(text)), "not an MCAP file"),
        (("replay", str(text)), "not an MCAP file"),
    ]:
        result = run_binpick(*args, check=False, timeout=30)
        assert result.returncode != 0, args
        assert needle in result.stderr, (args, result.stderr)
        assert "Traceback" not in result.stderr, (args, result.stderr)
    result = run_binpick("info", str(corrupt), check=False, timeout=30)
    assert "Traceback" not in result.stderr and "NOT finalised" in result.stdout and "unreadable record" in result.stdout
    result = subprocess.run(binpick_cmd("record", "-o", str(tmp_path / "no" / "such" / "folder.mcap")),
                            capture_output=True, text=True, timeout=30)
    assert result.returncode != 0 and "does not exist" in result.stderr and "Traceback" not in result.stderr


def test_a_restarted_recorder_never_overwrites_an_earlier_file(tmp_path):
    path = tmp_path / "cell.mcap"
    assert next_free_path(path) == path
    path.write_bytes(b"first run")
    assert next_free_path(path) == tmp_path / "cell.1.mcap"
    (tmp_path / "cell.1.mcap").write_bytes(b"second run")
    assert next_free_path(path) == tmp_path / "cell.2.mcap"
