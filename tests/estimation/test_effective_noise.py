"""The effective measurement weight for noisy regressors: Jacobians, and a consistent IV covariance."""

import numpy as np
import scipy.stats

from binpick.dynamics.load_model import data_matrix, stacked_data_matrix
from services.estimation.inertial import (
    RecursiveInstrumentalVariables,
    effective_wrench_covariance,
    signal_jacobians,
)

from .synthetic import phi_of, random_body, rich_states


def test_signal_jacobians_match_finite_differences():
    rng = np.random.default_rng(2)
    phi = phi_of(*random_body(rng)[:3])
    sf, w, al = rng.normal(size=(3, 3)) * 3.0
    J_sf, J_w, J_al = signal_jacobians(phi, w)
    f = lambda s, ww, a: data_matrix(s, np.zeros(3), ww, a) @ phi  # noqa: E731
    h = 1e-6
    for i in range(3):
        e = np.eye(3)[i] * h
        np.testing.assert_allclose((f(sf + e, w, al) - f(sf - e, w, al)) / (2 * h), J_sf[:, i], atol=1e-7)
        np.testing.assert_allclose((f(sf, w + e, al) - f(sf, w - e, al)) / (2 * h), J_w[:, i], atol=1e-7)
        np.testing.assert_allclose((f(sf, w, al + e) - f(sf, w, al - e)) / (2 * h), J_al[:, i], atol=1e-7)


def _run(seed, n=300):
    rng = np.random.default_rng(500 + seed)
    phi = phi_of(*random_body(rng)[:3])
    a, g, w, al = rich_states(rng, n)
    sig_y = np.array([0.2, 0.2, 0.2, 0.01, 0.01, 0.01])
    s_sf, s_w, s_al = 0.3, 0.005, 1.0
    y = (stacked_data_matrix(a, g, w, al) @ phi).reshape(n, 6) + rng.normal(0, sig_y, (n, 6))
    w_m = w + rng.normal(0, s_w, w.shape)
    V = stacked_data_matrix(a + rng.normal(0, s_sf, a.shape), g, w_m, al + rng.normal(0, s_al, al.shape))
    Z = stacked_data_matrix(a + rng.normal(0, 0.5, a.shape), g, w + rng.normal(0, 0.01, w.shape), al + rng.normal(0, 2, al.shape))
    V, Z = V.reshape(n, 6, 10), Z.reshape(n, 6, 10)
    est = RecursiveInstrumentalVariables(10)
    for k in range(n):
        R = effective_wrench_covariance(phi, w_m[k], np.diag(sig_y**2), s_sf**2, s_w**2, s_al**2)
        if k % 2:  # both ways of passing the weight
            est.update(V[k], Z[k], y[k], noise_cov=R)
        else:
            est.update(V[k], Z[k], y[k], np.linalg.inv(R))
    e = est.phi - phi
    return float(e @ np.linalg.solve(est.covariance, e))


def test_iv_covariance_with_effective_weight_is_consistent_for_noisy_regressors():
    n_seeds = 120
    nees = np.array([_run(s) for s in range(n_seeds)])
    lo, hi = scipy.stats.chi2.ppf([0.025, 0.975], 10 * n_seeds)
    assert lo < nees.sum() < hi, nees.mean()
