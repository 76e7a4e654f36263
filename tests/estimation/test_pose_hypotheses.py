"""Pose hypotheses of Eq. (6): the true pose is among them; symmetric twins merge; pruning by the
jaw geometry and grasp type; visual features from the depth image pick the right one."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from binpick.cell.gripper import load_gripper
from binpick.dynamics.load_model import transform_phi
from binpick.geometry.camera import PinholeCamera
from binpick.geometry.transforms import inv_X, make_X, rot_x, rot_z
from services.estimation.grasp import (
    GraspType,
    NoFeasibleHypothesisError,
    PartDescription,
    VisualEvidence,
    depth_region_features,
    pose_hypotheses,
    predicted_region_features,
    score_hypotheses,
)

from .parts import (
    THICKNESS_M,
    ROD_LENGTH_M,
    box_footprint,
    part_from_footprint,
    piston_rod,
    render_flat_part_depth,
    rod_footprint,
)
from .synthetic import random_body

GRIPPER = load_gripper("parallel_jaw")
# Sensor frame S 0.12 m behind the TCP along -z_G, turned 30 deg about z_G (cell calibration).
X_GS = make_X(rot_z(np.deg2rad(30.0)), np.array([0.0, 0.0, -0.12]))


def _pose_error(X_a, X_b):
    R = X_a[:3, :3].T @ X_b[:3, :3]
    ang = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
    return float(ang), float(np.linalg.norm(X_a[:3, 3] - X_b[:3, 3]))


def _random_part(rng) -> PartDescription:
    m, _, I_C, _ = random_body(rng)
    return PartDescription("random", m, rng.uniform(-0.05, 0.05, 3), I_C, 0.01)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_true_pose_is_among_the_four_hypotheses(seed):
    rng = np.random.default_rng(seed)
    part = _random_part(rng)
    X_SO = make_X(Rotation.random(random_state=rng).as_matrix(), rng.uniform(-0.2, 0.2, 3))
    phi_S = transform_phi(part.phi_O, X_SO)
    hyps = pose_hypotheses(phi_S, part, X_GS)
    assert len(hyps) == 4
    errs = [_pose_error(h.X_SO, X_SO) for h in hyps]
    best = min(errs, key=lambda e: e[0])
    assert best[0] < 1e-7 and best[1] < 1e-9
    # The other three are the half turns about the principal axes.
    assert sorted(round(e[0], 6) for e in errs) == [0.0, round(np.pi, 6), round(np.pi, 6), round(np.pi, 6)]
    for h in hyps:
        np.testing.assert_allclose(h.X_GO, X_GS @ h.X_SO)
        assert np.linalg.det(h.X_SO[:3, :3]) == pytest.approx(1.0)


def _error_mod_symmetry(X_a, X_b, part):
    """Smallest rotation error between X_a and X_b o (the part's symmetries, and E)."""
    errs = [_pose_error(X_a, X_b)[0]]
    for Rs in part.symmetry_rotations_O or (np.diag([1.0, -1, -1]),):
        X_sym = make_X(Rs, part.p_OC) @ make_X(np.eye(3), -part.p_OC)
        errs.append(_pose_error(X_a, X_b @ X_sym)[0])
    return min(errs)


def test_symmetric_twins_merge():
    part = piston_rod(symmetric=True)
    X_SO = make_X(Rotation.from_rotvec([0.3, -1.0, 0.4]).as_matrix(), np.array([0.02, -0.01, 0.15]))
    hyps = pose_hypotheses(transform_phi(part.phi_O, X_SO), part, X_GS)
    assert len(hyps) == 2
    assert all("|" in h.label for h in hyps)  # each a merged pair of Eq. (6)'s four
    assert min(_error_mod_symmetry(h.X_SO, X_SO, part) for h in hyps) < 1e-7


def _inner_grasp_at_small_bore(yaw_rad):
    """X_GO of an inner grasp in the small-end bore: bore centre on the TCP axis, jaw tips 2 mm past
    the part's far face, the rod at yaw about z_G."""
    R_GO = rot_z(yaw_rad) @ rot_x(np.pi)  # z_O = -z_G: the plate normal towards the gripper's palm
    p_GO = -R_GO @ np.array([ROD_LENGTH_M, 0.0, 0.0]) + np.array([0.0, 0.0, -(THICKNESS_M / 2 + 0.002)])
    return make_X(R_GO, p_GO)


@pytest.mark.parametrize("symmetric", [True, False])
@pytest.mark.parametrize("yaw_deg", [0.0, 73.0, -140.0])
def test_inner_grasp_leaves_the_true_pose_up_to_symmetry(symmetric, yaw_deg):
    part = piston_rod(symmetric=symmetric)
    X_GO = _inner_grasp_at_small_bore(np.deg2rad(yaw_deg))
    X_SO = inv_X(X_GS) @ X_GO
    hyps = pose_hypotheses(transform_phi(part.phi_O, X_SO), part, X_GS)
    scored = score_hypotheses(hyps, part, GRIPPER, GraspType.INNER)
    # The two half turns about the in-plane axes put the small bore on the far side of the COM:
    # pruned. What is left is the true pose and (if not declared) its twin under the rod's symmetry.
    assert len(hyps) == (2 if symmetric else 4)
    assert len(scored) == (1 if symmetric else 2)
    assert all(_error_mod_symmetry(s.hypothesis.X_GO, X_GO, part) < 1e-7 for s in scored)
    assert sum(s.score for s in scored) == pytest.approx(1.0)
    if not symmetric:
        assert scored[0].score == pytest.approx(0.5)  # the twins are indistinguishable


def test_inner_grasp_survives_estimation_errors_and_yaw_is_accurate():
    rng = np.random.default_rng(5)
    part = piston_rod()
    yaw = np.deg2rad(40.0)
    X_GO = _inner_grasp_at_small_bore(yaw)
    X_SO = inv_X(X_GS) @ X_GO
    phi = transform_phi(part.phi_O, X_SO)
    phi_noisy = phi * (1 + rng.normal(0, 0.005, 10))  # 0.5% on every parameter
    scored = score_hypotheses(pose_hypotheses(phi_noisy, part, X_GS), part, GRIPPER, GraspType.INNER)
    assert len(scored) == 1
    R = scored[0].hypothesis.X_GO[:3, :3]
    yaw_est = np.arctan2(R[1, 0], R[0, 0])
    assert abs(np.rad2deg(np.angle(np.exp(1j * (yaw_est - yaw))))) < 2.0


def test_all_pruned_raises():
    part = piston_rod()
    X_GO = make_X(np.eye(3), np.array([0.3, 0.0, 0.0]))  # the part nowhere near the jaws
    hyps = pose_hypotheses(transform_phi(part.phi_O, inv_X(X_GS) @ X_GO), part, X_GS)
    with pytest.raises(NoFeasibleHypothesisError):
        score_hypotheses(hyps, part, GRIPPER, GraspType.INNER)


# --- outer grasp on the shank, and the depth image at grasp time ---------------------------------

CAMERA = PinholeCamera.kinect_v1()
FLOOR_M = 1.09
TOP_M = 0.99


def _scene(yaw_rad, x_grasp_O=0.085, p_xy=(0.05, -0.03)):
    """Rod flat in the bin (z_O = -z_C, towards the camera), gripper closing across the shank at
    x_O = x_grasp_O. Returns X_CO, X_CG, X_GO."""
    R_CO = rot_z(yaw_rad) @ np.diag([1.0, -1.0, -1.0])
    p_CO = np.array([p_xy[0], p_xy[1], TOP_M + THICKNESS_M / 2])
    X_CO = make_X(R_CO, p_CO)
    z_G = np.array([0.0, 0.0, 1.0])
    x_G = R_CO @ np.array([0.0, 1.0, 0.0])  # jaws close across the shank
    R_CG = np.column_stack([x_G, np.cross(z_G, x_G), z_G])
    p_CG = X_CO[:3, :3] @ np.array([x_grasp_O, 0.0, 0.0]) + p_CO + np.array([0, 0, THICKNESS_M / 2 + 0.002])
    X_CG = make_X(R_CG, p_CG)
    return X_CO, X_CG, inv_X(X_CG) @ X_CO


def test_region_features_measure_angle_extent_and_centroid_offset():
    part = piston_rod()
    yaw = np.deg2rad(25.0)
    X_CO, X_CG, _ = _scene(yaw)
    depth = render_flat_part_depth(CAMERA, X_CO, rod_footprint, THICKNESS_M, FLOOR_M)
    uv = tuple(CAMERA.project(X_CG[:3, 3]))
    obs = depth_region_features(depth, CAMERA, uv, window_px=110, height_band_m=0.01, core_radius_px=8)
    assert obs is not None
    # The long axis in C: x_O rotated by yaw, in [0, pi).
    assert abs(np.rad2deg(obs.angle_rad) - 25.0) < 1.5
    px_m = CAMERA.pixel_scale_m(TOP_M)
    assert obs.extent_major_m == pytest.approx(ROD_LENGTH_M + 0.035 + 0.018, abs=3 * px_m)
    pred = predicted_region_features((X_CO[:3, :3] @ part.sample_points_O.T).T + X_CO[:3, 3], X_CG[:3, 3])
    np.testing.assert_allclose(obs.centroid_offset_C, pred.centroid_offset_C, atol=3e-3)
    assert abs(obs.angle_rad - pred.angle_rad) < np.deg2rad(1.5)


def test_outer_grasp_ambiguity_resolved_by_jaw_gap_or_by_the_depth_image():
    part = piston_rod()
    yaw = np.deg2rad(-62.0)
    X_CO, X_CG, X_GO = _scene(yaw)
    X_SO = inv_X(X_GS) @ X_GO
    hyps = pose_hypotheses(transform_phi(part.phi_O, X_SO), part, X_GS)
    # Geometry alone (jaw range only): the flipped rod puts the big-end ring between the jaws,
    # which fits the 80 mm opening, so two physical poses remain.
    geo = score_hypotheses(hyps, part, GRIPPER, GraspType.OUTER)
    assert len(geo) == 2
    # A measured jaw gap (the shank's 20 mm width) removes the flip ...
    gap = score_hypotheses(hyps, part, GRIPPER, GraspType.OUTER, jaw_gap_m=2 * 0.010)
    assert len(gap) == 1 and _pose_error(gap[0].hypothesis.X_GO, X_GO)[0] < 1e-6
    # ... and so does the depth image: the centroid lies towards the big end.
    depth = render_flat_part_depth(CAMERA, X_CO, rod_footprint, THICKNESS_M, FLOOR_M)
    uv = tuple(CAMERA.project(X_CG[:3, 3]))
    window = 110
    obs = depth_region_features(depth, CAMERA, uv, window_px=window, height_band_m=0.01, core_radius_px=8)
    ev = VisualEvidence(obs, X_CG, CAMERA, uv, window)
    vis = score_hypotheses(hyps, part, GRIPPER, GraspType.OUTER, visual=ev)
    assert _pose_error(vis[0].hypothesis.X_GO, X_GO)[0] < 1e-6
    assert vis[0].score > 0.99
    assert "visual" in vis[0].factors


def test_region_features_ignore_a_neighbour_part_across_a_gap():
    yaw = 0.3
    X_CO, X_CG, _ = _scene(yaw)
    depth = render_flat_part_depth(CAMERA, X_CO, rod_footprint, THICKNESS_M, FLOOR_M)
    # A box lying 3 cm beside the rod at the same height.
    X_CB = make_X(np.diag([1.0, -1.0, -1.0]), X_CO[:3, 3] + np.array([0.0, 0.09, 0.0]))
    box = render_flat_part_depth(CAMERA, X_CB, box_footprint(0.2, 0.03), THICKNESS_M, FLOOR_M)
    both = np.minimum(depth, box)
    uv = tuple(CAMERA.project(X_CG[:3, 3]))
    a = depth_region_features(depth, CAMERA, uv, 110, 0.01, 8)
    b = depth_region_features(both, CAMERA, uv, 110, 0.01, 8)
    assert a.n_points == b.n_points
    assert b.angle_rad == pytest.approx(a.angle_rad)


def test_box_outer_grasp_off_centre_is_unique_modulo_symmetry():
    # A box has the three half turns as symmetries: all four hypotheses are the same physical pose.
    box = part_from_footprint("box", box_footprint(0.12, 0.03), ((-0.06, 0.06), (-0.015, 0.015)), 0.01)
    box = PartDescription(
        box.name, box.mass_kg, box.p_OC, box.inertia_C_O, box.thickness_m, (), box.sample_points_O,
        (np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])),
    )
    X_GO = make_X(rot_z(np.pi / 2), np.array([0.0, 0.03, -0.007]))  # jaws across the 30 mm side
    hyps = pose_hypotheses(transform_phi(box.phi_O, inv_X(X_GS) @ X_GO), box, X_GS)
    assert len(hyps) == 1
    scored = score_hypotheses(hyps, box, GRIPPER, GraspType.OUTER, jaw_gap_m=0.03)
    assert len(scored) == 1


