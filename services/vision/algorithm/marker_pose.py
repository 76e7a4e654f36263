"""The camera's extrinsics X_WC from the markers seen in the depth image (a hand-eye step for the camera).

The depth correction (calibration.py) fits the Kinect's inverse-depth drift at the markers' pixels
projected through the told X_WC; it corrects depth only. A camera mounted a few millimetres and a
tenth of a degree off its told pose (or with its principal point a pixel or two off) also shifts
every point sideways: 0.15 deg at 1 m is 2.6 mm at the bin, more than an inner grasp in a bore can
take. The markers' tops are seen directly: each is a disc (a post's top face) standing well above
its surroundings, so its pixels are those within a depth band of the nearest surface around the
predicted pixel, and their centroid is where the marker's axis projects. Three of them give the
camera's pose by the reprojection error (a Gauss-Newton fit with a weak prior on the told pose: with
coplanar markers seen from above, a tilt and a sideways shift of the camera move the markers' images
alike, and the prior picks the smaller of the two; at the bin, 0.12 m below the markers, what the
data cannot tell apart moves a point by well under a millimetre).

The centroid of the band's pixels is not quite the top's centre: the band also takes in the post's
outer side wall down to ``band_m`` below the top (seen obliquely off the optical axis). The visible
set is the union of the top disc's images moved down the post by 0..band_m, so its centroid is the
image of the axis point ``band_m / 2`` below the top, which is the point fitted.

Pure: arrays in, arrays out.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from binpick.geometry.camera import PinholeCamera
from binpick.geometry.transforms import apply_X, inv_X, rot_vec
from services.vision.algorithm.frames import AveragedDepth


@dataclass(frozen=True)
class MarkerTops:
    """Where each marker's top was seen: the band pixels' centroid (u, v) (NaN: not found), the top's
    median depth (m, NaN: not found), the number of band pixels and the world point whose image the
    centroid is (the axis point ``band_m / 2`` below the top)."""

    pixels: np.ndarray  # (M, 2)
    depth_m: np.ndarray  # (M,)
    n_pixels: np.ndarray  # (M,)
    fitted_W: np.ndarray  # (M, 3)

    @property
    def found(self) -> np.ndarray:
        return np.isfinite(self.pixels[:, 0])


@dataclass(frozen=True)
class CameraPoseFit:
    """X_WC from the markers, the correction it applies to the told pose (translation m, rotation rad,
    in the told camera frame), the markers' reprojection residuals (px) and how many were used."""

    X_WC: np.ndarray
    delta_p_m: np.ndarray
    delta_rot_rad: np.ndarray
    residual_px: np.ndarray
    n_markers: int


