"""Outer grasps slid along the part's axis towards the centre of its whole region (slide.py), on
analytic scenes with known answers.

The rod: a big-end ring (outer radius 36 mm, bore 23 mm, 20 mm high) centred at x = -70 mm, a
small-end ring (18 / 11 mm) at x = +70 mm and a 20 mm wide shank between them (top 20 mm), axis
along x_W. The big end is wider than the open jaws (80 mm) less the contact margins; the jaws closing
across the shank (along y_W) clear it when their band (half width 8 mm + clearance 6 mm + the
half-pixel pad) stays beyond the ring's outline at the jaws' inner edge (shank half width 10 mm +
contact margin 6 mm): x >= -70 + sqrt(36^2 - 16^2) + 14 + pad = -23.8 + pad mm.
"""

import numpy as np
import pytest

from services.vision.algorithm.footprint import JawScene, evaluate_jaws
from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.algorithm.slide import part_extent, slide_centres
from services.vision.synthetic import Box, Cylinder, LyingCylinder

from .collision_check import collisions
from .helpers import angle_err_deg, scene_depth


def test_candidates_lie_on_the_axis_from_the_centroid_back():
    """A 100 x 10 mm bar of points along x from 0 to 100 mm (centroid x = 50 mm), grasp centre at
    x = 10 mm: candidates at 50, 45, ..., 15 mm on the axis (step 5 mm), the last one at least half a
    step from the grasp centre; the bar's direction is the principal one. A point of a neighbour 30 mm
    across the axis (outside the band) does not move the centroid."""
    xs, ys = np.meshgrid(np.arange(0.0, 0.1001, 0.001), np.arange(-0.005, 0.0051, 0.001))
    X = np.concatenate([xs.ravel(), np.full(200, 0.09)]).astype(np.float32)
    Y = np.concatenate([ys.ravel(), np.full(200, 0.03)]).astype(np.float32)
    extent = np.ones(X.shape, dtype=bool)
    cands, direction = slide_centres(X, Y, extent, (0.010, 0.0), np.array([1.0, 0.02]), 0.005, 0.02, 0.002)
    assert [c[0] for c in cands] == pytest.approx([0.050 - 0.005 * k for k in range(8)], abs=1e-4)
    assert all(abs(c[1]) < 1e-3 for c in cands)
    assert abs(direction[1]) < 1e-3
    # a grasp centre at the centroid: nothing to slide
    assert slide_centres(X, Y, extent, (0.048, 0.0), np.array([1.0, 0.0]), 0.005, 0.02, 0.002)[0] == []
    # candidates off the part are left out: a gap in the bar between 20 and 40 mm
    gap = ~((X > 0.020) & (X < 0.040) & (np.abs(Y) < 0.006))
    cands, _ = slide_centres(X, Y, gap, (0.010, 0.0), np.array([1.0, 0.0]), 0.005, 0.02, 0.002)
    assert all(not (0.0225 < c[0] < 0.0375) for c in cands) and len(cands) >= 4


def test_part_extent_is_the_component_holding_the_seed():
    solid = np.zeros((20, 30), dtype=bool)
    solid[2:6, 2:25] = True  # the part, reaching beyond the seed's window
    solid[10:15, 5:10] = True  # another part
    seed = np.zeros_like(solid)
    seed[3:5, 2:6] = True
    ext = part_extent(solid, seed)
    assert ext.sum() == 4 * 23 and not ext[10:15, 5:10].any()


def _rod(x0: float = 0.0):
    return [Cylinder(x0 - 0.07, 0.0, 0.036, 0.020, 0.023), Cylinder(x0 + 0.07, 0.0, 0.018, 0.020, 0.011),
            Box(x0, 0.0, 0.0, 0.104, 0.020, 0.017, 0.003)]


def test_grasp_on_a_rod_slides_towards_the_big_end(cell_and_walls, gripper):
    """Without the slide the jaws hold the rod where the correlation peaks, more than 20 mm towards the
    small end; with it they close across the shank right beside the big end (within one step and a
    pixel of the nearest clear position), collision-free (independent check), as deep as before."""
    cell, wall_h = cell_and_walls
    parts = _rod()
    depth, shapes = scene_depth(cell, wall_h, parts)
    p = VisionParams(max_valid_poses=3, centre_slack_m=0.07, slide_step_m=0.005)
    fixed = GripperPoseEstimator(cell, gripper, VisionParams(max_valid_poses=3, centre_slack_m=0.07, slide_step_m=0.0)).compute([depth])
    assert fixed.status is PoseStatus.POSE and fixed.pose.x_m > 0.02
    res = GripperPoseEstimator(cell, gripper, p).compute([depth])
    assert res.status is PoseStatus.POSE, [h.reason for h in res.hypotheses]
    pad = 0.75 * (cell.X_WC[2, 3] - 0.020) / cell.camera.fx
    x_clear = -0.070 + np.sqrt(0.036**2 - (0.010 + p.outer_contact_margin_m) ** 2) + gripper.jaw_width_m / 2 + p.clearance_margin_m + pad
    valid = [h.pose for h in res.hypotheses if h.valid]
    for pose in valid:
        assert x_clear - 0.002 <= pose.x_m <= x_clear + p.slide_step_m + 0.002
        assert abs(pose.y_m) < 0.002 and angle_err_deg(pose.phi_rad, np.pi / 2) < 2.0
        assert pose.overlap_m >= fixed.pose.overlap_m - p.slide_quality_tol_m
        assert collisions(pose, gripper, shapes, grasped=parts) == []


