"""Load model V(a, g, w, alpha): against pinocchio's body regressor and the Newton-Euler formula."""

import numpy as np
import pinocchio as pin
import pytest

from binpick.dynamics import load_model as lm

# pinocchio's dynamic parameters: [m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz];
# ours: [m, mcx, mcy, mcz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz]. PIN_FROM_OURS[k] = our index of pin's k.
PIN_FROM_OURS = np.array([0, 1, 2, 3, 4, 5, 7, 6, 8, 9])


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return pin.Quaternion(q[0], q[1], q[2], q[3]).toRotationMatrix()


def random_phi(rng: np.random.Generator) -> np.ndarray:
    mass = rng.uniform(0.05, 5.0)
    p_SC = rng.uniform(-0.3, 0.3, 3)
    moments = rng.uniform(1e-4, 0.05, 3)
    # Triangle inequality for physical principal moments.
    moments[2] = min(moments[2], moments[0] + moments[1] - 1e-6)
    return lm.phi_from_body(mass, p_SC, np.diag(moments), random_rotation(rng))


def random_state(rng: np.random.Generator):
    a = rng.normal(scale=5.0, size=3)
    g = random_rotation(rng) @ np.array([0.0, 0.0, -9.81])
    w = rng.normal(scale=3.0, size=3)
    alpha = rng.normal(scale=20.0, size=3)
    v = rng.normal(scale=1.0, size=3)  # linear velocity of the S origin, in S
    return a, g, w, alpha, v


def pinocchio_regressor(a, g, w, alpha, v):
    """Body regressor with pinocchio's spatial quantities; gravity enters as an acceleration."""
    vel = pin.Motion(v, w)
    # Spatial acceleration: linear part = classic accel - w x v; gravity as an upward acceleration.
    acc = pin.Motion(a - np.cross(w, v) - g, alpha)
    return pin.bodyRegressor(vel, acc)


def test_matches_pinocchio_body_regressor():
    rng = np.random.default_rng(20140601)
    for _ in range(500):
        a, g, w, alpha, v = random_state(rng)
        V = lm.data_matrix(a, g, w, alpha)
        Y = pinocchio_regressor(a, g, w, alpha, v)
        # Columns: reorder pinocchio's to ours.
        Y_ours = np.empty_like(Y)
        Y_ours[:, PIN_FROM_OURS] = Y
        np.testing.assert_allclose(V, Y_ours, rtol=0, atol=1e-12)


