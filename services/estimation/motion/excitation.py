"""Sinusoids superposed on the hand joints during the transfer motion, so the load's inertial
parameters become observable (paper Section III-C), with a smooth window so the superposition
starts and ends at rest in position, velocity and acceleration."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SinusoidalExcitation:
    """offset_j(t) = w(t) * sum_k A_jk sin(2 pi f_jk t + p_jk), on the joints in ``joints``.

    ``w`` rises from 0 to 1 over ``ramp_s`` as a quintic smoothstep and, when the motion has a
    duration ``T``, falls back to 0 over the last ``ramp_s`` before ``T``, so the superposition starts
    and ends at rest. Amplitudes rad, frequencies Hz.
    """

    joints: tuple[int, ...]
    amplitude_rad: np.ndarray   # (len(joints), K)
    frequency_hz: np.ndarray    # (len(joints), K)
    phase_rad: np.ndarray       # (len(joints), K)
    ramp_s: float = 0.25

    def _rise(self, t_s: float) -> tuple[float, float, float, float]:
        if t_s <= 0.0:
            return 0.0, 0.0, 0.0, 0.0
        if t_s >= self.ramp_s:
            return 1.0, 0.0, 0.0, 0.0
        T = self.ramp_s
        x = t_s / T
        # s(x) = 6x^5 - 15x^4 + 10x^3 and its derivatives w.r.t. t
        s = x**3 * (10 - 15 * x + 6 * x * x)
        ds = 30 * x * x * (1 - x) ** 2 / T
        dds = 60 * x * (1 - x) * (1 - 2 * x) / T**2
        ddds = 60 * (1 - 6 * x + 6 * x * x) / T**3
        return s, ds, dds, ddds

    def _window(self, t_s: float, duration_s: float) -> tuple[float, float, float, float]:
        a0, a1, a2, a3 = self._rise(t_s)
        if not np.isfinite(duration_s):
            return a0, a1, a2, a3
        b0, b1, b2, b3 = self._rise(duration_s - t_s)
        b1, b3 = -b1, -b3  # d/dt of rise(T - t)
        return (a0 * b0, a1 * b0 + a0 * b1, a2 * b0 + 2 * a1 * b1 + a0 * b2,
                a3 * b0 + 3 * a2 * b1 + 3 * a1 * b2 + a0 * b3)

    def sample(self, t_s: float, n_joints: int = 6, duration_s: float = float("inf")) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Offsets of all ``n_joints`` (position, velocity, acceleration, jerk) at ``t_s`` after the start
        of a motion lasting ``duration_s``."""
        w = 2 * np.pi * self.frequency_hz
        arg = w * t_s + self.phase_rad
        sin, cos = np.sin(arg), np.cos(arg)
        A = self.amplitude_rad
        g0 = (A * sin).sum(axis=1)
        g1 = (A * w * cos).sum(axis=1)
        g2 = -(A * w**2 * sin).sum(axis=1)
        g3 = -(A * w**3 * cos).sum(axis=1)
        s0, s1, s2, s3 = self._window(t_s, duration_s)
        out = [np.zeros(n_joints) for _ in range(4)]
        idx = list(self.joints)
        out[0][idx] = s0 * g0
        out[1][idx] = s1 * g0 + s0 * g1
        out[2][idx] = s2 * g0 + 2 * s1 * g1 + s0 * g2
        out[3][idx] = s3 * g0 + 3 * s2 * g1 + 3 * s1 * g2 + s0 * g3
        return out[0], out[1], out[2], out[3]

    def peaks(self, n_joints: int = 6, horizon_s: float | None = None, dt_s: float = 0.0005) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Peak |velocity|, |acceleration|, |jerk| per joint: sampled over both ramps, and at least the
        bound the plain sum of sinusoids has between them."""
        horizon = horizon_s if horizon_s is not None else 2 * self.ramp_s + 2.0 / float(np.min(self.frequency_hz))
        peaks = [np.zeros(n_joints) for _ in range(3)]
        for t in np.arange(0.0, horizon, dt_s):
            # a motion just long enough for both ramps is the worst case of the window's derivatives
            _, v, a, j = self.sample(float(t), n_joints, duration_s=horizon)
            for p, x in zip(peaks, (v, a, j)):
                np.maximum(p, np.abs(x), out=p)
        # The sum of sinusoids is bounded by the sum of amplitudes' derivatives: use that bound past the ramp.
        w = 2 * np.pi * self.frequency_hz
        idx = list(self.joints)
        for p, n in zip(peaks, (1, 2, 3)):
            p[idx] = np.maximum(p[idx], (self.amplitude_rad * w**n).sum(axis=1))
        return peaks[0], peaks[1], peaks[2]

    @classmethod
    def default(cls, joints: tuple[int, ...] = (3, 4, 5), amplitude_rad: float = 0.25, base_frequency_hz: float = 1.1) -> "SinusoidalExcitation":
        """Two incommensurate sinusoids per hand joint, frequencies spread so the stacked data matrix
        has rich, non-collinear columns."""
        n = len(joints)
        ratios = np.array([[1.0, 2.3], [1.37, 2.9], [1.71, 3.4]])[:n]
        freq = base_frequency_hz * ratios
        amp = amplitude_rad * np.array([[1.0, 0.4]] * n) / (1 + 0.2 * np.arange(n))[:, None]
        phase = np.array([[0.0, 1.1], [0.7, 2.0], [1.9, 0.4]])[:n]
        return cls(joints=tuple(joints), amplitude_rad=amp, frequency_hz=freq, phase_rad=phase)
