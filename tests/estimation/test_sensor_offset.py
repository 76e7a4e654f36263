"""Sensor offsets: estimated as parameters, removed by an at-rest reference, or both (the default)."""

import numpy as np

from binpick.dynamics.load_model import data_matrix, phi_from_parts
from services.estimation.inertial import (
    N_PARAMS_WITH_OFFSET,
    RecursiveInstrumentalVariables,
    augment_with_offset,
    offset_from_rest,
    offset_prior,
    split_offset,
    subtract_gripper,
)

from .synthetic import phi_of, random_body, rigid_body_wrench, smooth_motion

DT_S = 0.002


def _scenario(seed, n=1500):
    rng = np.random.default_rng(seed)
    gripper = random_body(rng, mass_range=(0.8, 1.2), com_radius_m=0.05)
    obj = random_body(rng, mass_range=(0.2, 0.6), com_radius_m=0.12)
    phi_g, phi_o = phi_of(*gripper[:3]), phi_of(*obj[:3])
    b = np.concatenate([rng.normal(0, 5.0, 3), rng.normal(0, 0.3, 3)])  # N, N m
    t = np.arange(n) * DT_S
    a, g, w, al, _ = smooth_motion(rng, t)
    y = np.array(
        [
            rigid_body_wrench(*gripper[:3], a[k], g[k], w[k], al[k])
            + rigid_body_wrench(*obj[:3], a[k], g[k], w[k], al[k])
            + b
            for k in range(n)
        ]
    )
    return rng, phi_g, phi_o, b, (a, g, w, al), y


def test_offsets_as_parameters_recover_phi_and_offset_exactly():
    _, phi_g, phi_o, b, (a, g, w, al), y = _scenario(1)
    est = RecursiveInstrumentalVariables(N_PARAMS_WITH_OFFSET)
    Va = np.empty((6, 16))
    for k in range(y.shape[0]):
        augment_with_offset(data_matrix(a[k], g[k], w[k], al[k]), out=Va)
        est.update(Va, Va, y[k])
    phi_t, b_hat, cov_phi, cov_b = split_offset(est.phi, est.covariance)
    np.testing.assert_allclose(b_hat, b, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(phi_t, phi_from_parts(phi_g, phi_o), rtol=1e-8, atol=1e-11)
    assert cov_phi.shape == (10, 10) and cov_b.shape == (6, 6)


def test_offset_from_rest_reference_is_exact_for_a_known_load():
    rng, phi_g, _, b, _, _ = _scenario(2)
    # Three orientations at rest with the gripper alone; noisy samples.
    g = np.repeat(np.array([[0, 0, -9.81], [0, -9.81, 0], [6.0, 0, -7.76]]), 200, axis=0)
    zero = np.zeros(3)
    y = np.array([data_matrix(zero, gk, zero, zero) @ phi_g for gk in g]) + b
    noise = rng.normal(0.0, [0.2, 0.2, 0.2, 0.01, 0.01, 0.01], y.shape)
    b_hat, cov_b = offset_from_rest(y + noise, g, phi_g)
    z = (b_hat - b) / np.sqrt(np.diag(cov_b))
    assert np.all(np.abs(z) < 4.0)
    b_exact, _ = offset_from_rest(y, g, phi_g)
    np.testing.assert_allclose(b_exact, b, atol=1e-12)


def test_rest_reference_as_prior_then_augmented_estimation_tracks_a_drifted_offset():
    _, phi_g, phi_o, b, (a, g, w, al), y = _scenario(3)
    # Reference taken before the drift: the offset has moved by `drift` since.
    drift = np.array([0.8, -0.5, 0.3, 0.02, -0.03, 0.01])
    b_ref = b - drift
    cov_phi = np.diag([1.0, 0.1, 0.1, 0.1, *([1e-2] * 6)])  # the unknown object's share
    cov_b = np.diag([1.0] * 3 + [0.1] * 3)  # inflated for drift
    phi0, P0 = offset_prior(phi_g, cov_phi, b_ref, cov_b)
    est = RecursiveInstrumentalVariables(N_PARAMS_WITH_OFFSET, phi0=phi0, P0=P0, weight=np.eye(6) * 1e6)
    Va = np.empty((6, 16))
    for k in range(y.shape[0]):
        augment_with_offset(data_matrix(a[k], g[k], w[k], al[k]), out=Va)
        est.update(Va, Va, y[k])
    phi_t, b_hat = split_offset(est.phi)
    np.testing.assert_allclose(b_hat, b, atol=1e-4)
    phi_obj, _ = subtract_gripper(phi_t, np.zeros((10, 10)), phi_g)
    np.testing.assert_allclose(phi_obj[:4], phi_o[:4], atol=1e-5)


def test_subtract_gripper_is_eq4_with_added_covariances():
    rng = np.random.default_rng(0)
    phi_t, phi_g = rng.normal(size=10), rng.normal(size=10)
    A, B = rng.normal(size=(2, 10, 10))
    phi_o, cov_o = subtract_gripper(phi_t, A @ A.T, phi_g, B @ B.T)
    np.testing.assert_array_equal(phi_o, phi_t - phi_g)
    np.testing.assert_allclose(cov_o, A @ A.T + B @ B.T)
