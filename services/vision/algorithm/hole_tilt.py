"""Which way and how far the surface around a hole leans from level: a plane fitted to the ring of
the part around the hole (inner grasps: the jaws come down along its normal, the bore's axis).

The hole's own rim is a poor gauge: its top edge is where the Kinect's flying pixels are, and a
ray from the hole's centre meets the inner wall of a tilted bore below its rim. The ring outside
the rim holds hundreds of pixels of the part's face; a robust least-squares plane through them
gives the bore's tilt within about a degree on the emulator's piles (0-43 deg, seeds 0-19)."""
from __future__ import annotations

import numpy as np

from services.vision.algorithm.footprint import JawScene

MIN_RING_POINTS = 20


def hole_surface_normal_W(scene: JawScene, centre_m: tuple[float, float], z_top_m: float, hole_radius_m: float,
                          R_WC: np.ndarray, ring_inner_m: float, ring_outer_m: float, depth_window_m: float) -> np.ndarray | None:
    """Unit normal (W, pointing up) of the plane through the scene's points lying ring_inner_m to
    ring_outer_m outside a hole of hole_radius_m at centre_m (camera x, y) and within
    depth_window_m of the grasped surface z_top_m; None with fewer than MIN_RING_POINTS.
    The fit is robust: points of neighbours at other depths inside the ring are left out."""
    r = np.hypot(scene.X_m - np.float32(centre_m[0]), scene.Y_m - np.float32(centre_m[1]))
    ring = ((r >= hole_radius_m + ring_inner_m) & (r <= hole_radius_m + ring_outer_m)
            & (np.abs(scene.depth_m - np.float32(z_top_m)) < depth_window_m))
    n = int(ring.sum())
    if n < MIN_RING_POINTS:
        return None
    A = np.column_stack([scene.X_m[ring], scene.Y_m[ring], np.ones(n)]).astype(np.float64)
    z = scene.depth_m[ring].astype(np.float64)
    # start from the points near the median depth (a neighbour lying across the ring is far from
    # it), then keep those within 3 robust sigmas (at least 4 mm) of each fit
    keep = np.abs(z - np.median(z)) <= 0.01
    for _ in range(3):
        if keep.sum() < MIN_RING_POINTS:
            return None
        coef = np.linalg.lstsq(A[keep], z[keep], rcond=None)[0]
        residual = np.abs(A @ coef - z)
        keep = residual <= max(0.004, 3.0 * 1.4826 * float(np.median(residual[keep])))
    normal_W = R_WC @ np.array([coef[0], coef[1], -1.0])
    normal_W /= np.linalg.norm(normal_W)
    return normal_W if normal_W[2] >= 0.0 else -normal_W


def tilt_deg(normal_W: np.ndarray | None) -> float:
    """Angle (deg) between world up and a plane's normal; NaN for none."""
    if normal_W is None:
        return float("nan")
    return float(np.degrees(np.arccos(min(1.0, abs(float(normal_W[2]))))))

