"""Invariant features f = [m, I1, I2, I3] of the paper's Sec. III-C.

Mass and the sorted principal moments do not change when the object moves relative to the sensor,
so they can be compared with the CAD reference before the grasp pose is known.
"""

from __future__ import annotations

import numpy as np

from binpick.dynamics.load_model import PHI_SIZE

__all__ = ["N_FEATURES", "invariant_features", "invariant_features_batch"]

N_FEATURES = 4


def invariant_features_batch(phi: np.ndarray) -> np.ndarray:
    """Features of many parameter vectors at once (vectorised for the sigma points).

    Args:
        phi: (N, 10) parameter vectors in S (kg, kg m, kg m^2).

    Returns:
        (N, 4) rows [m (kg), I1, I2, I3 (kg m^2)] with I1 <= I2 <= I3 about the COM. Rows with
        m <= 0 have no COM: their moments are NaN.
    """
    phi = np.asarray(phi, dtype=float).reshape(-1, PHI_SIZE)
    n = phi.shape[0]
    m = phi[:, 0]
    valid = m > 0.0
    out = np.empty((n, N_FEATURES))
    out[:, 0] = m
    if not np.all(valid):
        out[~valid, 1:] = np.nan
        if np.any(valid):
            out[valid] = invariant_features_batch(phi[valid])
        return out
    # Parallel axis: I_C = I_S - m (|c|^2 E - c c^T) = I_S - (|h|^2 E - h h^T) / m, h = m c;
    # written out per element (einsum's overhead dominates at 21 x 3 x 3).
    hx, hy, hz = phi[:, 1] / m, phi[:, 2], phi[:, 3]
    hy_m, hz_m = hy / m, hz / m
    I_C = np.empty((n, 3, 3))
    I_C[:, 0, 0] = phi[:, 4] - (hy * hy_m + hz * hz_m)
    I_C[:, 1, 1] = phi[:, 7] - (phi[:, 1] * hx + hz * hz_m)
    I_C[:, 2, 2] = phi[:, 9] - (phi[:, 1] * hx + hy * hy_m)
    I_C[:, 0, 1] = I_C[:, 1, 0] = phi[:, 5] + phi[:, 1] * hy_m
    I_C[:, 0, 2] = I_C[:, 2, 0] = phi[:, 6] + phi[:, 1] * hz_m
    I_C[:, 1, 2] = I_C[:, 2, 1] = phi[:, 8] + hy * hz_m
    out[:, 1:] = np.linalg.eigvalsh(I_C)
    return out


def invariant_features(phi: np.ndarray) -> np.ndarray:
    """f = [m (kg), I1, I2, I3 (kg m^2)] of one parameter vector phi (10,) in any frame."""
    return invariant_features_batch(np.asarray(phi, dtype=float)[None, :])[0]
