"""What the vision algorithm is told about the cell: camera, extrinsics, bin, markers (no ground truth)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.geometry.camera import PinholeCamera
from binpick.geometry.transforms import apply_X, inv_X
from services.vision.algorithm.tool_outline import ToolOutline


@dataclass(frozen=True)
class BinGeometry:
    """The bin's inner rectangle (axis-aligned in W) and floor height, all in metres in W."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float
    floor_z_m: float
    wall_top_z_m: float | None = None  # height of the walls' top in W (None: not told)

    def corners_W(self, z_m: float | None = None) -> np.ndarray:
        """(4, 3) inner corners at height z_m (default: the floor)."""
        z = self.floor_z_m if z_m is None else z_m
        return np.array(
            [[self.x_min_m, self.y_min_m, z], [self.x_max_m, self.y_min_m, z], [self.x_max_m, self.y_max_m, z], [self.x_min_m, self.y_max_m, z]]
        )


@dataclass(frozen=True)
class CellModel:
    """Camera intrinsics, told extrinsics X_WC, bin geometry and marker world coordinates p_W (3, 3) in m;
    tool: the outline of the tool above the jaws (None: the gripper's palm only)."""

    camera: PinholeCamera
    X_WC: np.ndarray
    bin: BinGeometry
    markers_W: np.ndarray | None = None
    tool: ToolOutline | None = None
    marker_radius_m: np.ndarray | None = None  # radii of the markers' top discs (None: the camera's pose is not fitted to them)

    @property
    def X_CW(self) -> np.ndarray:
        return inv_X(self.X_WC)

    def roi_mask(self, factor: int = 1) -> np.ndarray:
        """Pixels (at 1/factor resolution) whose rays meet the bin floor inside the inner rectangle.

        With the camera above the bin, such a ray stays inside the bin's inner walls all the way up,
        so these pixels see only the bin's contents (the walls are visible outside the mask).
        """
        cam = self.camera
        h, w = cam.height // factor, cam.width // factor
        u = np.arange(w) * factor + (factor - 1) / 2.0
        v = np.arange(h) * factor + (factor - 1) / 2.0
        ray_C = np.stack(np.broadcast_arrays(((u - cam.cx) / cam.fx)[None, :], ((v - cam.cy) / cam.fy)[:, None], 1.0), axis=-1)
        R, p = self.X_WC[:3, :3], self.X_WC[:3, 3]
        ray_W = ray_C @ R.T
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self.bin.floor_z_m - p[2]) / ray_W[..., 2]
        x = p[0] + t * ray_W[..., 0]
        y = p[1] + t * ray_W[..., 1]
        b = self.bin
        return (t > 0) & (x > b.x_min_m) & (x < b.x_max_m) & (y > b.y_min_m) & (y < b.y_max_m)

    def inside_bin(self, X_C_m: np.ndarray, Y_C_m: np.ndarray, Z_C_m: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """Which camera-frame points (arrays of one shape, m) lie inside the bin's inner rectangle in
        x-y (W), at least margin_m from its walls: the walls' tops and faces lie outside."""
        R, p = self.X_WC[:3, :3], self.X_WC[:3, 3]
        x = R[0, 0] * X_C_m + R[0, 1] * Y_C_m + R[0, 2] * Z_C_m + p[0]
        y = R[1, 0] * X_C_m + R[1, 1] * Y_C_m + R[1, 2] * Z_C_m + p[1]
        b = self.bin
        return (x > b.x_min_m + margin_m) & (x < b.x_max_m - margin_m) & (y > b.y_min_m + margin_m) & (y < b.y_max_m - margin_m)

    def height_gain(self, factor: int = 1) -> tuple[np.ndarray, float]:
        """(g, h0) such that the height above the bin floor is h0 + depth_m * g per pixel (1/factor res)."""
        cam = self.camera
        h, w = cam.height // factor, cam.width // factor
        un = ((np.arange(w) * factor + (factor - 1) / 2.0 - cam.cx) / cam.fx)[None, :]
        vn = ((np.arange(h) * factor + (factor - 1) / 2.0 - cam.cy) / cam.fy)[:, None]
        R = self.X_WC[:3, :3]
        g = (R[2, 0] * un + R[2, 1] * vn + R[2, 2]).astype(np.float32)
        return g, float(self.X_WC[2, 3] - self.bin.floor_z_m)

    @classmethod
    def from_description(cls, desc) -> "CellModel":
        """From a binpick.cell.cell.CellDescription (the nominal cell the services are told about)."""
        b = desc.bin
        c, half = np.asarray(b.floor_centre_W, dtype=float), 0.5 * np.asarray(b.inner_size_m, dtype=float)
        bin_geometry = BinGeometry(c[0] - half[0], c[0] + half[0], c[1] - half[1], c[1] + half[1], float(c[2]), float(c[2] + b.wall_height_m))
        markers = np.array([m.p_W for m in desc.markers], dtype=float) if desc.markers else None
        radii = np.array([m.radius_m for m in desc.markers], dtype=float) if desc.markers else None
        return cls(desc.camera, np.asarray(desc.X_WC, dtype=float), bin_geometry, markers, ToolOutline.from_cell(desc), radii)

    def project_W(self, p_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(pixels (..., 2), depth z_C (...)) of world points p_W (..., 3)."""
        p_C = apply_X(self.X_CW, p_W)
        return self.camera.project(p_C), p_C[..., 2]
