"""Gripper orientation Phi from the patch around a hypothesis (paper Sec. II-B, Fig. 3).

Threshold the patch's height halfway between the top at the hypothesis and the patch's low level (for
outer grasps at most region_depth_m below the top);
keep the connected region at the hypothesis (the part for outer grasps, the hole for inner grasps);
take its topological skeleton; fit a line to the skeleton pixels by RANSAC; the jaws close along the
line's normal. A region without a clear axis (round, square) gets the flag ``ambiguous`` and the
caller tries more angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.order_stats import quantile
from services.vision.algorithm.patch import LocalPatch
from services.vision.algorithm.ransac import Line2D, fit_line_tls, ransac_line
from services.vision.algorithm.skeleton import zhang_suen


@dataclass(frozen=True)
class OrientationEstimate:
    """Closing-direction angle in the camera x-y plane (rad, from x_C towards y_C) and the regions used."""

    phi_C_rad: float
    ambiguous: bool
    region: np.ndarray  # (h, w) bool: the part (outer) or the hole (inner) at the hypothesis
    solid: np.ndarray  # (h, w) bool: pixels above the threshold (the part material)
    threshold_m: float
    top_height_m: float
    n_skeleton: int
    line: Line2D | None
    window: tuple[int, int, int, int]  # (r0, r1, c0, c1) of the analysed window in the patch

    def region_clipped(self) -> bool:
        """True if the region touches the analysed window's border (its true extent is larger)."""
        rr, cc = np.nonzero(self.region)
        r0, r1, c0, c1 = self.window
        return bool(rr.min() <= r0 or rr.max() >= r1 - 1 or cc.min() <= c0 or cc.max() >= c1 - 1)


def _component_at(binary: np.ndarray, r: int, c: int, search_px: int = 3) -> np.ndarray | None:
    n, labels = cv2.connectedComponents(binary.astype(np.uint8), connectivity=8)
    if n <= 1:
        return None
    h, w = binary.shape
    r0, r1 = max(r - search_px, 0), min(r + search_px + 1, h)
    c0, c1 = max(c - search_px, 0), min(c + search_px + 1, w)
    win = labels[r0:r1, c0:c1]
    if labels[r, c] > 0:
        lab = labels[r, c]
    elif (win > 0).any():
        rr, cc = np.nonzero(win > 0)
        k = int(np.argmin((rr + r0 - r) ** 2 + (cc + c0 - c) ** 2))
        lab = win[rr[k], cc[k]]
    else:
        return None
    return labels == lab


def _nearest_allowed(allowed: np.ndarray, r: int, c: int, radius_px: int) -> tuple[int, int] | None:
    """The allowed pixel nearest to (r, c) within radius_px (ties: the first in row order), or None."""
    if radius_px <= 0:
        return None
    r0, c0 = max(r - radius_px, 0), max(c - radius_px, 0)
    rr, cc = np.nonzero(allowed[r0 : r + radius_px + 1, c0 : c + radius_px + 1])
    if not len(rr):
        return None
    d2 = (rr + r0 - r) ** 2 + (cc + c0 - c) ** 2
    k = int(np.argmin(d2))
    if d2[k] > radius_px * radius_px:
        return None
    return int(rr[k] + r0), int(cc[k] + c0)


def _skeleton_points(crop: np.ndarray) -> tuple[np.ndarray, float]:
    """Skeleton pixel coordinates (x, y) in the crop; thick regions are thinned at half resolution
    (the skeleton only has to pick the axis; the angle is refined on the full-resolution region)."""
    if min(crop.shape) >= 12:
        h2, w2 = crop.shape[0] // 2, crop.shape[1] // 2
        half = crop[: 2 * h2, : 2 * w2].reshape(h2, 2, w2, 2).mean(axis=(1, 3)) >= 0.5
        sy, sx = np.nonzero(zhang_suen(half))
        return np.stack([2.0 * sx + 0.5, 2.0 * sy + 0.5], axis=1), 2.0
    sy, sx = np.nonzero(zhang_suen(crop))
    return np.stack([sx, sy], axis=1).astype(float), 1.0


def _refine_direction(crop: np.ndarray, region_pts: np.ndarray, line: Line2D, offset: tuple[int, int]) -> np.ndarray:
    """Principal axis of the region pixels along the skeleton line (within its local half width).

    The skeleton line picks the part's axis robustly (branches, L shapes); its pixels are a staircase,
    so the angle comes from the second moments of the region pixels in the band around that line,
    between its inlier ends: the arm of the part the line belongs to.
    """
    dist = cv2.distanceTransform(np.pad(crop, 1).astype(np.uint8), cv2.DIST_L2, 3)[1:-1, 1:-1]
    on = np.clip(np.rint(line.point - np.array(offset)).astype(int), 0, np.array(crop.shape[::-1]) - 1)
    half_width = float(max(dist[on[1], on[0]], 1.0))
    rel = region_pts - line.point
    across = np.abs(rel @ line.normal)
    band = across <= 1.5 * half_width + 1.5
    if band.sum() < 5:
        return line.direction
    _, d, _ = fit_line_tls(region_pts[band])
    return d if d @ line.direction >= 0 else -d


