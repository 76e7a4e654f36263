"""Palm collision: the palm rectangle sits finger_length above the jaw tips (paper Sec. II-C)."""

from __future__ import annotations

import numpy as np

from binpick.cell.gripper import GripperGeometry
from services.vision.algorithm.patch import LocalPatch


def palm_footprint(patch: LocalPatch, centre_m: tuple[float, float], phi_C_rad: float, gripper: GripperGeometry, pad_m: float = 0.0) -> np.ndarray:
    """(h, w) bool: pixels whose points lie under the palm rectangle (x along the closing direction),
    the rectangle grown by pad_m on every side."""
    dx = patch.X_m - np.float32(centre_m[0])
    dy = patch.Y_m - np.float32(centre_m[1])
    c, s = np.float32(np.cos(phi_C_rad)), np.float32(np.sin(phi_C_rad))
    x = dx * c + dy * s
    y = -dx * s + dy * c
    return (np.abs(x) <= np.float32(gripper.palm_x_m / 2.0 + pad_m)) & (np.abs(y) <= np.float32(gripper.palm_y_m / 2.0 + pad_m))


def palm_collides(patch: LocalPatch, footprint: np.ndarray, z_top_m: float, d_a_m: float, gripper: GripperGeometry) -> tuple[bool, float]:
    """(collides, clearance in m) for jaw tips at depth z_top + d_a: the palm bottom is finger_length higher.

    clearance = smallest depth under the palm minus the palm bottom's depth; negative = collision.
    """
    if not footprint.any():
        return True, -np.inf
    palm_bottom = z_top_m + d_a_m - gripper.finger_length_m
    clearance = float(patch.depth_m[footprint].min()) - palm_bottom
    return clearance < 0.0, clearance
