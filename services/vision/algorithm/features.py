"""Principal direction and extent in W of the part region around a grasp (for ambiguity pruning)."""

from __future__ import annotations

import numpy as np

from binpick.geometry.transforms import apply_X
from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.orientation import OrientationEstimate
from services.vision.algorithm.patch import LocalPatch
from services.vision.algorithm.ransac import fit_line_tls
from services.vision.algorithm.result import RegionFeatures
from services.vision.algorithm.transform import wrap_angle


def region_features(patch: LocalPatch, est: OrientationEstimate, grasp: GraspType, X_WC: np.ndarray) -> RegionFeatures | None:
    """The region's (outer: the part; inner: the hole's walls) major axis and extents in W; None for
    fewer than 3 pixels."""
    region = (est.region if grasp is GraspType.OUTER else est.solid) & patch.valid
    if region.sum() < 3:
        return None
    p_C = np.stack([patch.X_m[region], patch.Y_m[region], patch.depth_m[region]], axis=1).astype(float)
    p_W = apply_X(X_WC, p_C)
    xy = p_W[:, :2]
    _, major, _ = fit_line_tls(xy)
    minor = np.array([-major[1], major[0]])
    angle = wrap_angle(float(np.arctan2(major[1], major[0])), np.pi)
    d = xy - xy.mean(axis=0)
    a = d @ major
    b = d @ minor
    return RegionFeatures(angle, float(a.max() - a.min()), float(b.max() - b.min()), p_W.mean(axis=0), int(region.sum()),
                          est.region_clipped())
