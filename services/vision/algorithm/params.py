"""Parameters of the gripper pose estimation (metres, pixels)."""

from __future__ import annotations

from dataclasses import dataclass

from services.vision.algorithm.kernel import GraspType


@dataclass(frozen=True)
class VisionParams:
    grasp: GraspType = GraspType.OUTER
    search_factor: int = 4  # correlation and maxima search at 1/search_factor resolution
    min_score_m: float = 0.0015  # smallest kernel height contrast a hypothesis may have
    empty_height_m: float = 0.008  # bin is empty when nothing in it is higher than this above the floor
    suppress_radius_m: float = 0.015  # local area suppressed around an evaluated hypothesis
    max_hypotheses: int = 25  # evaluated at most per pose request
    max_valid_poses: int = 1  # > 1: keep evaluating for alternatives (retries without a new image)
    contact_margin_m: float = 0.0035  # inner grasps: clearance between a jaw and the hole wall it opens against
    # Outer grasps. With the arm's deflection compensated it lands within 0.2 mm (p90) of the
    # commanded pose, but the poses carry the camera's extrinsic error (2 mm, 0.15 deg ~ 3 mm at the
    # bin): 3 mm margins measured 86 % success (9 jaw/housing collisions in 130) against 92 % at 6 mm
    outer_contact_margin_m: float = 0.006  # clearance between an open jaw and the part it closes on
    clearance_margin_m: float = 0.006  # jaw footprints and palm grown by this on their outer and tangential sides
    min_contact_overlap_m: float = 0.008  # d_a must reach this far below the jaws' contact level on the part
    quality_cap_m: float = 0.02  # overlap beyond this counts no more when valid poses are ranked
    palm_margin_m: float = 0.005  # descent capped at finger_length - palm_margin (palm above the part)
    z_window_m: float = 0.004  # radius of the window whose median depth is the grasped surface
    marker_window_px: int = 3  # half size of the window a marker's depth is measured in
    marker_max_error_m: float = 0.02  # a marker measured farther than this from its expected depth is occluded
    calibrate_extrinsics: bool = True  # fit X_WC to the markers' tops (marker_pose.py) when their radii are told
    projector_offset_x_m: float = 0.075  # Kinect IR projector position along x_C (shadow bounds)
    ransac_iterations: int = 64
    ransac_inlier_px: float = 1.5
    region_depth_m: float = 0.015  # outer grasps: the part region reaches at most this far below its top
    # outer grasps: tighter regions tried in turn when the region is wider than the open jaws (a part
    # merged with a touching, slightly lower neighbour); () = the paper's one region only. Measured
    # (90 attempts, all_mixed seeds 0..): 51 -> 55 placed, 2.1 -> 2.8 attempts per pile
    split_region_depths_m: tuple[float, ...] = (0.008, 0.004)
    wall_margin_m: float = 0.003  # outer grasps: part regions end this far inside the bin's inner walls
    fallback_angles: int = 6  # angles tried when the region has no clear axis (angle_search_deg = 0)
    # when the jaws at the skeleton's angle fail (overlap, tool collision), angles around it in
    # steps of angle_step_deg up to +-angle_search_deg (the whole period for a region with no clear
    # axis, in fallback_angles steps), the best by grasp quality; 0: the skeleton's angle only. First
    # frames of all_mixed seeds 0..29 (25 poses kept): valid poses 51 (0) -> 68 (+-60 or +-90 deg),
    # 62 (30 deg steps). Cell (with the tool outline), 130 attempts each, seeds 0.. and 60..:
    # 90.4 -> 92.3 % success, successes per pile 2.56 -> 3.25 and 1.83 -> 2.59
    angle_search_deg: float = 60.0
    angle_step_deg: float = 15.0
    centre_slack_m: float = 0.03  # the patch holds the tool for grasp centres this far from the hypothesis
    seed: int = 0  # RANSAC seed (combined with the hypothesis index)


# The vision service keeps this many valid poses per frame set: a failed grasp retries with the next
# one without waiting for a new image.
SERVICE_VALID_POSES = 3


def service_params(grasp: GraspType = GraspType.OUTER, seed: int = 0) -> VisionParams:
    """Algorithm 1's parameters as the vision service runs it: the engine, ``binpick bench vision``
    and the experiments' frozen configuration take them from here."""
    return VisionParams(grasp=grasp, seed=seed, max_valid_poses=SERVICE_VALID_POSES)
