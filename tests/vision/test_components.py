"""Unit tests of the algorithm's parts against known answers."""

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from binpick.cell.gripper import load_gripper
from binpick.geometry.transforms import X_WC_looking_down, rot_x
from services.vision.algorithm.frames import average_frames, check_frames
from services.vision.algorithm.kernel import GraspType, build_kernel, jaw_coverage, kernel_radii_m
from services.vision.algorithm.patch import fill_shadows
from services.vision.algorithm.peaks import PeakQueue
from services.vision.algorithm.ransac import ransac_line
from services.vision.algorithm.skeleton import zhang_suen
from services.vision.algorithm.transform import aligned_approach, grasp_pose_W, symmetry_period_rad


def test_kernel_is_zero_mean_symmetric_and_scaled():
    g = load_gripper("parallel_jaw")
    k = build_kernel(g, GraspType.OUTER, 0.002)
    assert np.isclose(k[k > 0].sum(), 1.0, atol=1e-5) and np.isclose(k[k < 0].sum(), -1.0, atol=1e-5)
    assert np.allclose(k, k.T, atol=1e-7) and np.allclose(k, k[::-1, ::-1], atol=1e-7)
    r_c, r_out = kernel_radii_m(g, GraspType.OUTER)
    assert r_c == 0.04 and np.isclose(r_out, np.hypot(0.048, 0.008))
    assert k.shape[0] == 2 * int(np.ceil(r_out / 0.002)) + 1
    # half the pitch, twice the size
    assert build_kernel(g, GraspType.OUTER, 0.001).shape[0] == 2 * int(np.ceil(r_out / 0.001)) + 1
    # inner kernel: small positive centre (the closed jaws), annulus around it
    ki = build_kernel(g, GraspType.INNER, 0.002)
    c = ki.shape[0] // 2
    assert ki[c, c] > 0 and ki[c, c + 8] < 0


def test_jaw_coverage_matches_the_angular_width_of_a_jaw():
    # a point at radius r on the jaw's mid-line is covered over the angle 2 asin(w / 2r) (inside the radial range)
    r = np.array([0.045])
    cov = jaw_coverage(r, 0.04, 0.048, 0.016, 1, n_angles=7200)
    assert np.isclose(cov[0], 2 * np.arcsin(0.008 / 0.045) / (2 * np.pi), atol=1e-3)
    three = load_gripper("three_jaw")
    r4 = np.array([0.04])
    assert np.isclose(jaw_coverage(r4, 0.035, 0.043, 0.012, 3, n_angles=7200)[0], 3 * 2 * np.arcsin(0.006 / 0.04) / (2 * np.pi), atol=2e-3)
    # each gripper's kernel is built from its own geometry
    k2 = build_kernel(load_gripper("parallel_jaw"), GraspType.OUTER, 0.002)
    k3 = build_kernel(three, GraspType.OUTER, 0.002)
    assert k2.shape != k3.shape or not np.allclose(k2, k3)


def test_zhang_suen_skeletons_of_known_shapes():
    bar = np.zeros((20, 40), bool)
    bar[8:13, 5:35] = True  # 5 px thick horizontal bar
    sk = zhang_suen(bar)
    rows = np.nonzero(sk)[0]
    assert set(rows) == {10}  # the mid row
    assert sk.sum() >= 20
    line = np.zeros((10, 10), bool)
    line[5, 2:8] = True
    assert np.array_equal(zhang_suen(line), line)  # already thin: unchanged
    disc = np.zeros((31, 31), np.uint8)
    cv2.circle(disc, (15, 15), 10, 1, -1)
    sk = zhang_suen(disc.astype(bool))
    ys, xs = np.nonzero(sk)
    assert len(ys) <= 4 and np.all(np.abs(ys - 15) <= 1) and np.all(np.abs(xs - 15) <= 1)


@settings(max_examples=30, deadline=None)
@given(angle=st.floats(0, np.pi), seed=st.integers(0, 1000))
def test_ransac_recovers_a_line_among_outliers(angle, seed):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-20, 20, 40)
    d = np.array([np.cos(angle), np.sin(angle)])
    pts = np.array([5.0, -3.0]) + t[:, None] * d + rng.normal(0, 0.2, (40, 2))
    pts = np.concatenate([pts, rng.uniform(-25, 25, (15, 2))])
    line = ransac_line(pts, np.random.default_rng(seed), 64, 1.0)
    assert abs(abs(line.direction @ d) - 1.0) < 1e-3
    assert abs((line.point - [5.0, -3.0]) @ line.normal) < 0.3


def test_averaging_excludes_invalid_samples_per_pixel():
    a = np.full((4, 4), 1000, np.uint16)
    b = np.full((4, 4), 1004, np.uint16)
    c = np.full((4, 4), 1010, np.uint16)
    b[0, 0] = 0
    c[0, 0] = 0
    c[1, 1] = 0
    a[2, 2] = b[2, 2] = c[2, 2] = 0
    d, valid = average_frames([a, b, c]).depth_m()
    assert np.isclose(d[0, 0], 1.000) and np.isclose(d[1, 1], 1.002) and np.isclose(d[3, 3], 1.00466667, atol=1e-6)
    assert not valid[2, 2] and d[2, 2] == 0.0
    # the block mean at reduced resolution is the mean of all valid samples in the block
    dl, vl = average_frames([a, b, c]).downsample(2)
    assert np.isclose(dl[0, 0], (1000 * 4 + 1004 * 3 + 1010 * 2) / 9 / 1000, atol=1e-6)
    assert check_frames([a, b], (4, 4)) == "" and "shape" in check_frames([a], (4, 5))


