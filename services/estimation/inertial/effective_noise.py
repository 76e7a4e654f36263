"""Measurement weight that accounts for the noise in the regressor's signals.

With V built from noisy signals s = (specific force, w, alpha), the residual is
y - V(s_meas) phi = e_y - (V(s_meas) - V(s)) phi, so the noise the estimator sees has covariance

    R_eff = R_y + J_sf C_sf J_sf^T + J_w C_w J_w^T + J_alpha C_alpha J_alpha^T     (first order)

with J_x = d(V phi)/dx. With h = m c and I the inertia about the S origin:

    f   = m sf + alpha x h + w x (w x h)          tau = I alpha + w x (I w) + h x sf
    J_sf    = [m E; [h]x]                          J_alpha = [-[h]x; I]
    J_w     = [(w.h) E + w h^T - 2 h w^T;  [w]x I - [I w]x]

W_k = R_eff^-1 (evaluated at the current estimate) is the weight for which the IV covariance
P S P^T is consistent. The second-order term of the gyro noise (a bias of order |h| sigma_w^2) is
left out.
"""

from __future__ import annotations

import numpy as np

from binpick.dynamics.load_model import inertia_matrix

__all__ = ["signal_jacobians", "effective_wrench_covariance"]


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def signal_jacobians(phi: np.ndarray, w_S: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """d(V phi)/d(specific force), d(V phi)/dw, d(V phi)/dalpha, each (6, 3), at phi and w_S (rad/s)."""
    phi = np.asarray(phi, dtype=float)
    w = np.asarray(w_S, dtype=float)
    m, h, I = phi[0], phi[1:4], inertia_matrix(phi)
    J_sf = np.vstack([m * np.eye(3), _skew(h)])
    J_al = np.vstack([-_skew(h), I])
    J_w = np.vstack(
        [
            np.dot(w, h) * np.eye(3) + np.outer(w, h) - 2.0 * np.outer(h, w),
            _skew(w) @ I - _skew(I @ w),
        ]
    )
    return J_sf, J_w, J_al


def effective_wrench_covariance(
    phi: np.ndarray,
    w_S: np.ndarray,
    cov_y: np.ndarray,
    cov_sf: np.ndarray | float = 0.0,
    cov_w: np.ndarray | float = 0.0,
    cov_alpha: np.ndarray | float = 0.0,
) -> np.ndarray:
    """R_eff (6, 6) of the residual y - V phi (N^2, N^2 m^2 ...), first order in the signal noise.

    Args:
        phi: (10,) current estimate of the total load in S.
        w_S: (3,) measured angular velocity (rad/s).
        cov_y: (6, 6) covariance of the F/T sensor noise.
        cov_sf: (3, 3) or scalar variance of the accelerometer's specific force ((m/s^2)^2).
        cov_w: (3, 3) or scalar variance of the gyro ((rad/s)^2).
        cov_alpha: (3, 3) or scalar variance of the angular acceleration ((rad/s^2)^2).
    """
    J_sf, J_w, J_al = signal_jacobians(phi, w_S)
    R = np.array(cov_y, dtype=float)
    for J, C in ((J_sf, cov_sf), (J_w, cov_w), (J_al, cov_alpha)):
        C = np.asarray(C, dtype=float)
        C = C * np.eye(3) if C.ndim == 0 else C
        R += J @ C @ J.T
    return 0.5 * (R + R.T)
