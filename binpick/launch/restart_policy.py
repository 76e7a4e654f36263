"""When to restart a crashed service: exponential backoff, and giving up after too many restarts."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class RestartPolicy:
    """Backoff ``initial_delay_s * 2**k`` (capped at ``max_delay_s``), k = restarts within ``window_s``.

    After ``max_restarts`` restarts within ``window_s`` the launcher gives up on the service. A
    service that ran quietly for a whole window starts again from ``initial_delay_s``.
    """

    initial_delay_s: float = 0.5
    max_delay_s: float = 10.0
    max_restarts: int = 5
    window_s: float = 60.0

    def __post_init__(self) -> None:
        if self.initial_delay_s < 0 or self.max_delay_s < self.initial_delay_s:
            raise ValueError("restart delays must satisfy 0 <= initial_delay_s <= max_delay_s")
        if self.max_restarts < 0 or self.window_s <= 0:
            raise ValueError("max_restarts must be >= 0 and window_s > 0")

    def recent(self, restart_times_s: Sequence[float], now_s: float) -> int:
        """Restarts within the window that ends at ``now_s`` (times in s on one monotonic clock)."""
        return sum(1 for t in restart_times_s if now_s - t < self.window_s)

    def delay_s(self, restart_times_s: Sequence[float], now_s: float) -> float | None:
        """Seconds to wait before the next restart, or None to give up."""
        k = self.recent(restart_times_s, now_s)
        if k >= self.max_restarts:
            return None
        return min(self.initial_delay_s * 2.0**k, self.max_delay_s)
