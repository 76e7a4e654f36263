"""Velocity, acceleration and jerk limits of the arm's joints, and a check of sampled motion against them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.robot.parameters import ArmParameters


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits: positions in rad, rates in rad/s, rad/s^2, rad/s^3."""

    lower_rad: np.ndarray
    upper_rad: np.ndarray
    velocity_rad_s: np.ndarray
    acceleration_rad_s2: np.ndarray
    jerk_rad_s3: np.ndarray

    @classmethod
    def of(cls, arm: ArmParameters, scale: float = 1.0) -> "JointLimits":
        """The arm's limits, rates scaled by ``scale`` (a controller's safety margin)."""
        return cls(
            lower_rad=np.asarray(arm.joint_lower_rad, float),
            upper_rad=np.asarray(arm.joint_upper_rad, float),
            velocity_rad_s=scale * np.asarray(arm.velocity_limit_rad_s, float),
            acceleration_rad_s2=scale * np.asarray(arm.acceleration_limit_rad_s2, float),
            jerk_rad_s3=scale * np.asarray(arm.jerk_limit_rad_s3, float),
        )

    def reduced(self, velocity: np.ndarray, acceleration: np.ndarray, jerk: np.ndarray) -> "JointLimits":
        """Limits left for a base trajectory when a superposition takes the given peaks."""
        out = JointLimits(
            self.lower_rad, self.upper_rad,
            self.velocity_rad_s - velocity, self.acceleration_rad_s2 - acceleration, self.jerk_rad_s3 - jerk,
        )
        if np.any(out.velocity_rad_s <= 0) or np.any(out.acceleration_rad_s2 <= 0) or np.any(out.jerk_rad_s3 <= 0):
            raise ValueError("the superposition alone exceeds the joint limits; lower its amplitudes or frequencies")
        return out


def limit_violations(q_rad: np.ndarray, dt_s: float, limits: JointLimits, tolerance: float = 1e-6) -> list[str]:
    """Check sampled joint positions (N x 6, one row per ``dt_s``) against position, velocity,
    acceleration and jerk limits by finite differences; returns one line per violated limit."""
    q = np.asarray(q_rad, float)
    found = []
    checks = [("position", q, None)]
    d = q
    for name, bound in (("velocity", limits.velocity_rad_s), ("acceleration", limits.acceleration_rad_s2), ("jerk", limits.jerk_rad_s3)):
        d = np.diff(d, axis=0) / dt_s
        checks.append((name, d, bound))
    for name, values, bound in checks:
        if values.size == 0:
            continue
        if bound is None:
            low = values < limits.lower_rad - tolerance
            high = values > limits.upper_rad + tolerance
            for j in np.flatnonzero(low.any(axis=0) | high.any(axis=0)):
                found.append(f"joint {j + 1} position leaves [{limits.lower_rad[j]:.4f}, {limits.upper_rad[j]:.4f}] rad")
            continue
        peak = np.abs(values).max(axis=0)
        for j in np.flatnonzero(peak > bound * (1 + tolerance) + tolerance):
            found.append(f"joint {j + 1} {name} {peak[j]:.4g} exceeds {bound[j]:.4g}")
    return found
