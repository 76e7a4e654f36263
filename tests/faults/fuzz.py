"""Hypothesis settings for the fuzz tests: a fixed seed in CI (derandomize), a longer random run on
request with ``BINPICK_FUZZ_EXAMPLES=N`` (examples per test; e.g. 2000)."""
from __future__ import annotations

import os

from hypothesis import HealthCheck, Phase, settings

_LONG = int(os.environ.get("BINPICK_FUZZ_EXAMPLES", "0"))


def fuzz_settings(ci_examples: int, shrink: bool = True):
    """``ci_examples`` per test from a fixed seed, or BINPICK_FUZZ_EXAMPLES from a random one.
    ``shrink=False`` for a running cell, which repeats no case exactly."""
    phases = tuple(Phase) if shrink else (Phase.explicit, Phase.generate)
    return settings(max_examples=_LONG or ci_examples, derandomize=not _LONG, deadline=None, database=None, phases=phases,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much,
                                           HealthCheck.function_scoped_fixture])
