"""Jerk-limited, time-optimal joint motion through ruckig, sampled once per control cycle.

A new target takes effect in the cycle it is set: the next :meth:`JointMotion.step` plans from the
current commanded state (position, velocity, acceleration) to the new target, which is the paper's
instantaneous switch of target poses (its ref. [20], an online trajectory generator).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig

from services.estimation.motion.limits import JointLimits


@dataclass
class MotionSample:
    """Commanded joint state of one cycle: rad, rad/s, rad/s^2."""

    position_rad: np.ndarray
    velocity_rad_s: np.ndarray
    acceleration_rad_s2: np.ndarray


class JointMotion:
    """One ruckig instance for the arm's joints; :meth:`step` advances one cycle of ``dt_s``."""

    def __init__(self, q0_rad: np.ndarray, limits: JointLimits, dt_s: float = 0.002):
        self.dofs = len(q0_rad)
        self.dt_s = dt_s
        self._otg = Ruckig(self.dofs, dt_s)
        self._inp = InputParameter(self.dofs)
        self._out = OutputParameter(self.dofs)
        self._inp.current_position = list(map(float, q0_rad))
        self._inp.current_velocity = [0.0] * self.dofs
        self._inp.current_acceleration = [0.0] * self.dofs
        self._inp.target_position = list(map(float, q0_rad))
        self._inp.target_velocity = [0.0] * self.dofs
        self._inp.target_acceleration = [0.0] * self.dofs
        self.set_limits(limits)
        self.finished = True
        self.duration_s = 0.0

    def set_limits(self, limits: JointLimits) -> None:
        self.limits = limits
        self._inp.max_velocity = list(map(float, limits.velocity_rad_s))
        self._inp.max_acceleration = list(map(float, limits.acceleration_rad_s2))
        self._inp.max_jerk = list(map(float, limits.jerk_rad_s3))

    def set_target(self, q_rad: np.ndarray, qd_rad_s: np.ndarray | None = None) -> None:
        """Move to ``q_rad`` (arriving with ``qd_rad_s``, default at rest), starting this cycle."""
        q = np.asarray(q_rad, float)
        if np.any(q < self.limits.lower_rad) or np.any(q > self.limits.upper_rad):
            raise ValueError(f"target {np.round(q, 4).tolist()} rad is outside the joint limits")
        self._inp.target_position = q.tolist()
        self._inp.target_velocity = [0.0] * self.dofs if qd_rad_s is None else list(map(float, qd_rad_s))
        self._inp.target_acceleration = [0.0] * self.dofs
        self.finished = False

    def reset_state(self, sample: MotionSample) -> None:
        """Continue from ``sample`` (e.g. where a superposed motion left the arm)."""
        self._inp.current_position = sample.position_rad.tolist()
        self._inp.current_velocity = sample.velocity_rad_s.tolist()
        self._inp.current_acceleration = sample.acceleration_rad_s2.tolist()

    @property
    def target_rad(self) -> np.ndarray:
        return np.asarray(self._inp.target_position)

    def current(self) -> MotionSample:
        return MotionSample(np.asarray(self._inp.current_position), np.asarray(self._inp.current_velocity),
                            np.asarray(self._inp.current_acceleration))

    def step(self) -> MotionSample:
        """Advance one cycle and return the commanded state at its end."""
        if self.finished:
            return self.current()
        result = self._otg.update(self._inp, self._out)
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f"ruckig could not plan the motion: {result}")
        if self._out.new_calculation:
            self.duration_s = self._out.trajectory.duration
        self._out.pass_to_input(self._inp)
        self.finished = result == Result.Finished
        return self.current()

    def plan_duration_s(self, q_from_rad: np.ndarray, q_to_rad: np.ndarray) -> float:
        """Duration of a rest-to-rest motion between two configurations under the current limits."""
        from ruckig import Trajectory

        inp = InputParameter(self.dofs)
        inp.current_position = list(map(float, q_from_rad))
        inp.target_position = list(map(float, q_to_rad))
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = self._inp.max_velocity, self._inp.max_acceleration, self._inp.max_jerk
        trajectory = Trajectory(self.dofs)
        result = self._otg.calculate(inp, trajectory)
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f"ruckig could not plan the motion: {result}")
        return float(trajectory.duration)
