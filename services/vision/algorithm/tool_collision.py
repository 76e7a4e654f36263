"""Collision of the tool above the jaws with the scene (paper Sec. II-C: "the gripper palm ... a simple
rectangle in the depth map, analysed in the same manner as d_a").

The jaw tips end at depth z_top + d_a; a prism of the tool outline whose bottom is height_m above the
tips has its bottom at depth z_top + d_a - height_m. Any scene point inside the prism's cross-section
and nearer to the camera than that bottom collides.
"""

from __future__ import annotations

import numpy as np

from services.vision.algorithm.tool_outline import ToolOutline


def tool_clearance(X_m: np.ndarray, Y_m: np.ndarray, depth_m: np.ndarray, outline: ToolOutline, centre_m: tuple[float, float],
                   phi_C_rad: float, z_top_m: float, d_a_m: float, pad_m: float = 0.0) -> tuple[float, str]:
    """(smallest clearance in m, name of the prism that has it) of the tool with x_G at angle phi_C_rad
    in the camera's x-y plane (y_G = z_C x x_G), centred at centre_m, jaw tips at depth z_top + d_a.

    X_m, Y_m, depth_m: scene points (camera frame, m; any shape). Each cross-section is grown by pad_m
    on every side. Negative clearance = collision; +inf when no point lies under any prism.
    """
    dx = X_m - np.float32(centre_m[0])
    dy = Y_m - np.float32(centre_m[1])
    c, s = np.float32(np.cos(phi_C_rad)), np.float32(np.sin(phi_C_rad))
    x_G = dx * c + dy * s
    y_G = dy * c - dx * s
    tips = z_top_m + d_a_m
    best, name = np.inf, ""
    for prism in outline.prisms:
        under = prism.contains(x_G, y_G, pad_m)
        if not under.any():
            continue
        clearance = float(depth_m[under].min()) - (tips - prism.height_m)
        if clearance < best:
            best, name = clearance, prism.name
    return best, name


def tool_descent(X_m: np.ndarray, Y_m: np.ndarray, depth_m: np.ndarray, outline: ToolOutline, centre_m: tuple[float, float],
                 phi_C_rad: float, turns_rad: tuple[float, ...], z_top_m: float, d_a_m: float, pad_m: float) -> tuple[float, float, str]:
    """(descent in m, turn in rad, name of the prism that limits it): the jaw tips' descent below z_top
    once the tool is clear. A tool part that would touch something at d_a stops the descent that much
    earlier (the clearance falls one for one with d_a): d_a shrinks instead of the pose being refused.
    turns_rad: the jaws' symmetric equivalents the tool may take (its outline need not share their
    symmetry, e.g. the IMU on one side), the first clear one, else the one that descends deepest."""
    d_best, turn_best, hit = -np.inf, 0.0, ""
    for turn in turns_rad:
        gap, hit_k = tool_clearance(X_m, Y_m, depth_m, outline, centre_m, phi_C_rad + turn, z_top_m, d_a_m, pad_m)
        d_k = d_a_m + min(gap, 0.0)
        if d_k > d_best:
            d_best, turn_best, hit = d_k, turn, hit_k
        if gap >= 0.0:
            break
    return d_best, turn_best, hit


def collision_reason(descent_m: float, hit: str, contact_level_m: float, epsilon_p_m: float, min_overlap_m: float, outer: bool) -> str:
    """Why a descent the tool limits fails ("" when it passes), naming the tool part it hit."""
    name = "palm" if hit in ("palm", "housing") else hit
    if descent_m <= epsilon_p_m:
        return f"{name} collision"
    if outer and descent_m - contact_level_m < min_overlap_m:
        return f"{name} collision: jaw tips reach {(descent_m - contact_level_m) * 1000:.1f} mm below the contact level"
    return ""
