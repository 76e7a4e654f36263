"""Covariance of the invariant features by the scaled unscented transform (paper Sec. III-C, [19]).

Sigma points: filterpy's ``MerweScaledSigmaPoints``. For n = 10 the common choice alpha = 1e-3,
kappa = 0 gives lambda = alpha^2 (n + kappa) - n = -9.99999 and a centre weight
Wm0 = lambda / (n + lambda) = -1e6 against 20 weights of +5e4: the transform then lives on the
cancellation of huge numbers, and the covariance can come out indefinite. Here the default is
alpha = 1, beta = 2, kappa = 0: lambda = 0, so Wm0 = 0, Wc0 = beta = 2 and Wm_i = Wc_i = 1/20, every
weight non-negative (the covariance is PSD by construction), spread sqrt(n) = 3.2 standard deviations
(the radius on which a 10-D Gaussian's mass lies), and beta = 2 is right for a Gaussian prior.
The weights are checked at construction: a choice that makes any covariance weight negative or any
weight larger than ``max_abs_weight`` is refused.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from filterpy.kalman import MerweScaledSigmaPoints

from binpick.dynamics.load_model import PHI_SIZE

from .errors import NotPositiveDefiniteError
from .invariant_features import invariant_features_batch

__all__ = ["FeatureUnscentedTransform"]


def _cholesky_upper(P: np.ndarray) -> np.ndarray:
    try:
        return scipy.linalg.cholesky(P, lower=False, check_finite=False)
    except np.linalg.LinAlgError as exc:
        raise NotPositiveDefiniteError("parameter covariance is not positive definite") from exc


class FeatureUnscentedTransform:
    """Maps (phi, Sigma_phi) to the features' mean and covariance (f_O, Sigma_fO).

    Args:
        alpha, beta, kappa: Van der Merwe's scaling parameters (see module docstring).
        max_abs_weight: largest weight magnitude accepted.
    """

    def __init__(
        self, alpha: float = 1.0, beta: float = 2.0, kappa: float = 0.0, max_abs_weight: float = 10.0
    ) -> None:
        self._points = MerweScaledSigmaPoints(
            PHI_SIZE, alpha=alpha, beta=beta, kappa=kappa, sqrt_method=_cholesky_upper
        )
        self.Wm = self._points.Wm.copy()
        self.Wc = self._points.Wc.copy()
        if np.any(self.Wc < 0.0):
            raise ValueError(f"negative covariance weights {self.Wc.min():.3g}: choose other parameters")
        if np.max(np.abs(self.Wm)) > max_abs_weight or np.max(np.abs(self.Wc)) > max_abs_weight:
            raise ValueError("sigma-point weights too large: choose alpha, kappa so that n + lambda ~ n")

    @property
    def n_sigma(self) -> int:
        """Number of sigma points (2 n + 1 = 21)."""
        return self._points.num_sigmas()

    def sigma_points(self, phi: np.ndarray, cov_phi: np.ndarray) -> np.ndarray:
        """(21, 10) sigma points of N(phi, cov_phi)."""
        cov = 0.5 * (np.asarray(cov_phi, dtype=float) + np.asarray(cov_phi, dtype=float).T)
        return self._points.sigma_points(np.asarray(phi, dtype=float), cov)

    def __call__(self, phi: np.ndarray, cov_phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Features' mean (4,) and covariance (4, 4) of phi ~ N(phi, cov_phi) (kg, kg m^2 units).

        Raises:
            NotPositiveDefiniteError: if cov_phi is not positive definite.
        """
        F = invariant_features_batch(self.sigma_points(phi, cov_phi))
        f_mean = self.Wm @ F
        D = F - f_mean
        cov_f = (D * self.Wc[:, None]).T @ D
        return f_mean, 0.5 * (cov_f + cov_f.T)

