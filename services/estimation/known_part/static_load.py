"""The held load from a static wrench at the JR3 (pure: arrays in, arrays out).

Two corrections a tilted wrist needs (an inner grasp approaches along a tilted bore's axis):

* the gripper's own weight, taken off as the tare measured before the grasp, acts in another
  direction in S once the wrist has turned about a tilted z_G (a regrasp): the tare is carried to
  the present orientation with the gripper's inertial parameters;
* one static wrench gives the load's centre of mass only across the force (tau = c x f): along it,
  c is unknown. With z_G vertical that is the height, which the angle about z_G does not need; with
  z_G tilted the missing component mixes into the direction about z_G (the sensor sits 0.11 m above
  the TCP: 28 mm sideways at 15 deg against the rod's 42 mm). The centre of mass is put on the line
  c_perp + lambda f at the height a square hold puts it.
"""
from __future__ import annotations

import numpy as np

from binpick.dynamics.load_model import G_W, wrench


def gravity_S(R_WS: np.ndarray) -> np.ndarray:
    """The gravity vector (m/s^2) in S for the sensor's orientation R_WS (3x3)."""
    return np.asarray(R_WS, float).T @ G_W


def tare_now(w_tare_S: np.ndarray, phi_gripper_S: np.ndarray, R_WS_tare: np.ndarray, R_WS_now: np.ndarray) -> np.ndarray:
    """The wrench (6,) the gripper alone would read at ``R_WS_now``, from the one read at ``R_WS_tare``
    (the sensor's offset cancels; the gripper's weight turns with the wrist)."""
    zero = np.zeros(3)
    return (np.asarray(w_tare_S, float) + wrench(phi_gripper_S, zero, gravity_S(R_WS_now), zero, zero)
            - wrench(phi_gripper_S, zero, gravity_S(R_WS_tare), zero, zero))


def com_G_at_height(w_load_S: np.ndarray, X_SG: np.ndarray, height_G_m: float) -> np.ndarray:
    """The load's centre of mass (3,) in G from its static wrench [f; tau] (6,) in S (the sensor on
    the load, gripper taken off): on the line f x tau / |f|^2 + lambda f, at z_G = ``height_G_m``
    (the across-the-force part alone where the force lies nearly in the x_G y_G plane)."""
    f, tau = np.asarray(w_load_S[:3], float), np.asarray(w_load_S[3:], float)
    ff = max(float(f @ f), 1e-12)
    c_perp_S = np.cross(f, tau) / ff
    R_GS = np.asarray(X_SG, float)[:3, :3].T
    c0_G = R_GS @ (c_perp_S - np.asarray(X_SG, float)[:3, 3])
    f_G = R_GS @ (f / np.sqrt(ff))
    lam = (height_G_m - c0_G[2]) / f_G[2] if abs(f_G[2]) > 0.3 else 0.0
    return c0_G + lam * f_G
