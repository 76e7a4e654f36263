"""Outer-grasp margins and quality: clearance around the open jaws, the jaws' contact level on the
part, and the ranking of valid poses (known answers on point sets and analytic depth images)."""

import numpy as np
import pytest

from services.vision.algorithm.footprint import JawScene, evaluate_jaws
from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.synthetic import Box

from .helpers import scene_depth

Z_TOP = 1.0  # depth of the grasped surface (m)


def _grid(half_m: float, step_m: float = 0.001):
    a = np.arange(-half_m, half_m + step_m / 2, step_m, dtype=np.float32)
    X, Y = np.meshgrid(a, a)
    return X.ravel(), Y.ravel()


def _scene(depth_fn, part_fn):
    """Points on a 1 mm grid with depth depth_fn(X, Y); the part (contact) points where part_fn."""
    X, Y = _grid(0.07)
    D = depth_fn(X, Y).astype(np.float32)
    part = part_fn(X, Y)
    return JawScene(X, Y, D, X[part], Y[part], D[part])


def test_clearance_grows_the_footprint_outwards_and_sideways(gripper):
    """A tall obstacle 3 mm outside the open jaw's outer face: unseen without clearance, limiting with it."""
    r_out = gripper.gap_max_m / 2 + gripper.jaw_thickness_m  # 48 mm
    part = lambda X, Y: (np.abs(X) <= 0.01) & (np.abs(Y) <= 0.03)  # 20 mm across the closing axis x
    floor_d, obst_d = Z_TOP + 0.03, Z_TOP + 0.01

    def depth(X, Y):
        d = np.where(part(X, Y), Z_TOP, floor_d)
        return np.where((X >= r_out + 0.003) & (X <= r_out + 0.010) & (np.abs(Y) <= 0.005), obst_d, d)

    scene = _scene(depth, part)
    plain = evaluate_jaws(scene, (0.0, 0.0), Z_TOP, 0.0, gripper, GraspType.OUTER, 0.004)
    assert plain.reason == "" and plain.d_jaw_m == pytest.approx(0.03, abs=1e-6)
    grown = evaluate_jaws(scene, (0.0, 0.0), Z_TOP, 0.0, gripper, GraspType.OUTER, 0.004, clearance_m=0.005)
    assert grown.d_jaw_m == pytest.approx(0.01, abs=1e-6)
    # sideways: an obstacle 3 mm beside the jaw's band (|tau| = w/2 + 3 mm) within the jaw's radial span
    side = lambda X, Y: (np.abs(Y - (gripper.jaw_width_m / 2 + 0.0035)) <= 0.0005) & (X >= 0.02) & (X <= 0.04)
    scene2 = _scene(lambda X, Y: np.where(part(X, Y), Z_TOP, np.where(side(X, Y), obst_d, floor_d)),
                    lambda X, Y: (np.abs(X) <= 0.01) & (np.abs(Y) <= 0.003))
    assert evaluate_jaws(scene2, (0.0, 0.0), Z_TOP, 0.0, gripper, GraspType.OUTER, 0.004).d_jaw_m == pytest.approx(0.03, abs=1e-6)
    assert evaluate_jaws(scene2, (0.0, 0.0), Z_TOP, 0.0, gripper, GraspType.OUTER, 0.004, clearance_m=0.005).d_jaw_m == pytest.approx(0.01, abs=1e-6)


def test_contact_level_is_the_depth_of_the_outermost_part_points(gripper):
    """A lying cylinder's top (radius R, axis along y): the part region reaches |x| <= 20 mm; the jaws
    first touch it at the region's edge, R - sqrt(R^2 - x^2) below the top."""
    R, half = 0.03, 0.02
    part = lambda X, Y: (np.abs(X) <= half + 1e-6) & (np.abs(Y) <= 0.04)

    def depth(X, Y):
        x = np.minimum(np.abs(X), R)
        return Z_TOP + R - np.sqrt(R * R - x * x)

    scene = _scene(depth, part)
    ev = evaluate_jaws(scene, (0.0, 0.0), Z_TOP, 0.0, gripper, GraspType.OUTER, 0.004, contact_band_m=0.0005)
    assert ev.reason == ""
    assert ev.contact_level_m == pytest.approx(R - np.sqrt(R * R - half * half), abs=2e-5)
    # a flat-topped box: the jaws touch it at its top edge
    box = _scene(lambda X, Y: np.where(part(X, Y), Z_TOP, Z_TOP + 0.03), part)
    assert evaluate_jaws(box, (0.0, 0.0), Z_TOP, 0.0, gripper, GraspType.OUTER, 0.004).contact_level_m == pytest.approx(0.0, abs=1e-6)


def test_shallow_grasp_below_the_contact_level_is_rejected(cell_and_walls, gripper):
    """A 14 mm box on the free floor: its jaws reach 14 mm below the contact at its top edge; an
    overlap demand of 8 mm passes it, one of 16 mm rejects it for that reason, unless the jaws may go
    down to the floor (the thin-part grasp: then that is what the pose says)."""
    cell, wall_h = cell_and_walls
    est = GripperPoseEstimator(cell, gripper, VisionParams(min_contact_overlap_m=0.008))
    on_floor = Box(0.0, 0.0, 0.3, 0.06, 0.025, 0.014)
    depth, _ = scene_depth(cell, wall_h, [on_floor])
    res = est.compute([depth])
    assert res.status is PoseStatus.POSE
    assert res.pose.d_a_m - res.pose.contact_level_m >= 0.008
    assert not res.pose.to_support
    strict = GripperPoseEstimator(cell, gripper, VisionParams(min_contact_overlap_m=0.016, support_grasp=False))
    res2 = strict.compute([depth])
    assert res2.status is PoseStatus.NO_VALID_POSE
    assert any("below the contact level" in h.reason for h in res2.hypotheses)
    to_floor = GripperPoseEstimator(cell, gripper, VisionParams(min_contact_overlap_m=0.016)).compute([depth])
    assert to_floor.status is PoseStatus.POSE and to_floor.pose.to_support


