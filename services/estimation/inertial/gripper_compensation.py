"""Eq. (4): the object's parameters are the total load's minus the gripper's."""

from __future__ import annotations

import numpy as np

__all__ = ["subtract_gripper"]


def subtract_gripper(
    phi_total: np.ndarray,
    cov_total: np.ndarray,
    phi_gripper: np.ndarray,
    cov_gripper: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """phi_obj = phi_total - phi_gripper, all in S (paper Eq. 4), with its covariance.

    Args:
        phi_total: (10,) estimate of gripper plus object, in S.
        cov_total: (10, 10) its covariance.
        phi_gripper: (10,) the gripper's calibrated parameters in S (jaws at the grasp opening).
        cov_gripper: (10, 10) covariance of the calibration, independent of the estimate; zero if
            omitted.

    Returns:
        (phi_obj (10,), cov_obj (10, 10)).
    """
    phi_obj = np.asarray(phi_total, dtype=float) - np.asarray(phi_gripper, dtype=float)
    cov_obj = np.array(cov_total, dtype=float)
    if cov_gripper is not None:
        cov_obj = cov_obj + np.asarray(cov_gripper, dtype=float)
    return phi_obj, cov_obj
