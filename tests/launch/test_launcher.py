"""The launcher over real processes: restarts with backoff, gives up, escalates SIGINT -> SIGTERM -> SIGKILL, leaves no orphans."""
from __future__ import annotations

import json
import re
import signal
import subprocess
import threading
import time

import pytest

from binpick.launch import Launcher, State, parse_deployment

from conftest import binpick_cmd, run_binpick
from support.launching import deployment, events, probe
from support.probes import kill_if_alive, pid_exists, wait_until


def test_restarts_a_crashing_child_with_backoff_then_gives_up_and_stops_cleanly(tmp_path, launched):
    d = parse_deployment(deployment(
        [probe("steady"), probe("crasher", "--crash-after", "0.6", "--exit-code", "3", critical=False)],
        cell="launch1",
        restart_policy={"initial_delay_s": 0.2, "max_delay_s": 5, "max_restarts": 2, "window_s": 60},
        shutdown={"sigint_grace_s": 3, "sigterm_grace_s": 2},
    ))
    lines: list[str] = []
    launcher = Launcher(d, run_dir=tmp_path / "run", out=lines.append)
    launched.append(launcher)
    launcher.start()
    assert launcher.states()["steady"] == State.ALIVE
    assert wait_until(lambda: (launcher.poll(), launcher.states()["crasher"] == State.FAILED)[1], 20.0), "\n".join(lines)

    kinds = [e.kind for e in events(launcher, "crasher")]
    assert kinds == ["started", "alive", "crashed", "restart_scheduled"] * 2 + ["started", "alive", "crashed", "gave_up"]
    scheduled = events(launcher, "crasher", "restart_scheduled")
    assert [e.data["delay_s"] for e in scheduled] == [0.2, 0.4]  # exponential backoff
    crashes, starts = events(launcher, "crasher", "crashed"), events(launcher, "crasher", "started")
    for crash, restart, event in zip(crashes, starts[1:], scheduled):
        assert restart.t_s - crash.t_s >= event.data["delay_s"] - 0.01  # never restarted before its backoff
    for crash in crashes:
        assert crash.data["code"] == 3 and "crashed (exit code 3)" in crash.text
        assert "probe crasher crashing with exit code 3" in crash.text  # the last lines of its log
        assert crash.text.count("crashing with exit code 3") == 1       # of this run only
    assert "giving up: 2 restarts within 60 s" in events(launcher, "crasher", "gave_up")[0].text
    assert launcher.failed is None  # not critical: the rest of the deployment keeps running
    pids = launcher.pids()
    assert len(set(pids["crasher"])) == 3 and len(pids["steady"]) == 1
    assert pid_exists(pids["steady"][0]) and launcher.states()["steady"] == State.ALIVE

    launcher.stop()
    assert launcher.states() == {"steady": State.STOPPED, "crasher": State.FAILED}
    assert events(launcher, "steady", "stopped")[0].data == {"code": 0, "signals": ["SIGINT"]}
    assert not [pid for p in pids.values() for pid in p if pid_exists(pid)], "orphan processes left"

    run = tmp_path / "run"
    assert sorted(p.name for p in run.iterdir()) == ["crasher.log", "deployment.json", "launcher.log", "steady.log"]
    crasher_log = (run / "crasher.log").read_text()
    assert crasher_log.count("===== launcher: start ") == 3
    assert crasher_log.count("probe crasher ready") == 3
    steady_log = (run / "steady.log").read_text()
    assert "SIGINT received, stopping" in steady_log and "steady stopped" in steady_log
    launcher_log = (run / "launcher.log").read_text()
    assert launcher_log == "".join(line + "\n" for line in lines)


def test_a_critical_service_that_gives_up_stops_thedeployment(tmp_path, launched):
    d = parse_deployment(deployment(
        [probe("bystander"), probe("fragile", "--crash-after", "0.2", "--exit-code", "7")],
        cell="launch2",
        restart_policy={"max_restarts": 0},
        shutdown={"sigint_grace_s": 3, "sigterm_grace_s": 2},
    ))
    launcher = Launcher(d, run_dir=tmp_path / "run", out=lambda _line: None)
    launched.append(launcher)
    launcher.start()
    stop = threading.Event()
    code = launcher.run(stop)  # returns by itself: nobody sets stop
    assert code == 1 and "fragile gave up" in launcher.failed
    assert launcher.states() == {"bystander": State.STOPPED, "fragile": State.FAILED}
    assert not stop.is_set()
    assert not [pid for p in launcher.pids().values() for pid in p if pid_exists(pid)]


def test_binpick_launch_runs_until_sigint_and_leaves_nothing_behind(tmp_path):
    path = tmp_path / "probes.json"
    spec = deployment([probe("one"), probe("two", "--subscribe")], cell="launch5",
                      shutdown={"sigint_grace_s": 5, "sigterm_grace_s": 2})
    path.write_text(json.dumps(spec))
    router = spec["router"]["endpoint"]
    run = tmp_path / "run"
    proc = subprocess.Popen(binpick_cmd("launch", str(path), "--run-dir", str(run)), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, stdin=subprocess.DEVNULL)
    pids: list[int] = []
    out: list[str] = []
    try:
        deadline = time.monotonic() + 20.0
        while sum(" alive after " in line for line in out) < 2:
            assert time.monotonic() < deadline and proc.poll() is None, "".join(out)
            line = proc.stdout.readline()
            out.append(line)
            pids += [int(p) for p in re.findall(r"started, pid (\d+)", line)]
        status = run_binpick("status", "--cell", "launch5", "--zenoh-mode", "client", "--connect", router, "--brief", timeout=30)
        assert status.stdout.splitlines() == ["one", "two"]
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=15)
        out.append(rest)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        kill_if_alive(pids)
    text = "".join(out)
    assert proc.returncode == 0, text
    assert len(pids) == 2 and not [pid for pid in pids if pid_exists(pid)]
    assert re.search(r"one +stopped \(exit code 0 after SIGINT\)", text), text
    assert re.search(r"two +stopped \(exit code 0 after SIGINT\)", text), text
    assert f"all stopped; logs in {run}" in text
    assert {"launcher.log", "one.log", "two.log", "deployment.json"} <= {p.name for p in run.iterdir()}
    assert "SIGINT received, stopping" in (run / "one.log").read_text()


def test_a_token_that_vanishes_while_the_process_runs_is_reported(tmp_path, launched):
    d = parse_deployment(deployment([probe("cutoff", "--close-session-after", "0.3")], cell="launch6",
                                     shutdown={"sigint_grace_s": 3, "sigterm_grace_s": 2}))
    launcher = Launcher(d, run_dir=tmp_path / "run", out=lambda _line: None)
    launched.append(launcher)
    launcher.start()
    assert wait_until(lambda: (launcher.poll(), bool(events(launcher, "cutoff", "token_lost")))[1], 10.0)
    (lost,) = events(launcher, "cutoff", "token_lost")
    (pid,) = launcher.pids()["cutoff"]
    assert f"liveliness token vanished while pid {pid} still runs" in lost.text
    assert pid_exists(pid)
    launcher.stop()
    assert not pid_exists(pid)
