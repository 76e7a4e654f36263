"""Acceptance tests of Algorithm 1 on analytic depth images with known answers (issue 4)."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from binpick.cell.gripper import load_gripper
from services.vision.algorithm.kernel import GraspType
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.synthetic import Box, Cylinder

from .collision_check import collisions
from .helpers import angle_err_deg, kinect_frames, scene_depth

BOXES = [  # x, y, yaw_deg, size_x, size_y, height (m)
    (0.030, -0.020, 30.0, 0.060, 0.025, 0.030),
    (-0.080, 0.050, -65.0, 0.070, 0.030, 0.025),
    (0.100, 0.060, 100.0, 0.050, 0.020, 0.040),
    (-0.020, -0.070, 5.0, 0.060, 0.035, 0.020),
]


@pytest.mark.parametrize("x,y,yaw_deg,sx,sy,h", BOXES)
def test_box_pose_without_noise(estimator, cell_and_walls, gripper, x, y, yaw_deg, sx, sy, h):
    cell, wall_h = cell_and_walls
    box = Box(x, y, np.deg2rad(yaw_deg), sx, sy, h)
    depth, shapes = scene_depth(cell, wall_h, [box])
    res = estimator.compute([depth])
    assert res.status is PoseStatus.POSE, (res.reason, res.hypotheses)
    pose = res.pose
    assert abs(pose.x_m - x) < 0.002 and abs(pose.y_m - y) < 0.002
    assert abs(pose.z_m - h) < 0.002  # the grasped surface: the box's top
    # the jaws close across the long axis (x of the box when size_x > size_y)
    assert angle_err_deg(pose.phi_rad, np.deg2rad(yaw_deg) + np.pi / 2) < 2.0
    # free floor around it: the jaws may go down to the floor
    assert abs(pose.d_a_m - min(h, gripper.finger_length_m - 0.005)) < 0.002
    assert collisions(pose, gripper, shapes) == []
    # the features: the box's long axis and its extent
    f = res.features
    assert angle_err_deg(f.angle_rad, np.deg2rad(yaw_deg)) < 2.0
    assert abs(f.length_m - sx) < 0.004 and abs(f.width_m - sy) < 0.004
    # the outputs a service publishes: stage timings (values not asserted), the correlation map
    assert {"average", "calibration", "preprocess", "correlation", "maxima", "evaluation", "total"} <= set(res.timings_s)
    assert all(t >= 0.0 for t in res.timings_s.values())
    assert res.correlation.shape == (480 // res.search_factor, 640 // res.search_factor)
    # the pose frame: z_G points down (approach), x_G is the closing direction
    assert np.allclose(pose.X_WG[:3, 2], [0, 0, -1], atol=1e-9)
    assert np.isclose(np.arctan2(pose.X_WG[1, 0], pose.X_WG[0, 0]), pose.phi_rad)


@pytest.mark.parametrize("case,seed", [(0, 1), (1, 2), (2, 3), (3, 4)])
def test_box_pose_with_kinect_noise(estimator, cell_and_walls, gripper, case, seed):
    cell, wall_h = cell_and_walls
    x, y, yaw_deg, sx, sy, h = BOXES[case]
    depth, shapes = scene_depth(cell, wall_h, [Box(x, y, np.deg2rad(yaw_deg), sx, sy, h)])
    res = estimator.compute(kinect_frames(cell, depth, seed=seed, n=3))
    assert res.status is PoseStatus.POSE, (res.reason, res.hypotheses)
    pose = res.pose
    assert abs(pose.x_m - x) < 0.004 and abs(pose.y_m - y) < 0.004
    assert abs(pose.z_m - h) < 0.004
    assert angle_err_deg(pose.phi_rad, np.deg2rad(yaw_deg) + np.pi / 2) < 3.0
    assert collisions(pose, gripper, shapes, tol_m=0.004) == []


def test_ring_gives_inner_grasp_at_its_centre(cell_and_walls, gripper):
    cell, wall_h = cell_and_walls
    est = GripperPoseEstimator(cell, gripper, VisionParams(grasp=GraspType.INNER))
    ring = Cylinder(0.04, -0.03, radius_m=0.035, height_m=0.02, inner_radius_m=0.018)
    depth, _ = scene_depth(cell, wall_h, [ring])
    for frames in ([depth], kinect_frames(cell, depth, seed=5)):
        res = est.compute(frames)
        assert res.status is PoseStatus.POSE, (res.reason, res.hypotheses)
        assert np.hypot(res.pose.x_m - 0.04, res.pose.y_m + 0.03) < 0.003
        assert abs(res.pose.z_m - 0.02) < 0.003  # top of the hole's wall
        assert abs(res.pose.d_a_m - 0.02) < 0.004  # the jaws reach the floor through the hole
        assert res.pose.grasp == "inner"


def test_inner_grasp_rejects_a_hole_too_small_for_the_closed_jaws(cell_and_walls, gripper):
    cell, wall_h = cell_and_walls
    est = GripperPoseEstimator(cell, gripper, VisionParams(grasp=GraspType.INNER))
    ring = Cylinder(0.0, 0.0, radius_m=0.03, height_m=0.02, inner_radius_m=0.008)  # 16 mm hole < 20 mm of closed jaws
    depth, _ = scene_depth(cell, wall_h, [ring])
    res = est.compute([depth])
    assert res.status is PoseStatus.NO_VALID_POSE and res.pose is None
    assert all(h.reason for h in res.hypotheses)


@pytest.mark.parametrize("noise_seed", [None, 6, 9])
def test_touching_boxes_no_grasp_hits_the_neighbour(estimator, cell_and_walls, gripper, noise_seed):
    cell, wall_h = cell_and_walls
    tol = 0.001 if noise_seed is None else 0.004
    # c (45 mm) touches a lower box d (20 mm); e (30 mm) touches a taller box f (50 mm)
    c = Box(0.09, -0.02, np.deg2rad(90), 0.060, 0.022, 0.045)
    d = Box(0.09 + 0.011 + 0.015, -0.02, np.deg2rad(90), 0.060, 0.030, 0.020)
    e = Box(-0.08, 0.0, 0.0, 0.060, 0.025, 0.030)
    f = Box(-0.08, 0.025, 0.0, 0.060, 0.025, 0.050)
    depth, shapes = scene_depth(cell, wall_h, [c, d, e, f])
    frames = [depth] if noise_seed is None else kinect_frames(cell, depth, seed=noise_seed)
    res = estimator.compute(frames)
    assert res.status is PoseStatus.POSE, (res.reason, res.hypotheses)
    pose = res.pose
    assert collisions(pose, gripper, shapes, tol_m=tol) == []
    # the neighbour matters: descending to the floor instead of d_a would hit it
    assert pose.d_a_m < pose.z_m - 0.01
    assert collisions(replace(pose, d_a_m=pose.z_m), gripper, shapes, tol_m=tol) != []
    # with the alternatives too: every valid pose is collision-free, and none lies on the lower box e
    # of the pair e, f (its jaws or palm would hit the taller f)
    alternatives = GripperPoseEstimator(cell, gripper, VisionParams(max_valid_poses=3)).compute(frames)
    valid = [h.pose for h in alternatives.hypotheses if h.valid]
    assert len(valid) >= 2
    for p in valid:
        assert collisions(p, gripper, shapes, tol_m=tol) == []
        assert not (abs(p.x_m - e.x_m) < e.size_x_m / 2 and abs(p.y_m - e.y_m) < e.size_y_m / 2), (p.x_m, p.y_m)


def test_touching_boxes_of_equal_height_are_grasped_as_one(estimator, cell_and_walls, gripper):
    """Two equal boxes side by side look like one slab in depth: the jaws close on both (a double
    pick, the paper's method has no object model), never between them."""
    cell, wall_h = cell_and_walls
    a = Box(0.0, 0.0, 0.0, 0.060, 0.025, 0.030)
    b = Box(0.0, 0.025, 0.0, 0.060, 0.025, 0.030)
    depth, shapes = scene_depth(cell, wall_h, [a, b])
    for frames in ([depth], kinect_frames(cell, depth, seed=10)):
        res = estimator.compute(frames)
        assert res.status is PoseStatus.POSE
        assert collisions(res.pose, gripper, shapes, tol_m=0.004, grasped=[a, b]) == []


def test_part_against_the_bin_wall_gives_no_pose_that_hits_the_wall(estimator, cell_and_walls, gripper):
    cell, wall_h = cell_and_walls
    y_wall = cell.bin.y_max_m
    box = Box(0.0, y_wall - 0.0125, 0.0, 0.060, 0.025, 0.030)  # long side against the wall
    depth, shapes = scene_depth(cell, wall_h, [box])
    for frames in ([depth], kinect_frames(cell, depth, seed=7)):
        res = estimator.compute(frames)
        if res.status is PoseStatus.POSE:
            assert collisions(res.pose, gripper, shapes, tol_m=0.002) == []
        else:
            assert res.status is PoseStatus.NO_VALID_POSE
        # the box was found and rejected because of what the depth image shows of the wall
        near = [h for h in res.hypotheses if abs(h.pixel[1] - cell.project_W(np.array([0.0, y_wall - 0.0125, 0.03]))[0][1]) < 15]
        assert near and all(("palm" in h.reason) or ("approach depth" in h.reason) for h in near)
    # control: the same box away from the wall is grasped
    depth2, _ = scene_depth(cell, wall_h, [Box(0.0, 0.0, 0.0, 0.060, 0.025, 0.030)])
    assert estimator.compute([depth2]).status is PoseStatus.POSE


def test_empty_bin(estimator, cell_and_walls):
    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, [])
    assert estimator.compute([depth]).status is PoseStatus.BIN_EMPTY
    assert estimator.compute(kinect_frames(cell, depth, seed=8)).status is PoseStatus.BIN_EMPTY


