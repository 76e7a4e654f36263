"""The stop rule fires in the cycle the SKLD first falls below the threshold, and only for the right part."""

import numpy as np
import pytest

from services.estimation.inertial import (
    FeatureUnscentedTransform,
    RecursiveInstrumentalVariables,
    ReferenceFeatures,
    StopRule,
    invariant_features,
    subtract_gripper,
    symmetric_kl_divergence,
)
from services.estimation.inertial.skld import floored_covariance
from binpick.dynamics.load_model import stacked_data_matrix

from .synthetic import phi_of, random_body, rich_states

SIG_Y = np.array([0.1, 0.1, 0.1, 0.002, 0.002, 0.002])


def _bodies(part_seed=0):
    rng = np.random.default_rng(part_seed)
    phi_g = phi_of(*random_body(rng, (0.8, 1.0), 0.04)[:3])
    phi_o = phi_of(*random_body(rng, (0.4, 0.6), 0.1)[:3])
    return phi_g, phi_o


def _estimates(seed, n=700, part_seed=0):
    """Per cycle (phi_obj, cov_obj) of a noisy estimation run: gripper + object, Eq. (4) applied."""
    phi_g, phi_o = _bodies(part_seed)
    rng = np.random.default_rng(seed)
    a, g, w, al = rich_states(rng, n)
    V = stacked_data_matrix(a, g, w, al).reshape(n, 6, 10)
    est = RecursiveInstrumentalVariables(10, weight=np.diag(1 / SIG_Y**2))
    out = []
    for k in range(n):
        est.update(V[k], V[k], V[k] @ (phi_g + phi_o) + rng.normal(0, SIG_Y))
        if est.started:
            out.append(subtract_gripper(est.phi, est.covariance, phi_g))
    return phi_o, out


def _reference(part_seed=0, n_runs=40, n=300, mass_factor=1.0):
    """Reference from dedicated estimation runs (the paper's second option): features of n_runs
    runs of n cycles each, their mean and covariance."""
    F = []
    for r in range(n_runs):
        _, est = _estimates(10_000 + r, n=n, part_seed=part_seed)
        F.append(invariant_features(est[-1][0]))
    F = np.array(F)
    F[:, 0] *= mass_factor
    return ReferenceFeatures.from_runs(F)


@pytest.fixture(scope="module")
def reference():
    return _reference()


@pytest.mark.parametrize("seed", range(3))
def test_fires_in_the_first_cycle_below_the_threshold(seed, reference):
    _, est = _estimates(seed)
    ref = reference
    threshold = StopRule.threshold_for(0.95)
    rule = StopRule(ref, threshold, floor_at_reference=False)  # Eq. (7) as printed
    ut = FeatureUnscentedTransform()
    series = []
    decisions = []
    for k, (phi, cov) in enumerate(est):
        f, C = ut(phi, cov)
        series.append(symmetric_kl_divergence(f, C, ref.f, ref.cov))
        decisions.append(rule.update(phi, cov, cycle=1000 + k))
    series = np.array(series)
    below = np.flatnonzero(series < threshold)
    assert below.size > 0 and below[0] > 0  # it starts above and comes down
    k_first = int(below[0])
    assert rule.fired_cycle == 1000 + k_first
    np.testing.assert_allclose([d.skld for d in decisions], series, rtol=1e-12)
    fired_now = [d.cycle for d in decisions if d.fired_now]
    assert fired_now == [1000 + k_first]
    assert all(d.fired == (d.cycle >= 1000 + k_first) for d in decisions)


def test_the_wrong_part_never_fires(reference):
    _, est = _estimates(0)
    wrong = ReferenceFeatures(reference.f * [1.05, 1, 1, 1], reference.cov, reference.cov_inv)
    rule = StopRule(wrong, StopRule.threshold_for(0.95))
    assert not any(rule.update(phi, cov).fired for phi, cov in est)


def test_min_updates_delays_and_reset_rearms(reference):
    _, est = _estimates(1)
    ref = reference
    thr = StopRule.threshold_for(0.95)
    rule = StopRule(ref, thr)
    first = next(i for i, (p, c) in enumerate(est) if rule.update(p, c).fired_now)
    delayed = StopRule(ref, thr, min_updates=first + 5)
    fired = [delayed.update(p, c).fired_now for p, c in est]
    assert not any(fired[: first + 5])
    rule.reset()
    assert not rule.fired
    assert rule.update(*est[-1], cycle=7).skld < np.inf


