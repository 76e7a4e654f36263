"""The restart policy: exponential backoff within a window, giving up after too many restarts."""
from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from binpick.launch import RestartPolicy


def test_backoff_doubles_then_caps_then_gives_up():
    policy = RestartPolicy(initial_delay_s=0.5, max_delay_s=3.0, max_restarts=5, window_s=60.0)
    restarts: list[float] = []
    delays = []
    now = 100.0
    for _ in range(6):
        delay = policy.delay_s(restarts, now)
        delays.append(delay)
        if delay is None:
            break
        now += delay
        restarts.append(now)
        now += 1.0  # it ran for a second, then crashed again
    assert delays == [0.5, 1.0, 2.0, 3.0, 3.0, None]


def test_a_quiet_window_starts_again_from_the_initial_delay():
    policy = RestartPolicy(initial_delay_s=0.25, max_delay_s=10.0, max_restarts=3, window_s=10.0)
    restarts = [0.0, 1.0, 2.0]
    assert policy.delay_s(restarts, 2.5) is None           # three within 10 s: give up
    assert policy.delay_s(restarts, 10.5) == 1.0            # the first fell out of the window: k = 2, 0.25 * 2**2
    assert policy.delay_s(restarts, 12.5) == 0.25           # all out of the window


def test_zero_restarts_means_give_up_at_the_first_crash():
    assert RestartPolicy(max_restarts=0).delay_s([], 0.0) is None


@pytest.mark.parametrize("kwargs", [dict(initial_delay_s=-1), dict(initial_delay_s=2, max_delay_s=1), dict(window_s=0), dict(max_restarts=-1)])
def test_invalid_policies_are_refused(kwargs):
    with pytest.raises(ValueError):
        RestartPolicy(**kwargs)


@given(
    initial=st.floats(0.01, 5.0), cap=st.floats(5.0, 60.0), max_restarts=st.integers(0, 10), window=st.floats(1.0, 100.0),
    times=st.lists(st.floats(0.0, 200.0), max_size=12), now=st.floats(0.0, 300.0),
)
def test_delay_is_the_capped_power_of_two_of_recent_restarts(initial, cap, max_restarts, window, times, now):
    policy = RestartPolicy(initial, cap, max_restarts, window)
    times = sorted(t for t in times if t <= now)
    k = sum(1 for t in times if now - t < window)
    delay = policy.delay_s(times, now)
    if k >= max_restarts:
        assert delay is None
    else:
        assert delay == pytest.approx(min(initial * 2**k, cap))
        assert initial <= delay <= cap
