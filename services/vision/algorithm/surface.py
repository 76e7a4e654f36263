"""The grasped surface's depth z and the initial grasp centre in the orientation's region."""

from __future__ import annotations

from binpick.geometry.camera import PinholeCamera
from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.order_stats import median
from services.vision.algorithm.orientation import OrientationEstimate
from services.vision.algorithm.patch import LocalPatch


def grasp_surface(patch: LocalPatch, est: OrientationEstimate, grasp: GraspType, camera: PinholeCamera, z_window_m: float,
                  depth0_m: float) -> tuple[float | None, tuple[float, float] | None]:
    """(depth of the grasped surface in m, initial grasp centre (X_C, Y_C) in m), or (None, None).

    Outer grasps: the centre is the part region's centroid (the hypothesis can sit anywhere on the
    plateau of C that a part smaller than the kernel's centre disc produces; the gripper centres
    itself across the part later), z the median depth within z_window_m of it. Inner grasps: z is
    the median depth of the hole's walls, the centre the hole region's centroid."""
    if grasp is GraspType.OUTER:
        r0, r1, c0, c1 = est.window  # the region lies inside the analysed window
        win = (slice(r0, r1), slice(c0, c1))
        part = est.region[win] & patch.valid[win]
        if not part.any():
            return None, None
        x_c, y_c = float(patch.X_m[win][part].mean()), float(patch.Y_m[win][part].mean())
        pr, pc = part.nonzero()
        rad = max(2.0, z_window_m / (depth0_m / camera.fx))
        near = (pr - pr.mean()) ** 2 + (pc - pc.mean()) ** 2 <= rad * rad
        depth_w = patch.depth_m[win]
        sel_d = depth_w[pr[near], pc[near]] if near.any() else depth_w[part]
        return median(sel_d), (x_c, y_c)
    walls = est.solid & patch.valid
    if not walls.any():
        return None, None
    z_top = median(patch.depth_m[walls])
    hr, hc = est.region.nonzero()
    uc, vc = hc.mean() + patch.c0, hr.mean() + patch.r0
    return z_top, ((uc - camera.cx) / camera.fx * z_top, (vc - camera.cy) / camera.fy * z_top)
