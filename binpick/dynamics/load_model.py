"""Load model of the paper's Eq. (3): the 6x10 data matrix V(a, g, w, alpha).

Conventions (shared by the emulator, the controller and the estimator):

* Everything is expressed in the force-torque sensor frame S.
* The inertial parameter vector is
  ``phi = [m, m*cx, m*cy, m*cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz]``
  (kg, kg m, kg m^2) with c = p_SC the centre of mass in S and the I** the entries of the
  3x3 inertia matrix about the S origin (not about the centre of mass). Products of inertia are
  matrix entries: ``Ixy = I[0, 1] = -integral(x*y dm)``.
* ``V @ phi = [f; tau]`` is the wrench (N, N m) that the sensor exerts ON the load, torque about the
  S origin, from the Newton-Euler equations:

      f   = m (a - g) + alpha x (m c) + w x (w x (m c))
      tau = I alpha + w x (I w) + (m c) x (a - g)

  with a the (classic) linear acceleration of the S origin, g the gravity vector, w the angular
  velocity and alpha the angular acceleration, all in S. A load at rest under gravity gives
  f = -m g (the sensor holds it up).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "G_W",
    "PHI_SIZE",
    "data_matrix",
    "stacked_data_matrix",
    "wrench",
    "inertia_matrix",
    "inertia_vector",
    "com",
    "phi_from_body",
    "phi_from_parts",
    "inertia_about_com",
    "transform_phi",
]

PHI_SIZE = 10

# The gravity vector in the world frame (m/s^2): rotated into S it is the g of the equations above.
G_W = np.array([0.0, 0.0, -9.81])
G_W.setflags(write=False)

# Indices of the six inertia entries of phi in the 3x3 matrix (upper triangle, row-major).
_I_ROWS = np.array([0, 0, 0, 1, 1, 2])
_I_COLS = np.array([0, 1, 2, 1, 2, 2])


def _fill(out: np.ndarray, a_S, g_S, w_S, alpha_S) -> None:
    """Write V into out (..., 6, 10); the leading axes broadcast over samples."""
    ag = np.asarray(a_S, dtype=float) - np.asarray(g_S, dtype=float)
    w = np.asarray(w_S, dtype=float)
    al = np.asarray(alpha_S, dtype=float)
    wx, wy, wz = w[..., 0], w[..., 1], w[..., 2]
    ax, ay, az = al[..., 0], al[..., 1], al[..., 2]
    gx, gy, gz = ag[..., 0], ag[..., 1], ag[..., 2]

    out[...] = 0.0
    # Force rows: f = m (a - g) + ([alpha]x + [w]x [w]x) (m c).
    out[..., 0, 0] = gx
    out[..., 1, 0] = gy
    out[..., 2, 0] = gz
    # [alpha]x + [w]x[w]x, with [w]x[w]x = w w^T - |w|^2 E.
    out[..., 0, 1] = -(wy * wy + wz * wz)
    out[..., 0, 2] = wx * wy - az
    out[..., 0, 3] = wx * wz + ay
    out[..., 1, 1] = wx * wy + az
    out[..., 1, 2] = -(wx * wx + wz * wz)
    out[..., 1, 3] = wy * wz - ax
    out[..., 2, 1] = wx * wz - ay
    out[..., 2, 2] = wy * wz + ax
    out[..., 2, 3] = -(wx * wx + wy * wy)
    # Torque rows, first part: (m c) x (a - g) = -[a - g]x (m c).
    out[..., 3, 2] = gz
    out[..., 3, 3] = -gy
    out[..., 4, 1] = -gz
    out[..., 4, 3] = gx
    out[..., 5, 1] = gy
    out[..., 5, 2] = -gx
    # Torque rows, second part: I alpha + w x (I w) = (L(alpha) + [w]x L(w)) [Ixx Ixy Ixz Iyy Iyz Izz],
    # with L(v) = [[vx vy vz 0 0 0], [0 vx 0 vy vz 0], [0 0 vx 0 vy vz]] so that L(v) @ Ivec = I v.
    # Row 3: alpha_x-part of L(alpha) + (wy * (L(w) row 2) - wz * (L(w) row 1)).
    out[..., 3, 4] = ax
    out[..., 3, 5] = ay - wx * wz
    out[..., 3, 6] = az + wx * wy
    out[..., 3, 7] = -wy * wz
    out[..., 3, 8] = wy * wy - wz * wz
    out[..., 3, 9] = wy * wz
    # Row 4: L(alpha) row 1 + (wz * L(w) row 0 - wx * L(w) row 2).
    out[..., 4, 4] = wx * wz
    out[..., 4, 5] = ax + wy * wz
    out[..., 4, 6] = wz * wz - wx * wx
    out[..., 4, 7] = ay
    out[..., 4, 8] = az - wx * wy
    out[..., 4, 9] = -wx * wz
    # Row 5: L(alpha) row 2 + (wx * L(w) row 1 - wy * L(w) row 0).
    out[..., 5, 4] = -wx * wy
    out[..., 5, 5] = wx * wx - wy * wy
    out[..., 5, 6] = ax - wy * wz
    out[..., 5, 7] = wx * wy
    out[..., 5, 8] = ay + wx * wz
    out[..., 5, 9] = az


def data_matrix(
    a_S: np.ndarray,
    g_S: np.ndarray,
    w_S: np.ndarray,
    alpha_S: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """The 6x10 data matrix V with ``V @ phi`` = wrench [f; tau] the sensor exerts on the load, in S.

    Args:
        a_S: (3,) linear acceleration of the S origin in m/s^2 (classic, not spatial), in S.
        g_S: (3,) gravity vector in m/s^2 expressed in S (g_W = [0, 0, -9.81] rotated into S).
        w_S: (3,) angular velocity of S in rad/s, in S.
        alpha_S: (3,) angular acceleration of S in rad/s^2, in S.
        out: optional preallocated C-contiguous (6, 10) float64 array to write into (avoids an
            allocation in a 2 ms loop).

    Returns:
        V, shape (6, 10); columns follow phi = [m, mcx, mcy, mcz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz].
    """
    if out is None:
        out = np.empty((6, PHI_SIZE))
    elif out.shape != (6, PHI_SIZE) or not out.flags.c_contiguous or out.dtype != np.float64:
        raise ValueError("out must be a C-contiguous float64 array of shape (6, 10)")
    # One sample: scalar arithmetic and a single write (numpy's per-element overhead would
    # dominate at this size).
    ax_, ay_, az_ = _vec3(a_S)
    gx_, gy_, gz_ = _vec3(g_S)
    gx, gy, gz = ax_ - gx_, ay_ - gy_, az_ - gz_
    wx, wy, wz = _vec3(w_S)
    ax, ay, az = _vec3(alpha_S)
    wxx, wyy, wzz = wx * wx, wy * wy, wz * wz
    wxy, wxz, wyz = wx * wy, wx * wz, wy * wz
    out.ravel()[:] = (
        gx, -(wyy + wzz), wxy - az, wxz + ay, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        gy, wxy + az, -(wxx + wzz), wyz - ax, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        gz, wxz - ay, wyz + ax, -(wxx + wyy), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, gz, -gy, ax, ay - wxz, az + wxy, -wyz, wyy - wzz, wyz,
        0.0, -gz, 0.0, gx, wxz, ax + wyz, wzz - wxx, ay, az - wxy, -wxz,
        0.0, gy, -gx, 0.0, -wxy, wxx - wyy, ax - wyz, wxy, ay + wxz, az,
    )  # fmt: skip
    return out


def _vec3(v) -> tuple[float, float, float]:
    """Three Python floats from a 3-vector (raises on any other shape)."""
    x, y, z = np.asarray(v, dtype=float).reshape(3).tolist()
    return x, y, z


def stacked_data_matrix(
    a_S: np.ndarray, g_S: np.ndarray, w_S: np.ndarray, alpha_S: np.ndarray
) -> np.ndarray:
    """Data matrices of N samples stacked row-wise into one (6N, 10) matrix.

    Args:
        a_S, w_S, alpha_S: (N, 3) per-sample signals as in :func:`data_matrix` (units likewise).
        g_S: (N, 3) per-sample gravity in S, or (3,) if S does not rotate with respect to gravity.

    Returns:
        (6N, 10) matrix; rows 6k..6k+5 are V of sample k, so ``Y @ phi`` stacks the N wrenches.
    """
    a = np.atleast_2d(np.asarray(a_S, dtype=float))
    n = a.shape[0]
    out = np.empty((n, 6, PHI_SIZE))
    _fill(out, a, g_S, w_S, alpha_S)
    return out.reshape(6 * n, PHI_SIZE)


def wrench(phi: np.ndarray, a_S, g_S, w_S, alpha_S) -> np.ndarray:
    """Wrench [f (N); tau (N m)] the sensor exerts on the load, by the Newton-Euler equations directly.

    Independent of :func:`data_matrix` (used to check it, and where the wrench alone is wanted).
    Arguments as in :func:`data_matrix`; phi as in the module docstring.
    """
    phi = np.asarray(phi, dtype=float)
    m = phi[0]
    mc = phi[1:4]
    inertia = inertia_matrix(phi)
    ag = np.asarray(a_S, dtype=float) - np.asarray(g_S, dtype=float)
    w = np.asarray(w_S, dtype=float)
    al = np.asarray(alpha_S, dtype=float)
    f = m * ag + np.cross(al, mc) + np.cross(w, np.cross(w, mc))
    tau = inertia @ al + np.cross(w, inertia @ w) + np.cross(mc, ag)
    return np.concatenate([f, tau])


def inertia_matrix(phi: np.ndarray) -> np.ndarray:
    """3x3 inertia matrix (kg m^2) about the reference-frame origin from phi."""
    phi = np.asarray(phi, dtype=float)
    ixx, ixy, ixz, iyy, iyz, izz = phi[4:10]
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def inertia_vector(inertia: np.ndarray) -> np.ndarray:
    """The six entries [Ixx, Ixy, Ixz, Iyy, Iyz, Izz] of a symmetric 3x3 inertia matrix."""
    inertia = np.asarray(inertia, dtype=float)
    return inertia[_I_ROWS, _I_COLS].copy()


def com(phi: np.ndarray) -> np.ndarray:
    """Centre of mass (m) in the reference frame: (m c) / m. Raises ValueError for m <= 0."""
    phi = np.asarray(phi, dtype=float)
    if not phi[0] > 0.0:
        raise ValueError(f"centre of mass undefined for mass {phi[0]!r} kg (needs m > 0)")
    return phi[1:4] / phi[0]


def _steiner(mass_kg: float, p: np.ndarray) -> np.ndarray:
    """Parallel-axis term m (|p|^2 E - p p^T) (kg m^2)."""
    p = np.asarray(p, dtype=float)
    return mass_kg * (np.dot(p, p) * np.eye(3) - np.outer(p, p))


def phi_from_body(
    mass_kg: float,
    p_SC: np.ndarray,
    I_C_about_com: np.ndarray,
    R_SC: np.ndarray | None = None,
) -> np.ndarray:
    """phi in S of a rigid body given its mass, centre of mass and inertia about the centre of mass.

    Args:
        mass_kg: mass in kg.
        p_SC: (3,) centre of mass C in S, metres.
        I_C_about_com: 3x3 inertia (kg m^2) about the centre of mass, expressed in frame C
            (for a principal frame C: diag of the principal moments).
        R_SC: rotation of frame C in S; identity if omitted (I_C given in S axes).

    Returns:
        phi (10,) in S, inertia about the S origin (parallel-axis theorem).
    """
    p_SC = np.asarray(p_SC, dtype=float)
    I_C = np.asarray(I_C_about_com, dtype=float)
    if R_SC is not None:
        R_SC = np.asarray(R_SC, dtype=float)
        I_C = R_SC @ I_C @ R_SC.T
    I_S = I_C + _steiner(mass_kg, p_SC)
    phi = np.empty(PHI_SIZE)
    phi[0] = mass_kg
    phi[1:4] = mass_kg * p_SC
    phi[4:10] = inertia_vector(0.5 * (I_S + I_S.T))
    return phi


def inertia_about_com(phi: np.ndarray) -> np.ndarray:
    """3x3 inertia (kg m^2) about the centre of mass, in the reference frame's axes (parallel axis)."""
    phi = np.asarray(phi, dtype=float)
    m = phi[0]
    c = com(phi)
    return inertia_matrix(phi) - _steiner(m, c)


