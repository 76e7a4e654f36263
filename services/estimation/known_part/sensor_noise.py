"""What the controller knows of its sensors' noise: datasheet-level white-noise standard deviations.

These weigh the estimator's samples (the effective weight of the recursive IV); they are the
sensors' specifications, not the emulator's truth (the emulator adds bias and drift on top).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SensorNoise:
    """One-sigma white noise per 2 ms sample: JR3 force (N), torque (N m), linear acceleration
    (m/s^2), angular acceleration (rad/s^2); ADIS gyro (rad/s)."""

    force_sigma_n: float = 0.04
    torque_sigma_nm: float = 0.002
    jr3_accel_sigma_mps2: float = 0.05
    jr3_angaccel_sigma_radps2: float = 1.0
    gyro_sigma_radps: float = 0.0122

    @property
    def wrench_cov(self) -> np.ndarray:
        """(6, 6) covariance of one wrench sample (N^2, (N m)^2)."""
        return np.diag([self.force_sigma_n**2] * 3 + [self.torque_sigma_nm**2] * 3)
