"""The tilted approach beside a bin wall (tilted.py). Known answers: boxes against the synthetic bin's
+x wall with this cell's tool (housing, IMU, force sensor) above the jaws."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from binpick.cell.cell import load_cell
from services.vision.algorithm.cell_model import CellModel
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.algorithm.tilted import solid_columns, walls_near
from services.vision.synthetic import Box

from .helpers import kinect_frames, scene_depth

WALL_X_M = 0.20  # the synthetic bin's +x wall (inner face)


@pytest.fixture(scope="module")
def cell_with_tool(cell_and_walls):
    cell, wall_h = cell_and_walls
    return replace(cell, tool=CellModel.from_description(load_cell()).tool), wall_h


def _against_wall(gap_m: float) -> Box:
    """A 60 x 25 x 30 mm box lying along the wall, gap_m from it."""
    return Box(WALL_X_M - 0.0125 - gap_m, 0.0, np.deg2rad(90.0), 0.06, 0.025, 0.03)


@pytest.mark.parametrize("gap_m, noise_seed", [(0.005, None), (0.02, None), (0.01, 2)])
def test_a_part_against_a_wall_is_grasped_tilted_away_from_it(cell_with_tool, gripper, gap_m, noise_seed):
    cell, wall_h = cell_with_tool
    part = _against_wall(gap_m)
    depth, _ = scene_depth(cell, wall_h, [part])
    frames = [depth] if noise_seed is None else kinect_frames(cell, depth, noise_seed)
    vertical = GripperPoseEstimator(cell, gripper, VisionParams(tilt_angles_deg=())).compute(frames)
    assert vertical.status is PoseStatus.NO_VALID_POSE  # the housing or the jaws land on the wall

    res = GripperPoseEstimator(cell, gripper).compute(frames)
    assert res.status is PoseStatus.POSE, res.hypotheses
    pose = res.pose
    z_G, x_G = pose.X_WG[:3, 2], pose.X_WG[:3, 0]
    assert 15.0 <= pose.tilt_deg <= 40.0
    assert np.rad2deg(np.arccos(-z_G[2])) == pytest.approx(pose.tilt_deg, abs=0.5)
    assert z_G[0] > 0.2 and abs(z_G[1]) < 0.02  # the tips lean towards the wall, the tool away from it
    assert abs(x_G[0]) < 0.05  # the jaws close along the wall, across the box
    # the jaws' centre at the box: the tips, d_a down the tilted axis, beside its middle
    tips = pose.X_WG[:3, 3] + pose.d_a_m * z_G
    assert abs(tips[1] - part.y_m) < 0.004 and abs(tips[0] - part.x_m) < 0.012
    assert pose.d_a_m > gripper.epsilon_p_m


def test_a_part_in_the_middle_keeps_the_vertical_approach(cell_with_tool, gripper):
    cell, wall_h = cell_with_tool
    depth, _ = scene_depth(cell, wall_h, [Box(0.0, 0.0, np.deg2rad(90.0), 0.06, 0.025, 0.03)])
    res = GripperPoseEstimator(cell, gripper).compute([depth])
    assert res.status is PoseStatus.POSE and res.pose.tilt_deg == 0.0
    assert np.allclose(res.pose.X_WG[:3, 2], [0.0, 0.0, -1.0], atol=1e-6)


def test_a_tall_neighbour_on_the_inner_side_leaves_no_room_to_lean(cell_with_tool, gripper):
    """A block 90 mm tall (too wide to grasp) 30 mm inside the box: the leaning force sensor would hit
    it; 70 mm away it does not."""
    cell, wall_h = cell_with_tool
    part = _against_wall(0.01)
    for gap_m, expect_pose in ((0.03, False), (0.07, True)):
        block = Box(part.x_m - 0.0125 - gap_m - 0.05, 0.0, 0.0, 0.10, 0.12, 0.09)
        depth, _ = scene_depth(cell, wall_h, [part, block])
        res = GripperPoseEstimator(cell, gripper).compute([depth])
        assert (res.pose is not None) == expect_pose, (gap_m, res.hypotheses)


def test_unseen_space_below_each_point_is_solid_down_to_the_floor():
    points = np.array([[0.1, 0.0, 1.0], [0.0, 0.2, 1.05]], dtype=np.float32)
    cols = solid_columns(points, np.array([0.032, 0.005]), 0.01)
    assert len(cols) == 2 + 3  # 30 mm of the first column in 10 mm steps; 5 mm < one step
    deeper = cols[2:]
    assert np.allclose(deeper[:, 2], [1.01, 1.02, 1.03], atol=1e-6)
    # along the camera ray behind the point: x / z stays the point's
    assert np.allclose(deeper[:, 0] / deeper[:, 2], 0.1, atol=1e-6)


def test_walls_near_a_corner_come_nearest_first_then_the_diagonal(cell_and_walls):
    cell, _ = cell_and_walls
    b = cell.bin
    near = walls_near(b, np.array([b.x_max_m - 0.03, b.y_min_m + 0.05, 0.02]), 0.07)
    assert np.allclose(near[0], [1, 0, 0]) and np.allclose(near[1], [0, -1, 0])
    assert np.allclose(near[2], np.array([1, -1, 0]) / np.sqrt(2))
    assert walls_near(b, np.array([0.0, 0.0, 0.02]), 0.07) == []
