"""Static deflection of an arm with flexible joints: motor angles versus link angles.

Each joint is a motor (the encoder reads its angle q_m) in series with a torsional spring of
stiffness k to the link. At rest the spring carries the gravity torque tau(q) of everything outboard
(:func:`binpick.robot.gravity.gravity_torques`, a function of where the links are), so

    q_link = q_m + delta(q_link),    delta(q) = tau(q) / k.

From link to motor angles this is explicit: q_m = q_link - delta(q_link), what to command so the
deflected arm lands at q_link. From motor to link angles it is a fixed point, solved by iteration
q <- q_m + delta(q); the map contracts by |d tau/d q| / k, about 0.01 for the RX60 (the shoulder
carries about 60 N m/rad of gravity stiffness against 5400 N m/rad), so each iteration gains two
digits and three leave under 1e-7 rad of a 1e-2 rad deflection.
"""

from __future__ import annotations

import numpy as np

from binpick.robot.forward import G_B_DEFAULT
from binpick.robot.gravity import gravity_torques
from binpick.robot.parameters import RX60, ArmParameters

__all__ = ["joint_deflection", "motor_angles", "link_angles"]


def _stiffness(params: ArmParameters) -> np.ndarray:
    k = params.joint_stiffness_nm_per_rad
    if not k:
        raise ValueError(f"arm {params.name!r} has no joint stiffness (a rigid arm has no deflection)")
    return np.asarray(k, dtype=float)


def joint_deflection(
    q_link_rad: np.ndarray,
    params: ArmParameters = RX60,
    phi_tool_F: np.ndarray | None = None,
    g_B: tuple[float, float, float] | np.ndarray = G_B_DEFAULT,
) -> np.ndarray:
    """Static deflection delta = tau / k (6,), rad, of each link beyond its motor at link angles q_link_rad.

    phi_tool_F: the flange load as in :func:`gravity_torques` (mass and first moment in F)."""
    return gravity_torques(q_link_rad, params, phi_tool_F, g_B) / _stiffness(params)


def motor_angles(
    q_link_rad: np.ndarray,
    params: ArmParameters = RX60,
    phi_tool_F: np.ndarray | None = None,
    g_B: tuple[float, float, float] | np.ndarray = G_B_DEFAULT,
) -> np.ndarray:
    """Motor angles (6,), rad, that hold the links at q_link_rad against gravity (exact, no iteration)."""
    q = np.asarray(q_link_rad, dtype=float)
    return q - joint_deflection(q, params, phi_tool_F, g_B)


def link_angles(
    q_motor_rad: np.ndarray,
    params: ArmParameters = RX60,
    phi_tool_F: np.ndarray | None = None,
    g_B: tuple[float, float, float] | np.ndarray = G_B_DEFAULT,
    iterations: int = 3,
) -> np.ndarray:
    """Link angles (6,), rad, of the arm at rest with its motors at q_motor_rad (fixed-point iteration)."""
    q_m = np.asarray(q_motor_rad, dtype=float)
    k = _stiffness(params)
    q = q_m
    for _ in range(iterations):
        q = q_m + gravity_torques(q, params, phi_tool_F, g_B) / k
    return q
