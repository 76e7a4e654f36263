"""Inverse kinematics along a path: Newton steps from the last cycle's joint angles.

On a path commanded every 2 ms the next pose is at most a millimetre from the last, so a Newton
step on the geometric Jacobian from the last solution lands on it to rounding in one or two
iterations, on the same branch the analytic solver would pick (the one nearest the seed). It costs
a tenth of the analytic solver's eight candidates and limit fits (about 40 against 430 us here),
which is what keeps a straight-line move inside the 2 ms cycle when the CPU is short. Where it does
not converge (a singularity, a long step) or leaves the joint limits, it returns None and the
caller falls back to :func:`binpick.robot.inverse.inverse_kinematics`.
"""
from __future__ import annotations

import numpy as np

from binpick.robot.forward import forward_kinematics, pose_and_jacobian
from binpick.robot.parameters import RX60, ArmParameters

# converged: flange position within this (m) and orientation within this (rad) of the target
# (a nanometre: a thousandth of the encoders' resolution)
TOLERANCE = 1e-9
MAX_ITERATIONS = 4
# a step longer than this (rad, any joint) is not tracking: the analytic solver decides
MAX_STEP_RAD = 0.05


def _pose_error(X_target: np.ndarray, X: np.ndarray) -> np.ndarray:
    """[dp; dw] in the base frame: the translation and the (small) rotation from X to X_target."""
    R_err = X_target[:3, :3] @ X[:3, :3].T
    dw = 0.5 * np.array([R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]])
    return np.concatenate([X_target[:3, 3] - X[:3, 3], dw])


def track_inverse_kinematics(X_BF: np.ndarray, q_near_rad: np.ndarray, params: ArmParameters = RX60,
                             q_guess_rad: np.ndarray | None = None) -> np.ndarray | None:
    """Joint angles (6,), rad, that put the flange at ``X_BF`` (4x4, in B), found by Newton steps
    from ``q_guess_rad`` (default ``q_near_rad``; the last step extrapolated is one iteration
    closer); None when they do not converge to TOLERANCE within MAX_ITERATIONS, end further than
    MAX_STEP_RAD from ``q_near_rad``, or leave the joint limits."""
    q0 = np.asarray(q_near_rad, dtype=float)
    q = (q0 if q_guess_rad is None else np.asarray(q_guess_rad, dtype=float)).copy()
    for _ in range(MAX_ITERATIONS):
        X, J = pose_and_jacobian(q, params)
        e = _pose_error(X_BF, X)
        if np.abs(e).max() < TOLERANCE:
            break
        try:
            q = q + np.linalg.solve(J, e)
        except np.linalg.LinAlgError:  # singular: the analytic solver handles it
            return None
    else:
        if np.abs(_pose_error(X_BF, forward_kinematics(q, params))).max() >= TOLERANCE:
            return None
    if np.abs(q - q0).max() > MAX_STEP_RAD:
        return None
    if np.any(q < params.joint_lower_rad) or np.any(q > params.joint_upper_rad):
        return None
    return q
