"""Symmetric Kullback-Leibler divergence of two Gaussians, paper Eq. (7)."""

from __future__ import annotations

import numpy as np

from .errors import NotPositiveDefiniteError

__all__ = ["symmetric_kl_divergence", "floored_covariance"]


def _inv_spd(S: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive definite matrix via its Cholesky factor L: S^-1 = L^-T L^-1."""
    try:
        L = np.linalg.cholesky(S)
    except np.linalg.LinAlgError as exc:
        raise NotPositiveDefiniteError("covariance is not positive definite") from exc
    Li = np.linalg.inv(L)
    return Li.T @ Li


def symmetric_kl_divergence(
    f_O: np.ndarray,
    cov_O: np.ndarray,
    f_Q: np.ndarray,
    cov_Q: np.ndarray,
    cov_Q_inv: np.ndarray | None = None,
) -> float:
    """J_KL = KL(O||Q) + KL(Q||O) of N(f_O, cov_O) and N(f_Q, cov_Q) (Eq. 7):

        J = 1/2 [df^T (Sigma_Q^-1 + Sigma_O^-1) df + tr(Sigma_Q^-1 Sigma_O + Sigma_O^-1 Sigma_Q - 2E)]

    Args:
        f_O, cov_O: estimated features (k,) and covariance (k, k).
        f_Q, cov_Q: reference features (k,) and covariance (k, k) (units as f_O).
        cov_Q_inv: optional precomputed inverse of cov_Q (the reference is fixed per part).

    Returns:
        J_KL >= 0 (dimensionless, nats).
    """
    cov_O = np.asarray(cov_O, dtype=float)
    cov_Q = np.asarray(cov_Q, dtype=float)
    df = np.asarray(f_O, dtype=float) - np.asarray(f_Q, dtype=float)
    Qi = _inv_spd(cov_Q) if cov_Q_inv is None else np.asarray(cov_Q_inv, dtype=float)
    Oi = _inv_spd(cov_O)
    k = df.shape[0]
    quad = df @ (Qi + Oi) @ df
    # tr(A B) for symmetric A, B is the sum of the elementwise product.
    tr = np.sum(Qi * cov_O) + np.sum(Oi * cov_Q) - 2.0 * k
    return float(0.5 * (quad + tr))


def floored_covariance(cov_O: np.ndarray, cov_Q: np.ndarray) -> np.ndarray:
    """cov_O with every direction in which it is tighter than cov_Q widened to cov_Q's: in the frame
    that whitens cov_Q (L^-1 with cov_Q = L L^T) the eigenvalues of cov_O below 1 are raised to 1.

    An estimate at least as certain as the reference then differs from it in its mean only: the
    divergence of Eq. (7) stops growing as the estimate keeps converging (tr(Sigma_O^-1 Sigma_Q)
    would grow without bound and reject a good estimate for being too precise).
    """
    try:
        L = np.linalg.cholesky(np.asarray(cov_Q, dtype=float))
    except np.linalg.LinAlgError as exc:
        raise NotPositiveDefiniteError("reference covariance is not positive definite") from exc
    Li = np.linalg.inv(L)
    A = Li @ np.asarray(cov_O, dtype=float) @ Li.T
    if not np.all(np.isfinite(A)):
        return np.asarray(cov_O, dtype=float)  # not yet a covariance: the divergence says so (inf)
    lam, V = np.linalg.eigh(0.5 * (A + A.T))
    if lam.min() <= 0.0:
        raise NotPositiveDefiniteError("covariance is not positive definite")
    A_floor = (V * np.maximum(lam, 1.0)) @ V.T
    return L @ A_floor @ L.T
