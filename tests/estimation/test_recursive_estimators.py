"""Recursive IV and RLS: exact recovery, equivalence with the batch solution, consistent covariance
(NEES chi-square test over many seeds), and the regressor-noise bias of RLS that IV avoids. The
noisy tests run on the production estimator (:class:`InformationFormIV`, which the known-part
program runs; least squares is the same class with the regressor as its own instruments) as well as
on the recursive form."""

import numpy as np
import pytest
import scipy.stats

from binpick.dynamics.load_model import data_matrix, stacked_data_matrix
from services.estimation.inertial import (
    NotEnoughExcitationError,
    RecursiveInstrumentalVariables,
    RecursiveLeastSquares,
)

from services.estimation.known_part.batch_iv import InformationFormIV

from .synthetic import phi_of, random_body, rich_states, rigid_body_wrench, smooth_motion

DT_S = 0.002


def _scale(phi):
    """Per-parameter scale for relative errors: m, m*|c|-ish, trace(I)-ish (products may be ~0)."""
    m = phi[0]
    s_c = max(np.linalg.norm(phi[1:4]), 1e-3 * m)
    s_I = max(phi[4] + phi[7] + phi[9], 1e-6)
    return np.array([m, s_c, s_c, s_c, s_I, s_I, s_I, s_I, s_I, s_I])


@pytest.mark.parametrize("seed", range(5))
def test_noise_free_smooth_motion_recovers_phi_to_1e9(seed):
    rng = np.random.default_rng(seed)
    m, p, I_C, _ = random_body(rng)
    phi = phi_of(m, p, I_C)
    t = np.arange(1500) * DT_S
    a, g, w, al, _ = smooth_motion(rng, t)
    riv = RecursiveInstrumentalVariables(10)
    rls = RecursiveLeastSquares(10)
    # Instruments from a second source with its own errors: for exact data they do not matter.
    _, _, w2, al2, _ = smooth_motion(np.random.default_rng(seed + 100), t)
    for k in range(t.shape[0]):
        V = data_matrix(a[k], g[k], w[k], al[k])
        Z = data_matrix(a[k] + 0.1, g[k], w2[k], al2[k])
        y = rigid_body_wrench(m, p, I_C, a[k], g[k], w[k], al[k])
        riv.update(V, Z, y)
        rls.update(V, y)
    scale = _scale(phi)
    assert np.max(np.abs(riv.phi - phi) / scale) < 1e-9
    assert np.max(np.abs(rls.phi - phi) / scale) < 1e-9


def test_recursion_equals_batch_iv_solution_at_every_checkpoint():
    rng = np.random.default_rng(42)
    m, p, I_C, _ = random_body(rng)
    phi = phi_of(m, p, I_C)
    n = 400
    a, g, w, al = rich_states(rng, n)
    V = stacked_data_matrix(a, g, w, al)
    Z = stacked_data_matrix(a + rng.normal(0, 0.3, a.shape), g, w + rng.normal(0, 0.1, w.shape), al)
    y = V @ phi + rng.normal(0, 0.5, 6 * n)
    Wd = rng.uniform(0.5, 2.0, 6)
    W = np.diag(Wd)
    riv = RecursiveInstrumentalVariables(10, weight=W)
    for k in range(n):
        s = slice(6 * k, 6 * k + 6)
        riv.update(V[s], Z[s], y[s])
        if k + 1 in (50, 200, 400):
            Zk, Vk, yk = Z[: 6 * (k + 1)], V[: 6 * (k + 1)], y[: 6 * (k + 1)]
            Wk = np.tile(Wd, k + 1)
            A = Zk.T @ (Wk[:, None] * Vk)
            phi_batch = np.linalg.solve(A, Zk.T @ (Wk * yk))
            np.testing.assert_allclose(riv.phi, phi_batch, rtol=1e-9, atol=1e-12)
            # Sandwich covariance of the batch IV estimate.
            Ainv = np.linalg.inv(A)
            cov_batch = Ainv @ (Zk.T @ (Wk[:, None] * Zk)) @ Ainv.T
            np.testing.assert_allclose(riv.covariance, cov_batch, rtol=1e-7, atol=0)


