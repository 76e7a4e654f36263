"""Thin parts lying on the bin floor: too shallow for the paper's epsilon_p, they are grasped with
jaws that go down to the floor (``to_support`` poses; the controller lands them with its contact
watch). Known answers: plates and a square ring on the floor, and the same plate lying on a block
(no floor beside it: no such grasp)."""
from __future__ import annotations

import numpy as np
import pytest

from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.synthetic import Box

from .helpers import kinect_frames, scene_depth


# a 5 mm plate is under two of the Kinect's disparity steps at this range (3 mm at 1.04 m): noise-free only
@pytest.mark.parametrize("thickness_m, noise_seed", [(0.005, None), (0.009, None), (0.007, 4), (0.010, 4), (0.007, 5)])
def test_a_plate_on_the_floor_is_grasped_with_the_jaws_down_to_the_floor(cell_and_walls, gripper, thickness_m, noise_seed):
    cell, wall_h = cell_and_walls
    plate = Box(-0.03, 0.02, 0.4, 0.07, 0.04, thickness_m)
    depth, _ = scene_depth(cell, wall_h, [plate])
    frames = [depth] if noise_seed is None else kinect_frames(cell, depth, noise_seed)
    res = GripperPoseEstimator(cell, gripper).compute(frames)
    assert res.status is PoseStatus.POSE, res.hypotheses
    pose = res.pose
    assert pose.to_support
    assert abs(pose.d_a_m - thickness_m) < (0.001 if noise_seed is None else 0.0035)  # the jaws reach the floor
    assert np.hypot(pose.x_m - plate.x_m, pose.y_m - plate.y_m) < 0.006
    # across the plate's 40 mm side: its long axis lies along the jaws
    x_G = pose.X_WG[:3, 0]
    assert abs(x_G[0] * np.cos(plate.yaw_rad) + x_G[1] * np.sin(plate.yaw_rad)) < np.sin(np.deg2rad(10.0))

    paper = GripperPoseEstimator(cell, gripper, VisionParams(support_grasp=False)).compute(frames)
    assert paper.status is PoseStatus.NO_VALID_POSE
    assert any("epsilon_p" in h.reason for h in paper.hypotheses)


def test_a_thin_plate_on_a_block_gets_no_floor_grasp(cell_and_walls, gripper):
    """The jaws beside a plate lying on a wide block would stop on the block, 6 mm below the plate's
    top: not the floor, so the paper's epsilon_p holds."""
    cell, wall_h = cell_and_walls
    block = Box(0.0, 0.0, 0.0, 0.16, 0.14, 0.04)
    plate = Box(0.0, 0.0, 0.4, 0.07, 0.04, 0.006, base_z_m=0.04)
    depth, _ = scene_depth(cell, wall_h, [block, plate])
    res = GripperPoseEstimator(cell, gripper).compute([depth])
    assert res.pose is None or not res.pose.to_support
    near = [h for h in res.hypotheses if np.hypot(*(h.p_W[:2] - [plate.x_m, plate.y_m])) < 0.02]
    assert near and all(h.pose is None for h in near)


def test_a_ring_on_the_floor_is_grasped_around_its_hole(cell_and_walls, gripper):
    """A square washer (56 mm outside, 28 mm hole, 7 mm thick): the correlation's maximum lies in
    the hole, on the floor; the region starts at the ring nearest to it and the jaws close on the
    ring's outside."""
    cell, wall_h = cell_and_walls
    cx, cy, t, side, hole = 0.02, -0.03, 0.007, 0.056, 0.028
    bar = (side - hole) / 2
    ring = [Box(cx, cy + (hole + bar) / 2, 0.0, side, bar, t), Box(cx, cy - (hole + bar) / 2, 0.0, side, bar, t),
            Box(cx + (hole + bar) / 2, cy, 0.0, bar, hole, t), Box(cx - (hole + bar) / 2, cy, 0.0, bar, hole, t)]
    depth, _ = scene_depth(cell, wall_h, ring)
    res = GripperPoseEstimator(cell, gripper).compute([depth])
    assert res.status is PoseStatus.POSE, res.hypotheses
    assert res.pose.to_support and abs(res.pose.d_a_m - t) < 0.003
    assert np.hypot(res.pose.x_m - cx, res.pose.y_m - cy) < 0.006

    no_seed = GripperPoseEstimator(cell, gripper, VisionParams(region_seed_search_m=0.0)).compute([depth])
    assert any(h.reason == "no region at the hypothesis" for h in no_seed.hypotheses)