def line_angle_C(direction_px: np.ndarray, fx: float, fy: float) -> float:
    """Angle (rad) in the camera x-y plane of an image direction (du, dv) in pixels."""
    return float(np.arctan2(direction_px[1] / fy, direction_px[0] / fx))


def estimate_orientation(
    patch: LocalPatch,
    r: int,
    c: int,
    radius_px: int,
    grasp: GraspType,
    rng: np.random.Generator,
    fx: float,
    fy: float,
    ransac_iterations: int = 64,
    ransac_inlier_px: float = 1.5,
    min_elongation: float = 0.75,
    region_depth_m: float = 0.015,
    allowed: np.ndarray | None = None,
    above_floor: np.ndarray | None = None,
    seed_search_px: int = 0,
) -> OrientationEstimate | None:
    """Orientation at patch pixel (r, c) from the window of radius radius_px; None if no region.

    allowed (patch-shaped bool, outer grasps): the pixels the analysis sees (the bin's inside: a
    wall's top next to a part as high is not part of it). above_floor (patch-shaped bool, outer
    grasps): the only ones a part region may hold (the floor around a thin part is not part of it;
    it still sets the threshold's low level). seed_search_px: when no such pixel lies within 2 px of
    (r, c), the region starts at the nearest one within this many pixels (0: none)."""
    h, w = patch.shape
    r0, r1 = max(r - radius_px, 0), min(r + radius_px + 1, h)
    c0, c1 = max(c - radius_px, 0), min(c + radius_px + 1, w)
    hgt = patch.height_m[r0:r1, c0:c1]
    val = patch.valid[r0:r1, c0:c1]
    if allowed is not None and grasp is GraspType.OUTER:
        val = val & allowed[r0:r1, c0:c1]
    if val.sum() < 10:
        return None
    rc, cc = r - r0, c - c0
    part = val if above_floor is None or grasp is not GraspType.OUTER else val & above_floor[r0:r1, c0:c1]
    if grasp is GraspType.OUTER:
        cw = part[max(rc - 2, 0) : rc + 3, max(cc - 2, 0) : cc + 3]
        if not cw.any():
            # the maximum of C lies where no part may be (the floor in a ring's hole, a gap between
            # parts): the region starts at the nearest pixel that may hold one
            near = _nearest_allowed(part, rc, cc, seed_search_px)
            if near is None:
                return None
            rc, cc = near
            cw = part[max(rc - 2, 0) : rc + 3, max(cc - 2, 0) : cc + 3]
        # the upper surface when the window straddles a step (the peak of C can sit on the edge
        # between a part and a lower neighbour): the grasp is on the higher one
        top = quantile(hgt[max(rc - 2, 0) : rc + 3, max(cc - 2, 0) : cc + 3][cw], 0.8)
        low = quantile(hgt[val], 0.05)
    else:
        top = quantile(hgt[val], 0.95)
        low = quantile(hgt[val], 0.05)
    thr = 0.5 * (top + low)
    if grasp is GraspType.OUTER:
        # a lower neighbour touching the part is not part of it: the region reaches at most
        # region_depth_m below the top (the paper's threshold is halfway, which merges them)
        thr = max(thr, top - region_depth_m)
    solid = part & (hgt >= thr)
    binary = solid if grasp is GraspType.OUTER else ~solid
    region = _component_at(binary, rc, cc)
    if region is None:
        return None
    rr, cc_ = np.nonzero(region)
    b0, b1, d0, d1 = rr.min(), rr.max() + 1, cc_.min(), cc_.max() + 1
    crop = region[b0:b1, d0:d1]
    pts, scale = _skeleton_points(crop)
    pts = pts + np.array([d0, b0], dtype=float)
    region_pts = np.stack([cc_, rr], axis=1).astype(float)
    _, pca_dir, minor_major = fit_line_tls(region_pts)
    line = ransac_line(pts, rng, ransac_iterations, ransac_inlier_px * scale) if len(pts) >= 3 else None
    ambiguous = line is None or line.n_inliers < 4 or minor_major > min_elongation
    if line is not None and line.n_inliers >= 4:
        direction = _refine_direction(crop, region_pts, line, (d0, b0))
    else:
        direction = pca_dir
    phi = line_angle_C(direction, fx, fy) + np.pi / 2.0
    full_region = np.zeros((h, w), dtype=bool)
    full_region[r0:r1, c0:c1] = region
    full_solid = np.zeros((h, w), dtype=bool)
    full_solid[r0:r1, c0:c1] = solid
    if line is not None:
        line = Line2D(point=line.point + np.array([c0, r0]), direction=line.direction, n_inliers=line.n_inliers, n_points=line.n_points)
    return OrientationEstimate(float(phi), bool(ambiguous), full_region, full_solid, thr, top, len(pts), line, (r0, r1, c0, c1))
