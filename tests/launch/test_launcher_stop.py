"""The launcher stopping things: SIGINT -> SIGTERM -> SIGKILL, reverse order, startup timeouts; no orphans."""
from __future__ import annotations

import signal
import sys
import time

import pytest

from binpick.launch import LaunchError, Launcher, parse_deployment

from support.launching import deployment, events, probe
from support.probes import pid_exists


def test_children_that_ignore_sigint_get_sigterm_then_sigkill(tmp_path, launched):
    d = parse_deployment(deployment(
        [probe("polite"), probe("stubborn", "--ignore", "INT"), probe("deaf", "--ignore", "INT", "--ignore", "TERM")],
        cell="launch3",
        shutdown={"sigint_grace_s": 2.5, "sigterm_grace_s": 2.5, "order": "parallel"},  # a clean ServiceFrame exit takes ~1 s
    ))
    launcher = Launcher(d, run_dir=tmp_path / "run", out=lambda _line: None)
    launched.append(launcher)
    launcher.start()
    assert launcher.wait_alive(timeout_s=10.0)
    pids = {name: p[0] for name, p in launcher.pids().items()}
    started = time.monotonic()
    launcher.stop()
    assert time.monotonic() - started < 10.0
    stopped = {name: events(launcher, name, "stopped")[0].data for name in pids}
    assert stopped["polite"] == {"code": 0, "signals": ["SIGINT"]}
    assert stopped["stubborn"] == {"code": 0, "signals": ["SIGINT", "SIGTERM"]}  # SIGTERM still stops it cleanly
    assert stopped["deaf"] == {"code": -signal.SIGKILL, "signals": ["SIGINT", "SIGTERM", "SIGKILL"]}
    assert not [name for name, pid in pids.items() if pid_exists(pid)]
    deaf_log = (tmp_path / "run" / "deaf.log").read_text()
    assert "ignoring SIGINT" in deaf_log and "ignoring SIGTERM" in deaf_log


def test_a_service_that_never_comes_alive_is_stopped_and_start_fails(tmp_path, launched):
    # SIGINT handled as a service does it (a shell that starts jobs in the background hands its
    # children SIGINT ignored, and a bare python then keeps ignoring it)
    sleeper = [sys.executable, "-c", "import signal, time; signal.signal(signal.SIGINT, signal.default_int_handler); "
               "print('sleeping', flush=True); time.sleep(60)"]
    d = parse_deployment(deployment(
        [{"name": "ghost", "argv": sleeper, "liveliness": "ghost", "startup_timeout_s": 1.0}],
        cell="launch4",
        restart_policy={"max_restarts": 0},
        shutdown={"sigint_grace_s": 1, "sigterm_grace_s": 1},
    ))
    launcher = Launcher(d, run_dir=tmp_path / "run", out=lambda _line: None)
    launched.append(launcher)
    with pytest.raises(LaunchError, match="ghost did not come up"):
        launcher.start()
    kinds = [e.kind for e in events(launcher, "ghost")]
    assert kinds == ["started", "not_alive", "crashed", "gave_up"]
    assert "not alive within 1 s" in events(launcher, "ghost", "not_alive")[0].text
    assert "sleeping" in events(launcher, "ghost", "crashed")[0].text
    (pid,) = launcher.pids()["ghost"]
    assert not pid_exists(pid, marker="time.sleep(60)")


def test_reverse_order_stops_the_last_started_first_and_waits_for_it(tmp_path, launched):
    d = parse_deployment(deployment([probe("first"), probe("second"), probe("third")], cell="launch7",
                                     shutdown={"sigint_grace_s": 3, "sigterm_grace_s": 2}))
    assert d.shutdown.order == "reverse"  # the default
    launcher = Launcher(d, run_dir=tmp_path / "run", out=lambda _line: None)
    launched.append(launcher)
    launcher.start()
    launcher.stop()
    steps = [(e.service, e.kind) for e in launcher.events if e.kind in ("signal", "stopped") and e.service != "launcher"]
    assert steps == [("third", "signal"), ("third", "stopped"), ("second", "signal"), ("second", "stopped"),
                     ("first", "signal"), ("first", "stopped")]
    assert all(e.data["code"] == 0 for e in launcher.events if e.kind == "stopped" and e.service != "launcher")
