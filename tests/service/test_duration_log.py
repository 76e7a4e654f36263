"""The duration log keeps every cycle of a long run (the stats ring keeps the last 65536 only)."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from binpick.service.stats import DurationLog, LatencyTracker


@settings(max_examples=30, deadline=None)
@given(n=st.integers(0, 40), chunk=st.integers(1, 7))
def test_values_come_back_in_order_across_chunks(n, chunk):
    log = DurationLog(chunk=chunk)
    for i in range(n):
        log.add(float(i))
    assert len(log) == n
    assert np.array_equal(log.values(), np.arange(n, dtype=np.float32))


def test_percentiles_over_a_long_run_see_its_start():
    """A slow start, then a long fast stretch: the ring forgets the start, the log does not."""
    ring, log = LatencyTracker(capacity=100), DurationLog(chunk=64)
    for i in range(1000):
        ms = 5.0 if i < 500 else 0.1
        ring.add(ms)
        log.add(ms)
    assert ring.percentile(50) == 0.1 and np.median(log.values()) == np.float32(2.55)
