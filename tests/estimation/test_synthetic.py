"""The synthetic motion generator is itself right: w, alpha against finite differences of R_WS."""

import numpy as np

from binpick.dynamics.load_model import wrench

from .synthetic import phi_of, random_body, rigid_body_wrench, smooth_motion


def _vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def test_angular_velocity_and_acceleration_match_finite_differences():
    rng = np.random.default_rng(3)
    h = 1e-5
    t = np.array([0.37 - h, 0.37, 0.37 + h])
    _, g, w, alpha, R = smooth_motion(rng, t)
    w_fd = _vee(R[1].T @ (R[2] - R[0]) / (2 * h))
    np.testing.assert_allclose(w[1], w_fd, rtol=0, atol=1e-8 * max(1.0, np.abs(w[1]).max()))
    # alpha_S = d/dt w_S as well (the frame's own rotation adds w x w = 0).
    alpha_fd = (w[2] - w[0]) / (2 * h)
    np.testing.assert_allclose(alpha[1], alpha_fd, atol=1e-5 * max(1.0, np.abs(alpha[1]).max()))
    np.testing.assert_allclose(np.linalg.norm(g, axis=1), 9.81)


def test_linear_acceleration_matches_second_difference_of_position():
    # Same seed gives the same position sinusoids; integrate nothing, differentiate the known p(t).
    rng = np.random.default_rng(5)
    h = 1e-4
    t = np.array([1.1 - h, 1.1, 1.1 + h])
    a_S, _, _, _, R = smooth_motion(rng, t)
    rng = np.random.default_rng(5)
    for _ in range(4):  # consume A, om, ph, off as smooth_motion did
        rng.uniform(size=3)
    B, nu, ps = rng.uniform(0.05, 0.3, 3), rng.uniform(2.0, 6.0, 3), rng.uniform(0, 2 * np.pi, 3)
    p = B[None, :] * np.sin(nu[None, :] * t[:, None] + ps[None, :])
    a_fd = (p[2] - 2 * p[1] + p[0]) / h**2
    np.testing.assert_allclose(R[1] @ a_S[1], a_fd, atol=1e-4)


def test_com_based_wrench_equals_load_model_wrench():
    rng = np.random.default_rng(11)
    m, p, I_C, _ = random_body(rng)
    phi = phi_of(m, p, I_C)
    for _ in range(5):
        a, g, w, al = rng.normal(size=(4, 3)) * 3.0
        np.testing.assert_allclose(
            rigid_body_wrench(m, p, I_C, a, g, w, al), wrench(phi, a, g, w, al), rtol=1e-12, atol=1e-12
        )
