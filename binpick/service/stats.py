"""Counters and latency trackers a service answers on its stats key."""
from __future__ import annotations

import threading
import time
from collections import defaultdict

import numpy as np

from binpick.msgs.v1 import stats_pb2


# Percentiles of a full ring are estimated from this many of its samples, evenly spaced: a stats
# reply then costs well under a millisecond. Exact percentiles of 20 full rings of 65536 took the
# recorder 178 ms per reply (its transport latency per key), and the launcher's stall watch asks
# it ten times a second: its writer stood still for 150-250 ms at a time (`binpick bench faults`).
# Benchmarks that need exact figures keep every duration (:class:`DurationLog`).
PERCENTILE_SAMPLES = 4096
# and a reply reuses a tracker's figures up to this old (a person reads them; the launcher's stall
# watch asks the recorder ten times a second), unless this many durations came since
REFRESH_S = 1.0
REFRESH_SAMPLES = 512


class LatencyTracker:
    """Keeps the last ``capacity`` durations (ms) in a preallocated ring; percentiles on demand
    (exact up to PERCENTILE_SAMPLES durations, estimated from that many evenly spaced ones beyond)."""

    def __init__(self, capacity: int = 65536):
        self._samples = np.zeros(capacity)
        self._count = 0
        self.max_ms = 0.0
        self._cached: tuple[int, float, tuple[float, ...], tuple[float, ...]] | None = None  # (count, time, qs, values)

    def add(self, duration_ms: float) -> None:
        self._samples[self._count % self._samples.size] = duration_ms
        self._count += 1
        if duration_ms > self.max_ms:
            self.max_ms = duration_ms

    @property
    def count(self) -> int:
        return self._count

    def values(self) -> np.ndarray:
        return self._samples[: min(self._count, self._samples.size)].copy()

    def percentiles(self, qs: tuple[float, ...]) -> tuple[float, ...]:
        """The ``qs`` percentiles; a figure at most REFRESH_S old unless REFRESH_SAMPLES came since."""
        n = min(self._count, self._samples.size)
        if not n:
            return tuple(0.0 for _ in qs)
        now = time.monotonic()
        c = self._cached
        if c is not None and c[2] == tuple(qs) and (self._count == c[0] or (
                self._count - c[0] < REFRESH_SAMPLES and now - c[1] < REFRESH_S)):
            return c[3]
        stride = max(1, n // PERCENTILE_SAMPLES)
        values = tuple(float(v) for v in np.percentile(self._samples[:n:stride], qs))
        self._cached = (self._count, now, tuple(qs), values)
        return values

    def percentile(self, q: float) -> float:
        return self.percentiles((q,))[0]


class DurationLog:
    """Every duration (ms) of a run, in preallocated float32 chunks: exact percentiles over a long
    run for benchmarks (a :class:`LatencyTracker` keeps only its last ``capacity``)."""

    def __init__(self, chunk: int = 1 << 18):
        self._chunk = chunk
        self._chunks = [np.empty(chunk, np.float32)]
        self._count = 0

    def add(self, duration_ms: float) -> None:
        i = self._count % self._chunk
        if i == 0 and self._count:
            self._chunks.append(np.empty(self._chunk, np.float32))  # once per 2^18 cycles (~9 min at 500 Hz)
        self._chunks[-1][i] = duration_ms
        self._count += 1

    def __len__(self) -> int:
        return self._count

    def values(self) -> np.ndarray:
        if not self._count:
            return np.empty(0, np.float32)
        full, last = divmod(self._count, self._chunk)
        parts = self._chunks[:full] + ([self._chunks[full][:last]] if last else [])
        return np.concatenate(parts)


class Stats:
    def __init__(self, service: str):
        self.service = service
        self._lock = threading.Lock()
        self.counters: dict[str, int] = defaultdict(int)
        self.values: dict[str, float] = {}
        self.latencies: dict[str, LatencyTracker] = {}

    def count(self, name: str, n: int = 1) -> None:
        with self._lock:
            self.counters[name] += n

    def set_value(self, name: str, value: float) -> None:
        with self._lock:
            self.values[name] = float(value)

    def latency(self, name: str) -> LatencyTracker:
        with self._lock:
            tracker = self.latencies.get(name)
            if tracker is None:
                tracker = self.latencies[name] = LatencyTracker()
            return tracker

    def to_msg(self, stamp_ns: int, uptime_s: float, extra_counters: dict[str, int] | None = None) -> stats_pb2.ServiceStats:
        msg = stats_pb2.ServiceStats(service=self.service, uptime_s=uptime_s)
        msg.header.stamp_ns = stamp_ns
        with self._lock:
            counters = dict(self.counters)
            values = dict(self.values)
            latencies = dict(self.latencies)
        counters.update(extra_counters or {})
        for name, value in sorted(counters.items()):
            msg.counters[name] = int(value)
        for name, value in sorted(values.items()):
            msg.values[name] = value
        for name, tracker in sorted(latencies.items()):
            p50, p99 = tracker.percentiles((50, 99))
            msg.latencies.add(name=name, count=tracker.count, p50_ms=p50, p99_ms=p99, max_ms=tracker.max_ms)
        return msg
