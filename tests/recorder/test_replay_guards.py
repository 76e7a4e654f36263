"""Replay does not drive a live cell unless asked, and says when its messages went nowhere."""
from __future__ import annotations

from pathlib import Path

from conftest import run_binpick
from support.probes import probe_cmd, running, wait_ready

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "vision_replay.mcap"  # keys of cell "fixture"


def test_replay_refuses_a_cell_whose_emulator_is_alive_unless_into_live(zenoh_router):
    with running(probe_cmd("sim", zenoh_router, "fixture")) as emulator:
        wait_ready(emulator)
        refused = run_binpick("replay", str(FIXTURE), "--fast", "--linger", "0", "--connect", zenoh_router,
                              check=False, timeout=60)
        assert refused.returncode == 1
        assert "fixture/sim" in refused.stderr and "--into-live" in refused.stderr
        assert "replayed" not in refused.stdout
        forced = run_binpick("replay", str(FIXTURE), "--fast", "--linger", "0", "--into-live", "--connect", zenoh_router,
                             timeout=60)
        assert "replayed 10 messages on 3 keys" in forced.stdout
        assert emulator.poll() is None


def test_replay_says_when_nobody_subscribed(zenoh_router):
    result = run_binpick("replay", str(FIXTURE), "--fast", "--linger", "0", "--connect", zenoh_router, timeout=60)
    assert "replayed 10 messages on 3 keys" in result.stdout
    assert "nobody subscribed to any of these keys" in result.stdout


def test_info_piped_into_a_reader_that_stops_ends_quietly():
    import subprocess

    from conftest import binpick_cmd

    info = subprocess.Popen(binpick_cmd("info", str(FIXTURE)), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    info.stdout.close()  # the reader is gone before the first line, as after `| head -0`
    _, err = info.communicate(timeout=60)
    assert b"Traceback" not in err and b"BrokenPipeError" not in err, err.decode()
