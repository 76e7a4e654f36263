"""Forward kinematics, Jacobian and tool-frame velocity/acceleration of the arm.

Frames and conventions are those of :mod:`binpick.robot.parameters` (base B, link frames L1..L6,
flange F = L6). A tool frame T is fixed on the flange by ``X_FT`` (identity if omitted: T = F).
Twists and Jacobians stack linear over angular: [v; w], matching the load model's [f; tau].

The chain and the velocity/acceleration recursion run in scalar Python arithmetic: numpy's per-call
overhead dominates at 3x3 sizes (see bench/kinematics.py for the timings).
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
    offsets = params.joint_offsets_m
    axes = params.axis_index
    q = q.tolist() if isinstance(q, np.ndarray) else q
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    px = py = pz = 0.0
    Rs = []
    ps = []
    for i in range(N_JOINTS):
        dx, dy, dz = offsets[i]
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


def _cross3(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _tool_frame(Rs, ps, X_FT):
    """R_BT (9-tuple, row-major) and p_BT (3-tuple) from the flange frame and X_FT."""
    R, p = Rs[-1], ps[-1]
    if X_FT is None:
        return R, p
    X = np.asarray(X_FT, dtype=float)
    f = X[:3, 3]
    fx, fy, fz = float(f[0]), float(f[1]), float(f[2])
    p_T = (
        p[0] + R[0] * fx + R[1] * fy + R[2] * fz,
        p[1] + R[3] * fx + R[4] * fy + R[5] * fz,
        p[2] + R[6] * fx + R[7] * fy + R[8] * fz,
    )
    R_T = tuple((np.array(R).reshape(3, 3) @ X[:3, :3]).ravel().tolist())
    return R_T, p_T


def _axes(Rs, params: ArmParameters):
    """Joint axes in B: column axis_index[i] of R_BLi."""
    return [(R[k], R[3 + k], R[6 + k]) for R, k in zip(Rs, params.axis_index)]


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
    Rs, ps = _chain(q_rad, params)
    R_T, p_T = _tool_frame(Rs, ps, X_FT)
    J = _jacobian_at(Rs, ps, p_T, params)
    if in_tool_frame:
        R_TB = np.array(R_T).reshape(3, 3).T
        J[:3] = R_TB @ J[:3]
        J[3:] = R_TB @ J[3:]
    return J


def _jacobian_at(Rs, ps, p_T, params: ArmParameters) -> np.ndarray:
    """Geometric Jacobian (6x6, in B) of the point p_T moving with the flange, from the chain."""
    cols = [_cross3(z, (p_T[0] - p[0], p_T[1] - p[1], p_T[2] - p[2])) + z for z, p in zip(_axes(Rs, params), ps)]
    return np.array(cols).T


def pose_and_jacobian(q_rad: np.ndarray, params: ArmParameters = RX60) -> tuple[np.ndarray, np.ndarray]:
    """The flange pose X_BF and its geometric Jacobian in B (as :func:`forward_kinematics` and
    :func:`geometric_jacobian` with T = F) from one pass along the chain."""
    Rs, ps = _chain(q_rad, params)
    return _pose(Rs[-1], ps[-1]), _jacobian_at(Rs, ps, ps[-1], params)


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
    """Pose of T, and the velocity/acceleration of T's origin and T's rotation in B.

    Outward recursion over the joint points (each fixed on the preceding link); exact.
    Returns (R_BT 9-tuple, p_BT, v, w, a, alpha); a and alpha are None if qdd is None.
    """
    Rs, ps = _chain(q_rad, params)
    R_T, p_T = _tool_frame(Rs, ps, X_FT)
    Z = _axes(Rs, params)
    want_acc = qdd is not None
    qd = np.asarray(qd, dtype=float).tolist()
    if want_acc:
        qdd = np.asarray(qdd, dtype=float).tolist()
    w = al = v = a = (0.0, 0.0, 0.0)
    prev = (0.0, 0.0, 0.0)  # joint 1's point is fixed at the base origin
    for i in range(N_JOINTS + 1):
        p = ps[i] if i < N_JOINTS else p_T
        d = (p[0] - prev[0], p[1] - prev[1], p[2] - prev[2])
        prev = p
        # Carry velocity (and acceleration) of the point from the previous joint point to p.
        wd = _cross3(w, d)
        v = (v[0] + wd[0], v[1] + wd[1], v[2] + wd[2])
        if want_acc:
            t1 = _cross3(al, d)
            t2 = _cross3(w, wd)
            a = (a[0] + t1[0] + t2[0], a[1] + t1[1] + t2[1], a[2] + t1[2] + t2[2])
        if i == N_JOINTS:
            break
        z = Z[i]
        qdi = qd[i]
        if want_acc:
            wz = _cross3(w, z)
            qddi = qdd[i]
            al = (
                al[0] + z[0] * qddi + wz[0] * qdi,
                al[1] + z[1] * qddi + wz[1] * qdi,
                al[2] + z[2] * qddi + wz[2] * qdi,
            )
        w = (w[0] + z[0] * qdi, w[1] + z[1] * qdi, w[2] + z[2] * qdi)
    if not want_acc:
        a = al = None
    return R_T, p_T, v, w, a, al


def _in_tool(R_T, vec) -> np.ndarray:
    """R_BT^T @ vec for a row-major 9-tuple rotation."""
    x, y, z = vec
    return np.array(
        (
            R_T[0] * x + R_T[3] * y + R_T[6] * z,
            R_T[1] * x + R_T[4] * y + R_T[7] * z,
            R_T[2] * x + R_T[5] * y + R_T[8] * z,
        )
    )


def tool_twist(
    q_rad: np.ndarray,
    qd_rad_s: np.ndarray,
    params: ArmParameters = RX60,
    X_FT: np.ndarray | None = None,
) -> np.ndarray:
    """Twist [v_T; w_T] (6,) of tool frame T, expressed in T: velocity of T's origin (m/s) and
    angular velocity (rad/s), for joint angles (rad) and rates (rad/s)."""
    R_T, _, v, w, _, _ = _motion_in_base(q_rad, qd_rad_s, None, params, X_FT)
    return np.concatenate([_in_tool(R_T, v), _in_tool(R_T, w)])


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
    R_T, _, _, w, a, alpha = _motion_in_base(q_rad, qd_rad_s, qdd_rad_s2, params, X_FT)
    return _in_tool(R_T, a), _in_tool(R_T, w), _in_tool(R_T, alpha)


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
    R_T, p_T, v, w, a, alpha = _motion_in_base(q_rad, qd_rad_s, qdd_rad_s2, params, X_FT)
    return ToolMotion(
        X_BT=_pose(R_T, p_T),
        v_T=_in_tool(R_T, v),
        w_T=_in_tool(R_T, w),
        a_T=_in_tool(R_T, a),
        alpha_T=_in_tool(R_T, alpha),
        g_T=_in_tool(R_T, tuple(float(x) for x in g_B)),
    )