def test_prior_start_matches_closed_form():
    rng = np.random.default_rng(7)
    n = 60
    a, g, w, al = rich_states(rng, n)
    V = stacked_data_matrix(a, g, w, al)
    Z = stacked_data_matrix(a, g, w + 0.05, al)
    y = rng.normal(size=6 * n)
    phi0 = rng.normal(size=10)
    P0 = np.diag(rng.uniform(0.5, 2.0, 10))
    riv = RecursiveInstrumentalVariables(10, phi0=phi0, P0=P0)
    assert riv.started
    for k in range(n):
        riv.update(V[6 * k : 6 * k + 6], Z[6 * k : 6 * k + 6], y[6 * k : 6 * k + 6])
    P0i = np.linalg.inv(P0)
    Pn = np.linalg.inv(P0i + Z.T @ V)
    np.testing.assert_allclose(riv.phi, Pn @ (P0i @ phi0 + Z.T @ y), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(riv.covariance, Pn @ (P0i + Z.T @ Z) @ Pn.T, rtol=1e-8, atol=1e-12)


def test_no_estimate_before_the_data_determine_phi():
    riv = RecursiveInstrumentalVariables(10)
    V = data_matrix(np.zeros(3), np.array([0, 0, -9.81]), np.zeros(3), np.zeros(3))
    for _ in range(20):  # at rest in one orientation: COM along gravity and inertia unobservable
        riv.update(V, V, V @ np.ones(10))
    assert not riv.started
    with pytest.raises(NotEnoughExcitationError):
        riv.phi


class _Estimator:
    """One interface over the two IV implementations: ``kind`` "information_form" (production) or
    "recursive"; ``least_squares`` uses the regressor as its own instruments."""

    def __init__(self, kind: str, n_params: int, weight: np.ndarray | None = None, least_squares: bool = False):
        self.kind, self.least_squares = kind, least_squares
        self.weight = np.eye(6) if weight is None else weight
        if kind == "information_form":
            self.est = InformationFormIV(n_params)
        elif least_squares:
            self.est = RecursiveLeastSquares(n_params, weight=weight)
        else:
            self.est = RecursiveInstrumentalVariables(n_params, weight=weight)

    def update(self, V, Z, y, weight=None):
        if self.least_squares:
            Z = V
        if self.kind == "information_form":
            self.est.update(V, Z, y, noise_cov=np.linalg.inv(self.weight if weight is None else weight))
        elif self.least_squares:
            self.est.update(V, y, weight)
        else:
            self.est.update(V, Z, y, weight)

    @property
    def phi(self):
        return self.est.phi

    @property
    def covariance(self):
        return self.est.covariance


KINDS = ["information_form", "recursive"]


def _nees_run(seed, n, use_instruments, per_sample_weight, kind="information_form"):
    rng = np.random.default_rng(seed)
    m, p, I_C, _ = random_body(rng)
    phi = phi_of(m, p, I_C)
    a, g, w, al = rich_states(rng, n)
    V = stacked_data_matrix(a, g, w, al).reshape(n, 6, 10)
    if use_instruments:
        Z = stacked_data_matrix(
            a + rng.normal(0, 0.5, a.shape), g, w + rng.normal(0, 0.2, w.shape), al + rng.normal(0, 1, al.shape)
        ).reshape(n, 6, 10)
    else:
        Z = V
    sig = np.array([0.3, 0.3, 0.3, 0.02, 0.02, 0.02])  # N, N m
    est = _Estimator(kind, 10, weight=np.diag(1 / sig**2))
    for k in range(n):
        s = sig * (rng.uniform(0.5, 2.0) if per_sample_weight else 1.0)
        y = V[k] @ phi + rng.normal(0.0, s)
        est.update(V[k], Z[k], y, np.diag(1 / s**2) if per_sample_weight else None)
    e = est.phi - phi
    return float(e @ np.linalg.solve(est.covariance, e))


@pytest.mark.parametrize(
    "use_instruments,per_sample_weight,kind",
    [(False, False, "information_form"), (True, False, "information_form"), (True, True, "information_form"),
     (True, True, "recursive")],
)
def test_nees_passes_chi_square_over_many_seeds(use_instruments, per_sample_weight, kind):
    n_seeds = 150
    nees = np.array([_nees_run(s, 150, use_instruments, per_sample_weight, kind) for s in range(n_seeds)])
    # Sum of n_seeds chi^2_10 variables: two-sided 95% interval of chi^2_{10 n_seeds}.
    lo, hi = scipy.stats.chi2.ppf([0.025, 0.975], 10 * n_seeds)
    assert lo < nees.sum() < hi, (nees.mean(), lo / n_seeds, hi / n_seeds)
    # And per seed: about 95% inside the chi^2_10 95% interval (binomial, generous bound).
    l1, h1 = scipy.stats.chi2.ppf([0.025, 0.975], 10)
    inside = np.mean((nees > l1) & (nees < h1))
    assert inside > 0.88


def _bias_run(seed, n=1500, kind="information_form"):
    """Errors (RLS, RIV) in phi with noise in the regressor's signals (accelerometer, gyro)."""
    rng = np.random.default_rng(1000 + seed)
    # The same body every seed, so the bias is a mean over seeds of one quantity.
    body_rng = np.random.default_rng(99)
    m, p, I_C, _ = random_body(body_rng)
    phi = phi_of(m, p, I_C)
    a, g, w, al = rich_states(rng, n)
    y = (stacked_data_matrix(a, g, w, al) @ phi).reshape(n, 6) + rng.normal(0, 0.05, (n, 6))
    # Primary source: the inertial sensors, noisy a (m/s^2) and alpha (rad/s^2), small gyro noise.
    V = stacked_data_matrix(
        a + rng.normal(0, 2.0, a.shape), g, w + rng.normal(0, 0.02, w.shape), al + rng.normal(0, 4.0, al.shape)
    ).reshape(n, 6, 10)
    # Secondary source: independent errors (as the filtered encoders).
    Z = stacked_data_matrix(
        a + rng.normal(0, 1.0, a.shape), g, w + rng.normal(0, 0.02, w.shape), al + rng.normal(0, 2.0, al.shape)
    ).reshape(n, 6, 10)
    riv = _Estimator(kind, 10)
    rls = _Estimator(kind, 10, least_squares=True)
    for k in range(n):
        riv.update(V[k], Z[k], y[k])
        rls.update(V[k], Z[k], y[k])
    return rls.phi - phi, riv.phi - phi, phi


@pytest.mark.parametrize("kind", KINDS)
def test_regressor_noise_biases_rls_but_not_iv(kind):
    runs = [_bias_run(s, kind=kind) for s in range(24)]
    e_rls = np.array([r[0] for r in runs])
    e_riv = np.array([r[1] for r in runs])
    phi = runs[0][2]
    se = lambda e: e.std(axis=0, ddof=1) / np.sqrt(e.shape[0])  # noqa: E731
    t_rls = e_rls.mean(axis=0) / se(e_rls)
    t_riv = e_riv.mean(axis=0) / se(e_riv)
    # Mass: least squares attenuates (noise in the regressor column a - g): a clearly negative bias.
    assert t_rls[0] < -10.0
    assert e_rls[:, 0].mean() / phi[0] < -0.01
    # IV: no parameter's mean error is significantly nonzero (Bonferroni over 10 at ~1%: |t| < 3.5).
    assert np.all(np.abs(t_riv) < 3.5), t_riv
    assert abs(e_riv[:, 0].mean() / phi[0]) < 0.003
