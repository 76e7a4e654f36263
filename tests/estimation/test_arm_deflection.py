"""The controller's arm model with static joint deflection: its wrist load is the emulator's, poses
round-trip through ik_gripper, and the compensation can be switched off."""

import mujoco
import numpy as np
from support.flange_load import flange_load_F
import pytest

from binpick.cell.cell import load_cell
from binpick.dynamics.load_model import transform_phi
from binpick.robot import RX60, JointLimitViolation, forward_kinematics, inverse_kinematics
from services.estimation.arm import ArmModel, wrist_phi_F
from sim.config import EmulatorConfig
from sim.emulator import CellEmulator

CELL = load_cell()
Q_HOME = np.array(RX60.q_home_rad)


def grasp_pose(x: float, y: float, z: float, yaw_rad: float = 0.0) -> np.ndarray:
    """Gripper pointing down (z_G = -z_W) at (x, y, z), turned by yaw about the vertical."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    X = np.eye(4)
    X[:3, :3] = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
    X[:3, 3] = (x, y, z)
    return X


POSES = [grasp_pose(0.36, 0.0, 0.12), grasp_pose(0.25, 0.12, 0.10, 0.7), grasp_pose(0.47, -0.14, 0.15, -1.2),
         grasp_pose(0.05, -0.42, 0.30, 0.3), grasp_pose(0.05, 0.42, 0.25)]


def test_wrist_load_is_the_emulators_at_nominal_truth():
    emu = CellEmulator(EmulatorConfig(depth=False, perfect_calibration=True), depth="off")
    m, d = emu.model, emu.data
    link6 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "link6")
    phi = wrist_phi_F(CELL)
    np.testing.assert_allclose(phi[:4], flange_load_F(m, d, link6), atol=1e-12)
    g = CELL.gripper
    assert phi[0] == pytest.approx(g.jr3_mass_robot_side_kg + g.jr3_mass_tool_side_kg + g.imu_mass_kg
                                   + g.housing_mass_kg + 2 * g.jaw_mass_kg)
    emu.close()


@pytest.mark.parametrize("X", POSES)
def test_gripper_pose_round_trips_through_ik(X):
    arm = ArmModel(CELL)
    q_m = arm.ik_gripper(X, Q_HOME)
    np.testing.assert_allclose(arm.X_WG(q_m), X, atol=1e-8)
    # the motors stand where the links would be less the deflection; the links are the rigid IK's
    q_rigid = inverse_kinematics(arm.X_BW @ X @ arm.X_GF, RX60, q_seed=Q_HOME)
    np.testing.assert_allclose(arm.q_link(q_m), q_rigid, atol=2e-8)
    sag_mm = 1e3 * np.linalg.norm((CELL.X_WB @ forward_kinematics(q_m) @ arm.X_FG)[:3, 3] - X[:3, 3])
    assert 1.0 < sag_mm < 10.0  # what the compensation is about: millimetres at the TCP


def test_switched_off_the_arm_is_rigid():
    arm = ArmModel(CELL, compensate_deflection=False)
    X = POSES[0]
    q = arm.ik_gripper(X, Q_HOME)
    np.testing.assert_array_equal(q, inverse_kinematics(arm.X_BW @ X @ arm.X_GF, RX60, q_seed=Q_HOME))
    np.testing.assert_array_equal(arm.q_link(q), q)
    np.testing.assert_allclose(arm.X_WG(q), CELL.X_WB @ forward_kinematics(q) @ arm.X_FG, atol=1e-15)


def test_sensor_frame_is_the_deflected_one():
    arm = ArmModel(CELL)
    q_m = arm.ik_gripper(POSES[1], Q_HOME)
    np.testing.assert_allclose(arm.X_WS(q_m) @ CELL.X_SG, POSES[1], atol=1e-8)


def test_payload_moves_the_motors_and_keeps_the_round_trip():
    arm = ArmModel(CELL)
    X = POSES[0]
    q_empty = arm.ik_gripper(X, Q_HOME)
    # 0.5 kg 20 mm beyond G: more sag, so the shoulder and elbow motors lift further (J2, J3 about +y
    # lean the arm forward and down, so lifting means smaller angles).
    p_S = CELL.X_SG[:3, 3] + [0.0, 0.0, 0.02]
    arm.set_payload(np.r_[0.5, 0.5 * p_S, np.zeros(6)])
    q_held = arm.ik_gripper(X, Q_HOME)
    np.testing.assert_allclose(arm.X_WG(q_held), X, atol=1e-7)
    assert q_held[1] < q_empty[1] - 1e-5 and q_held[2] < q_empty[2] - 1e-5
    np.testing.assert_allclose(arm.phi_tool_F, wrist_phi_F(CELL) + transform_phi(arm.payload_phi_S, CELL.X_FS))
    arm.set_payload(None)
    np.testing.assert_array_equal(arm.ik_gripper(X, Q_HOME), q_empty)


def test_motor_angles_beyond_a_limit_are_refused():
    arm = ArmModel(CELL)
    X = POSES[0]
    q_m = arm.ik_gripper(X, Q_HOME)
    q_link = arm.q_link(q_m)
    # an elbow limit just beyond the link angle: the rigid IK accepts the pose, the motor may not go there
    j = 2
    upper = list(RX60.joint_upper_rad)
    lower = list(RX60.joint_lower_rad)
    if q_m[j] > q_link[j]:
        upper[j] = float(0.5 * (q_m[j] + q_link[j]))
    else:
        lower[j] = float(0.5 * (q_m[j] + q_link[j]))
    from dataclasses import replace

    # no soft margin here: the limit lies between the link and the motor angle, a fraction of a degree
    tight = ArmModel(CELL, replace(RX60, joint_upper_rad=tuple(upper), joint_lower_rad=tuple(lower)), soft_limit_margin_rad=0.0)
    with pytest.raises(JointLimitViolation, match="motor angles"):
        tight.ik_gripper(X, Q_HOME)
