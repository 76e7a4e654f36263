"""The camera's pose from the markers' tops (marker_pose.py): a ray-cast scene of posts on a floor
seen by a camera that sits a few millimetres and tenths of a degree off its told pose."""

import numpy as np
import pytest

from binpick.cell.cell import load_cell
from binpick.geometry.transforms import apply_X, inv_X
from services.vision.algorithm.frames import average_frames
from services.vision.algorithm.marker_pose import (camera_pose_from_markers, corrected_X_WC, estimate_camera_pose,
                                                   locate_marker_tops)


def render_posts(camera, X_WC, posts_W, radius_m, floor_z_m=0.0, sigma_m=0.0, seed=0):
    """Depth (m, float32) of vertical cylinders from the floor to each post's top (posts_W: top
    centres) on a floor plane, ray-cast through a pinhole camera at X_WC; Gaussian noise sigma_m."""
    u, v = np.meshgrid(np.arange(camera.width), np.arange(camera.height))
    d_C = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u, dtype=float)], -1)
    R, o = X_WC[:3, :3], X_WC[:3, 3]
    d = d_C @ R.T  # ray direction in W per unit depth z_C
    t = (floor_z_m - o[2]) / d[..., 2]  # depth z_C of the floor
    for p, r in zip(posts_W, np.broadcast_to(radius_m, len(posts_W))):
        # top disc
        t_top = (p[2] - o[2]) / d[..., 2]
        x, y = o[0] + t_top * d[..., 0] - p[0], o[1] + t_top * d[..., 1] - p[1]
        t = np.where((x * x + y * y <= r * r) & (t_top < t), t_top, t)
        # side wall: |o_xy + s d_xy - p_xy| = r, the nearer root
        ox, oy = o[0] - p[0], o[1] - p[1]
        a = d[..., 0] ** 2 + d[..., 1] ** 2
        b = 2 * (ox * d[..., 0] + oy * d[..., 1])
        c = ox * ox + oy * oy - r * r
        disc = b * b - 4 * a * c
        s = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2 * a)
        z = o[2] + s * d[..., 2]
        t = np.where((disc >= 0) & (z <= p[2]) & (z >= floor_z_m) & (s > 0) & (s < t), s, t)
    rng = np.random.default_rng(seed)
    return (t + rng.normal(0.0, sigma_m, t.shape)).astype(np.float32)


def rot(v):
    th = np.linalg.norm(v)
    k = v / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


@pytest.fixture(scope="module")
def cell():
    return load_cell()


def true_pose(cell, dp_m, drot_deg):
    X = cell.X_WC.copy()
    X[:3, 3] += dp_m
    X[:3, :3] = rot(np.deg2rad(np.asarray(drot_deg, float))) @ X[:3, :3]
    return X


def lateral_error_mm(X_est, X_true, camera, z_m=0.02):
    """How far points on the bin floor land in x-y when their pixels (seen by the true camera) are
    placed through X_est at their true depth."""
    pts = np.array([[x, y, z_m] for x in (0.2, 0.36, 0.52) for y in (-0.15, 0.0, 0.15)])
    p_C = apply_X(inv_X(X_true), pts)
    p_est = apply_X(X_est, camera.unproject(camera.project(p_C), p_C[:, 2]))
    return float(np.linalg.norm((p_est - pts)[:, :2], axis=1).max() * 1e3)


def test_exact_pixels_of_three_points_give_their_reprojection(cell):
    """Noise-free pixels of three coplanar markers: the fit reprojects them within a tenth of a pixel
    (the prior on the told pose pulls a little)."""
    X_true = true_pose(cell, [0.002, -0.0015, 0.001], [0.12, -0.1, 0.08])
    P = np.array([m.p_W for m in cell.markers])
    uv = cell.camera.project(apply_X(inv_X(X_true), P))
    fit = estimate_camera_pose(uv, P, cell.camera, cell.X_WC)
    assert fit.residual_px.max() < 0.1
    assert lateral_error_mm(cell.X_WC, X_true, cell.camera) > 2.0  # the told pose is millimetres off
    assert lateral_error_mm(fit.X_WC, X_true, cell.camera) < 0.4


@pytest.mark.parametrize("dp_m, drot_deg", [([0.002, -0.0015, 0.001], [0.12, -0.1, 0.08]),
                                             ([-0.001, 0.002, -0.002], [-0.15, 0.15, -0.05])])