def test_matches_pinocchio_inertia_dynamics_on_a_body():
    """The wrench from pinocchio's Inertia (I a + v x* I v) equals V @ phi."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        phi = random_phi(rng)
        a, g, w, alpha, v = random_state(rng)
        inertia = pin.Inertia.FromDynamicParameters(phi[PIN_FROM_OURS])
        vel = pin.Motion(v, w)
        acc = pin.Motion(a - np.cross(w, v) - g, alpha)
        f_pin = inertia * acc + vel.cross(inertia * vel)
        np.testing.assert_allclose(
            lm.data_matrix(a, g, w, alpha) @ phi, f_pin.vector, rtol=0, atol=1e-11
        )


def test_matches_direct_newton_euler():
    rng = np.random.default_rng(11)
    for _ in range(500):
        phi = random_phi(rng)
        a, g, w, alpha, _ = random_state(rng)
        m, mc, inertia = phi[0], phi[1:4], lm.inertia_matrix(phi)
        f = m * (a - g) + np.cross(alpha, mc) + np.cross(w, np.cross(w, mc))
        tau = inertia @ alpha + np.cross(w, inertia @ w) + np.cross(mc, a - g)
        np.testing.assert_allclose(
            lm.data_matrix(a, g, w, alpha) @ phi, np.concatenate([f, tau]), rtol=0, atol=1e-11
        )
        np.testing.assert_allclose(lm.wrench(phi, a, g, w, alpha), np.concatenate([f, tau]), atol=1e-11)


def test_static_point_mass_known_answer():
    """1 kg at c = (0.1, 0, 0) hanging still: sensor pushes up with 9.81 N, torque -0.981 N m about y."""
    phi = lm.phi_from_body(1.0, [0.1, 0.0, 0.0], np.zeros((3, 3)))
    g = np.array([0.0, 0.0, -9.81])
    wr = lm.data_matrix(np.zeros(3), g, np.zeros(3), np.zeros(3)) @ phi
    # Sensor must hold the weight up (+z) and counter the gravity torque c x (m g) = (0, 0.981, 0).
    np.testing.assert_allclose(wr, [0, 0, 9.81, 0, -0.981, 0], atol=1e-14)


def test_free_fall_gives_zero_wrench():
    rng = np.random.default_rng(3)
    phi = random_phi(rng)
    g = random_rotation(rng) @ np.array([0.0, 0.0, -9.81])
    np.testing.assert_allclose(lm.data_matrix(g, g, np.zeros(3), np.zeros(3)) @ phi, 0.0, atol=1e-13)


def test_out_argument_and_stacking():
    rng = np.random.default_rng(5)
    n = 17
    a, w, alpha = (rng.normal(size=(n, 3)) for _ in range(3))
    g = rng.normal(size=(n, 3))
    Y = lm.stacked_data_matrix(a, g, w, alpha)
    assert Y.shape == (6 * n, 10)
    buf = np.full((6, 10), np.nan)
    for k in range(n):
        V = lm.data_matrix(a[k], g[k], w[k], alpha[k], out=buf)
        assert V is buf
        np.testing.assert_array_equal(Y[6 * k : 6 * k + 6], V)
    # A single gravity vector broadcasts over samples.
    Yg = lm.stacked_data_matrix(a, g[0], w, alpha)
    np.testing.assert_array_equal(Yg[:6], lm.data_matrix(a[0], g[0], w[0], alpha[0]))
    np.testing.assert_array_equal(Yg[6:12], lm.data_matrix(a[1], g[0], w[1], alpha[1]))


def test_phi_from_body_matches_pinocchio_inertia():
    rng = np.random.default_rng(13)
    for _ in range(100):
        mass = rng.uniform(0.1, 3.0)
        p_SC = rng.uniform(-0.2, 0.2, 3)
        R_SC = random_rotation(rng)
        I_C = np.diag(rng.uniform(1e-3, 1e-2, 3))
        phi = lm.phi_from_body(mass, p_SC, I_C, R_SC)
        ref = pin.Inertia(mass, p_SC, R_SC @ I_C @ R_SC.T).toDynamicParameters()
        np.testing.assert_allclose(phi[PIN_FROM_OURS], ref, atol=1e-14)
        np.testing.assert_allclose(lm.com(phi), p_SC, atol=1e-14)
        np.testing.assert_allclose(lm.inertia_about_com(phi), R_SC @ I_C @ R_SC.T, atol=1e-14)


def test_transform_phi_matches_pinocchio_se3_action():
    rng = np.random.default_rng(17)
    for _ in range(100):
        phi_B = random_phi(rng)
        X_AB = np.eye(4)
        X_AB[:3, :3] = random_rotation(rng)
        X_AB[:3, 3] = rng.uniform(-0.5, 0.5, 3)
        phi_A = lm.transform_phi(phi_B, X_AB)
        inertia_B = pin.Inertia.FromDynamicParameters(phi_B[PIN_FROM_OURS])
        ref = pin.SE3(X_AB[:3, :3], X_AB[:3, 3]).act(inertia_B).toDynamicParameters()
        np.testing.assert_allclose(phi_A[PIN_FROM_OURS], ref, atol=1e-13)
        # Round trip.
        np.testing.assert_allclose(lm.transform_phi(phi_A, np.linalg.inv(X_AB)), phi_B, atol=1e-13)


def test_transform_phi_is_linear_and_consistent_with_wrench_transform():
    """The wrench on a load computed in A equals the wrench computed in B, moved to A."""
    rng = np.random.default_rng(19)
    phi_B = random_phi(rng)
    X_AB = np.eye(4)
    X_AB[:3, :3] = random_rotation(rng)
    X_AB[:3, 3] = rng.uniform(-0.3, 0.3, 3)
    R, p = X_AB[:3, :3], X_AB[:3, 3]
    # Rigid motion of A and B together: state in A, then derived for B's origin.
    a_A, g_A, w_A, alpha_A, _ = random_state(rng)
    a_B = R.T @ (a_A + np.cross(alpha_A, p) + np.cross(w_A, np.cross(w_A, p)))
    wrench_B = lm.data_matrix(a_B, R.T @ g_A, R.T @ w_A, R.T @ alpha_A) @ phi_B
    f_A = R @ wrench_B[:3]
    tau_A = R @ wrench_B[3:] + np.cross(p, f_A)
    wrench_A = lm.data_matrix(a_A, g_A, w_A, alpha_A) @ lm.transform_phi(phi_B, X_AB)
    np.testing.assert_allclose(wrench_A, np.concatenate([f_A, tau_A]), atol=1e-11)
    # Linearity (also holds for zero mass).
    phi2 = random_phi(rng)
    np.testing.assert_allclose(
        lm.transform_phi(phi_B + 2.0 * phi2, X_AB),
        lm.transform_phi(phi_B, X_AB) + 2.0 * lm.transform_phi(phi2, X_AB),
        atol=1e-13,
    )


def test_com_rejects_zero_mass():
    with pytest.raises(ValueError, match="mass"):
        lm.com(np.zeros(10))


def test_inertia_vector_round_trip():
    rng = np.random.default_rng(23)
    phi = random_phi(rng)
    np.testing.assert_array_equal(lm.inertia_vector(lm.inertia_matrix(phi)), phi[4:10])


def test_out_argument_must_be_contiguous():
    z = np.zeros(3)
    with pytest.raises(ValueError, match="C-contiguous"):
        lm.data_matrix(z, z, z, z, out=np.empty((10, 6)).T)
    with pytest.raises(ValueError):
        lm.data_matrix(np.zeros(4), z, z, z)
