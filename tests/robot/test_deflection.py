"""Static joint deflection: motor and link angles are each other's inverse, delta = tau / k, and
the stiffness parameter is validated."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from binpick.robot import RX60, gravity_torques, joint_deflection, link_angles, motor_angles

TOOL_F = np.array([0.9, 0.0, 0.002, 0.06])  # about the cell's gripper: 0.9 kg, 67 mm beyond the flange


def test_rx60_has_positive_stiffness_for_every_joint():
    k = np.array(RX60.joint_stiffness_nm_per_rad)
    assert k.shape == (6,) and np.all(k > 0)


@pytest.mark.parametrize("k", [(1.0,) * 5, (1.0, 1.0, 1.0, 1.0, 1.0, 0.0), (1.0, -2.0, 1.0, 1.0, 1.0, 1.0)])
def test_bad_stiffness_is_refused(k):
    with pytest.raises(ValueError):
        replace(RX60, joint_stiffness_nm_per_rad=k)


def test_rigid_arm_has_no_deflection_model():
    with pytest.raises(ValueError):
        joint_deflection(RX60.q_home_rad, replace(RX60, joint_stiffness_nm_per_rad=()))


def test_deflection_is_torque_over_stiffness():
    q = np.array([0.3, 0.4, 1.2, -0.5, 1.0, 0.2])
    expected = gravity_torques(q, RX60, TOOL_F) / np.array(RX60.joint_stiffness_nm_per_rad)
    np.testing.assert_allclose(joint_deflection(q, RX60, TOOL_F), expected, rtol=1e-15)
    # a halved stiffness doubles it
    soft = replace(RX60, joint_stiffness_nm_per_rad=tuple(0.5 * k for k in RX60.joint_stiffness_nm_per_rad))
    np.testing.assert_allclose(joint_deflection(q, soft, TOOL_F), 2.0 * expected, rtol=1e-15)


@settings(max_examples=50, deadline=None)
@given(q=st.lists(st.floats(-2.5, 2.5), min_size=6, max_size=6))
def test_link_angles_invert_motor_angles(q):
    q_link = np.array(q)
    q_m = motor_angles(q_link, RX60, TOOL_F)
    # the motor side lags the link by the deflection, which is the spring's torque balance
    np.testing.assert_allclose(
        np.array(RX60.joint_stiffness_nm_per_rad) * (q_link - q_m), gravity_torques(q_link, RX60, TOOL_F), atol=1e-9
    )
    np.testing.assert_allclose(link_angles(q_m, RX60, TOOL_F), q_link, atol=2e-8)  # 10 nm at the TCP


def test_fixed_point_converges_by_two_digits_per_iteration():
    q_link = np.array([0.0, 0.9, 0.8, 0.0, 1.2, 0.0])  # arm stretched forward: the largest shoulder torque
    q_m = motor_angles(q_link, RX60, TOOL_F)
    errors = [np.abs(link_angles(q_m, RX60, TOOL_F, iterations=n) - q_link).max() for n in (1, 2, 3)]
    assert errors[0] > 1e-6  # one iteration evaluates the torque at the motor angles: not exact
    assert errors[1] < 0.05 * errors[0] and errors[2] < 0.05 * errors[1]
