"""Invariant features f = [m, I1, I2, I3] of the paper's Sec. III-C.

Mass and the sorted principal moments do not change when the object moves relative to the sensor,
so they can be compared with the CAD reference before the grasp pose is known.
"""

from __future__ import annotations

import numpy as np

from binpick.dynamics.load_model import PHI_SIZE

__all__ = ["N_FEATURES", "invariant_features", "invariant_features_batch"]

N_FEATURES = 4

# phi[4:10] = [Ixx, Ixy, Ixz, Iyy, Iyz, Izz] gathered into a row-major 3x3 matrix.
_I3_FROM_PHI = np.array([4, 5, 6, 5, 7, 8, 6, 8, 9])


def invariant_features_batch(phi: np.ndarray) -> np.ndarray:
    """Features of many parameter vectors at once (vectorised for the sigma points).

    Args:
        phi: (N, 10) parameter vectors in S (kg, kg m, kg m^2).

    Returns:
        (N, 4) rows [m (kg), I1, I2, I3 (kg m^2)] with I1 <= I2 <= I3 about the COM. Rows with
        m <= 0 have no COM: their moments are NaN.
    """
    phi = np.asarray(phi, dtype=float).reshape(-1, PHI_SIZE)
    m = phi[:, 0]
    h = phi[:, 1:4]  # m c
    I_S = phi[:, _I3_FROM_PHI].reshape(-1, 3, 3)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_m = np.where(m > 0.0, 1.0 / m, np.nan)
    # Parallel axis: I_C = I_S - m (|c|^2 E - c c^T) = I_S - (|h|^2 E - h h^T) / m.
    hh = np.einsum("ni,nj->nij", h, h)
    h2 = np.einsum("ni,ni->n", h, h)
    I_C = I_S - (h2[:, None, None] * np.eye(3) - hh) * inv_m[:, None, None]
    out = np.empty((phi.shape[0], N_FEATURES))
    out[:, 0] = m
    valid = m > 0.0
    out[~valid, 1:] = np.nan
    if np.any(valid):
        out[valid, 1:] = np.linalg.eigvalsh(I_C[valid])
    return out


def invariant_features(phi: np.ndarray) -> np.ndarray:
    """f = [m (kg), I1, I2, I3 (kg m^2)] of one parameter vector phi (10,) in any frame."""
    return invariant_features_batch(np.asarray(phi, dtype=float)[None, :])[0]
