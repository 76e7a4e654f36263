"""Pinhole camera model in the optical convention (x right, y down, z forward; depth = z_C in m).

Pixel (u, v) = (column, row); integer coordinates are pixel centres, so the image centre of a
640x480 sensor is (319.5, 239.5).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics of an undistorted pinhole camera (focal lengths and principal point in pixels)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    _rays: dict = field(default_factory=dict, init=False, repr=False, compare=False, hash=False)

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, vfov_deg: float) -> "PinholeCamera":
        """Intrinsics from the full horizontal and vertical fields of view (deg), centred principal point."""
        fx = (width / 2.0) / np.tan(np.deg2rad(hfov_deg) / 2.0)
        fy = (height / 2.0) / np.tan(np.deg2rad(vfov_deg) / 2.0)
        return cls(width, height, float(fx), float(fy), (width - 1) / 2.0, (height - 1) / 2.0)

    @classmethod
    def kinect_v1(cls) -> "PinholeCamera":
        """The Kinect v1 depth camera: 640x480, 57 x 43 deg."""
        return cls.from_fov(640, 480, 57.0, 43.0)

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape (rows, columns)."""
        return (self.height, self.width)

    @property
    def K(self) -> np.ndarray:
        """3x3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, p_C: np.ndarray) -> np.ndarray:
        """Points (..., 3) in C (m) -> pixel coordinates (..., 2) as (u, v)."""
        p_C = np.asarray(p_C, dtype=float)
        z = p_C[..., 2]
        return np.stack([self.fx * p_C[..., 0] / z + self.cx, self.fy * p_C[..., 1] / z + self.cy], axis=-1)

    def unproject(self, uv: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
        """Pixel coordinates (..., 2) and depth z_C (...) in m -> points (..., 3) in C (m)."""
        uv = np.asarray(uv, dtype=float)
        z = np.asarray(depth_m, dtype=float)
        x = (uv[..., 0] - self.cx) / self.fx * z
        y = (uv[..., 1] - self.cy) / self.fy * z
        return np.stack(np.broadcast_arrays(x, y, z), axis=-1)

    def rays_C(self) -> np.ndarray:
        """(H, W, 3) float64 per-pixel rays in C scaled so that z = 1: p_C = depth_m * ray (cached)."""
        if "rays" not in self._rays:
            u = (np.arange(self.width) - self.cx) / self.fx
            v = (np.arange(self.height) - self.cy) / self.fy
            rays = np.empty((self.height, self.width, 3))
            rays[..., 0] = u[None, :]
            rays[..., 1] = v[:, None]
            rays[..., 2] = 1.0
            rays.setflags(write=False)
            self._rays["rays"] = rays
        return self._rays["rays"]

    def depth_to_points_C(self, depth_m: np.ndarray) -> np.ndarray:
        """Depth image (H, W) in m -> points (H, W, 3) in C (m)."""
        return self.rays_C() * np.asarray(depth_m, dtype=float)[..., None]

    def pixel_scale_m(self, depth_m: float) -> float:
        """Metres per pixel at depth depth_m (intercept theorem), the mean of the x and y scales."""
        return float(depth_m) * 0.5 * (1.0 / self.fx + 1.0 / self.fy)

    def in_image(self, uv: np.ndarray, margin_px: float = 0.0) -> np.ndarray:
        """Boolean mask of pixel coordinates (..., 2) inside the image (with a margin in pixels)."""
        uv = np.asarray(uv, dtype=float)
        return (
            (uv[..., 0] >= -0.5 + margin_px)
            & (uv[..., 0] <= self.width - 0.5 - margin_px)
            & (uv[..., 1] >= -0.5 + margin_px)
            & (uv[..., 1] <= self.height - 0.5 - margin_px)
        )
