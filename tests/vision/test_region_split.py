"""Merged regions: a part touching a slightly lower, wide neighbour end to end looks like one region
too wide for the jaws; the tighter region (VisionParams.split_region_depths_m) is the part alone,
grasped across its own axis without touching the neighbour (known answer: the top box's pose)."""

import numpy as np
import pytest

from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.synthetic import Box

from .collision_check import collisions
from .helpers import angle_err_deg, kinect_frames, scene_depth

TOP = Box(0.02, -0.01, np.deg2rad(20.0), 0.060, 0.025, 0.040)  # long axis at 20 deg, 40 mm tall
# a wide plate 10 mm lower touching TOP's +x end: within the paper-style region depth (15 mm)
_ax = np.array([np.cos(TOP.yaw_rad), np.sin(TOP.yaw_rad)])
_c = np.array([TOP.x_m, TOP.y_m]) + (0.030 + 0.035) * _ax
LOW = Box(float(_c[0]), float(_c[1]), TOP.yaw_rad, 0.070, 0.075, 0.030)


@pytest.mark.parametrize("noise_seed", [None, 3])
def test_split_region_grasps_the_top_part_alone(cell_and_walls, gripper, noise_seed):
    cell, wall_h = cell_and_walls
    depth, shapes = scene_depth(cell, wall_h, [TOP, LOW])
    frames = [depth] if noise_seed is None else kinect_frames(cell, depth, seed=noise_seed)
    plain = GripperPoseEstimator(cell, gripper, VisionParams(split_region_depths_m=())).compute(frames)
    # one region: part and neighbour together are wider than the open jaws, whatever the axis
    assert plain.status is PoseStatus.NO_VALID_POSE
    assert any("wider than the open jaws" in h.reason for h in plain.hypotheses)
    split = GripperPoseEstimator(cell, gripper, VisionParams(split_region_depths_m=(0.008, 0.004))).compute(frames)
    assert split.status is PoseStatus.POSE, [h.reason for h in split.hypotheses]
    pose = split.pose
    tol = 0.002 if noise_seed is None else 0.004
    assert abs(pose.x_m - TOP.x_m) < tol and abs(pose.y_m - TOP.y_m) < tol
    assert abs(pose.z_m - TOP.height_m) < tol
    assert angle_err_deg(pose.phi_rad, TOP.yaw_rad + np.pi / 2) < (2.0 if noise_seed is None else 3.0)
    assert collisions(pose, gripper, shapes, tol_m=0.001 if noise_seed is None else 0.004, grasped=[TOP]) == []


def test_a_single_free_part_is_grasped_alike_with_and_without_splitting(cell_and_walls, gripper):
    """A free part passes with the paper's region: the tighter ones are never tried (same pose)."""
    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, [Box(0.0, 0.0, 0.3, 0.06, 0.03, 0.03)])
    a = GripperPoseEstimator(cell, gripper, VisionParams(split_region_depths_m=())).compute([depth])
    b = GripperPoseEstimator(cell, gripper, VisionParams(split_region_depths_m=(0.008,))).compute([depth])
    assert a.status is PoseStatus.POSE and b.status is PoseStatus.POSE
    assert np.array_equal(a.pose.X_WG, b.pose.X_WG)
