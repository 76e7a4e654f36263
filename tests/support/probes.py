"""Helpers for tests that run the probe service (binpick.launch.probe) in child processes."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


def probe_argv(name: str, *extra: str) -> list[str]:
    """Command line of the probe service without Zenoh options (a deployment adds them)."""
    return [sys.executable, "-m", "binpick.launch.probe", "--name", name, *extra]


def probe_cmd(name: str, router: str, cell: str, *extra: str) -> list[str]:
    """Command line of a probe that connects to ``router`` as a peer in ``cell``."""
    return probe_argv(name, *extra) + ["--cell", cell, "--connect", router, "--log-level", "INFO"]


@contextmanager
def running(argv: list[str], **kwargs) -> Iterator[subprocess.Popen]:
    """A child process that is killed (only this one, by pid) if the test leaves it running."""
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kwargs)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        if proc.stdout is not None:
            proc.stdout.close()


def wait_until(condition: Callable[[], bool], timeout_s: float, poll_s: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(poll_s)
    return condition()


def pid_exists(pid: int, marker: str = "binpick") -> bool:
    """True if ``pid`` is a live (not zombie) process whose command line contains ``marker``.

    The marker keeps a recycled pid (another program's new process) from counting as ours.
    """
    try:
        with open(f"/proc/{pid}/stat") as stat:
            if stat.read().rsplit(")", 1)[1].split()[0] == "Z":
                return False
        with open(f"/proc/{pid}/cmdline", "rb") as cmdline:
            return marker.encode() in cmdline.read()
    except OSError:
        return False


def kill_if_alive(pids: list[int]) -> None:
    """Last-resort cleanup of the pids a test started itself (by pid, and only if still a binpick process)."""
    for pid in pids:
        if pid_exists(pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def wait_ready(proc: subprocess.Popen, timeout_s: float = 15.0) -> list[str]:
    """Read the probe's output until its 'ready' line (printed once everything is declared)."""
    deadline = time.monotonic() + timeout_s
    lines = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            raise AssertionError("probe exited before it was ready:\n" + "".join(lines))
        lines.append(line)
        if " ready (pid " in line:
            return lines
    raise AssertionError("probe not ready in time:\n" + "".join(lines))
