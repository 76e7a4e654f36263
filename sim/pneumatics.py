"""Pneumatic drive of the parallel-jaw gripper: valve dead time, then first-order pressure build-up.

The normalised pressure difference p in [-1, 1] (+1 opens, -1 closes) follows the commanded
direction after ``valve_delay_s`` with time constant ``pressure_time_constant_s``; each jaw is pushed
with p * grip_force_n along its opening direction. The jaw speed is set by the flow restriction,
modelled as the jaws' viscous damping in the MJCF.
"""

from __future__ import annotations

import math


class PneumaticDrive:
    """State of the valve and cylinder; time in seconds of sim time."""

    def __init__(self, valve_delay_s: float, time_constant_s: float, grip_force_n: float, closed: bool = False):
        self.valve_delay_s = valve_delay_s
        self.time_constant_s = time_constant_s
        self.grip_force_n = grip_force_n
        self.closed_commanded = closed
        self.pressure = -1.0 if closed else 1.0
        self._switch_at_s = -math.inf
        self._pending: bool | None = None

    def command(self, close: bool, t_s: float) -> None:
        """Command the valve at sim time t_s (a repeated command changes nothing)."""
        target = self._pending if self._pending is not None else self.closed_commanded
        if close == target:
            return
        self._pending = close
        self._switch_at_s = t_s + self.valve_delay_s

    def advance(self, t_s: float, dt_s: float) -> float:
        """Advance to t_s + dt_s; returns the force (N) on each jaw along its opening direction."""
        if self._pending is not None and t_s + dt_s >= self._switch_at_s - 1e-12:
            self.closed_commanded = self._pending
            self._pending = None
        target = -1.0 if self.closed_commanded else 1.0
        self.pressure += (target - self.pressure) * (1.0 - math.exp(-dt_s / self.time_constant_s))
        return self.pressure * self.grip_force_n

    @property
    def target_closed(self) -> bool:
        """The direction last commanded (whether or not the valve has switched yet)."""
        return self._pending if self._pending is not None else self.closed_commanded

    @property
    def busy(self) -> bool:
        """True while a command waits for the valve."""
        return self._pending is not None
