"""Force-torque sensor offsets (bias) in the estimation.

The JR3 reports y = V phi + b + noise with an unknown, slowly drifting offset b = [b_f; b_tau].
Two ways are offered; the service uses both together (the recommended choice):

1. **At-rest reference** (:func:`offset_from_rest`): before grasping, the gripper alone is held still;
   then y = V(0, g_S, 0, 0) phi_gripper + b, and with the gripper's calibrated parameters the offset is
   b = mean(y - V phi_gripper). Cheap and exact while the offset does not drift, but any error in
   phi_gripper goes into b (and from there into the object's parameters).
2. **Offsets as parameters** (:func:`augment_with_offset`): estimate phi_aug = [phi; b] (16,) with the
   regressor [V, E6] (and the instruments [Z, E6]: the offset's regressor is exact). Tracks offsets that changed since the reference; needs orientation changes of S
   w.r.t. gravity during the motion (otherwise m g and b_f are indistinguishable), which the transfer
   trajectory with its hand-joint sinusoids gives.

Recommended: option 2 with its prior taken from option 1 (:func:`offset_prior`), so that the reference
both starts the offset estimate and the estimator still follows drift.
"""

from __future__ import annotations

import numpy as np

from binpick.dynamics.load_model import PHI_SIZE, data_matrix

__all__ = [
    "N_OFFSET",
    "N_PARAMS_WITH_OFFSET",
    "augment_with_offset",
    "split_offset",
    "offset_from_rest",
    "offset_prior",
]

N_OFFSET = 6
N_PARAMS_WITH_OFFSET = PHI_SIZE + N_OFFSET


def augment_with_offset(V: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Regressor [V, E6] (6, 16) for phi_aug = [phi; b_f; b_tau] (b in N and N m).

    Args:
        V: (6, 10) data matrix.
        out: optional preallocated (6, 16) array; its right block is (re)set to the identity.
    """
    if out is None:
        out = np.empty((6, N_PARAMS_WITH_OFFSET))
    out[:, :PHI_SIZE] = V
    out[:, PHI_SIZE:] = 0.0
    out[np.arange(6), PHI_SIZE + np.arange(6)] = 1.0
    return out


def split_offset(
    phi_aug: np.ndarray, cov_aug: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split [phi; b] (16,) into phi (10,) and b (6,); with cov_aug (16, 16) also their covariances."""
    phi_aug = np.asarray(phi_aug, dtype=float)
    phi, b = phi_aug[:PHI_SIZE].copy(), phi_aug[PHI_SIZE:].copy()
    if cov_aug is None:
        return phi, b
    cov_aug = np.asarray(cov_aug, dtype=float)
    return phi, b, cov_aug[:PHI_SIZE, :PHI_SIZE].copy(), cov_aug[PHI_SIZE:, PHI_SIZE:].copy()


def offset_from_rest(
    wrench_S: np.ndarray, g_S: np.ndarray, phi_known: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Sensor offset from samples taken at rest with a known load (the gripper before grasping).

    Args:
        wrench_S: (N, 6) measured wrenches [f (N); tau (N m)] at rest.
        g_S: (N, 3) or (3,) gravity in S (m/s^2) at those samples (from the forward kinematics).
        phi_known: (10,) parameters of the load at rest (the gripper's, in S).

    Returns:
        (b, cov_b): offset (6,) = mean of y - V(0, g, 0, 0) phi_known, and the covariance (6, 6) of
        that mean from the samples' scatter (excludes the error of phi_known).
    """
    y = np.atleast_2d(np.asarray(wrench_S, dtype=float))
    n = y.shape[0]
    g = np.broadcast_to(np.asarray(g_S, dtype=float), (n, 3))
    zero = np.zeros(3)
    V = np.empty((6, PHI_SIZE))
    residuals = np.empty((n, 6))
    for k in range(n):
        data_matrix(zero, g[k], zero, zero, out=V)
        residuals[k] = y[k] - V @ phi_known
    b = residuals.mean(axis=0)
    if n > 1:
        cov_b = np.cov(residuals, rowvar=False) / n
    else:
        cov_b = np.full((6, 6), np.nan)
    return b, cov_b


def offset_prior(
    phi_prior: np.ndarray, cov_phi: np.ndarray, b: np.ndarray, cov_b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Prior (phi0, P0) of the augmented estimator: [phi_prior; b] with block-diagonal covariance.

    Args:
        phi_prior: (10,) prior of the total load (e.g. the gripper's phi; the object adds to it).
        cov_phi: (10, 10) its covariance (large for the unknown object's share).
        b: (6,) offset from :func:`offset_from_rest`; cov_b its (6, 6) covariance (inflate it for
            drift expected since the reference).
    """
    phi0 = np.concatenate([np.asarray(phi_prior, dtype=float), np.asarray(b, dtype=float)])
    P0 = np.zeros((N_PARAMS_WITH_OFFSET, N_PARAMS_WITH_OFFSET))
    P0[:PHI_SIZE, :PHI_SIZE] = cov_phi
    P0[PHI_SIZE:, PHI_SIZE:] = cov_b
    return phi0, P0
