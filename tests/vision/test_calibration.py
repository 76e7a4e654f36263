"""Marker-based depth calibration removes drift (analytic drift and the Kinect model's thermal drift)."""

import numpy as np
import pytest

from services.vision.algorithm.calibration import estimate_depth_correction
from services.vision.algorithm.frames import average_frames
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.algorithm.result import PoseStatus
from services.vision.synthetic import Box
from sim.sensors.kinect import KinectDepthModel

from .helpers import kinect_frames, scene_depth


def _affine_inverse_depth_drift(cell, depth, a, b, c):
    cam = cell.camera
    u = np.arange(cam.width)[None, :]
    v = np.arange(cam.height)[:, None]
    k = a + b * (u - cam.cx) / cam.fx + c * (v - cam.cy) / cam.fy
    out = 1.0 / (1.0 / depth - k)  # measured = true with its inverse shifted by -k
    return np.where(depth > 0, out, 0.0).astype(np.float32)


def test_correction_recovers_an_inverse_depth_affine_drift_exactly(cell_and_walls):
    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, [Box(0.0, 0.0, 0.3, 0.06, 0.03, 0.03)])
    drifted = _affine_inverse_depth_drift(cell, depth, 0.004, -0.002, 0.003)
    assert np.abs(drifted - depth)[depth > 0].max() > 0.004  # several mm of drift
    corr = estimate_depth_correction(average_frames([drifted]), cell)
    assert corr.status == "three markers"
    assert np.allclose([corr.a, corr.b, corr.c], [0.004, -0.002, 0.003], atol=2e-5)
    cam = cell.camera
    u = np.arange(cam.width)[None, :]
    v = np.arange(cam.height)[:, None]
    fixed = corr.apply(cam, drifted.astype(np.float64), u, v)
    assert np.abs(fixed - depth)[depth > 0].max() < 1e-4


@pytest.mark.parametrize("seed", [20, 25])  # drifts of -4.4 mm and +5.2 mm after 30 min
def test_marker_calibration_removes_kinect_thermal_drift_from_poses(cell_and_walls, gripper, seed):
    cell, wall_h = cell_and_walls
    x, y, h = 0.05, 0.04, 0.03
    depth, _ = scene_depth(cell, wall_h, [Box(x, y, 0.4, 0.06, 0.025, h)])
    model = KinectDepthModel(cell.camera, seed=seed)
    t_ns = int(30 * 60e9)  # half an hour after power-up
    drift = model.drift_depth_m(1.06, cell.project_W(np.array([x, y, h]))[0], t_ns)
    assert abs(drift) > 0.003
    frames = kinect_frames(cell, depth, seed=seed, n=3, t0_ns=t_ns)
    with_markers = GripperPoseEstimator(cell, gripper).compute(frames)
    without = GripperPoseEstimator(type(cell)(cell.camera, cell.X_WC, cell.bin, None), gripper).compute(frames)
    assert with_markers.status is PoseStatus.POSE and without.status is PoseStatus.POSE
    assert abs(without.pose.z_m - h) > 0.0025  # the drift moves the uncorrected grasp
    assert abs(with_markers.pose.z_m - h) < 0.0015  # the markers take it out
    assert with_markers.correction.status == "three markers"
    # at stamp 0 there is no drift, and the correction is (nearly) nothing
    res0 = GripperPoseEstimator(cell, gripper).compute(kinect_frames(cell, depth, seed=seed, n=3))
    assert abs(res0.pose.z_m - h) < 0.0015


def test_missing_markers_fall_back_to_offset_or_none(cell_and_walls):
    cell, wall_h = cell_and_walls
    depth, _ = scene_depth(cell, wall_h, [])
    d = depth.copy()
    uv, _ = cell.project_W(cell.markers_W)
    u, v = int(round(uv[0, 0])), int(round(uv[0, 1]))
    d[v - 10 : v + 10, u - 10 : u + 10] = 0.0  # one marker unseen
    corr = estimate_depth_correction(average_frames([d]), cell)
    assert corr.status == "offset only" and np.isnan(corr.measured_depth_m[0])
    d[:, :] = 0.0
    d[200, 200] = 1.0
    assert estimate_depth_correction(average_frames([d]), cell).status == "none"


def test_collinear_markers_give_an_offset_only(cell_and_walls):
    from services.vision.algorithm.cell_model import CellModel
    from services.vision.synthetic import cell_shapes, render_depth

    cell, wall_h = cell_and_walls
    line = np.array([[-0.4, 0.3, 0.05], [-0.4, 0.0, 0.05], [-0.4, -0.3, 0.05]])  # one image column
    c2 = CellModel(cell.camera, cell.X_WC, cell.bin, line)
    depth = render_depth(cell.camera, cell.X_WC, cell_shapes(c2, wall_h))
    drifted = _affine_inverse_depth_drift(c2, depth, 0.003, 0.0, 0.0)
    corr = estimate_depth_correction(average_frames([drifted]), c2)
    assert corr.status == "offset only" and np.isclose(corr.a, 0.003, atol=3e-5)


def test_an_occluded_marker_is_left_out_of_the_fit(cell_and_walls, gripper):
    """The arm in front of one marker (its depth 20 cm short): the fit uses the other two (an offset),
    and poses keep their height, instead of an exact three-marker fit through the occluder."""
    cell, wall_h = cell_and_walls
    x, y, h = 0.05, 0.04, 0.03
    depth, _ = scene_depth(cell, wall_h, [Box(x, y, 0.4, 0.06, 0.025, h)])
    drifted = _affine_inverse_depth_drift(cell, depth, 0.003, 0.0, 0.0)  # a pure offset the two can fit
    uv, z = cell.project_W(cell.markers_W)
    u, v = int(round(uv[1, 0])), int(round(uv[1, 1]))
    occluded = drifted.copy()
    occluded[v - 15 : v + 15, u - 15 : u + 15] = z[1] - 0.2
    corr = estimate_depth_correction(average_frames([occluded]), cell)
    assert corr.status == "offset only" and np.isclose(corr.a, 0.003, atol=5e-5)
    res = GripperPoseEstimator(cell, gripper).compute([occluded])
    assert res.status is PoseStatus.POSE and abs(res.pose.z_m - h) < 0.0015
    # without the check the occluder enters an exact fit and the grasp height is centimetres off
    bad = estimate_depth_correction(average_frames([occluded]), cell, max_error_m=1.0)
    assert bad.status == "three markers" and abs(bad.b) + abs(bad.c) > 0.05
