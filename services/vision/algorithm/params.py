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
    # outer grasps: part points farther out than the open jaws (gap_max / 2) are no contacts (an L's
    # or V's other arm; under an open jaw they are footprint obstacles); False: all in the band are
    # (the paper's). Measured only together with the rescue and the snap (see rescue_step_m): off
    contacts_within_open_jaws: bool = False
    min_contact_overlap_m: float = 0.008  # d_a must reach this far below the jaws' contact level on the part
    quality_cap_m: float = 0.02  # overlap beyond this counts no more when valid poses are ranked
    palm_margin_m: float = 0.005  # descent capped at finger_length - palm_margin (palm above the part)
    z_window_m: float = 0.004  # radius of the window whose median depth is the grasped surface
    marker_window_px: int = 3  # half size of the window a marker's depth is measured in
    marker_max_error_m: float = 0.02  # a marker measured farther than this from its expected depth is occluded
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
    # also turn jaws whose d_a <= epsilon_p at the skeleton's angle (a jaw on a neighbour): more
    # poses (3.62 successes per pile, seeds 0..), but on a region merged with a lower neighbour the
    # turned jaws may close on both parts (test_region_split); off
    angle_search_low_d_a: bool = False
    # outer grasps: a valid grasp slides along the part's axis towards the centroid of the part's
    # whole region in steps of slide_step_m (nearest the centroid first; the first whose jaws and
    # tool pass with a quality at most slide_quality_tol_m below the grasp's); 0: no slide. How far
    # is bounded by centre_slack_m. Cell, 130 attempts, slide_step_m 0.005 with centre_slack_m
    # 0.07 against 0: seeds 0.. 116/130 (34 piles) -> 115/130 (34), seeds 60.. 119/130 (47 piles)
    # -> 119/130 (48); 13 of 156 poses of seeds 0..19 moved, most by < 2 cm (a tilted rod shows
    # only its top end within region_depth_m, a centroid of that piece is no nearer its centre of
    # mass; the held rods' median centre-of-mass offset stayed 42 mm): off
    slide_step_m: float = 0.0
    slide_quality_tol_m: float = 0.004
    # outer grasps whose jaws at the hypothesis fail (overlap, tool collision, wider than the open
    # jaws; with rescue_low_d_a also d_a <= epsilon_p): centres on the skeleton of the part's whole
    # region rescue_step_m apart (at most rescue_max_candidates, nearest its centroid first), jaws
    # across the skeleton, the best valid one by quality; 0: none. The stuck last frames of 34 piles
    # (all_mixed seeds 0..33): 2 -> 9 with a pose (12 with rescue_low_d_a), with the snap and the
    # contacts cut. Cell, 130 attempts (with snap_radius_m 0.015, contacts_within_open_jaws,
    # slide, centre_slack_m 0.07, rescue_low_d_a off): seeds 0..: 116/130 (34 piles) -> 115/130
    # (33 piles); seeds 60..: 119/130 (47 piles, 2.53 per pile) -> 108/130 (41 piles, 2.63 per
    # pile): piles cleared further, but the rescued grasps fail more often (collisions 1 -> 5,
    # slips and losses 7 -> 13): off
    rescue_step_m: float = 0.0
    rescue_max_candidates: int = 12
    rescue_low_d_a: bool = False
    # outer grasps: a hypothesis on the bin floor moves to the highest part pixel within this; 0: stays
    # (10 % of the hypotheses of the first 10 piles' requests lie on the floor; measured with the rescue)
    snap_radius_m: float = 0.0
    # outer grasps: jaws whose contacts enclose a hollow stretch longer than this along the closing
    # direction (hollow.py: points deeper than the jaw tips or hollow_depth_m below the grasped top,
    # solid on both sides, on most of the jaw's width) are refused at that angle (a ring across its
    # bore, two parts with a gap: two line contacts, the part turns out of the jaws); 0: no check.
    # Cell, 130 attempts, all_mixed seeds 0.. (controller with the contact grasp): off 122/130 (34
    # piles; rods 32/35, held 30-50 mm wide 10/12) -> 0.010: 120/130 (39 piles; rods 27/31, 30-50
    # mm 6/8), 0.015: 119/130 (37 piles; rods 28/32, 30-50 mm 8/10). Of the 129 grasps of the off
    # run, 0.010 would refuse 9: 8 were placed (rods across a seen-through small-end bore, one
    # across the big end's), 1 failed (a metal blank); the failed ring grasps show no hollow (at
    # most 3 mm on every line: their bore is not seen through): off
    max_hollow_between_jaws_m: float = 0.0
    hollow_depth_m: float = 0.008
    centre_slack_m: float = 0.03  # the patch holds the tool for grasp centres this far from the hypothesis
    seed: int = 0  # RANSAC seed (combined with the hypothesis index)
