"""Recorder, replay and traffic publisher as separate processes, and polling a service's stats."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

from binpick import codec, keys
from binpick.msgs.v1 import stats_pb2
from binpick.transport import get
from services.recorder.samples import iter_samples

from conftest import binpick_cmd

TRAFFIC = Path(__file__).with_name("traffic.py")


STARTED: list[subprocess.Popen] = []  # killed after each test (tests/recorder/conftest.py), whatever it asserted


def start_recorder(endpoint: str, path: Path, log: Path, *extra: str) -> subprocess.Popen:
    STARTED.append(subprocess.Popen(binpick_cmd("record", "-o", str(path), "--connect", endpoint, *extra),
                                    stdout=subprocess.DEVNULL, stderr=open(log, "w")))
    return STARTED[-1]


def start_traffic(endpoint: str, steps: int, *extra: str) -> subprocess.Popen:
    STARTED.append(subprocess.Popen([sys.executable, str(TRAFFIC), "--connect", endpoint, "--steps", str(steps), *extra],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    return STARTED[-1]


def kill_leftovers() -> None:
    while STARTED:
        proc = STARTED.pop()
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def traffic_counts(proc: subprocess.Popen, timeout_s: float = 60) -> dict[str, int]:
    out, err = proc.communicate(timeout=timeout_s)
    assert proc.returncode == 0, err
    return json.loads(out)["counts"]


def stats(session, service: str = "recorder", cell: str = keys.DEFAULT_CELL) -> stats_pb2.ServiceStats | None:
    for reply in get(session, keys.stats_key(service, cell), timeout_s=1.0):
        if reply.ok is not None:
            return codec.decode(stats_pb2.ServiceStats, reply.ok.payload.to_bytes())
    return None


def wait_recorded(session, expected: dict[str, int], service: str = "recorder", timeout_s: float = 30) -> dict[str, int]:
    """Polls the recorder's stats until it has recorded ``expected`` per key (or the time is up); returns its counts."""
    deadline = time.monotonic() + timeout_s
    got: dict[str, int] = {}
    while time.monotonic() < deadline:
        msg = stats(session, service)
        if msg is not None:
            got = {k.removeprefix("recorded/"): v for k, v in msg.counters.items() if k.startswith("recorded/")}
            if all(got.get(k, 0) >= n for k, n in expected.items()):
                return got
        time.sleep(0.1)
    return got


def stop(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout_s: float = 20) -> int:
    proc.send_signal(sig)
    return proc.wait(timeout=timeout_s)


def wait_alive(session, name: str, timeout_s: float = 60) -> bool:  # a loaded machine starts a service slowly
    from binpick.transport import alive_services

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if name in alive_services(session, timeout_s=0.5):
            return True
        time.sleep(0.05)
    return False


def per_key(path) -> dict[str, list[tuple[bytes, int | None, int]]]:
    """key -> [(payload, seq, stamp_ns)] of a recording, in recorded order."""
    out = defaultdict(list)
    for s in iter_samples(path):
        out[s.key].append((s.payload, s.attachment.seq if s.attachment else None, s.publish_time_ns))
    return dict(out)