def test_bad_frames_give_a_status_not_an_exception(estimator, cell_and_walls):
    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, [Box(0.0, 0.0, 0.0, 0.06, 0.025, 0.03)])
    nan = depth.copy()
    nan[100, 100] = np.nan
    cases = {
        "NaN": [nan],
        "zero": [np.zeros((480, 640), np.uint16)] * 3,
        "shape": [np.ones((240, 320), np.uint16)],
        "no frames": [],
        "dtype": [np.ones((480, 640), np.int32)],
        "one bad of three": [depth, depth[:, :-1], depth],
    }
    for name, frames in cases.items():
        res = estimator.compute(frames)
        assert res.status is PoseStatus.INVALID_FRAME, name
        assert res.reason and res.pose is None, name
    assert "NaN" in estimator.compute(cases["NaN"]).reason
    assert "zero" in estimator.compute(cases["zero"]).reason
    assert "shape" in estimator.compute(cases["shape"]).reason


def test_three_jaw_gripper_footprint_is_a_parameter(cell_and_walls):
    cell, wall_h = cell_and_walls
    g3 = load_gripper("three_jaw")
    est = GripperPoseEstimator(cell, g3)
    cyl = Cylinder(-0.05, 0.02, radius_m=0.02, height_m=0.035)
    depth, shapes = scene_depth(cell, wall_h, [cyl])
    res = est.compute([depth])
    assert res.status is PoseStatus.POSE, (res.reason, res.hypotheses)
    assert np.hypot(res.pose.x_m + 0.05, res.pose.y_m - 0.02) < 0.002
    assert collisions(res.pose, g3, shapes) == []
    # a 3-jaw pose is unique modulo 120 deg
    assert -np.pi / 3 - 1e-9 <= res.pose.phi_rad < np.pi / 3
    # a neighbour right where one of the three jaws goes: the 2-jaw answer differs from the 3-jaw one
    cyl2 = Cylinder(-0.05 + 0.038, 0.02, radius_m=0.012, height_m=0.035)
    depth2, shapes2 = scene_depth(cell, wall_h, [cyl, cyl2])
    for g in (g3, load_gripper("parallel_jaw")):
        r2 = GripperPoseEstimator(cell, g).compute([depth2])
        if r2.status is PoseStatus.POSE:
            assert collisions(r2.pose, g, shapes2) == []


