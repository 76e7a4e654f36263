"""Visual features of the grasped part from the depth image taken at grasp time (Sec. III-B).

The part around the gripper pose appears as a region of the top surface. Its principal direction
(the angle of its major axis in the image plane), its extent along the major and minor axes and the
offset of its centroid from the grasp point tell hypotheses apart that the inertial parameters
cannot (Fig. 5a): the angle resolves rotations about axes other than the approach axis; the span of
the region along its major axis measured from the grasp point (how far the part reaches ahead of and
behind the gripper) resolves the half turns that the angle (defined modulo pi) cannot. The
centroid offset alone cannot: for a part of uniform density the centroid is the centre of mass,
which every hypothesis shares.

All metric quantities are in the camera frame C's x-y plane (x right, y down), in metres; the
angle is measured from x_C towards y_C in [0, pi).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.ndimage

from binpick.geometry.camera import PinholeCamera

__all__ = ["RegionFeatures", "depth_region_features", "predicted_region_features"]


@dataclass(frozen=True)
class RegionFeatures:
    """Shape features of the part's region around the grasp point.

    Attributes:
        angle_rad: direction of the major axis in the x_C-y_C plane, in [0, pi).
        extent_major_m: extent (max - min) of the region along the major axis (m).
        extent_minor_m: extent along the minor axis (m).
        centroid_offset_C: (2,) centroid minus grasp point in (x_C, y_C) (m).
        major_span_m: (2,) smallest and largest coordinate of the region along the major axis
            direction (cos angle, sin angle), measured from the grasp point (m).
        n_points: pixels (or sample points) the features come from.
    """

    angle_rad: float
    extent_major_m: float
    extent_minor_m: float
    centroid_offset_C: np.ndarray
    major_span_m: np.ndarray
    n_points: int


def _features_of_points(xy: np.ndarray, grasp_xy: np.ndarray) -> RegionFeatures:
    centroid = xy.mean(axis=0)
    d = xy - centroid
    cov = d.T @ d / max(1, xy.shape[0])
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, 1]
    minor = evecs[:, 0]
    angle = float(np.mod(np.arctan2(major[1], major[0]), np.pi))
    direction = np.array([np.cos(angle), np.sin(angle)])
    pm = d @ major
    pn = d @ minor
    from_grasp = (xy - grasp_xy) @ direction
    return RegionFeatures(
        angle,
        float(pm.max() - pm.min()),
        float(pn.max() - pn.min()),
        centroid - grasp_xy,
        np.array([from_grasp.min(), from_grasp.max()]),
        int(xy.shape[0]),
    )


def depth_region_features(
    depth_m: np.ndarray,
    camera: PinholeCamera,
    grasp_uv: tuple[float, float],
    window_px: int,
    height_band_m: float,
    core_radius_px: float,
    min_pixels: int = 20,
) -> RegionFeatures | None:
    """Features of the part region around a grasp point in a depth image.

    The region: pixels of the square window (half-size ``window_px``) around ``grasp_uv`` whose depth
    lies within ``height_band_m`` of the window's top surface (its smallest valid depth), and of those
    the connected component with the most pixels within ``core_radius_px`` of the grasp point (for an
    inner grasp the grasp point itself lies over a bore, not on the part).

    Args:
        depth_m: (H, W) depth in metres, 0 or NaN for invalid pixels.
        camera: intrinsics.
        grasp_uv: (u, v) pixel of the gripper pose (column, row).
        window_px: half-size of the square window in pixels.
        height_band_m: depth band below the top surface that counts as the part (m).
        core_radius_px: radius around the grasp point a component must reach.
        min_pixels: fewer pixels give None.

    Returns:
        The features, or None if no region was found.
    """
    depth = np.asarray(depth_m, dtype=float)
    H, W = depth.shape
    u0, v0 = float(grasp_uv[0]), float(grasp_uv[1])
    r0, r1 = max(0, int(round(v0)) - window_px), min(H, int(round(v0)) + window_px + 1)
    c0, c1 = max(0, int(round(u0)) - window_px), min(W, int(round(u0)) + window_px + 1)
    patch = depth[r0:r1, c0:c1]
    valid = np.isfinite(patch) & (patch > 0.0)
    if not np.any(valid):
        return None
    top = float(patch[valid].min())
    mask = valid & (patch <= top + height_band_m)
    labels, n = scipy.ndimage.label(mask)
    if n == 0:
        return None
    vv, uu = np.mgrid[r0:r1, c0:c1]
    core = (uu - u0) ** 2 + (vv - v0) ** 2 <= core_radius_px**2
    counts = np.bincount(labels[core & mask], minlength=n + 1)
    counts[0] = 0
    if counts.max() == 0:
        return None
    region = labels == int(np.argmax(counts))
    if int(region.sum()) < min_pixels:
        return None
    z = patch[region]
    x = (uu[region] - camera.cx) / camera.fx * z
    y = (vv[region] - camera.cy) / camera.fy * z
    z_grasp = float(np.median(z))
    grasp_xy = np.array([(u0 - camera.cx) / camera.fx * z_grasp, (v0 - camera.cy) / camera.fy * z_grasp])
    return _features_of_points(np.stack([x, y], axis=1), grasp_xy)


def predicted_region_features(
    points_C: np.ndarray,
    p_C_grasp: np.ndarray,
    camera: PinholeCamera | None = None,
    grasp_uv: tuple[float, float] | None = None,
    window_px: int | None = None,
) -> RegionFeatures | None:
    """The same features predicted from the part's CAD sample points placed in C by a hypothesis.

    Args:
        points_C: (N, 3) part sample points in C (m), X_CO applied to the part's sample points.
        p_C_grasp: (3,) grasp point (the TCP) in C (m).
        camera, grasp_uv, window_px: if given, keep only points projecting into the same window as
            :func:`depth_region_features` looks at (so both see the same crop of a long part).
    """
    pts = np.asarray(points_C, dtype=float)
    if camera is not None and grasp_uv is not None and window_px is not None:
        uv = camera.project(pts)
        keep = (np.abs(uv[:, 0] - grasp_uv[0]) <= window_px + 0.5) & (
            np.abs(uv[:, 1] - grasp_uv[1]) <= window_px + 0.5
        )
        pts = pts[keep]
    if pts.shape[0] < 3:
        return None
    return _features_of_points(pts[:, :2], np.asarray(p_C_grasp, dtype=float)[:2])
