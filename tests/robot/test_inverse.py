"""Analytic inverse kinematics: round trips, all solutions, reach and limit errors, singularities."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from binpick.robot import RX60, JointLimitViolation, UnreachablePose, forward_kinematics
from binpick.robot.inverse import (
    WRIST_SINGULAR_TOL,
    check_joint_limits,
    inverse_kinematics,
    inverse_kinematics_all,
    joint_distance,
)
from binpick.robot.parameters import ArmParameters

from .test_forward import Ry, Rz


def pose(R, p):
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


def in_limits(q, params=RX60):
    return bool(np.all(q >= params.lower - 1e-9) and np.all(q <= params.upper + 1e-9))


def test_round_trip_random_reachable_poses():
    """Poses from random in-limit joint vectors: every returned solution reproduces the pose."""
    rng = np.random.default_rng(60)
    for _ in range(1000):
        q = rng.uniform(RX60.lower, RX60.upper)
        X = forward_kinematics(q)
        sols = inverse_kinematics_all(X)
        assert 1 <= len(sols) <= 8
        for s in sols:
            assert in_limits(s)
            np.testing.assert_allclose(forward_kinematics(s), X, atol=1e-9)
        # The solution nearest the generating q is q itself (up to 2 pi for J4/J6, here exact).
        q_ik = inverse_kinematics(X, q_seed=q)
        np.testing.assert_allclose(q_ik, q, atol=1e-8)
        np.testing.assert_allclose(forward_kinematics(q_ik), X, atol=1e-9)


def test_eight_distinct_solutions_for_a_general_pose():
    q = np.array([0.3, 0.4, 0.8, 0.5, 0.7, -0.2])
    X = forward_kinematics(q)
    sols = inverse_kinematics_all(X, within_limits=False)
    assert sols.shape == (8, 6)
    for s in sols:
        np.testing.assert_allclose(forward_kinematics(s), X, atol=1e-12)
    # Pairwise distinct.
    d = np.abs(sols[:, None, :] - sols[None, :, :]).max(axis=-1)
    assert np.all(d[~np.eye(8, dtype=bool)] > 1e-3)
    # Shoulder front/back differ in q1 by pi - 2 atan2(b, s); the wrist flip turns q4 and q6 by pi.
    np.testing.assert_allclose(np.cos(sols[0, 3] - sols[1, 3]), -1.0, atol=1e-12)
    np.testing.assert_allclose(sols[0, 4], -sols[1, 4], atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
)
def test_hypothesis_round_trip_nearest_to_seed(fr, seed_fr):
    lo, hi = RX60.lower, RX60.upper
    q = lo + (np.array(fr) + 1.0) / 2.0 * (hi - lo)
    seed = lo + (np.array(seed_fr) + 1.0) / 2.0 * (hi - lo)
    X = forward_kinematics(q)
    q_ik = inverse_kinematics(X, q_seed=seed)
    assert in_limits(q_ik)
    # 1e-8: at joint limits a rotation entry of 0 came back as 1.3e-9 (rounding, not a wrong branch)
    np.testing.assert_allclose(forward_kinematics(q_ik), X, atol=1e-8)
    # No other solution is closer to the seed.
    all_sols = inverse_kinematics_all(X, q_seed=seed)
    assert joint_distance(q_ik, seed) <= joint_distance(all_sols, seed).min() + 1e-12


def test_seed_picks_representative_of_wide_joints():
    """J4 and J6 span 540 deg: the same pose is reached with q6 = 200 deg or -160 deg."""
    q = np.array([0.2, 0.3, 0.9, 0.4, 0.8, math.radians(200.0)])
    X = forward_kinematics(q)
    near = inverse_kinematics(X, q_seed=q)
    np.testing.assert_allclose(near, q, atol=1e-9)
    seed = q.copy()
    seed[5] = math.radians(-150.0)
    other = inverse_kinematics(X, q_seed=seed)
    np.testing.assert_allclose(other[5], math.radians(-160.0), atol=1e-9)
    np.testing.assert_allclose(forward_kinematics(other), X, atol=1e-12)


def test_out_of_reach_raises_unreachable():
    X = pose(Ry(math.pi), [0.9, 0.0, 0.4])  # wrist centre ~0.91 m from the shoulder, reach 0.6 m
    with pytest.raises(UnreachablePose, match="beyond the reach of 600.0 mm"):
        inverse_kinematics(X)
    with pytest.raises(UnreachablePose):
        inverse_kinematics_all(X, within_limits=False)


def test_too_close_to_shoulder_raises_unreachable():
    # Wrist centre 5 mm from J2's axis point, in the arm plane: inside |c2 - c3| = 20 mm.
    p_C = np.array([0.0, RX60.b_m, RX60.c1_m + 0.005])
    R = Ry(math.pi / 2)
    X = pose(R, p_C + RX60.c4_m * R[:, 2])
    with pytest.raises(UnreachablePose, match="closer than the folded arm's 20.0 mm"):
        inverse_kinematics(X)


def test_inside_lateral_offset_raises_unreachable():
    p_C = np.array([0.01, 0.0, 0.6])  # 10 mm from the J1 axis, b = 49 mm
    R = np.eye(3)
    X = pose(R, p_C + RX60.c4_m * R[:, 2])
    with pytest.raises(UnreachablePose, match="lateral offset b = 49.0 mm"):
        inverse_kinematics(X)


def test_out_of_limits_raises_joint_limit_violation():
    """A wrist centre 0.55 m straight below the shoulder needs |q2| near 180 deg in every solution."""
    p_C = np.array([0.0, RX60.b_m, RX60.c1_m - 0.55])
    R = Ry(math.pi)
    X = pose(R, p_C + RX60.c4_m * R[:, 2])
    sols = inverse_kinematics_all(X, within_limits=False)
    assert len(sols) > 0
    for s in sols:
        np.testing.assert_allclose(forward_kinematics(s), X, atol=1e-12)
        assert not in_limits(s)
    with pytest.raises(JointLimitViolation, match=r"J2 = .* outside \[-127.50, 127.50\]"):
        inverse_kinematics(X)


def test_limit_check_on_q1():
    """Wrist centre straight behind the base: q1 ~ +-180 deg is outside +-160 deg for the front
    solutions; the back solutions (leaning backwards) stay in range."""
    q_back = np.array([0.0, -0.6, -0.9, 0.3, 0.6, 0.1])
    X = forward_kinematics(q_back)
    sols = inverse_kinematics_all(X)
    for s in sols:
        assert abs(s[0]) <= math.radians(160.0) + 1e-9
    assert any(np.allclose(s, q_back, atol=1e-9) for s in sols)
    # The front solutions would need |q1| near 180 deg and are rejected.
    all_sols = inverse_kinematics_all(X, within_limits=False)
    assert len(all_sols) > len(sols)


def test_wrist_singularity_keeps_seed_q4():
    q = np.array([0.3, 0.2, 1.0, 0.0, 0.0, 0.0])  # q5 = 0: J4 and J6 aligned
    q[3], q[5] = 0.7, -0.4  # only q4 + q6 = 0.3 matters
    X = forward_kinematics(q)
    for seed_q4 in (-1.0, 0.0, 0.7, 2.0):
        seed = q.copy()
        seed[3] = seed_q4
        s = inverse_kinematics(X, q_seed=seed)
        np.testing.assert_allclose(s[3], seed_q4, atol=1e-12)
        np.testing.assert_allclose(s[3] + s[5], 0.3, atol=1e-12)
        np.testing.assert_allclose(forward_kinematics(s), X, atol=1e-12)
    # The singular arm solution has one wrist solution, the three others two each.
    sols = inverse_kinematics_all(X, within_limits=False)
    assert len(sols) == 7
    assert np.sum(np.abs(np.sin(sols[:, 4])) < WRIST_SINGULAR_TOL) == 1


@pytest.mark.parametrize("q5", [1e-13, 1e-11, 1e-9, 1e-7, 1e-5, -1e-8])
def test_near_wrist_singularity_round_trip(q5):
    q = np.array([-0.4, 0.5, 0.7, 1.1, q5, -0.9])
    X = forward_kinematics(q)
    for s in inverse_kinematics_all(X, within_limits=False):
        np.testing.assert_allclose(forward_kinematics(s), X, atol=1e-9)
    s = inverse_kinematics(X, q_seed=q)
    np.testing.assert_allclose(forward_kinematics(s), X, atol=1e-9)
    if abs(math.sin(q5)) >= WRIST_SINGULAR_TOL:
        np.testing.assert_allclose(s, q, atol=1e-6)


def test_stretched_arm_at_reach_boundary():
    q = np.array([0.2, 0.5, 0.0, 0.3, 0.4, 0.1])  # elbow straight
    X = forward_kinematics(q)
    sols = inverse_kinematics_all(X, within_limits=False)
    assert len(sols) == 4  # elbow up/down coincide: 2 shoulders x 2 wrists
    for s in sols:
        np.testing.assert_allclose(forward_kinematics(s), X, atol=1e-9)
    np.testing.assert_allclose(inverse_kinematics(X, q_seed=q), q, atol=1e-6)


def test_shoulder_singularity_without_offset_keeps_seed_q1():
    from dataclasses import replace

    params = replace(RX60, b_m=0.0)
    q = np.array([0.0, 0.3, -0.6, 0.2, 0.5, 0.1])
    # Wrist centre on the J1 axis: x' = c2 sin q2 + c3 sin(q2 + q3) = 0.
    q[1] = math.atan2(params.c3_m * math.sin(0.6), params.c2_m + params.c3_m * math.cos(0.6))
    X = forward_kinematics(q, params)
    assert np.hypot(*(X[:2, 3] - params.c4_m * X[:2, 2])) < 1e-12
    for seed_q1 in (-0.5, 0.4):
        seed = q.copy()
        seed[0] = seed_q1
        s = inverse_kinematics(X, params, q_seed=seed)
        np.testing.assert_allclose(forward_kinematics(s, params), X, atol=1e-9)
        np.testing.assert_allclose(s[0], seed_q1, atol=1e-12)


def test_general_opw_offsets_round_trip():
    """Nonzero a1 and a2 (as on other OPW arms) exercise the offset terms of the solver."""
    from dataclasses import replace

    params = replace(RX60, a1_m=0.05, a2_m=-0.03, b_m=-0.02)
    assert isinstance(params, ArmParameters)
    rng = np.random.default_rng(8)
    for _ in range(300):
        q = rng.uniform(params.lower, params.upper)
        X = forward_kinematics(q, params)
        for s in inverse_kinematics_all(X, params, within_limits=False):
            np.testing.assert_allclose(forward_kinematics(s, params), X, atol=1e-9)
        np.testing.assert_allclose(inverse_kinematics(X, params, q_seed=q), q, atol=1e-8)


def test_rejects_improper_rotation():
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, 1.0, -1.0])
    X[:3, 3] = [0.3, 0.0, 0.5]
    with pytest.raises(ValueError, match="proper rotation"):
        inverse_kinematics(X)


def test_check_joint_limits():
    check_joint_limits(np.array(RX60.q_home_rad))
    check_joint_limits(RX60.upper.copy())
    q = np.zeros(6)
    q[1] = math.radians(130.0)
    q[4] = math.radians(-110.0)
    with pytest.raises(JointLimitViolation, match=r"J2 = 130.00 deg .*J5 = -110.00 deg"):
        check_joint_limits(q)
    with pytest.raises(JointLimitViolation, match="6 finite"):
        check_joint_limits(np.full(6, np.nan))


def test_wide_joint_at_limit_next_to_wrist_singularity():
    """q6 = 270 deg (its limit) with q5 = 1e-7: the solver's J4/J6 split puts q6 a hair past the
    limit; the solution is clipped onto it with J4 absorbing the change, and still exact."""
    q = np.array([0.3, 0.2, 0.9, 0.0, 1e-7, RX60.upper[5]])
    X = forward_kinematics(q)
    s = inverse_kinematics(X, q_seed=q)
    assert in_limits(s) and s[5] <= RX60.upper[5]
    np.testing.assert_allclose(forward_kinematics(s), X, atol=1e-8)
    np.testing.assert_allclose(s, q, atol=1e-6)
    for s2 in inverse_kinematics_all(X, q_seed=q):
        assert np.all(s2 >= RX60.lower) and np.all(s2 <= RX60.upper)
        np.testing.assert_allclose(forward_kinematics(s2), X, atol=1e-8)
