"""SIGINT/SIGTERM stop a ServiceFrame service cleanly and its token vanishes; ``binpick status`` lists who is alive."""
from __future__ import annotations

import signal
import time

import pytest

from binpick.transport import AliveWatcher, alive_services

from conftest import run_binpick
from support.probes import probe_cmd, running, wait_ready, wait_until

CELL = "stopcell"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=lambda s: s.name)
def test_signal_stops_service_cleanly_and_its_token_vanishes(zenoh_router, peer_session, sig):
    watcher = AliveWatcher(peer_session, CELL)
    with running(probe_cmd("stopper", zenoh_router, CELL, "--pose", "--subscribe")) as child:
        wait_ready(child)
        assert watcher.wait_for({"stopper"}, timeout_s=10.0)
        sent_at = time.monotonic()
        child.send_signal(sig)
        code = child.wait(timeout=5.0)  # "within a few seconds": the test fails if it hangs
        output = child.stdout.read()
    assert code == 0, output
    assert f"{sig.name} received, stopping" in output
    assert "stopper stopped" in output
    assert wait_until(lambda: "stopper" not in watcher.alive(), 5.0), "the token outlived the process"
    assert "stopper" not in alive_services(peer_session, CELL)
    assert time.monotonic() - sent_at < 10.0
    watcher.undeclare()


def test_status_lists_alive_services_with_their_stats(zenoh_router, peer_session):
    watcher = AliveWatcher(peer_session, CELL)
    with running(probe_cmd("alpha", zenoh_router, CELL)) as a, running(probe_cmd("beta", zenoh_router, CELL, "--subscribe")) as b:
        wait_ready(a)
        wait_ready(b)
        assert watcher.wait_for({"alpha", "beta"}, timeout_s=10.0)
        brief = run_binpick("status", "--cell", CELL, "--zenoh-mode", "client", "--connect", zenoh_router, "--brief", timeout=30)
        full = run_binpick("status", "--cell", CELL, "--zenoh-mode", "client", "--connect", zenoh_router, timeout=30)
        b.send_signal(signal.SIGTERM)
        assert b.wait(timeout=5.0) == 0
        assert wait_until(lambda: "beta" not in watcher.alive(), 5.0)
        after = run_binpick("status", "--cell", CELL, "--zenoh-mode", "client", "--connect", zenoh_router, "--brief", timeout=30)
    watcher.undeclare()
    assert brief.stdout.splitlines() == ["alpha", "beta"]
    lines = full.stdout.splitlines()
    assert lines[0] == "alpha" and "beta" in lines
    assert sum(1 for line in lines if line.startswith("  uptime ")) == 2
    assert "  dropped_malformed: 0" in lines
    assert after.stdout.splitlines() == ["alpha"]


def test_status_says_when_nobody_is_alive(zenoh_router):
    result = run_binpick("status", "--cell", "emptycell", "--zenoh-mode", "client", "--connect", zenoh_router, check=False, timeout=30)
    assert result.returncode == 1
    assert "no binpick service is alive in cell emptycell" in result.stdout


def test_status_without_a_router_is_a_one_line_error():
    from experiments.demo import free_port

    result = run_binpick("status", "--connect", f"tcp/127.0.0.1:{free_port()}", "--zenoh-mode", "client", check=False, timeout=30)
    assert result.returncode == 1
    assert result.stderr.startswith("binpick status: cannot open a zenoh client session")
    assert "Traceback" not in result.stderr
