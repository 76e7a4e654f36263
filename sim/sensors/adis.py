"""ADIS16364 IMU: angular rate and specific force in its frame I, with per-run bias and white noise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.config import AdisNoise


@dataclass(frozen=True)
class AdisSample:
    gyro_radps: np.ndarray
    accel_mps2: np.ndarray  # specific force a_I - g_I


class AdisModel:
    def __init__(self, noise: AdisNoise, rng: np.random.Generator):
        self.noise = noise
        self.rng = rng
        self.bias_gyro = rng.normal(0.0, noise.gyro_bias_sigma_radps, 3)
        self.bias_accel = rng.normal(0.0, noise.accel_bias_sigma_mps2, 3)

    def sample(self, w_I: np.ndarray, specific_force_I: np.ndarray) -> AdisSample:
        n = self.noise
        g = w_I + self.bias_gyro + n.gyro_sigma_radps * self.rng.standard_normal(3)
        a = specific_force_I + self.bias_accel + n.accel_sigma_mps2 * self.rng.standard_normal(3)
        return AdisSample(g, a)
