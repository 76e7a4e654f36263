"""Kalman filter of the quantised joint encoders: q, qd, qdd per joint (paper Sec. III-A, ref [12]).

One filterpy ``KalmanFilter`` holds all joints (block-diagonal, state ordered joint by joint), each
joint a kinematic chain of order 3 (constant acceleration: [q, qd, qdd], white jerk) or 4 (constant
jerk: [q, qd, qdd, qddd], white snap, the natural model of jerk-limited trajectories). The measurement
is the encoder reading; quantisation with step Delta adds noise of variance Delta^2 / 12.

The filtered joint states, mapped through the forward kinematics, are the *secondary* source of
w_S, alpha_S and a_S: their errors come from quantisation and filter lag, independent of the noise of
the JR3's and the IMU's own signals, which is what instruments need.
"""

from __future__ import annotations

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

__all__ = ["EncoderKalmanFilter"]


class EncoderKalmanFilter:
    """Joint position, velocity and acceleration from quantised encoder readings.

    Args:
        n_joints: number of joints.
        dt_s: sample period (s), e.g. 0.002.
        quantum_rad: encoder step (rad), scalar or (n_joints,).
        process_noise_var: variance of the white highest derivative per step: jerk (rad^2/s^6)
            for ``order=3``, snap (rad^2/s^8) for ``order=4``; scalar or (n_joints,).
        order: 3 (constant acceleration) or 4 (constant jerk).
        extra_meas_var_rad2: measurement variance on top of quantisation (rad^2).
        q0_rad: (n_joints,) initial positions; initial velocities/accelerations zero (robot at rest).
        init_var: initial variances of [q, qd, qdd(, qddd)] (rad^2, (rad/s)^2, ...).
    """

    def __init__(
        self,
        n_joints: int,
        dt_s: float,
        quantum_rad: float | np.ndarray,
        process_noise_var: float | np.ndarray,
        order: int = 4,
        extra_meas_var_rad2: float = 0.0,
        q0_rad: np.ndarray | None = None,
        init_var: tuple[float, ...] | None = None,
    ) -> None:
        if order not in (3, 4):
            raise ValueError("order must be 3 (constant acceleration) or 4 (constant jerk)")
        self.n_joints = n = int(n_joints)
        self.order = order
        self.dt_s = float(dt_s)
        quantum = np.broadcast_to(np.asarray(quantum_rad, dtype=float), (n,))
        qvar = np.broadcast_to(np.asarray(process_noise_var, dtype=float), (n,))
        dt = self.dt_s
        # One joint's transition: Taylor series of the chain.
        F1 = np.eye(order)
        for i in range(order):
            for j in range(i + 1, order):
                F1[i, j] = dt ** (j - i) / np.prod(np.arange(1, j - i + 1))
        kf = KalmanFilter(dim_x=n * order, dim_z=n)
        kf.F = np.kron(np.eye(n), F1)
        kf.Q = np.zeros((n * order, n * order))
        for j in range(n):
            s = slice(j * order, (j + 1) * order)
            kf.Q[s, s] = Q_discrete_white_noise(dim=order, dt=dt, var=float(qvar[j]))
        kf.H = np.zeros((n, n * order))
        kf.H[np.arange(n), np.arange(n) * order] = 1.0
        kf.R = np.diag(quantum**2 / 12.0 + float(extra_meas_var_rad2))
        if init_var is None:
            init_var = (float(np.max(quantum)) ** 2, 1e-4, 1e-2, 1.0)[:order]
        kf.P = np.kron(np.eye(n), np.diag(np.asarray(init_var[:order], dtype=float)))
        kf.x = np.zeros((n * order, 1))
        if q0_rad is not None:
            kf.x[np.arange(n) * order, 0] = np.asarray(q0_rad, dtype=float)
        self._kf = kf
        self._z = np.empty((n, 1))
        self._idx = np.arange(n) * order

    def update(self, q_meas_rad: np.ndarray) -> None:
        """One cycle: predict by dt_s and correct with the encoder readings (n_joints,) in rad."""
        self._kf.predict()
        self._z[:, 0] = q_meas_rad
        self._kf.update(self._z)

    def _state(self, k: int) -> np.ndarray:
        return self._kf.x[self._idx + k, 0].copy()

    @property
    def q_rad(self) -> np.ndarray:
        """Filtered joint positions (n_joints,) in rad."""
        return self._state(0)

    @property
    def qd_rad_s(self) -> np.ndarray:
        """Filtered joint velocities (n_joints,) in rad/s."""
        return self._state(1)

    @property
    def qdd_rad_s2(self) -> np.ndarray:
        """Filtered joint accelerations (n_joints,) in rad/s^2."""
        return self._state(2)

    @property
    def covariance(self) -> np.ndarray:
        """Full state covariance (n_joints*order, n_joints*order), state ordered joint by joint."""
        return self._kf.P.copy()