def test_inner_grasp_checks_the_measured_jaw_gap_against_the_bore():
    part = piston_rod()
    X_GO = _inner_grasp_at_small_bore(0.4)
    hyps = pose_hypotheses(transform_phi(part.phi_O, inv_X(X_GS) @ X_GO), part, X_GS)
    # Small-end bore 22 mm, jaws 8 mm thick: the jaws stand 6 mm apart inside it.
    ok = score_hypotheses(hyps, part, GRIPPER, GraspType.INNER, jaw_gap_m=0.006)
    assert len(ok) == 1
    with pytest.raises(NoFeasibleHypothesisError):
        score_hypotheses(hyps, part, GRIPPER, GraspType.INNER, jaw_gap_m=0.024)  # that is the big bore's


@pytest.mark.parametrize("seed", range(4))
def test_nearly_equal_moments_add_rotations_about_the_distinct_axis(seed):
    # A square bar: I2 = I3 up to a small difference, so the estimated axes 2, 3 are arbitrary.
    rng = np.random.default_rng(seed)
    m = 0.5
    moments = np.array([1e-4, 2.0e-3, 2.01e-3])
    R_true = Rotation.random(random_state=rng).as_matrix()
    part = PartDescription("bar", m, np.array([0.01, 0.0, 0.0]), np.diag(moments), 0.02)
    X_SO = make_X(R_true, rng.uniform(-0.1, 0.1, 3))
    # The estimate: the pair (2, 3) comes out turned by an arbitrary angle about the bar's axis.
    phi = transform_phi(part.phi_O, X_SO)
    turn = make_X(rot_x(rng.uniform(0, 2 * np.pi)), np.zeros(3))
    X_C = make_X(np.eye(3), part.p_OC)
    phi_est = transform_phi(transform_phi(part.phi_O, X_C @ turn @ inv_X(X_C)), X_SO)
    assert np.allclose(phi_est[:4], phi[:4])
    n = 12
    hyps = pose_hypotheses(phi_est, part, X_GS, degenerate_rel_gap=0.02, n_about_axis=n)
    assert len(hyps) == 4 * n
    best = min(_pose_error(h.X_SO, X_SO)[0] for h in hyps)
    # Only a rotation about the bar's axis is unknown: the grid has steps of pi / n.
    assert best <= np.pi / (2 * n) + 1e-9
    assert len(pose_hypotheses(phi_est, part, X_GS)) == 4  # off by default


def test_catalogue_part_converts_and_its_inner_grasp_prunes():
    from binpick.cell.parts import load_part

    cad = load_part("piston_rod")
    part = PartDescription.from_cad(cad, symmetry_rotations_O=(np.diag([1.0, -1, -1]),))
    np.testing.assert_allclose(part.principal_moments_kgm2, cad.principal_moments, rtol=1e-12)
    ref = part.reference_features
    np.testing.assert_allclose(ref.f, cad.feature_vector(), rtol=1e-12)
    np.testing.assert_allclose(ref.cov, cad.feature_covariance(), rtol=1e-12)
    R_GO = rot_z(1.1) @ rot_x(np.pi)
    small = next(b for b in cad.bores if b.name == "small_end")
    X_GO = make_X(R_GO, -R_GO @ small.centre_O + np.array([0, 0, -(cad.thickness_m / 2 + 0.002)]))
    hyps = pose_hypotheses(transform_phi(part.phi_O, inv_X(X_GS) @ X_GO), part, X_GS)
    scored = score_hypotheses(hyps, part, GRIPPER, GraspType.INNER)
    assert len(scored) == 1
    assert _error_mod_symmetry(scored[0].hypothesis.X_GO, X_GO, part) < 1e-7