def test_slide_stops_where_a_neighbour_blocks_the_jaws(cell_and_walls, gripper):
    """A 30 mm tall block beside the shank at x = -10 mm (in the jaws' way there): the slid grasp stops
    short of it, still collision-free and nearer the big end than without the slide."""
    cell, wall_h = cell_and_walls
    parts = _rod()
    block = Box(-0.010, 0.045, 0.0, 0.012, 0.012, 0.030)
    depth, shapes = scene_depth(cell, wall_h, parts + [block])
    fixed = GripperPoseEstimator(cell, gripper, VisionParams(max_valid_poses=3, centre_slack_m=0.07, slide_step_m=0.0)).compute([depth])
    res = GripperPoseEstimator(cell, gripper, VisionParams(max_valid_poses=3, centre_slack_m=0.07, slide_step_m=0.005)).compute([depth])
    assert fixed.status is PoseStatus.POSE and res.status is PoseStatus.POSE
    assert res.pose.x_m < fixed.pose.x_m - 0.005
    # the block's footprint grown by the jaw's half width and the clearance: the jaws' band stays off it
    assert res.pose.x_m > -0.010 + 0.006 + gripper.jaw_width_m / 2 + VisionParams().clearance_margin_m - 0.001
    assert collisions(res.pose, gripper, shapes, grasped=parts) == []


def test_rescue_along_the_axis_when_a_neighbour_stops_the_jaws(cell_and_walls, gripper):
    """A lying cylinder (r 12 mm, 100 mm long, along x_W) with a 10.5 mm high cube beside its middle
    (centre y = 40 mm) where the jaws closing across it come down: there they reach only 6.8 mm below
    the contact level (< 8 mm), and without the angle search nothing passes. The rescue moves the
    jaws along the axis to the nearest step whose band clears the cube grown by the jaw's half
    width, the clearance and the pad (|x| >= 6 + 8 + 6 mm + pad), down to the floor, collision-free."""
    cell, wall_h = cell_and_walls
    cyl = LyingCylinder(0.0, 0.0, 0.0, 0.012, 0.100)
    cube = Box(0.0, 0.040, 0.0, 0.012, 0.012, 0.0105)
    depth, shapes = scene_depth(cell, wall_h, [cyl, cube])
    p = VisionParams(angle_search_deg=0.0, rescue_step_m=0.01)
    fixed = GripperPoseEstimator(cell, gripper, VisionParams(angle_search_deg=0.0, rescue_step_m=0.0)).compute([depth])
    assert fixed.status is PoseStatus.NO_VALID_POSE
    assert all("below the contact level" in h.reason for h in fixed.hypotheses)
    res = GripperPoseEstimator(cell, gripper, p).compute([depth])
    assert res.status is PoseStatus.POSE, [h.reason for h in res.hypotheses]
    pose = res.pose
    pad = 0.75 * (cell.X_WC[2, 3] - 0.024) / cell.camera.fx
    x_clear = 0.006 + gripper.jaw_width_m / 2 + p.clearance_margin_m + pad
    assert x_clear - 0.001 <= abs(pose.x_m) <= x_clear + p.rescue_step_m + 0.001
    assert abs(pose.y_m) < 0.002 and angle_err_deg(pose.phi_rad, np.pi / 2) < 2.0
    assert pose.d_a_m == pytest.approx(0.024, abs=1.5e-3)
    assert collisions(pose, gripper, shapes, grasped=[cyl]) == []


def _v_shape(opening_deg: float, length_m: float, height_m: float = 0.016) -> list:
    """Two 16 mm wide arms of length_m meeting at the origin, opening_deg apart, symmetric about x_W."""
    arms = []
    for sg in (1.0, -1.0):
        t = np.deg2rad(sg * opening_deg / 2.0)
        arms.append(Box(length_m / 2 * np.cos(t), length_m / 2 * np.sin(t), t, length_m, 0.016, height_m))
    return arms