@pytest.mark.parametrize("pile_seed", [3, 4])
def test_poses_in_random_piles_are_collision_free(estimator, cell_and_walls, gripper, pile_seed):
    """Seeded piles of boxes, standing and lying cylinders and rings: the chosen pose's open jaws come
    down, and its palm sits, without touching anything (checked on the true scene geometry)."""
    from services.vision.synthetic import random_pile

    cell, wall_h = cell_and_walls
    rng = np.random.default_rng(pile_seed)
    for k in range(3):
        parts = random_pile(rng, cell.bin, 20)
        depth, shapes = scene_depth(cell, wall_h, parts)
        for frames, tol in (([depth], 0.001), (kinect_frames(cell, depth, seed=100 * pile_seed + k), 0.004)):
            res = estimator.compute(frames)
            assert res.status is PoseStatus.POSE
            assert collisions(res.pose, gripper, shapes, tol_m=tol, descent_only=True) == []
            assert res.pose.d_a_m > gripper.epsilon_p_m


def test_tilted_and_rotated_camera(cell_and_walls, gripper):
    """Extrinsics are used in full: a camera yawed 17 deg and tilted by 3 and 2 deg still gives the box."""
    from binpick.geometry.transforms import X_WC_looking_down, rot_x, rot_y
    from services.vision.algorithm.cell_model import CellModel

    cell0, wall_h = cell_and_walls
    X_WC = X_WC_looking_down([0.02, -0.01, 1.09], yaw_rad=0.3)
    X_WC[:3, :3] = X_WC[:3, :3] @ rot_x(np.deg2rad(3)) @ rot_y(np.deg2rad(-2))
    cell = CellModel(cell0.camera, X_WC, cell0.bin, cell0.markers_W)
    est = GripperPoseEstimator(cell, gripper)
    for x, y, yaw in [(0.03, -0.02, 0.5), (-0.1, 0.06, 2.0), (0.12, 0.08, -1.0)]:
        depth, _ = scene_depth(cell, wall_h, [Box(x, y, yaw, 0.06, 0.025, 0.03)])
        res = est.compute([depth])
        assert res.status is PoseStatus.POSE
        p = res.pose
        assert abs(p.x_m - x) < 0.002 and abs(p.y_m - y) < 0.002 and abs(p.z_m - 0.03) < 0.002
        assert angle_err_deg(p.phi_rad, yaw + np.pi / 2) < 2.0
        assert np.allclose(p.X_WG[:3, 2], X_WC[:3, 2])  # the approach is the optical axis


