"""Invariant features, the scaled unscented transform, and the SKLD of Eq. (7) against Monte Carlo."""

import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from binpick.dynamics.load_model import transform_phi
from binpick.geometry.transforms import make_X
from services.estimation.inertial import (
    FeatureUnscentedTransform,
    NotPositiveDefiniteError,
    invariant_features,
    invariant_features_batch,
    principal_axes,
    symmetric_kl_divergence,
)

from .synthetic import phi_of, random_body


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_features_are_invariant_under_rigid_motion_of_the_body(seed):
    rng = np.random.default_rng(seed)
    m, p, I_C, _ = random_body(rng)
    phi = phi_of(m, p, I_C)
    X = make_X(Rotation.random(random_state=rng).as_matrix(), rng.uniform(-0.3, 0.3, 3))
    f1, f2 = invariant_features(phi), invariant_features(transform_phi(phi, X))
    np.testing.assert_allclose(f1, f2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(f1[1:], np.sort(np.linalg.eigvalsh(I_C)), rtol=1e-9)
    assert f1[0] == pytest.approx(m)


def test_principal_axes_are_a_proper_rotation_that_diagonalises_the_com_inertia():
    rng = np.random.default_rng(1)
    for _ in range(20):
        m, p, I_C, _ = random_body(rng)
        pa = principal_axes(phi_of(m, p, I_C))
        assert np.linalg.det(pa.R_SP) == pytest.approx(1.0)
        np.testing.assert_allclose(pa.R_SP.T @ pa.R_SP, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(pa.R_SP @ np.diag(pa.moments_kgm2) @ pa.R_SP.T, I_C, atol=1e-12)
        np.testing.assert_allclose(pa.p_SC, p, atol=1e-14)
        assert np.all(np.diff(pa.moments_kgm2) >= 0)


def test_batch_features_flag_nonpositive_mass():
    phi = np.zeros((2, 10))
    phi[0, 0] = -1.0
    F = invariant_features_batch(phi)
    assert np.all(np.isnan(F[:, 1:]))


def test_unscented_weights_stay_sane_in_ten_dimensions():
    ut = FeatureUnscentedTransform()
    assert ut.n_sigma == 21
    assert np.all(ut.Wc >= 0) and np.max(np.abs(ut.Wm)) <= 2.0
    assert ut.Wm.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError):
        FeatureUnscentedTransform(alpha=1e-3)  # the usual choice: Wm0 = -1e6 for n = 10


def test_unscented_transform_matches_monte_carlo_moments():
    rng = np.random.default_rng(3)
    m, p, I_C, _ = random_body(rng, mass_range=(0.8, 1.2))
    phi = phi_of(m, p, I_C)
    # A covariance like the estimator's: a few percent on mass and moments, correlated.
    A = rng.normal(size=(10, 10))
    scale = np.abs(phi) * 0.01 + np.array([0, 1e-4, 1e-4, 1e-4] + [2e-5] * 6)
    cov = (A @ A.T / 10) * np.outer(scale, scale)
    f_ut, cov_ut = FeatureUnscentedTransform()(phi, cov)
    S = rng.multivariate_normal(phi, cov, size=200_000)
    F = invariant_features_batch(S)
    f_mc, cov_mc = F.mean(axis=0), np.cov(F, rowvar=False)
    sd = np.sqrt(np.diag(cov_mc))
    # The mean, including the UT's second-order shift of the moments, within 5% of a std.
    assert np.all(np.abs(f_ut - f_mc) < 0.05 * sd + 3 * sd / np.sqrt(S.shape[0]))
    np.testing.assert_allclose(np.sqrt(np.diag(cov_ut)), sd, rtol=0.05)
    corr = lambda C: C / np.sqrt(np.outer(np.diag(C), np.diag(C)))  # noqa: E731
    np.testing.assert_allclose(corr(cov_ut), corr(cov_mc), atol=0.05)


def test_unscented_transform_refuses_an_indefinite_covariance():
    with pytest.raises(NotPositiveDefiniteError):
        FeatureUnscentedTransform()(np.ones(10), -np.eye(10))


def _random_spd(rng, k, scale):
    A = rng.normal(size=(k, k))
    return (A @ A.T + 0.5 * np.eye(k)) * np.outer(scale, scale)


@pytest.mark.parametrize("seed", range(3))
def test_skld_matches_monte_carlo_symmetric_kl(seed):
    rng = np.random.default_rng(seed)
    scale = np.array([0.01, 1e-4, 2e-4, 3e-4])
    f_Q = np.array([1.0, 2e-3, 5e-3, 6e-3])
    f_O = f_Q + rng.normal(0, 1, 4) * scale
    cov_O, cov_Q = _random_spd(rng, 4, scale), _random_spd(rng, 4, scale)
    J = symmetric_kl_divergence(f_O, cov_O, f_Q, cov_Q)
    pO, pQ = scipy.stats.multivariate_normal(f_O, cov_O), scipy.stats.multivariate_normal(f_Q, cov_Q)
    n = 400_000
    xo = pO.rvs(n, random_state=rng)
    xq = pQ.rvs(n, random_state=rng)
    d_oq = pO.logpdf(xo) - pQ.logpdf(xo)  # samples of KL(O||Q)
    d_qo = pQ.logpdf(xq) - pO.logpdf(xq)  # samples of KL(Q||O)
    J_mc = d_oq.mean() + d_qo.mean()
    se = np.sqrt(d_oq.var() / n + d_qo.var() / n)
    assert abs(J - J_mc) < 4 * se, (J, J_mc, se)
    assert abs(J - J_mc) / J < 0.02


def test_skld_is_symmetric_zero_for_equal_gaussians_and_uses_a_given_inverse():
    rng = np.random.default_rng(9)
    C1, C2 = _random_spd(rng, 4, np.ones(4)), _random_spd(rng, 4, np.ones(4))
    f1, f2 = rng.normal(size=(2, 4))
    assert symmetric_kl_divergence(f1, C1, f1, C1) == pytest.approx(0.0, abs=1e-10)
    assert symmetric_kl_divergence(f1, C1, f2, C2) == pytest.approx(symmetric_kl_divergence(f2, C2, f1, C1))
    assert symmetric_kl_divergence(f1, C1, f2, C2, cov_Q_inv=np.linalg.inv(C2)) == pytest.approx(
        symmetric_kl_divergence(f1, C1, f2, C2)
    )
