"""The production estimator (:class:`OnlineInertialEstimator`: the information-form IV the known-part
program runs) against an independent oracle: loads whose wrench pinocchio's rigid-body dynamics
computes (:mod:`.oracle`), the transfer the program commands, white noise at the estimator's
stated levels.

Noise-free, the object comes out exactly. With noise, over 30 piston-rod grasps: the NEES lies in
its chi-square interval (the covariance is right), the errors sit at the Cramer-Rao bound (the
estimator is efficient), the IV is unbiased where least squares on the same data is biased by the
regressor's noise, and no published estimate is physically inconsistent although raw ones are.
"""
import numpy as np
import pytest
import scipy.stats

from binpick.dynamics.load_model import data_matrix
from services.estimation.inertial import is_physically_consistent

from . import oracle

N_LOADS = 30
EARLY = 150  # 0.3 s into the transfer: the estimates the issue found inconsistent


def test_pinocchio_wrench_agrees_with_the_load_model():
    # the two are written independently; they must agree before either is trusted
    q, _, motions = oracle.transfer()
    rng = np.random.default_rng(0)
    phi = oracle.rod_load(rng)
    wrench = oracle.PinocchioWrench(phi)
    for m in motions[::50]:
        np.testing.assert_allclose(wrench(m), data_matrix(m.a_T, m.g_T, m.w_T, m.alpha_T) @ phi, rtol=0, atol=1e-12)


def test_noise_free_transfer_gives_the_object_exactly():
    q, _, _ = oracle.transfer()
    phi = oracle.rod_load(np.random.default_rng(1))
    end = len(q) - 1
    r = oracle.run(phi, 1, (end,), noise=False)
    e = r.estimates[end]
    scale = np.maximum(np.abs(phi), 1e-3 * np.abs(phi).max())
    assert np.max(np.abs(e.phi_raw - phi) / scale) < 1e-9
    assert not e.projected and np.array_equal(e.phi, e.phi_raw)  # a rigid body stays as it is


@pytest.fixture(scope="module")
def runs():
    q, _, _ = oracle.transfer()
    end = len(q) - 1
    return end, [oracle.run(oracle.rod_load(np.random.default_rng([7, s])), 100 + s, (EARLY, end)) for s in range(N_LOADS)]


def _errors(runs, k):
    e_iv = np.array([r.estimates[k].phi_raw - r.phi_obj for r in runs])
    e_ls = np.array([r.ls[k] - r.phi_obj for r in runs])
    sd = np.array([np.sqrt(np.diag(r.crb[k])) for r in runs])
    return e_iv, e_ls, sd


@pytest.mark.slow
def test_nees_is_within_its_chi_square_interval(runs):
    end, rs = runs
    nees = np.array([e @ np.linalg.solve(r.estimates[end].covariance, e) for e, r in zip(_errors(rs, end)[0], rs)])
    lo, hi = scipy.stats.chi2.ppf([0.005, 0.995], 10 * N_LOADS)
    assert lo < nees.sum() < hi, (nees.mean(), lo / N_LOADS, hi / N_LOADS)


@pytest.mark.slow
def test_errors_are_at_the_cramer_rao_bound(runs):
    end, rs = runs
    e_iv = _errors(rs, end)[0]
    # e^T F e ~ chi^2_10 for an efficient estimator: the ratio of the error to the bound is its root
    normalised = np.array([e @ np.linalg.solve(r.crb[end], e) for e, r in zip(e_iv, rs)])
    ratio = float(np.sqrt(normalised.mean() / 10.0))
    assert 0.8 <= ratio <= 1.2, ratio


@pytest.mark.slow
def test_iv_is_unbiased_where_least_squares_is_not(runs):
    end, rs = runs
    e_iv, e_ls, sd = _errors(rs, end)

    def t_stat(e):
        z = e / sd
        return z.mean(axis=0) / (z.std(axis=0, ddof=1) / np.sqrt(len(z)))

    t_iv, t_ls = t_stat(e_iv), t_stat(e_ls)
    # IV: no parameter's mean error significantly off zero (Bonferroni over 10 at ~1%)
    assert np.all(np.abs(t_iv) < 3.5), t_iv
    # least squares: the noisy angular acceleration in the regressor attenuates the inertia
    # about S (its diagonal, positive for every load)
    diag = [4, 7, 9]
    assert np.all(t_ls[diag] < -3.5), t_ls
    assert np.all((e_ls / sd)[:, diag].mean(axis=0) < -0.5), (e_ls / sd).mean(axis=0)


@pytest.mark.slow
def test_no_published_estimate_is_physically_inconsistent(runs):
    end, rs = runs
    for k in (EARLY, end):
        for r in rs:
            e = r.estimates[k]
            assert is_physically_consistent(e.phi)
            assert e.projected or is_physically_consistent(e.phi_raw)
    # the case the projection is for does happen with a flat part and little data
    assert sum(not is_physically_consistent(r.estimates[EARLY].phi_raw) for r in rs) >= 5