def test_same_frames_same_decisions(cell_and_walls, gripper):
    """Deterministic: the same frames give bit-identical poses and hypotheses (timings aside)."""
    from services.vision.synthetic import random_pile

    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, random_pile(np.random.default_rng(11), cell.bin, 20))
    frames = kinect_frames(cell, depth, seed=11)
    a = GripperPoseEstimator(cell, gripper).compute(frames)
    est = GripperPoseEstimator(cell, gripper)
    est.compute(kinect_frames(cell, depth, seed=12))  # an earlier, different call changes nothing
    b = est.compute(frames)
    assert a.status == b.status and a.pose is not None
    assert np.array_equal(a.pose.X_WG, b.pose.X_WG) and a.pose.d_a_m == b.pose.d_a_m
    assert a.hypotheses == b.hypotheses
    assert np.array_equal(a.correlation, b.correlation)


def test_no_valid_depth_in_the_bin_is_an_invalid_frame(estimator, cell_and_walls):
    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, [])
    roi = cell.roi_mask(1)
    depth[roi] = 0.0  # e.g. the arm still in the view, closer than the Kinect's range
    res = estimator.compute([depth])
    assert res.status is PoseStatus.INVALID_FRAME and "bin" in res.reason


def _piston_rod(x: float, y: float, yaw: float) -> list:
    """The catalogue's piston rod lying flat: big end (46 mm bore, 72 mm outside), small end at 140 mm
    (22 / 36 mm), a 20 mm wide shank; 20 mm thick."""
    c, s = np.cos(yaw), np.sin(yaw)
    mid = (0.036 + 0.14 - 0.018) / 2
    return [
        Cylinder(x, y, 0.036, 0.02, 0.023),
        Cylinder(x + 0.14 * c, y + 0.14 * s, 0.018, 0.02, 0.011),
        Box(x + mid * c, y + mid * s, yaw, 0.14 - 0.018 - 0.036 + 0.004, 0.02, 0.014, 0.003),
    ]


