"""Inverse kinematics along a path (Newton steps from the last cycle's angles) gives what the
analytic solver gives, and declines where it should."""
from __future__ import annotations

import numpy as np

from binpick.robot.forward import forward_kinematics, geometric_jacobian, pose_and_jacobian
from binpick.robot.inverse import inverse_kinematics
from binpick.robot.parameters import RX60
from binpick.robot.tracking_ik import track_inverse_kinematics

Q0 = np.array(RX60.q_home_rad, float) + np.array([0.1, 0.2, -0.1, 0.3, 0.5, -0.2])


def test_pose_and_jacobian_from_one_pass_equal_the_two_functions():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = Q0 + rng.uniform(-0.5, 0.5, 6)
        X, J = pose_and_jacobian(q, RX60)
        assert np.allclose(X, forward_kinematics(q, RX60), atol=1e-14)
        assert np.allclose(J, geometric_jacobian(q, RX60), atol=1e-14)


def test_along_a_straight_line_it_follows_the_analytic_solution():
    X0 = forward_kinematics(Q0, RX60)
    q_last = q_before = Q0.copy()
    for k in range(1, 400):  # 0.9 mm per 2 ms cycle (0.45 m/s), down and sideways
        X = X0.copy()
        X[:3, 3] += k * np.array([0.0003, 0.0002, -0.0008])
        q = track_inverse_kinematics(X, q_last, RX60, q_guess_rad=2 * q_last - q_before)
        assert q is not None
        assert np.abs(q - inverse_kinematics(X, RX60, q_seed=q_last)).max() < 1e-8
        q_before, q_last = q_last, q


def test_it_declines_a_jump_and_a_pose_beyond_the_limits():
    X = forward_kinematics(Q0, RX60)
    far = forward_kinematics(Q0 + 0.3, RX60)
    assert track_inverse_kinematics(far, Q0, RX60) is None  # not a step along a path
    q_at_limit = np.array(RX60.joint_upper_rad, float) - 1e-4
    X_out = forward_kinematics(q_at_limit + np.array([0, 0, 0, 0, 0, 2e-4]), RX60)
    assert track_inverse_kinematics(X_out, q_at_limit, RX60) is None
    assert np.abs(track_inverse_kinematics(X, Q0 + 1e-3, RX60) - Q0).max() < 1e-9
