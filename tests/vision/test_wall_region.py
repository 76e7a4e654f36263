"""A part against the bin wall whose top is a little below the wall's: thresholded, the wall's top
joins the part's region, and jaws that close on that region straddle the wall (one jaw outside the
bin). The walls are never part of a part: every pose keeps its jaws and palm off the wall. The same
part far enough from the wall for the open jaws and their clearance must give a pose (so the check
on the poses is not empty)."""

import numpy as np
import pytest

from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.result import PoseStatus
from services.vision.synthetic import Box

from .collision_check import collisions
from .helpers import kinect_frames, scene_depth

# 60 mm between the part and the wall leave room for the open jaw (40 mm from the centre, 8 mm thick),
# its clearance margin (6 mm) and the tool above it (at 40 mm the wall still stops every grasp);
# against the wall (0 mm) the wall is in the footprint of every grasp across the part
CLEAR_OF_WALL_M = 0.060


@pytest.mark.parametrize("noise_seed", [None, 4])
@pytest.mark.parametrize("split", [(), (0.008, 0.004)])
@pytest.mark.parametrize("below_m,width_m", [(0.008, 0.030), (0.002, 0.030), (0.0, 0.020), (0.004, 0.015)])
@pytest.mark.parametrize("gap_m", [0.0, CLEAR_OF_WALL_M])
def test_wall_top_never_joins_a_part_region(cell_and_walls, gripper, noise_seed, split, below_m, width_m, gap_m):
    cell, wall_h = cell_and_walls
    y_wall = cell.bin.y_max_m
    # a box along the wall, gap_m from it, its top below_m below the wall's top
    box = Box(0.02, y_wall - width_m / 2 - gap_m, 0.0, 0.070, width_m, wall_h - below_m)
    depth, shapes = scene_depth(cell, wall_h, [box])
    frames = [depth] if noise_seed is None else kinect_frames(cell, depth, seed=noise_seed)
    res = GripperPoseEstimator(cell, gripper, VisionParams(max_valid_poses=3, split_region_depths_m=split)).compute(frames)
    tol = 0.001 if noise_seed is None else 0.003
    valid = [h.pose for h in res.hypotheses if h.pose is not None]
    if gap_m >= CLEAR_OF_WALL_M:
        assert res.status is PoseStatus.POSE and valid, [h.reason for h in res.hypotheses]
    for pose in valid:
        assert collisions(pose, gripper, shapes, tol_m=tol, grasped=[box]) == [], (pose.x_m, pose.y_m, np.degrees(pose.phi_rad))
        assert cell.bin.y_min_m < pose.y_m < y_wall
