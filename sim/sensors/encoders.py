"""Joint encoders: motor-side positions quantised to the encoder's counts per joint revolution."""

from __future__ import annotations

import numpy as np


class Encoders:
    def __init__(self, counts_per_rev: int):
        self.quantum_rad = 2.0 * np.pi / counts_per_rev

    def counts(self, q_rad: np.ndarray) -> np.ndarray:
        """Integer counts (int64) of joint angles (rad)."""
        return np.floor(np.asarray(q_rad) / self.quantum_rad + 0.5).astype(np.int64)

    def position_rad(self, q_rad: np.ndarray) -> np.ndarray:
        """Quantised joint angles (rad)."""
        return self.counts(q_rad) * self.quantum_rad
