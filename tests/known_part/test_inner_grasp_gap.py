"""The inner grasp from the centre of mass and the jaw gap: the gap model against the analytic
circle, its inversion, and the grasp pose recovered from a known one."""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from binpick.cell.cell import load_cell
from binpick.dynamics.load_model import transform_phi
from binpick.geometry.transforms import inv_X, make_X, rot_z
from services.estimation.known_part.grasp_pose import bore_sides, choose_grasp_pose, known_part_description
from services.estimation.known_part.inner_grasp_gap import (
    bore_offsets_from_gap,
    grasp_pose_from_com_and_gap,
    jaw_gap_for_offset,
)

R, T, W = 0.023, 0.008, 0.016


def test_circle_gap_is_the_chord_at_the_far_jaw_corner():
    dy = np.array([0.0, 0.001, -0.0025, 0.004])
    g, dx = jaw_gap_for_offset(dy, 0.3, R, 0, T, W)
    expected = 2.0 * (np.sqrt(R**2 - (np.abs(dy) + 0.5 * W) ** 2) - T)
    np.testing.assert_allclose(g, expected, atol=1e-12)
    np.testing.assert_allclose(dx, 0.0, atol=1e-12)  # a circle stays centred along x_G


def test_ngon_with_many_sides_approaches_the_circle():
    dy = np.linspace(-0.004, 0.004, 9)
    g_circle, _ = jaw_gap_for_offset(dy, 0.0, R, 0, T, W)
    g_ngon, _ = jaw_gap_for_offset(dy, 0.37, R / np.cos(np.pi / 720), 720, T, W)
    np.testing.assert_allclose(g_ngon, g_circle, atol=2e-6)


@settings(max_examples=30, deadline=None)
@given(dy=st.floats(0.0008, 0.006), yaw=st.floats(-np.pi, np.pi), n=st.sampled_from([0, 16]))
def test_offsets_from_the_gap_invert_the_gap_model(dy, yaw, n):
    g, _ = jaw_gap_for_offset(np.array([dy]), yaw, R, n, T, W)
    sols = bore_offsets_from_gap(float(g[0]), yaw, R, n, T, W)
    dys = [s[1] for s in sols]
    assert min(abs(d - dy) for d in dys) < 1e-4
    if n == 0:  # a circle: both sides of the axis fit
        assert len(dys) == 2 and min(abs(d + dy) for d in dys) < 1e-4


def test_grasp_pose_from_the_com_and_gap_recovers_a_known_grasp():
    part = known_part_description("piston_rod")
    bore = part.bores[0]
    cell = load_cell()
    n = bore_sides("piston_rod")
    for yaw, dy, flip in ((0.4, 0.0021, False), (-2.5, -0.0013, True), (1.9, 0.0, False)):
        Rf = rot_z(yaw) @ (np.diag([1.0, -1.0, -1.0]) if flip else np.eye(3))
        g, dx = jaw_gap_for_offset(np.array([dy]), yaw, 0.5 * bore.diameter_m, n, cell.gripper.geometry.jaw_thickness_m,
                                   cell.gripper.geometry.jaw_width_m)
        X_GO = make_X(Rf, np.array([dx[0], dy, -0.004]))
        c_G = X_GO[:3, :3] @ part.p_OC + X_GO[:3, 3]
        # a hypothesis 0.3 deg off (the Eq. 6 axes) picks the side of the axis
        X_hyp = make_X(rot_z(np.deg2rad(0.3)) @ Rf, X_GO[:3, 3])
        X_est, dy_est, decided = grasp_pose_from_com_and_gap(c_G, X_hyp, part.p_OC, bore.p_O, 0.5 * bore.diameter_m, n,
                                                     cell.gripper.geometry.jaw_thickness_m, cell.gripper.geometry.jaw_width_m,
                                                     float(g[0]))
        assert decided and abs(dy_est - dy) < 1e-4
        a_est = np.arctan2(X_est[1, 0], X_est[0, 0])
        assert abs(np.angle(np.exp(1j * (a_est - yaw)))) < np.deg2rad(0.2)
        np.testing.assert_allclose(X_est[:3, 3], X_GO[:3, 3], atol=1.5e-4)
        np.testing.assert_allclose(X_est[2, 2], X_GO[2, 2], atol=1e-9)  # the flip kept


def test_side_of_the_offset_waits_for_a_clear_hypothesis():
    part = known_part_description("piston_rod")
    bore, geo = part.bores[0], load_cell().gripper.geometry
    yaw, dy = 0.3, 0.0025
    g, dx = jaw_gap_for_offset(np.array([dy]), yaw, 0.5 * bore.diameter_m, 16, geo.jaw_thickness_m, geo.jaw_width_m)
    X_GO = make_X(rot_z(yaw), np.array([dx[0], dy, -0.004]))
    c_G = X_GO[:3, :3] @ part.p_OC + X_GO[:3, 3]
    # the other side's angle is atan2(c_y + dy, c_x): a hypothesis half-way between decides nothing
    yaw_other = np.arctan2(c_G[1] + dy, c_G[0] + dx[0])
    X_mid = make_X(rot_z(0.5 * (yaw + yaw_other)), X_GO[:3, 3])
    _, _, decided = grasp_pose_from_com_and_gap(c_G, X_mid, part.p_OC, bore.p_O, 0.5 * bore.diameter_m, 16,
                                                geo.jaw_thickness_m, geo.jaw_width_m, float(g[0]))
    assert not decided


def test_choose_grasp_pose_uses_the_gap_for_inner_grasps():
    part = known_part_description("piston_rod")
    cell = load_cell()
    geo = cell.gripper.geometry
    yaw, dy = 0.9, 0.0018
    g, dx = jaw_gap_for_offset(np.array([dy]), yaw, 0.5 * part.bores[0].diameter_m, bore_sides("piston_rod"),
                               geo.jaw_thickness_m, geo.jaw_width_m)
    X_GO = make_X(rot_z(yaw), np.array([dx[0], dy, -0.003]))
    phi = transform_phi(part.phi_O, cell.X_SG @ X_GO)
    ch = choose_grasp_pose(phi, None, part, inv_X(cell.X_SG), geo, float(g[0]), 0.0, bore_sides=bore_sides("piston_rod"))
    assert ch.out.hypotheses[ch.out.chosen].label.endswith("+com+gap")
    np.testing.assert_allclose(ch.X_GO[:3, 3], X_GO[:3, 3], atol=1.5e-4)
    assert abs(np.angle(np.exp(1j * (np.arctan2(ch.X_GO[1, 0], ch.X_GO[0, 0]) - yaw)))) < np.deg2rad(0.2)

