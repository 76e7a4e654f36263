"""Pixel -> camera -> world, and the gripper pose X_WG of a grasp found in the image."""

from __future__ import annotations

import numpy as np

from binpick.geometry.transforms import apply_X, make_X


def grasp_frame_C(phi_C_rad: float) -> np.ndarray:
    """R_CG: z_G along the optical axis z_C (the approach), x_G the closing direction at phi in x_C-y_C."""
    c, s = np.cos(phi_C_rad), np.sin(phi_C_rad)
    # columns x_G, y_G = z_G x x_G, z_G
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def aligned_approach(X_WG: np.ndarray, a_W: np.ndarray) -> np.ndarray:
    """X_WG turned about its origin by the smallest rotation that takes z_G onto the unit direction
    a_W (x_G stays as close to where it was as that allows)."""
    z = X_WG[:3, 2]
    a = np.asarray(a_W, dtype=float) / np.linalg.norm(a_W)
    axis = np.cross(z, a)
    s, c = float(np.linalg.norm(axis)), float(z @ a)
    if s < 1e-12:
        return X_WG.copy()
    k = axis / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R = np.eye(3) + s * K + (1.0 - c) * (K @ K)
    return make_X(R @ X_WG[:3, :3], X_WG[:3, 3])


def symmetry_period_rad(jaw_angles_deg: tuple[float, ...]) -> float:
    """Rotation about z_G that maps the jaw set onto itself (2 pi / n for equally spaced jaws, else 2 pi)."""
    n = len(jaw_angles_deg)
    a = np.sort(np.mod(np.asarray(jaw_angles_deg, dtype=float), 360.0))
    gaps = np.diff(np.concatenate([a, [a[0] + 360.0]]))
    return float(2.0 * np.pi / n) if np.allclose(gaps, 360.0 / n) else float(2.0 * np.pi)


def wrap_angle(phi_rad: float, period_rad: float) -> float:
    """phi wrapped into [-period/2, period/2)."""
    return float((phi_rad + period_rad / 2.0) % period_rad - period_rad / 2.0)


def _phi_W(X_WC: np.ndarray, phi_C_rad: float) -> float:
    R_WG = X_WC[:3, :3] @ grasp_frame_C(phi_C_rad)
    return float(np.arctan2(R_WG[1, 0], R_WG[0, 0]))


def canonical_phi_C(X_WC: np.ndarray, phi_C_rad: float, period_rad: float) -> float:
    """The closing angle in C, among phi_C_rad's symmetric equivalents (rotations about z_G by the
    period), whose Phi_W lies in [-period/2, period/2): the pose grasp_pose_W returns."""
    phi_W = _phi_W(X_WC, phi_C_rad)
    target = wrap_angle(phi_W, period_rad)
    # a rotation about z_G by delta turns Phi_W by +delta or -delta (z_G up or down in W)
    return min((phi_C_rad + sg * (target - phi_W) for sg in (1.0, -1.0)), key=lambda p: abs(wrap_angle(_phi_W(X_WC, p) - target, 2 * np.pi)))


def pose_from_phi_C(X_WC: np.ndarray, p_C: np.ndarray, phi_C_rad: float, period_rad: float) -> tuple[np.ndarray, float]:
    """(X_WG, Phi_W) with x_G exactly at phi_C_rad (no choice among symmetric equivalents; the tool's
    outline need not share the jaws' symmetry); Phi_W wrapped to the jaws' symmetry period."""
    R_WG = X_WC[:3, :3] @ grasp_frame_C(phi_C_rad)
    return make_X(R_WG, apply_X(X_WC, np.asarray(p_C, dtype=float))), wrap_angle(_phi_W(X_WC, phi_C_rad), period_rad)


def grasp_pose_W(X_WC: np.ndarray, p_C: np.ndarray, phi_C_rad: float, period_rad: float) -> tuple[np.ndarray, float]:
    """(X_WG, Phi_W): the grasp frame in W and its rotation about z_W (wrapped to the jaws' symmetry).

    Phi_W is the angle of x_G projected on the world's x-y plane. Among the symmetric equivalents
    (rotations about z_G by the period) the one with Phi_W in [-period/2, period/2) is returned.
    """
    return pose_from_phi_C(X_WC, p_C, canonical_phi_C(X_WC, phi_C_rad, period_rad), period_rad)


def closing_angle_W(X_WC: np.ndarray, phi_C_rad: float, period_rad: float) -> float:
    """Phi_W of a closing direction at phi_C_rad in C: its angle about z_W, wrapped to the period."""
    x_W = X_WC[:3, :3] @ np.array([np.cos(phi_C_rad), np.sin(phi_C_rad), 0.0])
    return wrap_angle(float(np.arctan2(x_W[1], x_W[0])), period_rad)
