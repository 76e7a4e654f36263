"""Online depth calibration from three markers at known world coordinates (paper Sec. II-A).

The Kinect v1's thermal drift shifts its disparity, i.e. its inverse depth, nearly as an affine
function of the image coordinates. With three markers we solve exactly for

    1 / z_true = 1 / z_meas + a + b * un + c * vn,     un = (u - cx) / fx,  vn = (v - cy) / fy,

from each marker's measured depth (median of the valid averaged depth in a small window around its
predicted pixel) against the depth its known position p_W predicts through the told extrinsics. The
correction also absorbs a depth offset in those extrinsics, which is what we want: poses then agree
with the markers. With fewer than three usable markers only the offset a is estimated.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from binpick.geometry.camera import PinholeCamera
from services.vision.algorithm.cell_model import CellModel
from services.vision.algorithm.frames import AveragedDepth
from services.vision.algorithm.order_stats import median


@dataclass(frozen=True)
class DepthCorrection:
    """Inverse-depth correction plane (a in 1/m, b and c in 1/m per unit normalised coordinate)."""

    a: float = 0.0
    b: float = 0.0
    c: float = 0.0
    status: str = "none"  # "three markers", "offset only", "none"
    marker_pixels: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    measured_depth_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    expected_depth_m: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def inv_depth_offset(self, camera: PinholeCamera, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """a + b un + c vn at pixel coordinates u, v (1/m)."""
        return self.a + self.b * (np.asarray(u) - camera.cx) / camera.fx + self.c * (np.asarray(v) - camera.cy) / camera.fy

    def apply(self, camera: PinholeCamera, depth_m: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Corrected depth (m) of measured depth_m at pixel coordinates u, v (broadcast; 0 stays 0)."""
        if self.status == "none":
            return depth_m
        k = self.inv_depth_offset(camera, u, v)
        out = depth_m / (1.0 + depth_m * k)
        return np.where(depth_m > 0, out, 0.0).astype(np.asarray(depth_m).dtype)


def measure_marker_depths(avg: AveragedDepth, cell: CellModel, window_px: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pixels (M, 2), measured depth (M,) in m or NaN, expected depth (M,) in m) of the cell's markers."""
    if cell.markers_W is None or len(cell.markers_W) == 0:
        return np.zeros((0, 2)), np.zeros(0), np.zeros(0)
    uv, z_exp = cell.project_W(np.asarray(cell.markers_W, dtype=float))
    h, w = avg.shape
    meas = np.full(len(uv), np.nan)
    for i, (u, v) in enumerate(uv):
        c, r = int(round(u)), int(round(v))
        if not (0 <= c < w and 0 <= r < h):
            continue
        rows = slice(max(r - window_px, 0), min(r + window_px + 1, h))
        cols = slice(max(c - window_px, 0), min(c + window_px + 1, w))
        d, valid = avg.depth_m(rows, cols)
        if valid.sum() >= max(3, valid.size // 4):
            meas[i] = median(d[valid])
    return uv, meas, z_exp


def estimate_depth_correction(avg: AveragedDepth, cell: CellModel, window_px: int = 3, max_error_m: float = 0.02) -> DepthCorrection:
    """Fit the inverse-depth correction to the markers visible in the averaged depth.

    A marker measured more than max_error_m from its expected depth is not seen (the arm, or a part
    it carries, is in front of it): the drift and the extrinsics' error are millimetres, and one
    occluded marker in an exact three-marker fit would tilt every depth by centimetres."""
    uv, meas, z_exp = measure_marker_depths(avg, cell, window_px)
    ok = np.isfinite(meas) & (meas > 0) & (np.abs(meas - z_exp) <= max_error_m)
    cam = cell.camera
    if ok.sum() == 0:
        return DepthCorrection(status="none", marker_pixels=uv, measured_depth_m=meas, expected_depth_m=z_exp)
    rhs = 1.0 / z_exp[ok] - 1.0 / meas[ok]
    A = np.stack([np.ones(ok.sum()), (uv[ok, 0] - cam.cx) / cam.fx, (uv[ok, 1] - cam.cy) / cam.fy], axis=1)
    if ok.sum() >= 3:
        # exact for three markers (least squares for more), unless they are nearly collinear in the image
        AtA = A.T @ A
        if np.linalg.det(AtA) > 1e-8 * np.trace(AtA) ** 3:
            coef = np.linalg.solve(AtA, A.T @ rhs)
            return DepthCorrection(float(coef[0]), float(coef[1]), float(coef[2]), "three markers", uv, meas, z_exp)
    return DepthCorrection(float(rhs.mean()), 0.0, 0.0, "offset only", uv, meas, z_exp)
