"""The tool outline above the jaws (housing, IMU, JR3) and the angle search, on analytic scenes with
known answers.

Tool of the cell: housing 100 x 50 mm from the palm (60 mm above the jaw tips) up; the IMU box
36 x 14 x 44 mm on the +y_G side (y_G 25..39 mm, its bottom 63 mm above the tips); the JR3 disc
(85 mm across) 110 mm above the tips. The default test cell's walls are 120 mm high.
"""

import numpy as np
import pytest

from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.algorithm.tool_collision import tool_clearance
from services.vision.algorithm.tool_outline import ToolOutline
from services.vision.synthetic import Box, LyingCylinder

from .collision_check import collisions
from .helpers import angle_err_deg, scene_depth


@pytest.fixture(scope="module")
def tool(gripper):
    X_SG = np.eye(4)
    X_SG[2, 3] = 0.110
    X_SI = np.eye(4)
    X_SI[:3, 3] = [0.0, 0.032, 0.025]
    return ToolOutline.from_wrist(gripper, X_SG, [0.100, 0.050, 0.050], X_SI, [0.036, 0.014, 0.044], 0.085)


def test_outline_of_the_cell_tool(tool, gripper):
    by = {p.name: p for p in tool.prisms}
    assert by["housing"].height_m == pytest.approx(gripper.finger_length_m)
    assert (by["housing"].x_max_m, by["housing"].y_max_m) == pytest.approx((0.05, 0.025))
    imu = by["imu"]
    assert (imu.y_min_m, imu.y_max_m, imu.x_max_m, imu.height_m) == pytest.approx((0.025, 0.039, 0.018, 0.063))
    assert by["jr3"].r_m == pytest.approx(0.0425) and by["jr3"].height_m == pytest.approx(0.110)
    assert not tool.symmetric() and ToolOutline.palm_only(gripper).symmetric()
    # a half turn puts the IMU on the other side
    flipped = {p.name: p for p in tool.flipped().prisms}["imu"]
    assert (flipped.y_min_m, flipped.y_max_m) == pytest.approx((-0.039, -0.025))


def test_tool_clearance_of_single_points(tool):
    """Single points 0.95 m deep, jaw tips at 1.0 m (phi = 0: x_G = x_C, y_G = y_C): the clearance is
    the depth minus the bottom of the lowest prism the point lies under (housing 0.94 m, IMU 0.937 m,
    JR3 0.89 m), inf under none."""
    cases = [((0.0, 0.0), "housing", 0.94), ((0.0, 0.045), "", None), ((0.032, 0.032), "", None),
             ((0.0, 0.041), "jr3", 0.89), ((0.01, 0.03), "imu", 1.0 - 0.063), ((0.049, -0.024), "housing", 0.94)]
    for (x, y), name, bottom in cases:
        gap, hit = tool_clearance(np.float32([x]), np.float32([y]), np.float32([0.95]), tool, (0.0, 0.0), 0.0, 0.9, 0.1)
        if bottom is None:
            assert hit == "" and gap == np.inf, (x, y)
        else:
            assert hit == name and gap == pytest.approx(0.95 - bottom, abs=1e-6), (x, y)
    # turned by pi the IMU's point is under the JR3 only; a pad of 3 mm reaches (0, 0.045) from the JR3
    gap, hit = tool_clearance(np.float32([0.01]), np.float32([0.03]), np.float32([0.95]), tool, (0.0, 0.0), np.pi, 0.9, 0.1)
    assert hit == "jr3"
    gap, hit = tool_clearance(np.float32([0.0]), np.float32([0.045]), np.float32([0.95]), tool, (0.0, 0.0), 0.0, 0.9, 0.1, pad_m=0.003)
    assert hit == "jr3" and gap == pytest.approx(0.06, abs=1e-6)