def transform_phi(phi_B: np.ndarray, X_AB: np.ndarray) -> np.ndarray:
    """Re-express inertial parameters given in frame B (about B's origin) in frame A (about A's origin).

    Args:
        phi_B: (10,) parameters in B.
        X_AB: 4x4 pose of B in A (metres).

    Returns:
        phi_A (10,). Works for m = 0 too (then only the inertia is rotated), and is linear in phi.
    """
    phi_B = np.asarray(phi_B, dtype=float)
    X_AB = np.asarray(X_AB, dtype=float)
    R = X_AB[:3, :3]
    p = X_AB[:3, 3]
    m = phi_B[0]
    mc_B = phi_B[1:4]
    mc_A = R @ mc_B + m * p
    # I_A = R I_B R^T + shift; the shift from origin B to origin A, written with (m c) so that it
    # stays linear in phi and defined for m = 0:
    #   I_A = R I_B R^T + m(|p|^2 E - p p^T) + (2 (p . Rmc) E - p (Rmc)^T - (Rmc) p^T)
    Rmc = R @ mc_B
    I_A = (
        R @ inertia_matrix(phi_B) @ R.T
        + m * (np.dot(p, p) * np.eye(3) - np.outer(p, p))
        + 2.0 * np.dot(p, Rmc) * np.eye(3)
        - np.outer(p, Rmc)
        - np.outer(Rmc, p)
    )
    phi_A = np.empty(PHI_SIZE)
    phi_A[0] = m
    phi_A[1:4] = mc_A
    phi_A[4:10] = inertia_vector(0.5 * (I_A + I_A.T))
    return phi_A


def phi_from_parts(*phis: np.ndarray) -> np.ndarray:
    """Sum of parameter vectors of bodies rigidly joined (all in the same frame): phi is additive."""
    return np.sum(np.asarray(phis, dtype=float), axis=0)
