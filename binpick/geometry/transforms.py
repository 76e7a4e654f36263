"""Small SE(3) helpers on 4x4 homogeneous matrices, in monogram notation (X_AB: pose of B in A)."""

from __future__ import annotations

import numpy as np


def make_X(R_AB: np.ndarray, p_AB: np.ndarray) -> np.ndarray:
    """Pose X_AB (4x4) from rotation R_AB (3x3) and position p_AB (3,) in m."""
    X = np.eye(4)
    X[:3, :3] = R_AB
    X[:3, 3] = p_AB
    return X


def inv_X(X_AB: np.ndarray) -> np.ndarray:
    """X_BA = inverse of X_AB, using R^T."""
    R = X_AB[:3, :3]
    X = np.eye(4)
    X[:3, :3] = R.T
    X[:3, 3] = -R.T @ X_AB[:3, 3]
    return X


def apply_X(X_AB: np.ndarray, p_B: np.ndarray) -> np.ndarray:
    """Points p_B (..., 3) expressed in B -> the same points expressed in A (..., 3)."""
    p_B = np.asarray(p_B, dtype=float)
    return p_B @ X_AB[:3, :3].T + X_AB[:3, 3]


def rot_x(theta_rad: float) -> np.ndarray:
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(theta_rad: float) -> np.ndarray:
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(theta_rad: float) -> np.ndarray:
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_vec(rotvec_rad: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (axis times angle, rad; Rodrigues' formula)."""
    v = np.asarray(rotvec_rad, dtype=float)
    th = float(np.linalg.norm(v))
    if th < 1e-15:
        return np.eye(3)
    k = v / th
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(th) * K + (1.0 - np.cos(th)) * K @ K


# Camera looking straight down at the world: x_C = x_W, y_C = -y_W, z_C = -z_W.
R_WC_DOWN = np.diag([1.0, -1.0, -1.0])


def X_WC_looking_down(p_WC: np.ndarray, yaw_rad: float = 0.0) -> np.ndarray:
    """Pose of an optical-convention camera at p_WC (m) looking along -z_W, rotated by yaw about z_W."""
    return make_X(rot_z(yaw_rad) @ R_WC_DOWN, np.asarray(p_WC, dtype=float))


def yaw_of(R_AB: np.ndarray) -> float:
    """Rotation angle (rad) about z_A of the x axis of B projected onto the x-y plane of A."""
    return float(np.arctan2(R_AB[1, 0], R_AB[0, 0]))
