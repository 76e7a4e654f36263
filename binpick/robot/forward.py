"""Forward kinematics, Jacobian and tool-frame velocity/acceleration of the arm.

Frames and conventions are those of :mod:`binpick.robot.parameters` (base B, link frames L1..L6,
flange F = L6). A tool frame T is fixed on the flange by ``X_FT`` (identity if omitted: T = F).
Twists and Jacobians stack linear over angular: [v; w], matching the load model's [f; tau].

The chain is evaluated with scalar arithmetic (about ten microseconds for the frames on a desktop
CPU) since numpy's per-call overhead dominates at 3x3 sizes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from binpick.robot.parameters import N_JOINTS, ArmParameters, RX60

__all__ = [
    "joint_axes_at_zero",
    "link_frames",
    "forward_kinematics",
    "geometric_jacobian",
    "tool_twist",
    "tool_acceleration",
    "tool_motion",
    "ToolMotion",
]

G_B_DEFAULT = (0.0, 0.0, -9.81)


def joint_axes_at_zero(params: ArmParameters = RX60) -> tuple[np.ndarray, np.ndarray]:
    """Joint axes and positions in the base frame B at q = 0.

    Returns:
        (axes, positions): (6, 3) unit axes and (6, 3) points on the axes in metres, which are the
        origins of the link frames L1..L6 (all parallel to B at q = 0). Read-only arrays.
    """
    return params.joint_axes_at_zero, params.joint_positions_at_zero_m


def _chain(q, params: ArmParameters):
    """Rotations (6 tuples of 9 floats, row-major) and origins (6 tuples of 3) of L1..L6 in B."""
    P0 = params.joint_positions_at_zero_m
    axes = params.axis_index
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    px = py = pz = 0.0
    prev = (0.0, 0.0, 0.0)
    Rs = []
    ps = []
    for i in range(N_JOINTS):
        zi = P0[i]
        dx, dy, dz = float(zi[0]) - prev[0], float(zi[1]) - prev[1], float(zi[2]) - prev[2]
        prev = (float(zi[0]), float(zi[1]), float(zi[2]))
        # Joint i sits at a fixed offset in link i-1.
        px += r00 * dx + r01 * dy + r02 * dz
        py += r10 * dx + r11 * dy + r12 * dz
        pz += r20 * dx + r21 * dy + r22 * dz
        c = math.cos(q[i])
        s = math.sin(q[i])
        if axes[i] == 2:  # R @ Rz(q): columns 0 and 1 turn
            r00, r01 = c * r00 + s * r01, c * r01 - s * r00
            r10, r11 = c * r10 + s * r11, c * r11 - s * r10
            r20, r21 = c * r20 + s * r21, c * r21 - s * r20
        else:  # R @ Ry(q): columns 2 and 0 turn
            r00, r02 = c * r00 - s * r02, s * r00 + c * r02
            r10, r12 = c * r10 - s * r12, s * r10 + c * r12
            r20, r22 = c * r20 - s * r22, s * r20 + c * r22
        Rs.append((r00, r01, r02, r10, r11, r12, r20, r21, r22))
        ps.append((px, py, pz))
    return Rs, ps


def _pose(R9, p3, out: np.ndarray | None = None) -> np.ndarray:
    X = np.empty((4, 4)) if out is None else out
    X[0, 0], X[0, 1], X[0, 2], X[1, 0], X[1, 1], X[1, 2], X[2, 0], X[2, 1], X[2, 2] = R9
    X[0, 3], X[1, 3], X[2, 3] = p3
    X[3, 0] = X[3, 1] = X[3, 2] = 0.0
    X[3, 3] = 1.0
    return X


def link_frames(q_rad: np.ndarray, params: ArmParameters = RX60) -> list[np.ndarray]:
    """Poses X_BLi (4x4) of the link frames L1..L6 in B for joint angles q_rad (rad).

    L_i's origin lies on joint i's axis; L6 is the flange frame F.
    """
    Rs, ps = _chain(q_rad, params)
    return [_pose(R, p) for R, p in zip(Rs, ps)]


def forward_kinematics(
    q_rad: np.ndarray, params: ArmParameters = RX60, out: np.ndarray | None = None
) -> np.ndarray:
    """Pose X_BF (4x4, metres) of the flange frame F in the base frame B for joint angles q_rad (rad).

    ``out`` may be a preallocated 4x4 array to write into.
    """
    Rs, ps = _chain(q_rad, params)
    return _pose(Rs[-1], ps[-1], out)


def _axes_and_points(q_rad, params: ArmParameters, X_FT):
    """Joint axes Z (6,3), points P (6,3) in B, the tool pose X_BT, from one chain evaluation."""
    Rs, ps = _chain(q_rad, params)
    axes = params.axis_index
    Z = np.empty((N_JOINTS, 3))
    for i in range(N_JOINTS):
        R = Rs[i]
        k = axes[i]
        Z[i, 0], Z[i, 1], Z[i, 2] = R[k], R[3 + k], R[6 + k]
    P = np.array(ps)
    X_BT = _pose(Rs[-1], ps[-1])
    if X_FT is not None:
        X_BT = X_BT @ np.asarray(X_FT, dtype=float)
    return Z, P, X_BT


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n,3) arrays (np.cross is several times slower at this size)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def geometric_jacobian(
    q_rad: np.ndarray,
    params: ArmParameters = RX60,
    X_FT: np.ndarray | None = None,
    in_tool_frame: bool = False,
) -> np.ndarray:
    """Geometric Jacobian (6x6) of a tool frame T fixed on the flange.

    ``J @ qd = [v; w]``: v the velocity of T's origin (m/s), w the angular velocity (rad/s), both
    expressed in B, or in T when ``in_tool_frame``. qd in rad/s.

    Args:
        q_rad: (6,) joint angles, rad.
        params: arm parameters.
        X_FT: 4x4 pose of T in F (metres); None for T = F.
        in_tool_frame: express the twist in T instead of B.
    """
    Z, P, X_BT = _axes_and_points(q_rad, params, X_FT)
    J = np.empty((6, N_JOINTS))
    J[:3] = _cross(Z, X_BT[:3, 3] - P).T
    J[3:] = Z.T
    if in_tool_frame:
        R_TB = X_BT[:3, :3].T
        J[:3] = R_TB @ J[:3]
        J[3:] = R_TB @ J[3:]
    return J


@dataclass(frozen=True)
class ToolMotion:
    """Pose, velocity and acceleration of a tool frame T, what the load model needs, all in T.

    Attributes:
        X_BT: 4x4 pose of T in B (metres).
        v_T: velocity of T's origin, m/s.
        w_T: angular velocity of T, rad/s.
        a_T: linear (classic) acceleration of T's origin, m/s^2.
        alpha_T: angular acceleration of T, rad/s^2.
        g_T: gravity vector expressed in T, m/s^2.
    """

    X_BT: np.ndarray
    v_T: np.ndarray
    w_T: np.ndarray
    a_T: np.ndarray
    alpha_T: np.ndarray
    g_T: np.ndarray


def _motion_in_base(q_rad, qd, qdd, params, X_FT):
    """Twist and acceleration of T's origin in B (exact, via J and dJ/dt)."""
    Z, P, X_BT = _axes_and_points(q_rad, params, X_FT)
    qd = np.asarray(qd, dtype=float)
    p_T = X_BT[:3, 3]
    r = p_T - P  # from each joint point to the tool origin
    zqd = Z * qd[:, None]
    W = np.cumsum(zqd, axis=0)  # angular velocity of links 1..6
    J_lin = _cross(Z, r)
    v_T = qd @ J_lin
    w_T = W[-1]
    if qdd is None:
        return X_BT, v_T, w_T, None, None
    qdd = np.asarray(qdd, dtype=float)
    # Joint point i lies on link i-1: v_P[i] = sum_{k<=i} W[k-1] x (P[k] - P[k-1]), W[-1] = 0.
    W_prev = np.zeros_like(W)
    W_prev[1:] = W[:-1]
    dP = np.diff(P, axis=0, prepend=np.zeros((1, 3)))
    v_P = np.cumsum(_cross(W_prev, dP), axis=0)
    dZ = _cross(W_prev, Z)  # axis i is fixed in link i-1
    dJ_lin = _cross(dZ, r) + _cross(Z, v_T - v_P)
    a_T = qdd @ J_lin + qd @ dJ_lin
    alpha_T = qdd @ Z + qd @ dZ
    return X_BT, v_T, w_T, a_T, alpha_T


