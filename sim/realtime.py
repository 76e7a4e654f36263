"""Real-time mode: step the emulator on a wall-clock grid of one control cycle.

Each tick takes the newest command that arrived (``command_source()``, None if nothing came) and
steps once; a tick that starts more than one cycle late is counted. The run reports the real-time
factor (sim time over wall time) and the late ticks. The wall clock only paces; every stamp is
sim time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Callable

from sim.commands import Command
from sim.emulator import CellEmulator
from sim.outputs import StepOutput


@dataclass
class RealtimeStats:
    steps: int = 0
    late_ticks: int = 0
    sim_s: float = 0.0
    wall_s: float = 0.0
    max_lag_s: float = 0.0

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else 0.0


class SlipWatch:
    """Says when the emulator cannot keep real time: the real-time factor over the last stretch of
    wall time (one ``run`` chunk) below ``min_factor``, at most once per ``every_s`` of wall time."""

    def __init__(self, min_factor: float = 0.95, every_s: float = 10.0):
        self.min_factor = min_factor
        self.every_s = every_s
        self.factor = 1.0  # over the last stretch
        self._last = RealtimeStats()
        self._warned_at_s: float | None = None

    def update(self, stats: RealtimeStats) -> str | None:
        d_sim, d_wall = stats.sim_s - self._last.sim_s, stats.wall_s - self._last.wall_s
        d_late = stats.late_ticks - self._last.late_ticks
        self._last = replace(stats)  # the runner updates its stats in place
        if d_wall <= 0.0:
            return None
        self.factor = d_sim / d_wall
        if self.factor >= self.min_factor or (self._warned_at_s is not None and stats.wall_s - self._warned_at_s < self.every_s):
            return None
        self._warned_at_s = stats.wall_s
        return (f"cannot keep real time: real-time factor {self.factor:.2f} over the last {d_wall:.1f} s of wall time, "
                f"{d_late} late ticks; sim time slips behind the wall clock")


# Sleep until this long before a tick, then spin: sleep overshoots by ~80 us at 1 us timer slack
# (~120 us at Linux's default 50 us), and every microsecond spun is CPU the other services lack.
_SPIN_S = 0.00012


def _reduce_timer_slack() -> None:
    """Linux: wake from sleep within ~1 us of the deadline instead of up to 50 us late (best effort)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(29, 1000, 0, 0, 0)  # PR_SET_TIMERSLACK, ns
    except OSError:
        pass


class RealtimeRunner:
    def __init__(self, emulator: CellEmulator, command_source: Callable[[], Command | None],
                 sink: Callable[[StepOutput], None], catch_up: bool = True, max_catch_up_s: float = 0.05):
        self.emulator = emulator
        self.command_source = command_source
        self.sink = sink
        # catch_up True: run late ticks back to back until the grid is met again (sim time stays
        # tied to the wall clock), unless more than max_catch_up_s behind; False: after a late tick
        # the grid restarts from now.
        self.catch_up = catch_up
        self.max_catch_up_s = max_catch_up_s
        self.stats = RealtimeStats()
        self._stop = False
        self._t0: float | None = None
        self._sim0 = emulator.step_index
        self._next_tick = 0.0

    def stop(self) -> None:
        self._stop = True

    def run(self, duration_s: float | None = None) -> RealtimeStats:
        """Run for duration_s more sim seconds (None: until stop()); stats are cumulative over calls."""
        e = self.emulator
        dt = e.cycle_s
        if self._t0 is None:
            _reduce_timer_slack()
            self._t0 = self._next_tick = time.perf_counter()
        t0, sim0, next_tick = self._t0, self._sim0, self._next_tick
        end_step = None if duration_s is None else e.step_index + int(round(duration_s / dt))
        while not self._stop:
            now = time.perf_counter()
            if now < next_tick:
                time.sleep(max(0.0, next_tick - now - _SPIN_S))
                while time.perf_counter() < next_tick:
                    pass
            else:
                lag = now - next_tick
                self.stats.max_lag_s = max(self.stats.max_lag_s, lag)
                if lag > dt:
                    self.stats.late_ticks += 1
                    if not self.catch_up or lag > self.max_catch_up_s:
                        next_tick = now
            self.sink(e.step(self.command_source()))
            next_tick += dt
            self.stats.steps += 1
            self.stats.sim_s = (e.step_index - sim0) * dt
            self.stats.wall_s = time.perf_counter() - t0
            if end_step is not None and e.step_index >= end_step:
                break
        self._next_tick = next_tick
        return self.stats