def test_close_neighbour_is_kept_clear_by_the_clearance_margin(cell_and_walls, gripper):
    """A tall wide block whose face is 3 mm beyond the open jaws' outer face: with a 6 mm clearance
    margin no pose is chosen on the small box beside it; without the margin there is one (at the
    skeleton's angle: turned 60 deg the jaws would fit diagonally, see test_angle_search)."""
    cell, wall_h = cell_and_walls
    r_out = gripper.gap_max_m / 2 + gripper.jaw_thickness_m
    target = Box(0.0, 0.0, 0.0, 0.06, 0.02, 0.03)  # jaws close along y (across the short side)
    block = Box(0.0, r_out + 0.003 + 0.05, 0.0, 0.12, 0.10, 0.045)  # wider than the open jaws
    depth, _ = scene_depth(cell, wall_h, [target, block])
    loose = GripperPoseEstimator(cell, gripper, VisionParams(clearance_margin_m=0.0, outer_contact_margin_m=0.0035, angle_search_deg=0.0))
    res = loose.compute([depth])
    assert res.status is PoseStatus.POSE and abs(res.pose.x_m) < 0.003 and abs(res.pose.y_m) < 0.003
    tight = GripperPoseEstimator(cell, gripper, VisionParams(clearance_margin_m=0.006, outer_contact_margin_m=0.0035, angle_search_deg=0.0))
    res2 = tight.compute([depth])
    assert res2.pose is None or np.hypot(res2.pose.x_m, res2.pose.y_m) > 0.03


def test_valid_poses_are_ranked_by_reach_below_the_contact(cell_and_walls, gripper):
    """Two valid boxes: A (50 mm) beside a 25 mm plate is evaluated first but its jaws reach only
    25 mm down (to the plate's top); B (35 mm, on the free floor) reaches 35 mm and is returned."""
    cell, wall_h = cell_and_walls
    a = Box(-0.06, -0.03, 0.0, 0.05, 0.02, 0.05)
    plate = Box(-0.06, 0.04, 0.0, 0.12, 0.10, 0.025)  # wider than the open jaws: never a pose itself
    b = Box(0.08, -0.05, 0.4, 0.05, 0.02, 0.035)
    depth, _ = scene_depth(cell, wall_h, [a, plate, b])
    first = GripperPoseEstimator(cell, gripper, VisionParams(max_valid_poses=1, quality_cap_m=0.05)).compute([depth])
    assert abs(first.pose.x_m - a.x_m) < 0.003 and first.pose.overlap_m == pytest.approx(0.025, abs=0.002)
    ranked = GripperPoseEstimator(cell, gripper, VisionParams(max_valid_poses=2, quality_cap_m=0.05)).compute([depth])
    valid = [h for h in ranked.hypotheses if h.valid]
    assert len(valid) == 2 and valid[0].pose.x_m == pytest.approx(first.pose.x_m)
    assert ranked.pose is valid[1].pose and abs(ranked.pose.x_m - b.x_m) < 0.003
    assert ranked.pose.overlap_m == pytest.approx(0.035, abs=0.002)
    # beyond the cap every grasp counts alike: the evaluation order decides
    capped = GripperPoseEstimator(cell, gripper, VisionParams(max_valid_poses=2, quality_cap_m=0.02)).compute([depth])
    assert capped.pose.x_m == pytest.approx(first.pose.x_m)


def test_every_part_point_in_a_jaws_band_is_a_contact(gripper):
    """A 20 mm wide bar across the closing axis x at the centre, and a piece of the same part (an L's
    other arm) in the jaws' band: 60 mm out, beyond the open jaw's outer face, the part is wider than
    the open jaws (the contact radius is its farthest point in the band, 60 mm); 45 mm out, the
    jaws centre themselves between the bar's far edge and the arm (19 mm) and reach the floor."""
    z_top, floor = 1.0, 1.03
    a = np.arange(-0.07, 0.0705, 0.001, dtype=np.float32)
    X, Y = (v.ravel() for v in np.meshgrid(a, a))
    for arm_x in (0.060, 0.045):
        part = (np.abs(X) <= 0.010) | ((np.abs(X - arm_x) <= 0.003) & (np.abs(Y) <= 0.03))
        D = np.where(part, z_top, floor).astype(np.float32)
        ev = evaluate_jaws(JawScene(X, Y, D, X[part], Y[part], D[part]), (0.0, 0.0), z_top, 0.0, gripper, GraspType.OUTER, 0.004,
                           clearance_m=0.005)
        if arm_x > 0.05:
            assert ev.reason == "part wider than the open jaws"
        else:
            assert ev.reason == "" and ev.centre_m[0] == pytest.approx(0.019, abs=1e-3)
            assert ev.contact_radii_m == pytest.approx((0.029, 0.029), abs=1e-3)
            assert ev.d_jaw_m == pytest.approx(floor - z_top, abs=1e-6)
