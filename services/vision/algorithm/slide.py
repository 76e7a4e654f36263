"""Outer grasps: the grasp point slid along the part's axis towards the centre of its whole region.

The orientation window holds only the part's piece near the hypothesis (a maximum of C can sit at
one end of a long part: a rod's small end); jaws there hold the part far from its centre of mass,
and it turns out of them. The part's region over the whole patch (the window's threshold, the
connected component that holds the window's region, kept within a band along the axis) has a
centroid; the candidate centres lie on the axis through the grasp centre, from the centroid's
projection back towards the grasp centre in fixed steps. Each candidate is then tested like any
grasp (jaws, d_a, overlap, tool): this module only proposes points.
"""

from __future__ import annotations

import cv2
import numpy as np

from services.vision.algorithm.ransac import fit_line_tls
from services.vision.algorithm.skeleton import zhang_suen


def part_extent(solid: np.ndarray, seed_region: np.ndarray) -> np.ndarray:
    """The connected components (8-connected) of solid that hold a pixel of seed_region (bool, same shape)."""
    n, labels = cv2.connectedComponents(solid.astype(np.uint8), connectivity=8)
    labs = np.unique(labels[seed_region & solid])
    labs = labs[labs > 0]
    if n <= 1 or not len(labs):
        return seed_region & solid
    return np.isin(labels, labs)


def slide_centres(X_m: np.ndarray, Y_m: np.ndarray, extent: np.ndarray, centre_m: tuple[float, float], axis_C: np.ndarray | None,
                  step_m: float, band_m: float, on_part_m: float) -> tuple[list[tuple[float, float]], np.ndarray | None]:
    """Candidate grasp centres (X_C, Y_C in m), nearest the part's centroid first, the grasp centre
    excluded, and the principal direction of the part's points that count (unit, C's x-y plane; None
    if they have no clear one).

    X_m, Y_m: the patch's points (camera frame, m); extent: the part's pixels. axis_C: unit direction
    of the part's axis in the camera x-y plane (None: no clear axis, the line towards the centroid).
    Only the part's points within band_m across the axis count for the centroid (a neighbour merged
    into the region beside the part does not pull it); a candidate needs a part point within on_part_m.
    """
    px, py = X_m[extent].astype(float), Y_m[extent].astype(float)
    if len(px) < 3:
        return [], None
    c = np.array(centre_m, dtype=float)
    rel = np.stack([px - c[0], py - c[1]], axis=1)
    if axis_C is None:
        g = rel.mean(axis=0)
        length = float(np.hypot(*g))
        if length < step_m:
            return [], None
        axis, t_star = g / length, length
        sel = np.ones(len(rel), dtype=bool)
    else:
        axis = np.asarray(axis_C, dtype=float) / np.linalg.norm(axis_C)
        for _ in range(3):  # the band's own axis (a skeleton of the piece in the window can be a few degrees off)
            sel = np.abs(rel @ np.array([-axis[1], axis[0]])) <= band_m
            if sel.sum() < 3:
                return [], None
            _, d, ratio = fit_line_tls(rel[sel])
            if ratio > 0.5:
                break
            axis = d if d @ axis >= 0.0 else -d
        t_star = float(rel[sel].mean(axis=0) @ axis)
        if abs(t_star) < step_m:
            return [], None
        if t_star < 0.0:
            axis, t_star = -axis, -t_star
    out = []
    n = int(np.floor((t_star - 0.5 * step_m) / step_m + 1e-9))
    ts = [t_star - k * step_m for k in range(n + 1)]  # from the centroid back, the last >= step / 2 out
    for t in ts:
        q = c + t * axis
        if np.min((rel[:, 0] - t * axis[0]) ** 2 + (rel[:, 1] - t * axis[1]) ** 2) <= on_part_m ** 2:
            out.append((float(q[0]), float(q[1])))
    _, direction, minor_major = fit_line_tls(rel[sel])
    return out, (direction if minor_major <= 0.5 else None)


def skeleton_candidates(X_m: np.ndarray, Y_m: np.ndarray, extent: np.ndarray, spacing_m: float, window_m: float,
                        max_candidates: int) -> list[tuple[tuple[float, float], float]]:
    """Grasp centres on the topological skeleton of the part's whole region and the direction of the
    skeleton there: [((X_C, Y_C) in m, axis angle in rad in C's x-y plane)], nearest the region's
    centroid first, at least spacing_m apart.

    For a thin part (a rod, an arm of an L or a V) the skeleton runs along the middle of each arm:
    jaws closing across it there hold that arm alone. A skeleton point whose neighbourhood (window_m)
    has no clear direction (a junction, a blob's single point) is left out.
    """
    rr, cc = np.nonzero(extent)
    if len(rr) < 10:
        return []
    b0, d0 = rr.min(), cc.min()
    crop = extent[b0 : rr.max() + 1, d0 : cc.max() + 1]
    if min(crop.shape) >= 12:  # thinned at half resolution, as the orientation's skeleton
        h2, w2 = crop.shape[0] // 2, crop.shape[1] // 2
        half = crop[: 2 * h2, : 2 * w2].reshape(h2, 2, w2, 2).mean(axis=(1, 3)) >= 0.5
        sy, sx = np.nonzero(zhang_suen(half))
        sy, sx = np.minimum(2 * sy + 1, crop.shape[0] - 1), np.minimum(2 * sx + 1, crop.shape[1] - 1)
    else:
        sy, sx = np.nonzero(zhang_suen(crop))
    if len(sy) < 3:
        return []
    sX = X_m[sy + b0, sx + d0].astype(float)
    sY = Y_m[sy + b0, sx + d0].astype(float)
    eX, eY = X_m[extent].astype(float), Y_m[extent].astype(float)
    g = np.array([eX.mean(), eY.mean()])
    order = np.argsort(np.hypot(sX - g[0], sY - g[1]), kind="stable")
    out: list[tuple[tuple[float, float], float]] = []
    for i in order:
        q = (sX[i], sY[i])
        if any((q[0] - c[0]) ** 2 + (q[1] - c[1]) ** 2 < spacing_m ** 2 for c, _ in out):
            continue
        near = (sX - q[0]) ** 2 + (sY - q[1]) ** 2 <= window_m ** 2
        if near.sum() < 3:
            continue
        _, d, ratio = fit_line_tls(np.stack([sX[near], sY[near]], axis=1))
        if ratio > 0.5:
            continue
        # the skeleton is a staircase (at half resolution): the direction from the part's own pixels
        # in a short band along it
        rel = np.stack([eX - q[0], eY - q[1]], axis=1)
        band = (np.abs(rel @ d) <= 1.5 * window_m) & (np.abs(rel @ np.array([-d[1], d[0]])) <= window_m)
        if band.sum() >= 5:
            _, d2, ratio2 = fit_line_tls(rel[band])
            if ratio2 < 0.8 and abs(float(d2 @ d)) > np.cos(np.deg2rad(20.0)):
                d = d2
        out.append(((float(q[0]), float(q[1])), float(np.arctan2(d[1], d[0]))))
        if len(out) >= max_candidates:
            break
    return out
