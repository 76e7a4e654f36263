"""Gripper footprints of a pose as polygons in W and in the image (for debug overlays)."""

from __future__ import annotations

import numpy as np

from binpick.cell.gripper import GripperGeometry
from binpick.geometry.transforms import apply_X
from services.vision.algorithm.cell_model import CellModel
from services.vision.algorithm.result import GripperPose


def footprint_polygons_W(pose: GripperPose, gripper: GripperGeometry) -> dict[str, np.ndarray]:
    """(4, 3) corners in W: each open jaw at the tip depth (z_G = d_a) and the palm above it."""
    out = {}
    r0, r1, hw = gripper.gap_max_m / 2.0, gripper.gap_max_m / 2.0 + gripper.jaw_thickness_m, gripper.jaw_width_m / 2.0
    for i, a_deg in enumerate(gripper.jaw_angles_deg):
        a = np.deg2rad(a_deg)
        c, s = np.cos(a), np.sin(a)
        local = np.array([[r0, -hw], [r1, -hw], [r1, hw], [r0, hw]])
        xy = local @ np.array([[c, s], [-s, c]])
        p_G = np.column_stack([xy, np.full(4, pose.d_a_m)])
        out[f"jaw{i}"] = apply_X(pose.X_WG, p_G)
    px, py = gripper.palm_x_m / 2.0, gripper.palm_y_m / 2.0
    palm_G = np.array([[-px, -py, 0.0], [px, -py, 0.0], [px, py, 0.0], [-px, py, 0.0]])
    palm_G[:, 2] = pose.d_a_m - gripper.finger_length_m
    out["palm"] = apply_X(pose.X_WG, palm_G)
    return out


def footprint_polygons_px(pose: GripperPose, gripper: GripperGeometry, cell: CellModel) -> dict[str, np.ndarray]:
    """(4, 2) pixel corners (u, v) of the footprints of footprint_polygons_W."""
    return {k: cell.project_W(v)[0] for k, v in footprint_polygons_W(pose, gripper).items()}
