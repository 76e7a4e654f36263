"""Parameters of the gripper pose estimation (metres, pixels)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from services.vision.algorithm.kernel import GraspType


@dataclass(frozen=True)
class VisionParams:
    grasp: GraspType = GraspType.OUTER
    search_factor: int = 4  # correlation and maxima search at 1/search_factor resolution
    min_score_m: float = 0.0015  # smallest kernel height contrast a hypothesis may have
    # the bin is empty when less than empty_area_m2 of it stands higher than empty_height_m above the
    # floor: low enough for a 4 mm plate, an area that the floor's noise (p99 2.5 mm at search
    # resolution) does not fill. Was 8 mm, any one pixel: thin blanks were left in "empty" bins
    empty_height_m: float = 0.0035
    empty_area_m2: float = 3e-4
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
    # thin parts: when the jaws' footprints are clear down to the bin floor (what stops them stands at
    # most support_height_tol_m above it) but d_a <= epsilon_p or the overlap falls short, the jaws go
    # down to the floor (the controller descends onto it with its contact watch) and close on the
    # part's whole edge; it must reach support_min_depth_m, and the contact level lie that far above
    # the floor. False: the paper's epsilon_p for every part
    support_grasp: bool = True
    support_height_tol_m: float = 0.005
    # ... and no footprint pixel more than this above that (an edge of a wall or a part in 5% of a
    # footprint is not noise: end-of-pile frames had "floor" grasps whose jaws would land on a wall)
    support_spike_m: float = 0.003
    support_min_depth_m: float = 0.0035
    # part regions never hold points this close to the bin floor (0: they may): a part thinner than
    # region_depth_m would otherwise merge with the floor around it
    region_floor_margin_m: float = 0.0025
    # outer grasps: a maximum of C where no part may be (the floor in a ring's hole) starts its region
    # at the nearest pixel that may hold one, up to this far away (0: no region there)
    region_seed_search_m: float = 0.022
    # outer grasps by a wall (tilted.py): when the vertical approach fails on something in the way and
    # the part lies within tilt_wall_zone_m of a wall, the jaws come down tilted by these angles
    # towards it, the tool leaning away; () = the paper's vertical approach only
    tilt_angles_deg: tuple[float, ...] = (20.0, 35.0)
    tilt_wall_zone_m: float = 0.07
    tilt_column_step_m: float = 0.01  # unseen space below each point sampled every this much depth (m)
    # inner grasps: the jaws open only against walls whose top lies at most this far below the
    # grasped surface (a lower one, e.g. a part seen through the hole or the lower of two parts
    # beside a gap, passes under jaw tips that stop at the grip depth); inf: any wall the region holds
    inner_wall_level_max_m: float = 0.008
    # inner grasps: a hole closed across the jaws too (a wall within the open jaws' reach on both
    # sides at right angles to the closing direction): a bore, not a slot between two parts
    inner_closed_hole: bool = True
    # ... and as wide along the closing direction as across it within this, measured through its
    # middle, where the jaws then go down (a bore seen end-on; a bore tilted 20-40 deg looks
    # narrower along its tilt, gaps between rods are seldom as wide one way as the other); inf: any
    inner_roundness_max_m: float = 0.006
    # ... and the part's face around the hole (a ring from 3 to 12 mm outside its wall, within 25 mm
    # of the grasped surface's depth) level within this. Taken along the optical axis, a rod held by
    # the bore of a rod lying tilted hangs tilted in the jaws (seated 1 of 8 such picks, 13 of 16
    # held within 10 deg of level; this was 10 deg then); the jaws now come down along the face's
    # normal from inner_align_min_deg on (hole_tilt.py: the normal within about a degree), and the
    # vertical tests above still hold a bore up to about 20 deg (a 46 mm bore tilted 20 deg looks
    # 43 mm along its tilt). It replaced a test of the four contacts' depths (12 mm), which the
    # flying pixels at the rim's edge made noisy. inf: any tilt
    inner_surface_tilt_max_deg: float = 20.0
    # ... from this tilt of the face on, the approach is along its normal (the bore's axis), so the
    # rod hangs square in the jaws; below it along the optical axis, the paper's (inf: never)
    inner_align_min_deg: float = 2.0
    inner_tilt_ring_m: tuple[float, float] = (0.003, 0.012)
    inner_tilt_depth_window_m: float = 0.025
    centre_slack_m: float = 0.03  # the patch holds the tool for grasp centres this far from the hypothesis
    seed: int = 0  # RANSAC seed (combined with the hypothesis index)


# Read only when vision evaluates an inner grasp (an experiment whose program asks for outer grasps
# only leaves them out of its configuration hash).
INNER_ONLY_FIELDS = tuple(f.name for f in dataclasses.fields(VisionParams) if f.name.startswith("inner_"))

# The vision service keeps this many valid poses per frame set: a failed grasp retries with the next
# one without waiting for a new image.
SERVICE_VALID_POSES = 3


def service_params(grasp: GraspType = GraspType.OUTER, seed: int = 0) -> VisionParams:
    """Algorithm 1's parameters as the vision service runs it: the engine, ``binpick bench vision``
    and the experiments' frozen configuration take them from here."""
    return VisionParams(grasp=grasp, seed=seed, max_valid_poses=SERVICE_VALID_POSES)
