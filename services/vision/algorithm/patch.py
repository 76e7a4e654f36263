"""A full-resolution local patch around a hypothesis, as metric points in the camera frame.

The approach direction is the optical axis z_C, so a gripper part is a prism along z_C and a pixel
collides with it when its point (X_C, Y_C) lies inside the prism's cross-section and its depth is
smaller than the part's depth. Invalid pixels get a conservative depth: Kinect shadows lie on the
projector's side of an occluding edge, and a pixel k columns into the shadow of an edge with
disparity d_e can only see a surface deeper than f b / (d_e - k) (the projector ray grazing the
edge); pixels with no such bound take the smallest depth in the patch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.vision.algorithm.calibration import DepthCorrection
from services.vision.algorithm.cell_model import CellModel
from services.vision.algorithm.frames import AveragedDepth


@dataclass(frozen=True)
class LocalPatch:
    """Patch rows r0.. and columns c0.. of the full-resolution image (all arrays (h, w))."""

    r0: int
    c0: int
    depth_m: np.ndarray  # corrected depth, invalid pixels filled conservatively
    valid: np.ndarray  # measured (not filled)
    X_m: np.ndarray  # camera-frame x of each pixel's point (m)
    Y_m: np.ndarray  # camera-frame y (m)
    height_m: np.ndarray  # height above the bin floor (m), from the filled depth

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth_m.shape


def fill_shadows(depth_m: np.ndarray, valid: np.ndarray, fb_px_m: float, projector_side: int) -> np.ndarray:
    """Depth with invalid pixels replaced by the projector-ray bound (see module doc), per row."""
    h, w = depth_m.shape
    if valid.all():
        return depth_m
    near = float(depth_m[valid].min()) if valid.any() else 0.0
    cols = np.arange(w)[None, :]
    if projector_side >= 0:  # occluders lie to the right (+u)
        idx = np.where(valid, cols, w)
        nxt = np.minimum.accumulate(idx[:, ::-1], axis=1)[:, ::-1]
        k = nxt - cols
        has = nxt < w
    else:
        idx = np.where(valid, cols, -1)
        nxt = np.maximum.accumulate(idx, axis=1)
        k = cols - nxt
        has = nxt >= 0
    z_e = np.take_along_axis(depth_m, np.clip(nxt, 0, w - 1), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        den = fb_px_m / z_e - k
        bound = np.where(has & (den > 0), fb_px_m / den, np.inf)
    bound = np.where(has, bound, near)
    far = float(depth_m[valid].max()) if valid.any() else near
    bound = np.minimum(bound, max(far, near))
    return np.where(valid, depth_m, bound).astype(np.float32)


def extract_patch(
    avg: AveragedDepth,
    cell: CellModel,
    correction: DepthCorrection,
    rows: tuple[int, int],
    cols: tuple[int, int],
    fb_px_m: float,
    projector_side: int,
) -> LocalPatch:
    """The patch rows[0]:rows[1], cols[0]:cols[1] (clipped to the image by the caller)."""
    cam = cell.camera
    r0, r1 = rows
    c0, c1 = cols
    depth, valid = avg.depth_m(slice(r0, r1), slice(c0, c1))
    u = np.arange(c0, c1, dtype=np.float32)[None, :]
    v = np.arange(r0, r1, dtype=np.float32)[:, None]
    depth = correction.apply(cam, depth, u, v).astype(np.float32)
    filled = fill_shadows(depth, valid, fb_px_m, projector_side)
    un = (u - np.float32(cam.cx)) / np.float32(cam.fx)
    vn = (v - np.float32(cam.cy)) / np.float32(cam.fy)
    X = un * filled
    Y = vn * filled
    R = cell.X_WC[:3, :3]
    height = np.float32(cell.X_WC[2, 3] - cell.bin.floor_z_m) + filled * (np.float32(R[2, 0]) * un + np.float32(R[2, 1]) * vn + np.float32(R[2, 2]))
    return LocalPatch(r0, c0, filled, valid, X, Y, height.astype(np.float32))


def nearest_depth_m(cell: CellModel, m_d: float) -> float:
    """Smallest depth any relevant point can have (m): M_d, or the bin walls' top if nearer."""
    z = m_d
    if cell.bin.wall_top_z_m is not None:
        z = min(z, float(cell.X_WC[2, 3] - cell.bin.wall_top_z_m))
    return z - 0.005


def _box_pixels(camera, x_m: float, y_m: float, half_m: float, z_near_m: float, z_far_m: float) -> np.ndarray:
    """(8, 2) pixels of the box of half size half_m around (x_m, y_m) (camera x-y) between two depths."""
    corners = np.array([[x_m + sx * half_m, y_m + sy * half_m, z] for sx in (-1, 1) for sy in (-1, 1) for z in (z_near_m, z_far_m)])
    return camera.project(corners)


def patch_box(camera, u: float, v: float, depth0_m: float, half_m: float, z_near_m: float, z_far_m: float
              ) -> tuple[tuple[int, int], tuple[int, int], bool]:
    """(rows, cols, inside): the pixel box holding every point within half_m (x-y) of the ray through
    (u, v) at depth0_m, between depths z_near_m and z_far_m, clipped to the image; inside: no clipping."""
    x0, y0 = (u - camera.cx) / camera.fx * depth0_m, (v - camera.cy) / camera.fy * depth0_m
    uv = _box_pixels(camera, x0, y0, half_m, z_near_m, z_far_m)
    c0, c1 = int(np.floor(uv[:, 0].min())) - 1, int(np.ceil(uv[:, 0].max())) + 2
    r0, r1 = int(np.floor(uv[:, 1].min())) - 1, int(np.ceil(uv[:, 1].max())) + 2
    inside = c0 >= 0 and r0 >= 0 and c1 <= camera.width and r1 <= camera.height
    return (max(r0, 0), min(r1, camera.height)), (max(c0, 0), min(c1, camera.width)), inside


def patch_sees(patch: LocalPatch, camera, centre_m: tuple[float, float], half_m: float, z_near_m: float, z_far_m: float) -> bool:
    """True if every point within half_m (x-y) of centre_m, between depths z_near_m and z_far_m, is
    seen by a pixel of the patch (a footprint test on the patch is then complete)."""
    uv = _box_pixels(camera, centre_m[0], centre_m[1], half_m, z_near_m, z_far_m)
    h, w = patch.shape
    return bool(uv[:, 0].min() >= patch.c0 and uv[:, 0].max() <= patch.c0 + w - 1
                and uv[:, 1].min() >= patch.r0 and uv[:, 1].max() <= patch.r0 + h - 1)


def box_slices(patch: LocalPatch, camera, centre_m: tuple[float, float], half_m: float, z_near_m: float, z_far_m: float
               ) -> tuple[slice, slice]:
    """The patch's rows and columns that see points within half_m (x-y) of centre_m between the depths."""
    uv = _box_pixels(camera, centre_m[0], centre_m[1], half_m, z_near_m, z_far_m)
    h, w = patch.shape
    c0, c1 = max(int(np.floor(uv[:, 0].min())) - patch.c0, 0), min(int(np.ceil(uv[:, 0].max())) - patch.c0 + 1, w)
    r0, r1 = max(int(np.floor(uv[:, 1].min())) - patch.r0, 0), min(int(np.ceil(uv[:, 1].max())) - patch.r0 + 1, h)
    return slice(r0, r1), slice(c0, c1)
