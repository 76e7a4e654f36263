"""Joint encoders: motor-side positions quantised to the encoder's counts per joint revolution; the
gripper's jaw-position sensor: the inner gap with white noise, read to its resolution."""

from __future__ import annotations

import numpy as np

from sim.config import JawSensorConfig


class Encoders:
    def __init__(self, counts_per_rev: int):
        self.quantum_rad = 2.0 * np.pi / counts_per_rev

    def counts(self, q_rad: np.ndarray) -> np.ndarray:
        """Integer counts (int64) of joint angles (rad)."""
        return np.floor(np.asarray(q_rad) / self.quantum_rad + 0.5).astype(np.int64)

    def position_rad(self, q_rad: np.ndarray) -> np.ndarray:
        """Quantised joint angles (rad)."""
        return self.counts(q_rad) * self.quantum_rad


class JawSensor:
    """The jaw-gap reading: true gap + N(0, noise_sigma_m^2), rounded to resolution_m (both 0: exact)."""

    def __init__(self, config: JawSensorConfig, rng: np.random.Generator):
        self.config = config
        self.rng = rng

    def read(self, gap_m: float) -> float:
        c = self.config
        if c.noise_sigma_m > 0.0:
            gap_m = gap_m + c.noise_sigma_m * float(self.rng.standard_normal())
        if c.resolution_m > 0.0:
            gap_m = c.resolution_m * float(np.floor(gap_m / c.resolution_m + 0.5))
        return gap_m