@pytest.mark.parametrize("x,y,yaw", [(-0.05, 0.0, 0.3), (0.0, -0.05, 2.0), (-0.1, 0.05, -1.0)])
def test_piston_rod_inner_grasp_in_the_big_end_bore(cell_and_walls, gripper, x, y, yaw):
    """Inner grasps on the known part: the big-end bore (the small end's 22 mm bore is narrower than
    the closed jaws); the region's principal direction is the rod's axis (for ambiguity pruning)."""
    cell, wall_h = cell_and_walls
    est = GripperPoseEstimator(cell, gripper, VisionParams(grasp=GraspType.INNER))
    depth, _ = scene_depth(cell, wall_h, _piston_rod(x, y, yaw))
    for frames, tol in (([depth], 0.002), (kinect_frames(cell, depth, seed=3), 0.003)):
        res = est.compute(frames)
        assert res.status is PoseStatus.POSE
        assert np.hypot(res.pose.x_m - x, res.pose.y_m - y) < tol
        assert abs(res.pose.z_m - 0.02) < tol
        assert res.pose.d_a_m > gripper.epsilon_p_m
        assert angle_err_deg(res.features.angle_rad, yaw) < 4.0


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["uniform", "spikes", "float_mix", "saturated", "sparse"]), seed=st.integers(0, 10_000))
def test_garbage_frames_never_raise(estimator, kind, seed):
    rng = np.random.default_rng(seed)
    shape = (480, 640)
    if kind == "uniform":
        frames = [rng.integers(0, 65535, shape).astype(np.uint16)]
    elif kind == "spikes":
        f = np.full(shape, 1090, np.uint16)
        idx = rng.integers(0, f.size, 500)
        f.ravel()[idx] = rng.integers(300, 5000, 500)
        frames = [f, f]
    elif kind == "float_mix":
        frames = [rng.uniform(-1.0, 5.0, shape).astype(np.float32)]
    elif kind == "saturated":
        frames = [np.full(shape, 65535, np.uint16)] * 3
    else:
        f = np.zeros(shape, np.uint16)
        f[rng.random(shape) < 0.01] = 1000
        frames = [f]
    res = estimator.compute(frames)
    assert isinstance(res.status, PoseStatus)
    assert not any("internal error" in h.reason for h in res.hypotheses)
    if res.status is PoseStatus.POSE:  # epsilon_p, or the thin-part minimum for jaws sent down to the floor
        assert res.pose.d_a_m >= (estimator.params.support_min_depth_m if res.pose.to_support else 0.012)
    assert estimator.compute(None).status is PoseStatus.INVALID_FRAME


def test_excluded_points_and_alternatives(cell_and_walls, gripper):
    """A failed grasp's neighbourhood is excluded; alternatives come with their poses."""
    cell, wall_h = cell_and_walls
    a = Box(-0.06, 0.0, 0.2, 0.06, 0.025, 0.035)
    b = Box(0.07, 0.03, -0.7, 0.05, 0.02, 0.025)
    depth, shapes = scene_depth(cell, wall_h, [a, b])
    est = GripperPoseEstimator(cell, gripper, VisionParams(max_valid_poses=2))
    res = est.compute([depth])
    valid = [h for h in res.hypotheses if h.valid]
    assert res.status is PoseStatus.POSE and len(valid) == 2
    assert valid[0].pose is res.pose and valid[1].pose is not None
    centres = {(round(h.pose.x_m, 2), round(h.pose.y_m, 2)) for h in valid}
    assert centres == {(-0.06, 0.0), (0.07, 0.03)}
    first = np.array([res.pose.x_m, res.pose.y_m, res.pose.z_m])
    res2 = est.compute([depth], exclude_p_W=first[None], exclude_radius_m=0.03)
    assert res2.status is PoseStatus.POSE
    assert np.hypot(res2.pose.x_m - first[0], res2.pose.y_m - first[1]) > 0.03
    assert any(h.reason.startswith("excluded") for h in res2.hypotheses)
    both = np.array([[p.pose.x_m, p.pose.y_m, p.pose.z_m] for p in valid])
    res3 = est.compute([depth], exclude_p_W=both, exclude_radius_m=0.03)
    assert res3.status is PoseStatus.NO_VALID_POSE


def test_thin_and_too_wide_parts_are_rejected_early(cell_and_walls, gripper):
    """The paper's rules (no grasp down to the floor: tests/vision/test_thin_parts.py has that)."""
    cell, wall_h = cell_and_walls
    thin = Box(-0.08, 0.0, 0.3, 0.06, 0.025, 0.009)  # 9 mm < epsilon_p = 12 mm: no jaw can get deep enough
    plate = Box(0.07, 0.0, 0.0, 0.12, 0.10, 0.03)  # wider than the open jaws in every direction
    depth, _ = scene_depth(cell, wall_h, [thin, plate])
    res = GripperPoseEstimator(cell, gripper, VisionParams(support_grasp=False)).compute([depth])
    assert res.status is PoseStatus.NO_VALID_POSE
    p_thin = cell.project_W(np.array([-0.08, 0.0, 0.009]))[0]
    near_thin = [h for h in res.hypotheses if np.hypot(*(np.array(h.pixel) - p_thin)) < 12]
    assert near_thin and all("epsilon_p" in h.reason for h in near_thin)
    assert any(h.reason == "part wider than the open jaws" for h in res.hypotheses)
