"""Gravity torques of the arm: the static torque gravity exerts about each joint axis.

For joint i with axis z_i through the point p_i (both in B), gravity acting on every body outboard
of joint i (links i..6 and the tool on the flange) exerts

    tau_i = z_i . sum_{j >= i} (c_j - p_i) x (m_j g_B) = z_i . ((S_i - M_i p_i) x g_B),

with M_i the outboard mass and S_i = sum_{j >= i} m_j c_j its first moment in B. One backward sum
over the chain, so only each body's mass and first moment enter (a symmetric jaw pair's gap does
not). tau is the generalised gravity force: MuJoCo's ``-qfrc_bias`` of the arm at rest; a drive
holding the arm still supplies ``-tau``.

Scalar Python arithmetic as in :mod:`binpick.robot.forward` (it runs inside every IK call).
"""

from __future__ import annotations

import numpy as np

from binpick.robot.forward import G_B_DEFAULT, _chain
from binpick.robot.parameters import N_JOINTS, RX60, ArmParameters

__all__ = ["gravity_torques"]


def gravity_torques(
    q_rad: np.ndarray,
    params: ArmParameters = RX60,
    phi_tool_F: np.ndarray | None = None,
    g_B: tuple[float, float, float] | np.ndarray = G_B_DEFAULT,
) -> np.ndarray:
    """Torques (6,) in N m that gravity exerts about the joint axes at link angles q_rad (rad).

    Args:
        q_rad: (6,) link-side joint angles, rad (where the links are, not what the motors read).
        params: arm parameters with link mass data (``params.links``); an arm without it has only
            the tool's torques.
        phi_tool_F: inertial parameters (10,) or (m, m c) (4,) of everything fixed on the flange, in
            the flange frame F about F's origin (kg, kg m); only mass and first moment are used.
            None: no tool.
        g_B: gravity in the base frame, m/s^2 (default: B's z axis up).

    Returns:
        tau (6,), N m: right-handed about each joint's axis; the joint-i spring of a flexible arm
        turns the link by tau_i / k_i beyond its motor.
    """
    Rs, ps = _chain(q_rad, params)
    moments = list(params.link_mass_moments) or [(0.0, 0.0, 0.0, 0.0)] * N_JOINTS
    if phi_tool_F is not None:
        m, mx, my, mz = (float(x) for x in phi_tool_F[:4])
        l6 = moments[-1]
        moments[-1] = (l6[0] + m, l6[1] + mx, l6[2] + my, l6[3] + mz)
    gx, gy, gz = (float(x) for x in g_B)
    axes = params.axis_index
    tau = [0.0] * N_JOINTS
    M = Sx = Sy = Sz = 0.0
    for i in range(N_JOINTS - 1, -1, -1):
        R = Rs[i]
        px, py, pz = ps[i]
        m, mx, my, mz = moments[i]
        # m c in B = m p_i + R_BLi (m c)_Li
        M += m
        Sx += m * px + R[0] * mx + R[1] * my + R[2] * mz
        Sy += m * py + R[3] * mx + R[4] * my + R[5] * mz
        Sz += m * pz + R[6] * mx + R[7] * my + R[8] * mz
        rx, ry, rz = Sx - M * px, Sy - M * py, Sz - M * pz
        k = axes[i]
        tau[i] = R[k] * (ry * gz - rz * gy) + R[3 + k] * (rz * gx - rx * gz) + R[6 + k] * (rx * gy - ry * gx)
    return np.array(tau)
