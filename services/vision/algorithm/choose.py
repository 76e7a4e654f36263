"""Choosing among the valid poses of one request, and keeping away from failed grasps."""

from __future__ import annotations

import numpy as np

from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.result import GripperPose, RegionFeatures


def grasp_quality(d_a_m: float, contact_level_m: float, grasp: GraspType, cap_m: float) -> float:
    """Ranking of valid poses (m): outer grasps by how far the jaws reach below their contact level on
    the part, capped (beyond the cap every grasp holds alike); inner grasps all 0."""
    if grasp is not GraspType.OUTER:
        return 0.0
    return min(d_a_m - contact_level_m, cap_m)


def choose_pose(valid: list[tuple[GripperPose, RegionFeatures | None]], grasp: GraspType, cap_m: float
                ) -> tuple[GripperPose, RegionFeatures | None] | None:
    """The best of the valid poses (in the order evaluated, best correlation first) by grasp quality;
    ties: the first evaluated. None when there is none."""
    if not valid:
        return None
    ranked = [(grasp_quality(pose.d_a_m, pose.contact_level_m, grasp, cap_m), -i, pose, feats) for i, (pose, feats) in enumerate(valid)]
    _, _, pose, feats = max(ranked, key=lambda v: (v[0], v[1]))
    return pose, feats


def near_any(p_xy: np.ndarray, points_xy: np.ndarray, radius_m: float) -> bool:
    """True if p_xy lies within radius_m (x-y) of one of points_xy (K, 2); False for none."""
    if not len(points_xy):
        return False
    return bool(np.min(np.hypot(*(points_xy - p_xy).T)) <= radius_m)
