"""The per-grasp online estimator on noise-free rigid-body signals (known answer), the place pose, and
the excitation choice's measured condition numbers and limits."""
import numpy as np

from binpick.cell.cell import load_cell
from binpick.dynamics.load_model import data_matrix, transform_phi
from binpick.geometry.transforms import inv_X, make_X, rot_z
from binpick.robot import RX60, tool_motion
from services.estimation.arm import ArmModel
from services.estimation.config import ControllerConfig
from services.estimation.known_part.excitation_choice import (
    choose_excitation,
    evaluate_excitations,
    make_excitation,
    sample_transfer,
    stacked_condition_number,
)
from services.estimation.known_part.grasp_pose import known_part_description, place_pose
from services.estimation.known_part.online_estimator import OnlineInertialEstimator
from services.estimation.motion import JointLimits, limit_violations
from services.estimation.sensor_frame import SensorFrame

CELL = load_cell()
GAP_REST, GAP_HELD = 0.004, 0.0275
Q0 = np.array([-0.14, 0.37, 1.82, 0.0, 0.95, 3.0])


def _frame(step, q, qd, qdd, phi_load, b, gap):
    m = tool_motion(q, qd, qdd, RX60, X_FT=CELL.X_FS)
    y = data_matrix(m.a_T, m.g_T, m.w_T, m.alpha_T) @ phi_load + b
    w_I = CELL.X_SI[:3, :3].T @ m.w_T
    return SensorFrame(step, step * 2_000_000, q, qd, y[:3], y[3:], m.a_T - m.g_T, m.alpha_T, w_I, np.zeros(3),
                       gap, False, True)


def test_noise_free_signals_give_the_object_parameters_exactly():
    part = known_part_description("piston_rod")
    X_GO = make_X(rot_z(0.7), np.array([0.0, 0.002, 0.007]))
    phi_obj = transform_phi(part.phi_O, CELL.X_SG @ X_GO)
    b = np.array([0.8, -0.3, 0.5, 0.01, -0.02, 0.005])
    est = OnlineInertialEstimator(CELL)
    z = np.zeros(6)
    for k in range(50):
        est.add_rest(_frame(k, Q0, z, z, CELL.phi_gripper_S(GAP_REST), b, GAP_REST))
    b_rest, _ = est.rest_offset()
    np.testing.assert_allclose(b_rest, b, atol=1e-12)
    phi_load = CELL.phi_gripper_S(GAP_HELD) + phi_obj
    est.start(_frame(100, Q0, z, z, phi_load, b, GAP_HELD), phi_obj)
    amp, om = np.array([0.2, 0.1, 0.1, 0.3, 0.3, 0.4]), np.array([2.0, 2.5, 3.0, 6.0, 7.0, 8.5])
    out = None
    for k in range(1, 600):
        t = k * 0.002
        q, qd, qdd = Q0 + amp * np.sin(om * t), amp * om * np.cos(om * t), -amp * om**2 * np.sin(om * t)
        out = est.update(_frame(100 + k, q, qd, qdd, phi_load, b, GAP_HELD))
    np.testing.assert_allclose(out.phi, phi_obj, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(out.offset, b, atol=1e-8)


def test_place_pose_seats_the_part_frame_on_the_feeder_frame():
    part = known_part_description("piston_rod")
    X_WF = CELL.feeder.X_WF
    for yaw, flip in ((0.3, False), (-2.0, True)):
        R = rot_z(yaw) @ (np.diag([1.0, -1.0, -1.0]) if flip else np.eye(3))
        X_GO = make_X(R, np.array([0.0, 0.001, 0.007]))
        X_WG = place_pose(X_WF, X_GO, part)
        assert X_WG[2, 2] < -0.99  # the approach axis points down
        X_WO = X_WG @ X_GO
        # O lands on X_WF itself or on its symmetric twin about the COM (the same seated rod)
        c_W = X_WO[:3, :3] @ part.p_OC + X_WO[:3, 3]
        np.testing.assert_allclose(c_W, X_WF[:3, :3] @ part.p_OC + X_WF[:3, 3], atol=1e-12)
        np.testing.assert_allclose(np.abs(X_WO[:3, 0] @ X_WF[:3, 0]), 1.0, atol=1e-12)
        np.testing.assert_allclose(np.abs(X_WO[:3, 2] @ X_WF[:3, 2]), 1.0, atol=1e-12)


def test_chosen_excitation_stays_within_the_arm_limits_and_is_conditioned():
    arm = ArmModel(CELL)
    cfg = ControllerConfig()
    limits = JointLimits.of(arm.params, cfg.limit_scale)
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X[:3, 3] = CELL.bin.floor_centre_W + [0.0, 0.0, 0.32]
    q_a = arm.ik_gripper(X, Q0)
    X[:3, 3] = CELL.feeder.X_WF[:3, 3] + [0.0, 0.0, 0.10]
    q_b = arm.ik_gripper(X, q_a)
    exc = make_excitation(cfg.excitation_amplitude_rad, cfg.excitation_base_frequency_hz, cfg.excitation_ramp_s)
    q, qd, qdd, T = sample_transfer(q_a, q_b, limits, exc)
    assert limit_violations(q, 0.002, limits, tolerance=1e-3) == []
    assert np.abs(q[-1] - q_b).max() < 1e-9  # ends at the target, at rest
    cond = stacked_condition_number(q, qd, qdd, CELL.X_FS)
    assert np.isfinite(cond) and cond < 100.0
    grid = evaluate_excitations(q_a, q_b, limits, CELL.X_FS, amplitudes_rad=(0.1, 0.3), base_frequencies_hz=(0.7,))
    assert [c.feasible for c in grid] == [True, False]  # 0.3 rad exceeds the wrist's jerk limit
    assert choose_excitation(grid, 100.0).amplitude_rad == 0.1