def corrected_X_WC(X_WC_told: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """The told pose moved by delta = [translation (m); rotation vector (rad)] in its own frame C."""
    X = np.eye(4)
    X[:3, :3] = rot_vec(delta[3:])
    X[:3, 3] = np.asarray(delta[:3], float)
    return np.asarray(X_WC_told, float) @ X


def locate_marker_tops(avg: AveragedDepth, camera: PinholeCamera, X_WC_told: np.ndarray, markers_W: np.ndarray,
                       radius_m: np.ndarray, search_px: int = 40, expected_depth_error_m: float = 0.03,
                       band_m: float = 0.008, min_area_share: float = 0.6, max_area_share: float = 1.6) -> MarkerTops:
    """Each marker's top in the averaged depth: around its pixel predicted through the told X_WC,
    the valid pixels within ``expected_depth_error_m`` of the depth it predicts, the top's depth their
    median, the top's pixels the connected piece of those within ``band_m`` of it nearest the
    predicted pixel. A marker is not found when its top's
    pixel count is not ``min_area_share``..``max_area_share`` of the disc's predicted area (an arm or a
    part in front of it, or a window that cuts it), or its pixels reach the window's edge."""
    markers_W = np.asarray(markers_W, float).reshape(-1, 3)
    radius_m = np.broadcast_to(np.asarray(radius_m, float), (len(markers_W),))
    M = len(markers_W)
    pixels = np.full((M, 2), np.nan)
    depth = np.full(M, np.nan)
    count = np.zeros(M, dtype=int)
    fitted = markers_W.copy()
    fitted[:, 2] -= 0.5 * band_m
    p_C = apply_X(inv_X(np.asarray(X_WC_told, float)), markers_W)
    uv = camera.project(p_C)
    h, w = avg.shape
    for i in range(M):
        z_exp = float(p_C[i, 2])
        if not np.all(np.isfinite(uv[i])) or z_exp <= 0.0:
            continue
        c0, r0 = int(round(uv[i, 0])), int(round(uv[i, 1]))
        rows = slice(max(r0 - search_px, 0), min(r0 + search_px + 1, h))
        cols = slice(max(c0 - search_px, 0), min(c0 + search_px + 1, w))
        d, valid = avg.depth_m(rows, cols)
        near = valid & (np.abs(d - z_exp) < expected_depth_error_m)
        if near.sum() < 10:
            continue
        d_top = float(np.median(d[near]))
        band = (near & (np.abs(d - d_top) < band_m)).astype(np.uint8)
        # other surfaces at the tops' height (a bin wall's top) may share the window: the top is
        # the connected piece of the band nearest the predicted pixel
        n_lab, labels = cv2.connectedComponents(band, connectivity=8)
        if n_lab < 2:
            continue
        rr_all, cc_all = np.nonzero(band)
        dist = np.hypot(rr_all + rows.start - uv[i, 1], cc_all + cols.start - uv[i, 0])
        top = labels == labels[rr_all[int(np.argmin(dist))], cc_all[int(np.argmin(dist))]]
        rr, cc = np.nonzero(top)
        area_px = np.pi * (radius_m[i] * camera.fx / z_exp) * (radius_m[i] * camera.fy / z_exp)
        share = len(rr) / area_px
        if not (min_area_share <= share <= max_area_share):
            continue
        if rr.min() == 0 or cc.min() == 0 or rr.max() == top.shape[0] - 1 or cc.max() == top.shape[1] - 1:
            continue
        pixels[i] = (cols.start + cc.mean(), rows.start + rr.mean())
        depth[i] = float(np.median(d[top]))
        count[i] = len(rr)
    return MarkerTops(pixels, depth, count, fitted)


def estimate_camera_pose(pixels: np.ndarray, points_W: np.ndarray, camera: PinholeCamera, X_WC_told: np.ndarray,
                         sigma_px: float = 0.3, prior_position_m: float = 0.005, prior_rotation_rad: float = np.deg2rad(0.5),
                         iterations: int = 10) -> CameraPoseFit:
    """X_WC minimising the markers' reprojection error (``sigma_px`` each) plus a prior on the change
    from the told pose (``prior_position_m``, ``prior_rotation_rad`` one-sigma per axis), by
    Gauss-Newton on the 6 parameters of that change (a numerical Jacobian: a few markers).

    Args:
        pixels: (M, 2) where each point was seen (u, v).
        points_W: (M, 3) the world points seen there.
        camera: the told intrinsics.
        X_WC_told: the pose the cell file tells.
    """
    uv = np.asarray(pixels, float).reshape(-1, 2)
    P = np.asarray(points_W, float).reshape(-1, 3)
    w_prior = 1.0 / np.r_[np.full(3, prior_position_m), np.full(3, prior_rotation_rad)]

    def residual(delta: np.ndarray) -> np.ndarray:
        X = corrected_X_WC(X_WC_told, delta)
        r_img = (camera.project(apply_X(inv_X(X), P)) - uv).ravel() / sigma_px
        return np.r_[r_img, w_prior * delta]

    delta = np.zeros(6)
    eps = np.r_[np.full(3, 1e-6), np.full(3, 1e-7)]
    for _ in range(iterations):
        r = residual(delta)
        J = np.stack([(residual(delta + e) - r) / e[k] for k, e in enumerate(np.diag(eps))], axis=1)
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        delta = delta + step
        if np.all(np.abs(step) < 1e-3 * eps):
            break
    X = corrected_X_WC(X_WC_told, delta)
    res = camera.project(apply_X(inv_X(X), P)) - uv
    return CameraPoseFit(X, delta[:3].copy(), delta[3:].copy(), np.linalg.norm(res, axis=1), len(P))


def camera_pose_from_markers(avg: AveragedDepth, camera: PinholeCamera, X_WC_told: np.ndarray, markers_W: np.ndarray,
                             radius_m: np.ndarray, min_markers: int = 3, max_residual_px: float = 2.0,
                             **locate_kwargs) -> tuple[CameraPoseFit | None, MarkerTops]:
    """Locate the markers' tops and fit X_WC to them; None when fewer than ``min_markers`` are found
    or a residual exceeds ``max_residual_px`` (a marker partly hidden, its centroid pulled off)."""
    tops = locate_marker_tops(avg, camera, X_WC_told, markers_W, radius_m, **locate_kwargs)
    ok = tops.found
    if ok.sum() < min_markers:
        return None, tops
    fit = estimate_camera_pose(tops.pixels[ok], tops.fitted_W[ok], camera, X_WC_told)
    if float(fit.residual_px.max()) > max_residual_px:
        return None, tops
    return fit, tops
