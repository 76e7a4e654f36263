"""Time the host takes away from this machine's CPUs, measured beside a benchmark.

On a virtual machine the host can stop a vCPU whatever the guest's priorities: on this project's
2-vCPU machine, when the guest keeps both busy (two busy loops beside the cell), each vCPU in turn
stops for 100 ms at a time, about once every 2-4 s (the host's CPU quota, by its 100 ms period).
A SCHED_FIFO thread that needs no CPU at all then misses 50 of the cell's 2 ms steps, and no
niceness or real-time priority inside the guest can prevent it. So a real-time figure names these
gaps beside itself: one thread per CPU, pinned to it at the highest SCHED_FIFO priority the guest
grants (normal priority where it grants none), sleeps ``PERIOD_S`` and records every wake-up later
than ``GAP_S``; ``/proc/stat``'s steal time is read at the start and the end.
"""
from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field

PERIOD_S = 0.002
GAP_S = 0.020  # ten periods: far beyond any wake-up latency of a real-time thread on an idle CPU
WATCH_PRIORITY = 90  # above every service of the cell (controller 20, emulator 10)


def steal_s() -> float | None:
    """Steal time of all CPUs so far (s), from /proc/stat; None where there is none."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


@dataclass
class HostStalls:
    """Gaps longer than GAP_S seen by the watch threads: (cpu, wall-clock end, length in s)."""

    gaps: list[tuple[int, float, float]] = field(default_factory=list)
    steal_s: float | None = None
    realtime: bool = False  # the watch threads ran under SCHED_FIFO

    def summary(self) -> dict:
        lengths = [g[2] for g in self.gaps]
        return {"host_stalls": len(lengths),
                "host_stall_ms_max": round(1e3 * max(lengths), 1) if lengths else 0.0,
                "host_stalled_s": round(sum(lengths), 3),
                "steal_s": None if self.steal_s is None else round(self.steal_s, 2),
                "host_watch_realtime": self.realtime}

    def ended_within(self, t_wall: float, before_s: float) -> bool:
        """A gap ended within ``before_s`` before ``t_wall`` (or spans it)."""
        return any(t_wall - before_s <= end <= t_wall + length for _, end, length in self.gaps)


class HostStallWatch:
    """``with HostStallWatch() as watch: ...``; then ``watch.result``."""

    def __init__(self, cpus: list[int] | None = None):
        self.cpus = sorted(os.sched_getaffinity(0)) if cpus is None else cpus
        self.result = HostStalls()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._threads = [threading.Thread(target=self._watch, args=(cpu,), name=f"host-stall-watch-{cpu}", daemon=True)
                         for cpu in self.cpus]
        self._steal0: float | None = None

    def __enter__(self) -> "HostStallWatch":
        self._steal0 = steal_s()
        for t in self._threads:
            t.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=1.0)
        steal1 = steal_s()
        if self._steal0 is not None and steal1 is not None:
            self.result.steal_s = steal1 - self._steal0

    def _watch(self, cpu: int) -> None:
        try:
            os.sched_setaffinity(0, {cpu})  # this thread only (Linux: 0 is the calling thread)
        except OSError:
            pass
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(WATCH_PRIORITY))
            self.result.realtime = True
        except (AttributeError, PermissionError, OSError):
            pass
        last = time.monotonic()
        while not self._stop.is_set():
            time.sleep(PERIOD_S)
            now = time.monotonic()
            if now - last > GAP_S:
                with self._lock:
                    self.result.gaps.append((cpu, time.time(), now - last))
            last = now