def test_imu_side_turned_away_from_the_wall(cell_and_walls, gripper, tool):
    """A 60 mm tall part 40 mm from the y_min wall, jaws closing along x_W. The canonical pose
    (x_G = +x_W) has y_G = -y_W: the IMU (out to 39 mm + margins) would reach over the wall and must
    stay 63 mm above the tips, above the wall's top (120 mm): d_a <= 3 mm. Turned by pi (y_G = +y_W)
    the IMU is clear; the JR3 (42.5 mm + margins, over the wall too) stops the tips 10 mm above the
    floor: d_a shrinks to 60 - 10 = 50 mm (a tool part that would touch stops the descent; the pose
    is not refused). The palm-only outline sees neither and descends to d_max = 55 mm."""
    cell, wall_h = cell_and_walls
    part = Box(0.0, cell.bin.y_min_m + 0.040, 0.0, 0.020, 0.050, 0.060)
    depth, _ = scene_depth(cell, wall_h, [part])
    palm = GripperPoseEstimator(cell, gripper, VisionParams()).compute([depth])
    assert palm.status is PoseStatus.POSE
    assert palm.pose.X_WG[:3, 1] == pytest.approx([0.0, -1.0, 0.0], abs=1e-6)
    assert palm.pose.d_a_m == pytest.approx(gripper.finger_length_m - VisionParams().palm_margin_m, abs=1e-3)
    full = GripperPoseEstimator(cell, gripper, VisionParams(), tool=tool).compute([depth])
    assert full.status is PoseStatus.POSE
    pose = full.pose
    assert pose.X_WG[:3, 1] == pytest.approx([0.0, 1.0, 0.0], abs=1e-6)  # IMU towards +y_W, away from the wall
    assert pose.d_a_m == pytest.approx(0.060 - (wall_h - 0.110), abs=1.5e-3)
    assert angle_err_deg(pose.phi_rad, 0.0) < 1.0 and abs(pose.x_m) < 0.002
    # independent check: the IMU box of the returned pose, in W, stays off the wall's volume
    # (G's origin is on the part's top; the tips are d_a further along z_G)
    imu_G = np.array([[x, y, pose.d_a_m - h] for x in (-0.018, 0.018) for y in (0.025, 0.039) for h in (0.063, 0.107)])
    imu_W = imu_G @ pose.X_WG[:3, :3].T + pose.X_WG[:3, 3]
    assert imu_W[:, 1].min() > cell.bin.y_min_m or imu_W[:, 2].min() > wall_h
    # its canonical twin would have put the IMU within the clearance margin of the wall, below its top
    twin_W = imu_G @ (pose.X_WG[:3, :3] @ np.diag([-1.0, -1.0, 1.0])).T + pose.X_WG[:3, 3]
    assert twin_W[:, 1].min() < cell.bin.y_min_m + VisionParams().clearance_margin_m and twin_W[:, 2].min() < wall_h


def test_turned_grasp_when_the_skeleton_angle_puts_a_jaw_on_a_neighbour(cell_and_walls, gripper):
    """A lying cylinder (r 12 mm, 40 mm long, axis along x_W) with a 10.5 mm high cube where the jaw
    closing across its axis comes down: the jaws reach only 13 mm below the top, 6.8 mm below the
    contact level (< 8 mm). Turned, the jaws miss the cube and reach the floor; the pose is
    collision-free (independent check) and no longer across the axis."""
    cell, wall_h = cell_and_walls
    cyl = LyingCylinder(0.0, 0.0, 0.0, 0.012, 0.040)
    cube = Box(0.0, 0.040, 0.0, 0.012, 0.012, 0.0105)
    depth, shapes = scene_depth(cell, wall_h, [cyl, cube])
    fixed = GripperPoseEstimator(cell, gripper, VisionParams(angle_search_deg=0.0)).compute([depth])
    assert fixed.status is PoseStatus.NO_VALID_POSE
    assert all("below the contact level" in h.reason for h in fixed.hypotheses)
    turned = GripperPoseEstimator(cell, gripper, VisionParams()).compute([depth])
    assert turned.status is PoseStatus.POSE, [h.reason for h in turned.hypotheses]
    pose = turned.pose
    assert angle_err_deg(pose.phi_rad, np.pi / 2) >= VisionParams().angle_step_deg - 1e-6
    assert pose.d_a_m == pytest.approx(0.024, abs=1.5e-3)  # down to the floor (2 r)
    assert np.hypot(pose.x_m, pose.y_m) < 0.003
    assert collisions(pose, gripper, shapes, grasped=[cyl]) == []


def test_no_turned_grasp_on_a_region_wider_than_the_jaws(cell_and_walls, gripper):
    """A 120 x 75 mm block is wider than the open jaws less the contact margins (68 mm) across its own
    axis, where it is narrowest: no other angle is tried and the skeleton angle's reason stands."""
    cell, wall_h = cell_and_walls
    block = Box(0.0, 0.0, 0.3, 0.120, 0.075, 0.030)
    depth, _ = scene_depth(cell, wall_h, [block])
    res = GripperPoseEstimator(cell, gripper, VisionParams()).compute([depth])
    assert res.status is PoseStatus.NO_VALID_POSE
    assert any(h.reason == "part wider than the open jaws" for h in res.hypotheses)
