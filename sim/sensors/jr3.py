"""JR3 85M35A3 wrist sensor: wrench the sensor exerts on its load (+V phi) and its 6D acceleration, in S.

Force and torque: the true wrench plus a per-run bias, a random-walk drift, a warm-up (temperature)
drift that settles after power-up, and white noise.
Acceleration: the specific force a_S - g_S of the S origin (reads +9.81 m/s^2 along "up" at rest)
and the angular acceleration alpha_S, each with bias and white noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.config import Jr3Noise


@dataclass(frozen=True)
class Jr3Sample:
    force_n: np.ndarray
    torque_nm: np.ndarray
    accel_mps2: np.ndarray  # specific force a_S - g_S
    angaccel_radps2: np.ndarray


class Jr3Model:
    """Seeded noise of one JR3 sensor (draw biases once, drift and noise per sample)."""

    def __init__(self, noise: Jr3Noise, rng: np.random.Generator):
        self.noise = noise
        self.rng = rng
        self.bias_wrench = np.concatenate(
            [rng.normal(0.0, noise.force_bias_sigma_n, 3), rng.normal(0.0, noise.torque_bias_sigma_nm, 3)]
        )
        self.bias_accel = rng.normal(0.0, noise.accel_bias_sigma_mps2, 3)
        self.bias_angaccel = rng.normal(0.0, noise.angaccel_bias_sigma_radps2, 3)
        self.drift_wrench = np.zeros(6)
        # warm-up drift: each channel settles towards its own share of the configured amplitude
        amp = np.array([noise.force_thermal_drift_n] * 3 + [noise.torque_thermal_drift_nm] * 3)
        self._thermal_amp = rng.uniform(-1.0, 1.0, 6) * amp if amp.any() else np.zeros(6)
        self._t_s = 0.0
        self._white_sigma = np.array([noise.force_sigma_n] * 3 + [noise.torque_sigma_nm] * 3)
        self._drift_sigma = np.array(
            [noise.force_drift_n_per_sqrt_s] * 3 + [noise.torque_drift_nm_per_sqrt_s] * 3
        )

    @property
    def thermal_wrench(self) -> np.ndarray:
        """The warm-up drift of the offsets now (6,): A (1 - exp(-t / tau)) since power-up."""
        return self._thermal_amp * (1.0 - np.exp(-self._t_s / self.noise.thermal_tau_s))

    def sample(self, wrench_true: np.ndarray, specific_force_S: np.ndarray, alpha_S: np.ndarray,
               dt_s: float) -> Jr3Sample:
        """One sample from the true wrench (6,), specific force (3,) and angular acceleration (3,)."""
        n = self.noise
        self.drift_wrench += self._drift_sigma * np.sqrt(dt_s) * self.rng.standard_normal(6)
        self._t_s += dt_s
        w = wrench_true + self.bias_wrench + self.drift_wrench + self.thermal_wrench + self._white_sigma * self.rng.standard_normal(6)
        acc = specific_force_S + self.bias_accel + n.accel_sigma_mps2 * self.rng.standard_normal(3)
        alp = alpha_S + self.bias_angaccel + n.angaccel_sigma_radps2 * self.rng.standard_normal(3)
        return Jr3Sample(w[:3], w[3:], acc, alp)
