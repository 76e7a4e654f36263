"""Whether the arm is out of the Kinect's view of the bin, so a fresh depth frame shows the parts
unoccluded (paper Fig. 6: "another image may be acquired as soon as the manipulator is out of the
sensor view")."""
from __future__ import annotations

import numpy as np

from binpick.geometry.transforms import inv_X
from services.estimation.arm import ArmModel


class CameraView:
    def __init__(self, arm: ArmModel, margin_m: float = 0.04):
        cell = arm.cell
        self.arm = arm
        self.X_CW = inv_X(cell.X_WC)
        cam = cell.camera
        self.camera = cam
        # The bin's opening and the calibration markers, grown by a margin, as one pixel rectangle:
        # arm points projecting into it occlude parts or a marker (and a marker hidden from the
        # camera would spoil the depth calibration of the frame).
        c = cell.bin.floor_centre_W
        half = 0.5 * cell.bin.inner_size_m + cell.bin.wall_thickness_m + margin_m
        top = c[2] + cell.bin.wall_height_m
        corners = [[c[0] + sx * half[0], c[1] + sy * half[1], z] for sx in (-1, 1) for sy in (-1, 1) for z in (c[2], top)]
        for marker in cell.markers:
            r = marker.radius_m + margin_m
            corners += [[marker.p_W[0] + sx * r, marker.p_W[1] + sy * r, marker.p_W[2]] for sx in (-1, 1) for sy in (-1, 1)]
        uv = self._project(np.array(corners))
        self.u_range = (uv[:, 0].min(), uv[:, 0].max())
        self.v_range = (uv[:, 1].min(), uv[:, 1].max())
        self.floor_z_W = c[2]

    def _project(self, p_W: np.ndarray) -> np.ndarray:
        return self.camera.project(p_W @ self.X_CW[:3, :3].T + self.X_CW[:3, 3])

    def arm_occludes_bin(self, q_rad: np.ndarray) -> bool:
        pts = self.arm.body_points_W(q_rad)
        pts = pts[pts[:, 2] > self.floor_z_W]
        if pts.size == 0:
            return False
        uv = self._project(pts)
        inside = (uv[:, 0] >= self.u_range[0]) & (uv[:, 0] <= self.u_range[1]) & (uv[:, 1] >= self.v_range[0]) & (uv[:, 1] <= self.v_range[1])
        return bool(inside.any())
