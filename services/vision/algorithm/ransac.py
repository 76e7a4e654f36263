"""RANSAC line fit on 2D points (vectorised over hypotheses), refined by total least squares."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Line2D:
    """A line through ``point`` along the unit vector ``direction`` (both in the points' units)."""

    point: np.ndarray
    direction: np.ndarray
    n_inliers: int
    n_points: int

    @property
    def normal(self) -> np.ndarray:
        return np.array([-self.direction[1], self.direction[0]])


def fit_line_tls(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(centroid, unit direction, ratio of minor to major spread) of points (N, 2) by total least squares."""
    c = points.mean(axis=0)
    d = points - c
    sxx = float(d[:, 0] @ d[:, 0])
    syy = float(d[:, 1] @ d[:, 1])
    sxy = float(d[:, 0] @ d[:, 1])
    theta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)  # major axis of the 2x2 scatter matrix
    mean = 0.5 * (sxx + syy)
    dev = np.hypot(0.5 * (sxx - syy), sxy)
    ratio = float(np.sqrt(max(mean - dev, 0.0) / (mean + dev))) if mean + dev > 0 else 1.0
    return c, np.array([np.cos(theta), np.sin(theta)]), ratio


def ransac_line(points: np.ndarray, rng: np.random.Generator, n_iterations: int = 64, inlier_tol: float = 1.5) -> Line2D | None:
    """Best line through points (N, 2) by RANSAC (inlier distance inlier_tol), None for < 2 distinct points."""
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    if n < 2:
        return None
    i = rng.integers(0, n, size=n_iterations)
    j = rng.integers(0, n - 1, size=n_iterations)
    j = j + (j >= i)  # j != i
    d = pts[j] - pts[i]
    norm = np.hypot(d[:, 0], d[:, 1])
    ok = norm > 1e-9
    if not ok.any():
        return None
    d = d[ok] / norm[ok, None]
    p0 = pts[i[ok]]
    nrm = np.stack([-d[:, 1], d[:, 0]], axis=1)
    # distance of every point to every candidate line: |(p - p0) . n|
    dist = np.abs(pts @ nrm.T - np.sum(p0 * nrm, axis=1)[None, :]).T
    counts = (dist <= inlier_tol).sum(axis=1)
    best = int(np.argmax(counts))  # first best: deterministic
    inliers = dist[best] <= inlier_tol
    c, direction, _ = fit_line_tls(pts[inliers])
    if direction @ d[best] < 0:
        direction = -direction
    return Line2D(point=c, direction=direction, n_inliers=int(inliers.sum()), n_points=n)
