"""Forward kinematics, Jacobian and tool motion: against closed-form OPW, pinocchio, finite differences."""

import math

import numpy as np
import pinocchio as pin

from binpick.robot import (
    RX60,
    forward_kinematics,
    geometric_jacobian,
    joint_axes_at_zero,
    link_frames,
    tool_acceleration,
    tool_motion,
    tool_twist,
)

from .conftest import build_pinocchio_model, random_pose_on_flange


def Rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def Ry(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def opw_forward(q, p=RX60):
    """Closed-form OPW forward kinematics (Brandstötter et al. 2014, zero pose upright)."""
    q1, q2, q3, q4, q5, q6 = q
    L3 = math.hypot(p.a2_m, p.c3_m)
    psi = math.atan2(p.a2_m, p.c3_m)
    u = p.a1_m + p.c2_m * math.sin(q2) + L3 * math.sin(q2 + q3 + psi)
    v = p.c1_m + p.c2_m * math.cos(q2) + L3 * math.cos(q2 + q3 + psi)
    p_C = Rz(q1) @ np.array([u, p.b_m, v])
    R = Rz(q1) @ Ry(q2 + q3) @ Rz(q4) @ Ry(q5) @ Rz(q6)
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p_C + p.c4_m * R[:, 2]
    return X


def random_q(rng):
    return rng.uniform(RX60.lower, RX60.upper)


def test_zero_pose_known_answer():
    X = forward_kinematics(np.zeros(6))
    np.testing.assert_allclose(X[:3, :3], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(X[:3, 3], [0.0, 0.049, 0.341 + 0.290 + 0.310 + 0.065], atol=1e-15)
    axes, points = joint_axes_at_zero()
    np.testing.assert_array_equal(axes, [[0, 0, 1], [0, 1, 0], [0, 1, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1]])
    for X_BL, p in zip(link_frames(np.zeros(6)), points):
        np.testing.assert_allclose(X_BL[:3, :3], np.eye(3), atol=1e-15)
        np.testing.assert_allclose(X_BL[:3, 3], p, atol=1e-15)


def test_home_pose_known_answer():
    """Forearm horizontal, flange pointing down 0.31 m ahead of the base axis."""
    X = forward_kinematics(np.array(RX60.q_home_rad))
    np.testing.assert_allclose(X[:3, 2], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(X[:3, 3], [0.310, 0.049, 0.341 + 0.290 - 0.065], atol=1e-15)


def test_joint1_quarter_turn_known_answer():
    q = np.zeros(6)
    q[0] = math.pi / 2
    np.testing.assert_allclose(forward_kinematics(q)[:3, 3], [-0.049, 0.0, 1.006], atol=1e-15)


def test_matches_closed_form_opw(rng):
    for _ in range(300):
        q = random_q(rng)
        np.testing.assert_allclose(forward_kinematics(q), opw_forward(q), atol=1e-14)


def test_link_frames_match_pinocchio(rng):
    model, fid = build_pinocchio_model()
    data = model.createData()
    for _ in range(100):
        q = random_q(rng)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        for i, X_BL in enumerate(link_frames(q)):
            np.testing.assert_allclose(X_BL, data.oMi[i + 1].homogeneous, atol=1e-14)
        np.testing.assert_allclose(forward_kinematics(q), data.oMf[fid].homogeneous, atol=1e-14)


def test_out_argument():
    buf = np.full((4, 4), np.nan)
    q = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    assert forward_kinematics(q, out=buf) is buf
    np.testing.assert_array_equal(buf, forward_kinematics(q))


def test_jacobian_matches_pinocchio_and_finite_differences(rng):
    for _ in range(40):
        X_FT = random_pose_on_flange(rng)
        model, fid = build_pinocchio_model(X_FT=X_FT)
        data = model.createData()
        q = random_q(rng)
        J = geometric_jacobian(q, X_FT=X_FT)
        J_pin = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(J, J_pin, atol=1e-13)
        J_T = geometric_jacobian(q, X_FT=X_FT, in_tool_frame=True)
        np.testing.assert_allclose(J_T, pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL), atol=1e-13)
        # Finite differences of FK (central, h = 1e-6): linear columns from positions, angular from
        # the rotation's log.
        h = 1e-6
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = h
            Xp = forward_kinematics(q + dq) @ X_FT
            Xm = forward_kinematics(q - dq) @ X_FT
            np.testing.assert_allclose((Xp[:3, 3] - Xm[:3, 3]) / (2 * h), J[:3, j], atol=1e-8)
            w = pin.log3(Xp[:3, :3] @ Xm[:3, :3].T) / (2 * h)
            np.testing.assert_allclose(w, J[3:, j], atol=1e-8)


def test_tool_motion_matches_pinocchio(rng):
    for _ in range(40):
        X_FT = random_pose_on_flange(rng)
        model, fid = build_pinocchio_model(X_FT=X_FT)
        data = model.createData()
        q = random_q(rng)
        qd = rng.normal(scale=2.0, size=6)
        qdd = rng.normal(scale=10.0, size=6)
        pin.forwardKinematics(model, data, q, qd, qdd)
        pin.updateFramePlacements(model, data)
        vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL)
        a_T, w_T, alpha_T = tool_acceleration(q, qd, qdd, X_FT=X_FT)
        np.testing.assert_allclose(a_T, acc.linear, atol=1e-11)
        np.testing.assert_allclose(alpha_T, acc.angular, atol=1e-11)
        np.testing.assert_allclose(w_T, vel.angular, atol=1e-12)
        np.testing.assert_allclose(tool_twist(q, qd, X_FT=X_FT), vel.vector, atol=1e-12)
        m = tool_motion(q, qd, qdd, X_FT=X_FT)
        np.testing.assert_allclose(m.X_BT, data.oMf[fid].homogeneous, atol=1e-14)
        np.testing.assert_allclose(m.a_T, a_T, atol=1e-14)
        np.testing.assert_allclose(m.g_T, m.X_BT[:3, :3].T @ [0, 0, -9.81], atol=1e-14)


def test_tool_acceleration_matches_finite_differences_of_fk(rng):
    """Along q(t) = q0 + qd0 t + qdd0 t^2 / 2: second differences of the tool origin give a_T,
    first differences of the rotation give w_T; differences of w give alpha_T."""
    h = 1e-4
    for _ in range(20):
        X_FT = random_pose_on_flange(rng)
        q0 = random_q(rng)
        qd0 = rng.normal(scale=1.5, size=6)
        qdd0 = rng.normal(scale=5.0, size=6)

        def pose(t):
            return forward_kinematics(q0 + qd0 * t + 0.5 * qdd0 * t * t) @ X_FT

        def w_base(t):
            # Angular velocity in B by central differences of the rotation.
            d = 1e-6
            return pin.log3(pose(t + d)[:3, :3] @ pose(t - d)[:3, :3].T) / (2 * d)

        X0, Xp, Xm = pose(0.0), pose(h), pose(-h)
        R_TB = X0[:3, :3].T
        a_fd = R_TB @ (Xp[:3, 3] - 2 * X0[:3, 3] + Xm[:3, 3]) / (h * h)
        alpha_fd = R_TB @ (w_base(h) - w_base(-h)) / (2 * h)
        a_T, w_T, alpha_T = tool_acceleration(q0, qd0, qdd0, X_FT=X_FT)
        np.testing.assert_allclose(a_T, a_fd, atol=2e-4 * max(1.0, np.abs(a_T).max()))
        np.testing.assert_allclose(w_T, R_TB @ w_base(0.0), atol=1e-7)
        np.testing.assert_allclose(alpha_T, alpha_fd, atol=1e-3 * max(1.0, np.abs(alpha_T).max()))


def test_tool_motion_at_rest_is_gravity_only():
    q = np.array(RX60.q_home_rad)
    m = tool_motion(q, np.zeros(6), np.zeros(6))
    np.testing.assert_array_equal(m.v_T, 0.0)
    np.testing.assert_array_equal(m.a_T, 0.0)
    np.testing.assert_array_equal(m.alpha_T, 0.0)
    # Flange z points down at home: gravity is +9.81 along the flange z axis.
    np.testing.assert_allclose(m.g_T, [0, 0, 9.81], atol=1e-14)