def test_shadow_fill_is_the_projector_ray_bound():
    fb = 589.37 * 0.075
    z_top, z_floor = 1.0, 1.09
    depth = np.full((1, 20), z_floor, np.float32)
    depth[0, 10:] = z_top
    valid = np.ones((1, 20), bool)
    valid[0, 7:10] = False  # the shadow left of the step (projector on +x)
    filled = fill_shadows(depth, valid, fb, +1)
    for u in (7, 8, 9):
        k = 10 - u
        assert np.isclose(filled[0, u], fb / (fb / z_top - k), rtol=1e-5)
    assert np.all(filled[0, 7:10] > z_top) and np.all(np.diff(filled[0, 7:10]) < 0)
    assert np.array_equal(filled[valid], depth[valid])


def test_peak_queue_best_first_with_suppression():
    C = np.zeros((50, 50), np.float32)
    for (r, c, s) in [(10, 10, 3.0), (12, 11, 2.5), (40, 40, 2.0), (25, 5, 1.0)]:
        C[r, c] = s
    C = cv2.GaussianBlur(C, (0, 0), 1.0)
    q = PeakQueue(C, np.ones_like(C, bool), +1.0, 1e-3, suppress_radius_px=4)
    got = [(round(r), round(c)) for r, c, _ in q]
    assert got == [(10, 10), (40, 40), (25, 5)]  # (12, 11) is suppressed by (10, 10)
    q_min = PeakQueue(-C, np.ones_like(C, bool), -1.0, 1e-3, suppress_radius_px=4)
    assert (round(next(q_min)[0]), round(next(q_min)[1])) != (0, 0)


def test_grasp_pose_frame_and_symmetry():
    X_WC = X_WC_looking_down([0.1, -0.2, 1.09])
    X_WG, phi = grasp_pose_W(X_WC, np.array([0.0, 0.0, 1.0]), 0.3, np.pi)
    assert np.allclose(X_WG[:3, 3], [0.1, -0.2, 0.09])
    assert np.allclose(X_WG[:3, 2], [0, 0, -1])  # approach along the optical axis
    assert np.isclose(phi, -0.3)  # y_C = -y_W flips the angle
    X2, phi2 = grasp_pose_W(X_WC, np.array([0.0, 0.0, 1.0]), 0.3 + np.pi, np.pi)
    assert np.isclose(phi2, phi) and np.allclose(X2, X_WG)  # the symmetric grasp is the same pose
    assert np.isclose(symmetry_period_rad((0.0, 120.0, 240.0)), 2 * np.pi / 3)
    assert np.isclose(symmetry_period_rad((0.0, 90.0)), 2 * np.pi)
    # a tilted camera: x_G stays orthogonal to the approach
    X_tilt = X_WC_looking_down([0, 0, 1.0]) @ np.block([[rot_x(0.1), np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]])
    Xg, _ = grasp_pose_W(X_tilt, np.array([0.0, 0.0, 1.0]), 0.7, np.pi)
    assert np.allclose(Xg[:3, :3].T @ Xg[:3, :3], np.eye(3), atol=1e-12)


def test_an_approach_aligned_with_a_tilted_axis_keeps_its_origin_and_closing_direction_as_far_as_it_can():
    X_WG, _ = grasp_pose_W(X_WC_looking_down([0.1, -0.2, 1.09]), np.array([0.0, 0.0, 1.0]), 0.3, np.pi)
    tilt = np.deg2rad(15.0)
    axis_W = np.array([np.sin(tilt), 0.0, -np.cos(tilt)])  # down, leaning 15 deg towards +x_W
    X = aligned_approach(X_WG, axis_W)
    assert np.allclose(X[:3, 2], axis_W) and np.allclose(X[:3, 3], X_WG[:3, 3])
    assert np.allclose(X[:3, :3].T @ X[:3, :3], np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(X[:3, :3]), 1.0)
    # the smallest turn: about the axis at right angles to both approaches, by the tilt
    assert np.isclose(np.degrees(np.arccos((np.trace(X_WG[:3, :3].T @ X[:3, :3]) - 1.0) / 2.0)), 15.0)
    assert np.allclose(aligned_approach(X_WG, X_WG[:3, 2]), X_WG)


def test_footprint_polygons_of_a_pose():
    from services.vision.algorithm.overlay import footprint_polygons_px, footprint_polygons_W
    from services.vision.algorithm.result import GripperPose
    from services.vision.algorithm.transform import grasp_pose_W
    from services.vision.synthetic import default_cell

    cell, _ = default_cell()
    g = load_gripper("parallel_jaw")
    X_WG, phi = grasp_pose_W(cell.X_WC, np.array([0.0, 0.0, 1.0]), 0.0, np.pi)
    pose = GripperPose(X_WG, 0.0, 0.0, 0.09, phi, 0.03, (319.5, 239.5), 1.0, "outer")
    polys = footprint_polygons_W(pose, g)
    assert np.allclose(polys["jaw0"][:, 2], 0.06) and np.allclose(polys["palm"][:, 2], 0.12)
    assert np.isclose(np.abs(polys["jaw0"][:, 0]).min(), 0.04) and np.isclose(np.abs(polys["jaw1"][:, 0]).max(), 0.048)
    assert np.isclose(np.ptp(polys["palm"][:, 0]), 0.1) and np.isclose(np.ptp(polys["palm"][:, 1]), 0.05)
    px = footprint_polygons_px(pose, g, cell)
    assert px["palm"].shape == (4, 2) and cell.camera.in_image(px["palm"]).all()