def test_markers_in_a_noisy_depth_image_give_the_camera_pose(cell, dp_m, drot_deg):
    X_true = true_pose(cell, dp_m, drot_deg)
    P = np.array([m.p_W for m in cell.markers])
    radius = np.array([m.radius_m for m in cell.markers])
    frames = [render_posts(cell.camera, X_true, P, radius, sigma_m=0.0015, seed=k) for k in range(3)]
    fit, tops = camera_pose_from_markers(average_frames(frames), cell.camera, cell.X_WC, P, radius)
    assert tops.found.all()
    assert fit is not None
    before, after = lateral_error_mm(cell.X_WC, X_true, cell.camera), lateral_error_mm(fit.X_WC, X_true, cell.camera)
    assert before > 2.5
    assert after < 0.6, (before, after)


def test_the_band_centroid_is_the_axis_point_half_the_band_below_the_top(cell):
    """Off the optical axis the band takes in the post's outer wall; the fitted point allows for it."""
    P = np.array([m.p_W for m in cell.markers])
    radius = np.array([m.radius_m for m in cell.markers])
    depth = render_posts(cell.camera, cell.X_WC, P, radius)
    tops = locate_marker_tops(average_frames([depth]), cell.camera, cell.X_WC, P, radius)
    uv_fitted = cell.camera.project(apply_X(inv_X(cell.X_WC), tops.fitted_W))
    uv_top = cell.camera.project(apply_X(inv_X(cell.X_WC), P))
    assert np.linalg.norm(tops.pixels - uv_fitted, axis=1).max() < 0.25
    assert np.linalg.norm(tops.pixels - uv_top, axis=1).max() > 0.4  # the wall's share is not negligible


def test_a_hidden_marker_leaves_the_told_pose(cell):
    X_true = true_pose(cell, [0.002, 0.0, 0.0], [0.1, 0.0, 0.0])
    P = np.array([m.p_W for m in cell.markers])
    radius = np.array([m.radius_m for m in cell.markers])
    depth = render_posts(cell.camera, X_true, P, radius)
    uv = cell.camera.project(apply_X(inv_X(cell.X_WC), P[:1]))[0]
    r, c = int(round(uv[1])), int(round(uv[0]))
    depth[r - 30:r + 30, c - 30:c + 30] = 0.6  # an arm in front of the first marker
    fit, tops = camera_pose_from_markers(average_frames([depth]), cell.camera, cell.X_WC, P, radius)
    assert fit is None
    assert not tops.found[0] and tops.found[1:].all()


def test_corrected_pose_is_the_told_one_moved_in_its_own_frame(cell):
    X = corrected_X_WC(cell.X_WC, np.r_[0.001, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert np.allclose(X[:3, 3] - cell.X_WC[:3, 3], cell.X_WC[:3, 0] * 0.001)


@pytest.mark.parametrize("calibrate", [False, True])
def test_the_pipeline_places_an_inner_grasp_through_the_fitted_pose(calibrate):
    """A camera 2 mm and 0.2 deg off its told pose: the told extrinsics put a ring's inner grasp
    millimetres off its centre, the pose fitted to the markers (the synthetic cell's square plates,
    told as 20 mm discs) within a millimetre."""
    from dataclasses import replace

    from binpick.cell.gripper import load_gripper
    from services.vision.algorithm.kernel import GraspType
    from services.vision.algorithm.params import VisionParams
    from services.vision.algorithm.pipeline import GripperPoseEstimator
    from services.vision.algorithm.result import PoseStatus
    from services.vision.synthetic import Cylinder, default_cell

    from .helpers import scene_depth

    told, wall_h = default_cell()
    told = replace(told, marker_radius_m=np.full(len(told.markers_W), 0.02))
    X_true = told.X_WC.copy()
    X_true[:3, 3] += [0.002, -0.001, 0.001]
    X_true[:3, :3] = rot(np.deg2rad([0.2, -0.1, 0.05])) @ X_true[:3, :3]
    ring = Cylinder(0.04, -0.03, radius_m=0.035, height_m=0.02, inner_radius_m=0.018)
    depth, _ = scene_depth(replace(told, X_WC=X_true), wall_h, [ring])
    est = GripperPoseEstimator(told, load_gripper("parallel_jaw"), VisionParams(grasp=GraspType.INNER, calibrate_extrinsics=calibrate))
    res = est.compute([depth])
    assert res.status is PoseStatus.POSE, (res.reason, res.hypotheses)
    err_mm = 1e3 * np.hypot(res.pose.x_m - 0.04, res.pose.y_m + 0.03)
    if calibrate:
        assert res.extrinsics is not None
        assert err_mm < 1.0, err_mm
    else:
        assert res.extrinsics is None
        assert err_mm > 3.0, err_mm