def tool_twist(
    q_rad: np.ndarray,
    qd_rad_s: np.ndarray,
    params: ArmParameters = RX60,
    X_FT: np.ndarray | None = None,
) -> np.ndarray:
    """Twist [v_T; w_T] (6,) of tool frame T, expressed in T: velocity of T's origin (m/s) and
    angular velocity (rad/s), for joint angles (rad) and rates (rad/s)."""
    X_BT, v, w, _, _ = _motion_in_base(q_rad, qd_rad_s, None, params, X_FT)
    R_TB = X_BT[:3, :3].T
    return np.concatenate([R_TB @ v, R_TB @ w])


def tool_acceleration(
    q_rad: np.ndarray,
    qd_rad_s: np.ndarray,
    qdd_rad_s2: np.ndarray,
    params: ArmParameters = RX60,
    X_FT: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a_T, w_T, alpha_T) of tool frame T, each (3,) expressed in T.

    a_T is the classic linear acceleration of T's origin (m/s^2, gravity not included), w_T the
    angular velocity (rad/s) and alpha_T the angular acceleration (rad/s^2): the a_S, w_S, alpha_S
    of the load model when T is the sensor frame S.
    """
    X_BT, _, w, a, alpha = _motion_in_base(q_rad, qd_rad_s, qdd_rad_s2, params, X_FT)
    R_TB = X_BT[:3, :3].T
    return R_TB @ a, R_TB @ w, R_TB @ alpha


def tool_motion(
    q_rad: np.ndarray,
    qd_rad_s: np.ndarray,
    qdd_rad_s2: np.ndarray,
    params: ArmParameters = RX60,
    X_FT: np.ndarray | None = None,
    g_B: np.ndarray = G_B_DEFAULT,
) -> ToolMotion:
    """Everything the load model needs for tool frame T in one chain evaluation (see ToolMotion).

    g_B is gravity in the base frame (m/s^2); the default assumes B's z axis points up.
    """
    X_BT, v, w, a, alpha = _motion_in_base(q_rad, qd_rad_s, qdd_rad_s2, params, X_FT)
    R_TB = X_BT[:3, :3].T
    return ToolMotion(
        X_BT=X_BT,
        v_T=R_TB @ v,
        w_T=R_TB @ w,
        a_T=R_TB @ a,
        alpha_T=R_TB @ alpha,
        g_T=R_TB @ np.asarray(g_B, dtype=float),
    )