def test_v_shaped_part_is_held_by_one_arm_from_its_skeleton(cell_and_walls, gripper):
    """A V of two 100 mm arms 60 deg apart. The correlation's best maximum lies on the floor between
    the arms; moved to the part (snap) its region is the whole V, wider than the open jaws across the
    window's axis, and every jaw placed across an arm near the vertex lands on the other arm. The
    skeleton rescue closes the jaws across one arm far enough out that the other arm is beyond the
    jaws' footprints: on that arm's centre line, across it (within 3 deg), collision-free with the
    other arm (independent check); without the snap or without the rescue there is no pose."""
    cell, wall_h = cell_and_walls
    arms = _v_shape(60.0, 0.100)
    depth, shapes = scene_depth(cell, wall_h, arms)
    base = dict(centre_slack_m=0.07, contacts_within_open_jaws=True)
    for kw in (dict(rescue_step_m=0.0, snap_radius_m=0.015), dict(rescue_step_m=0.01, snap_radius_m=0.0)):
        assert GripperPoseEstimator(cell, gripper, VisionParams(**base, **kw)).compute([depth]).status is PoseStatus.NO_VALID_POSE, kw
    res = GripperPoseEstimator(cell, gripper, VisionParams(**base, rescue_step_m=0.01, snap_radius_m=0.015)).compute([depth])
    assert res.status is PoseStatus.POSE, [h.reason for h in res.hypotheses]
    pose = res.pose
    held = [a for a in arms if abs(np.sin(a.yaw_rad) * pose.x_m - np.cos(a.yaw_rad) * pose.y_m) < 0.002]
    assert len(held) == 1
    arm = held[0]
    s = np.cos(arm.yaw_rad) * pose.x_m + np.sin(arm.yaw_rad) * pose.y_m  # distance from the vertex along the arm
    assert 0.03 < s < 0.1
    assert angle_err_deg(pose.phi_rad, arm.yaw_rad + np.pi / 2) < 3.0
    assert pose.d_a_m == pytest.approx(0.016, abs=1.5e-3)
    assert collisions(pose, gripper, shapes, grasped=held) == []


def test_part_points_beyond_the_open_jaws_are_no_contacts(gripper):
    """A 20 mm wide bar across the closing axis x at the centre, and a piece of the same part (an
    L's other arm) in the jaws' band 60 mm out, beyond the open jaw's outer face (48 mm + clearance
    5 mm): the jaws close on the bar (contact radius 10 mm) and reach the floor; counting every part
    point in the band, the part is 'wider than the open jaws'. The arm moved to 45 mm lies under the
    open jaw: d_a is its depth (an obstacle), not a contact (counting every point, the jaws centre
    19 mm out and close on both). A 65 mm wide plate from -20 to +45 mm: the cut moves with the
    self-centring, the jaws centre on the plate (12.5 mm) with contacts 32.5 mm out on both sides."""
    z_top, floor = 1.0, 1.03
    a = np.arange(-0.07, 0.0705, 0.001, dtype=np.float32)
    X, Y = (v.ravel() for v in np.meshgrid(a, a))
    for arm_x, d_expect in ((0.060, 0.03), (0.045, 0.0)):
        part = (np.abs(X) <= 0.010) | ((np.abs(X - arm_x) <= 0.003) & (np.abs(Y) <= 0.03))
        D = np.where(part, z_top, floor).astype(np.float32)
        scene = JawScene(X, Y, D, X[part], Y[part], D[part])
        ev = evaluate_jaws(scene, (0.0, 0.0), z_top, 0.0, gripper, GraspType.OUTER, 0.004, clearance_m=0.005, contacts_within_open_jaws=True)
        assert ev.reason == "" and ev.contact_radii_m == pytest.approx((0.010, 0.010), abs=1e-3)
        assert ev.d_jaw_m == pytest.approx(d_expect, abs=1e-6)
        old = evaluate_jaws(scene, (0.0, 0.0), z_top, 0.0, gripper, GraspType.OUTER, 0.004, clearance_m=0.005, contacts_within_open_jaws=False)
        if arm_x > 0.05:
            assert old.reason == "part wider than the open jaws"
        else:
            assert old.reason == "" and old.centre_m[0] == pytest.approx(0.019, abs=1e-3)
    plate = (X >= -0.020) & (X <= 0.045) & (np.abs(Y) <= 0.03)
    D = np.where(plate, z_top, floor).astype(np.float32)
    ev = evaluate_jaws(JawScene(X, Y, D, X[plate], Y[plate], D[plate]), (0.0, 0.0), z_top, 0.0, gripper, GraspType.OUTER, 0.004,
                       contacts_within_open_jaws=True)
    assert ev.reason == "" and ev.centre_m[0] == pytest.approx(0.0125, abs=1e-3)
    assert ev.contact_radii_m == pytest.approx((0.0325, 0.0325), abs=1e-3) and ev.d_jaw_m == pytest.approx(0.03, abs=1e-6)
