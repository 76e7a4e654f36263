"""Synthetic rigid-body data for the estimation tests (analytically known answers).

The motion of S: orientation R_WS(t) = Rz(t1) Ry(t2) Rx(t3) with sinusoidal angles, position
sinusoidal; w, alpha and a follow analytically. The wrench comes from the Newton-Euler equations
about the centre of mass (written independently of the load model's data matrix).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

G_W = np.array([0.0, 0.0, -9.81])


def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def random_body(rng: np.random.Generator, mass_range=(0.3, 2.0), com_radius_m=0.1):
    """A physical rigid body: (mass, p_SC, I_C in S, R_SC) from a random box with a random pose."""
    m = rng.uniform(*mass_range)
    dims = rng.uniform(0.03, 0.25, size=3)
    a, b, c = dims
    moments = m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = Rotation.random(random_state=rng).as_matrix()
    p = rng.uniform(-com_radius_m, com_radius_m, size=3)
    return m, p, R @ np.diag(moments) @ R.T, R


def phi_of(m, p_SC, I_C_S):
    """phi in S from mass, COM and inertia about the COM (parallel axis), written out here."""
    I_S = I_C_S + m * (p_SC @ p_SC * np.eye(3) - np.outer(p_SC, p_SC))
    return np.array(
        [m, *(m * p_SC), I_S[0, 0], I_S[0, 1], I_S[0, 2], I_S[1, 1], I_S[1, 2], I_S[2, 2]]
    )


def rigid_body_wrench(m, p_SC, I_C_S, a_S, g_S, w_S, alpha_S):
    """Wrench [f; tau about the S origin] the sensor exerts on the body, via the COM (all in S)."""
    a_C = a_S + np.cross(alpha_S, p_SC) + np.cross(w_S, np.cross(w_S, p_SC))
    f = m * (a_C - g_S)
    tau_C = I_C_S @ alpha_S + np.cross(w_S, I_C_S @ w_S)
    return np.concatenate([f, tau_C + np.cross(p_SC, f)])


def smooth_motion(rng: np.random.Generator, t_s: np.ndarray):
    """Rich smooth motion of S: arrays (N, 3) a_S, g_S, w_S, alpha_S, and R_WS (N, 3, 3).

    Euler angles t_i(t) = A_i sin(om_i t + ph_i) (plus an offset), position p_i = B_i sin(nu_i t + ps_i).
    """
    A = rng.uniform(0.5, 1.5, 3)
    om = rng.uniform(2.0, 6.0, 3)
    ph = rng.uniform(0, 2 * np.pi, 3)
    off = rng.uniform(-np.pi, np.pi, 3)
    B = rng.uniform(0.05, 0.3, 3)
    nu = rng.uniform(2.0, 6.0, 3)
    ps = rng.uniform(0, 2 * np.pi, 3)
    n = t_s.shape[0]
    out = {k: np.empty((n, 3)) for k in ("a_S", "g_S", "w_S", "alpha_S")}
    Rs = np.empty((n, 3, 3))
    ez, ey, ex = np.eye(3)[2], np.eye(3)[1], np.eye(3)[0]
    for k, t in enumerate(t_s):
        th = off + A * np.sin(om * t + ph)
        thd = A * om * np.cos(om * t + ph)
        thdd = -A * om**2 * np.sin(om * t + ph)
        R1, R2, R3 = _rz(th[0]), _ry(th[1]), _rx(th[2])
        R12 = R1 @ R2
        R = R12 @ R3
        u1, u2, u3 = ez, R1 @ ey, R12 @ ex
        w1 = thd[0] * u1
        w12 = w1 + thd[1] * u2
        w = w12 + thd[2] * u3
        alpha = (
            thdd[0] * u1
            + thdd[1] * u2
            + thd[1] * np.cross(w1, u2)
            + thdd[2] * u3
            + thd[2] * np.cross(w12, u3)
        )
        a = -B * nu**2 * np.sin(nu * t + ps)
        RT = R.T
        out["a_S"][k] = RT @ a
        out["g_S"][k] = RT @ G_W
        out["w_S"][k] = RT @ w
        out["alpha_S"][k] = RT @ alpha
        Rs[k] = R
    return out["a_S"], out["g_S"], out["w_S"], out["alpha_S"], Rs


def rich_states(rng: np.random.Generator, n: int):
    """Independent random states (a, g, w, alpha) (N, 3) each, g of magnitude 9.81 in a random direction."""
    a = rng.normal(0.0, 3.0, (n, 3))
    g = rng.normal(size=(n, 3))
    g *= 9.81 / np.linalg.norm(g, axis=1, keepdims=True)
    w = rng.normal(0.0, 1.5, (n, 3))
    alpha = rng.normal(0.0, 6.0, (n, 3))
    return a, g, w, alpha
