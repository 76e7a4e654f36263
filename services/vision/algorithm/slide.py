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


def part_extent(solid: np.ndarray, seed_region: np.ndarray) -> np.ndarray:
    """The connected components (8-connected) of solid that hold a pixel of seed_region (bool, same shape)."""
    n, labels = cv2.connectedComponents(solid.astype(np.uint8), connectivity=8)
    labs = np.unique(labels[seed_region & solid])
    labs = labs[labs > 0]
    if n <= 1 or not len(labs):
        return seed_region & solid
    return np.isin(labels, labs)


def slide_centres(X_m: np.ndarray, Y_m: np.ndarray, extent: np.ndarray, centre_m: tuple[float, float], axis_C: np.ndarray | None,
                  step_m: float, band_m: float, on_part_m: float, whole_axis: bool = False,
                  max_candidates: int = 64) -> tuple[list[tuple[float, float]], np.ndarray | None]:
    """Candidate grasp centres (X_C, Y_C in m), nearest the part's centroid first, the grasp centre
    excluded, and the principal direction of the part's points that count (unit, C's x-y plane; None
    if they have no clear one).

    X_m, Y_m: the patch's points (camera frame, m); extent: the part's pixels. axis_C: unit direction
    of the part's axis in the camera x-y plane (None: no clear axis, the line towards the centroid).
    Only the part's points within band_m across the axis count for the centroid (a neighbour merged
    into the region beside the part does not pull it); a candidate needs a part point within on_part_m.
    whole_axis: candidates in steps over the part's whole extent along the axis, both ways from the
    grasp centre, nearest the centroid first (a grasp that fails where it is may hold elsewhere).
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
        if abs(t_star) < step_m and not whole_axis:
            return [], None
        if t_star < 0.0:
            axis, t_star = -axis, -t_star
    out = []
    if whole_axis:
        t_along = rel[sel] @ axis
        t_lo, t_hi = float(t_along.min()), float(t_along.max())
        ts = [t for t in (k * step_m for k in range(int(np.floor(t_lo / step_m)), int(np.ceil(t_hi / step_m)) + 1))
              if abs(t) >= 0.5 * step_m and t_lo <= t <= t_hi]
        ts.sort(key=lambda t: (abs(t - t_star), t))
    else:
        n = int(np.floor((t_star - 0.5 * step_m) / step_m + 1e-9))
        ts = [t_star - k * step_m for k in range(n + 1)]  # from the centroid back, the last >= step / 2 out
    for t in ts:
        q = c + t * axis
        if np.min((rel[:, 0] - t * axis[0]) ** 2 + (rel[:, 1] - t * axis[1]) ** 2) <= on_part_m ** 2:
            out.append((float(q[0]), float(q[1])))
            if len(out) >= max_candidates:
                break
    _, direction, minor_major = fit_line_tls(rel[sel])
    return out, (direction if minor_major <= 0.5 else None)