def test_a_singular_covariance_does_not_fire(reference):
    _, est = _estimates(2)
    rule = StopRule(reference, 1e9)
    d = rule.update(est[-1][0], np.zeros((10, 10)))
    assert d.skld == np.inf and not d.fired and np.all(np.isnan(d.f_mean))


def test_threshold_is_the_two_chi_square_quantile_at_equal_covariances():
    # At Sigma_O = Sigma_Q and df ~ N(0, 2 Sigma) the SKLD is 2 chi^2_4: check the quantile empirically.
    rng = np.random.default_rng(0)
    C = np.diag([1.0, 2.0, 0.5, 3.0])
    df = rng.multivariate_normal(np.zeros(4), 2 * C, size=4000)
    J = np.array([symmetric_kl_divergence(d, C, np.zeros(4), C) for d in df])
    assert np.mean(J < StopRule.threshold_for(0.95)) == pytest.approx(0.95, abs=0.015)


def test_the_floor_widens_only_directions_tighter_than_the_reference():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4))
    cov_Q = A @ A.T + 4 * np.eye(4)
    # wider than the reference in every direction: unchanged
    np.testing.assert_allclose(floored_covariance(2.0 * cov_Q, cov_Q), 2.0 * cov_Q, rtol=1e-9)
    # tighter in every direction: the reference itself
    np.testing.assert_allclose(floored_covariance(0.01 * cov_Q, cov_Q), cov_Q, rtol=1e-9)
    # mixed: at least as wide as the reference, and as wide as the estimate
    B = rng.normal(size=(4, 4))
    cov_O = B @ B.T + 0.1 * np.eye(4)
    F = floored_covariance(cov_O, cov_Q)
    assert np.linalg.eigvalsh(F - cov_Q).min() > -1e-9
    assert np.linalg.eigvalsh(F - cov_O).min() > -1e-9


def test_an_estimate_more_certain_than_the_reference_is_judged_by_its_mean():
    # Eq. (7) as printed rejects a perfect estimate once it is 16 times tighter than the reference
    # (trace term (1/16 + 16 - 2) * 4 / 2 = 28.1 nats); floored, only its mean counts.
    C = np.diag([1.0, 2.0, 0.5, 3.0])
    ref = ReferenceFeatures.from_covariance(np.zeros(4), C)
    threshold = StopRule.threshold_for(0.9)
    assert symmetric_kl_divergence(np.zeros(4), C / 16.0, ref.f, ref.cov) > threshold
    rule = StopRule(ref, threshold)
    assert rule.divergence(np.zeros(4), C / 16.0) == pytest.approx(0.0, abs=1e-9)
    df = np.array([1.0, 0.0, 0.0, 0.0])
    assert rule.divergence(df, C / 16.0) == pytest.approx(float(df @ np.linalg.inv(C) @ df))
    # the wrong part still far off
    assert rule.divergence(np.array([10.0, 0, 0, 0]), C / 16.0) > threshold


def test_a_converged_run_that_missed_the_window_fires_with_the_floor():
    # the reference as certain as the estimate 100 cycles in (as the piston rod's is 1.2 s into the
    # transfer); the rule allowed to fire only from cycle 1500: Eq. (7) as printed has grown past
    # the threshold by then (the estimate is far tighter), the floored rule fires on the same run
    phi_o, est = _estimates(0, n=2000)
    ref = ReferenceFeatures.from_covariance(invariant_features(phi_o), FeatureUnscentedTransform()(*est[100])[1])
    thr = StopRule.threshold_for(0.95)
    late = 1500
    plain = StopRule(ref, thr, min_updates=late, floor_at_reference=False)
    floored = StopRule(ref, thr, min_updates=late)
    plain_J = [plain.update(p, c).skld for p, c in est][late:]
    assert min(plain_J) > thr and not plain.fired
    assert any(floored.update(p, c).fired for p, c in est)
