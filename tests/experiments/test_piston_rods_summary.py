"""The piston-rod experiment's report: both grasp-pose methods side by side, and the consistency
counts read from the published estimates themselves."""
import numpy as np

from binpick.geometry.transforms import make_X, rot_z
from experiments.piston_rods import consistency_counts, grasp_pose_methods, summarise
from services.estimation.setpoint import GraspHypothesisOut, GraspPoseOut, InertialEstimateOut

RIGID = np.array([0.8, 0.02, 0.0, -0.08, 0.012, 0.0, 0.002, 0.011, 0.0, 0.003])


def _estimate(phi, phi_raw=None, projected=False):
    return InertialEstimateOut(np.asarray(phi, float), np.eye(10), np.zeros(4), np.eye(4), 1.0, 100, 0,
                               phi_raw=None if phi_raw is None else np.asarray(phi_raw, float), projected=projected)


def _grasp_pose(yaw_eq6_deg, yaw_com_gap_deg):
    eq6 = GraspHypothesisOut(make_X(rot_z(np.deg2rad(yaw_eq6_deg)), np.zeros(3)), 0.9, "E@0", "refined: com+gap")
    other = GraspHypothesisOut(make_X(rot_z(1.0), np.zeros(3)), 0.1, "E@15")
    chosen = GraspHypothesisOut(make_X(rot_z(np.deg2rad(yaw_com_gap_deg)), np.zeros(3)), 0.9, "E@0+com+gap")
    return GraspPoseOut([eq6, other, chosen], 2, 1.0, True)


def test_both_methods_are_measured_and_the_placement_is_named_from_the_chosen_label():
    X_true = make_X(rot_z(np.deg2rad(10.0)), np.zeros(3))
    m = grasp_pose_methods(_grasp_pose(12.5, 9.5), X_true)
    assert m["placement_method"] == "com_gap"
    np.testing.assert_allclose(m["yaw_error_principal_axes_deg"], 2.5, atol=1e-9)
    np.testing.assert_allclose(m["yaw_error_com_gap_deg"], -0.5, atol=1e-9)
    # a pose from the principal axes alone (levelled, fitted) is the placement's then
    gp = GraspPoseOut([GraspHypothesisOut(make_X(rot_z(np.deg2rad(7.0)), np.zeros(3)), 1.0, "E@0+level+fit")], 0, 1.0, True)
    m = grasp_pose_methods(gp, X_true)
    assert m["placement_method"] == "principal_axes" and "yaw_error_com_gap_deg" not in m
    np.testing.assert_allclose(m["yaw_error_principal_axes_deg"], -3.0, atol=1e-9)


def test_consistency_counts_check_the_published_phi_not_the_flag():
    bad = RIGID.copy()
    bad[[4, 7]] = 1e-6  # inertia about S far below the parallel-axis term: not a body
    counts = consistency_counts([
        _estimate(RIGID, RIGID),
        _estimate(RIGID, bad, projected=True),   # projected: fine
        _estimate(bad, bad, projected=False),    # published as it was: counted as used
    ])
    assert counts == {"estimates_published": 3, "estimates_projected": 1, "raw_estimates_inconsistent": 2,
                      "physically_inconsistent_used": 1}


def test_summary_pools_the_picks_of_every_bin_and_counts_every_transfer():
    base = {"outcome": "placed", "seated": True, "switched": True, "estimation_steps": 0, "placement_method": "com_gap",
            "estimates_published": 10, "estimates_projected": 2, "raw_estimates_inconsistent": 2, "physically_inconsistent_used": 0,
            "transfer_s": 1.1, "transfer_plain_s": 1.0, "transfer_excited_planned_s": 1.2}
    a = dict(base, yaw_error_deg=0.5, yaw_error_com_gap_deg=0.5, yaw_error_principal_axes_deg=-2.0, mass_error_rel=0.002,
             com_error_mm=0.4, switch_estimate_projected=True)
    b = dict(base, yaw_error_deg=-1.0, yaw_error_com_gap_deg=-1.0, yaw_error_principal_axes_deg=3.0, mass_error_rel=-0.004,
             com_error_mm=0.6)
    # rejected after an estimation step: its whole transfer counts against the time-optimal one
    c = dict(base, outcome="rejected: grasp pose not estimated", seated=False, switched=False, estimation_steps=1, transfer_s=2.5)
    bin_ = {"seed": 1, "rods": 12, "attempts": 5, "picks": [a, b], "attempts_lifting_nothing": {"failed: empty": 2},
            "taken_by_feeder": 2, "rods_left_in_bin": 9, "rods_elsewhere": 1, "finish": "no graspable part (x)", "commands_refused": 0,
            "threshold": 13.0}
    bin2 = dict(bin_, seed=2, attempts=2, picks=[c], attempts_lifting_nothing={"failed: empty": 1}, rods_left_in_bin=0,
                taken_by_feeder=0, rods_elsewhere=12, finish="bin empty")
    s = summarise([bin_, bin2])
    assert s["picks"] == 3 and s["bins"] == 2 and s["attempts"] == 7 and s["rods_in_bins"] == 24
    assert s["placement_method"] == "com_gap"
    assert s["rejected"] == 1 and s["re_estimated"] == 1 and s["seated"] == 2 and s["bins_emptied"] == 1
    assert s["attempts_lifting_nothing"] == {"failed: empty": 3}
    assert s["finish_reasons"] == {"no graspable part": 1, "bin empty": 1}
    np.testing.assert_allclose(s["angle_error_deg_mean"], 0.75)
    np.testing.assert_allclose(s["angle_error_deg_mean_com_gap"], 0.75)
    np.testing.assert_allclose(s["angle_error_deg_mean_principal_axes"], 2.5)
    np.testing.assert_allclose(s["mass_error_pct_mean"], 0.3)
    np.testing.assert_allclose(s["com_error_mm_mean"], 0.5)
    np.testing.assert_allclose(s["transfer_increase_pct_all"], 100 * ((1.1 + 1.1 + 2.5) / 3 - 1.0))
    np.testing.assert_allclose(s["transfer_increase_pct_without_switch"], 20.0)
    assert s["physically_inconsistent_used"] == 0 and s["estimates_projected"] == 6 and s["switch_estimates_projected"] == 1
