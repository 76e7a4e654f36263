"""The CAD reference f_Q and its covariance Sigma_fQ for Eq. (7).

The paper leaves Sigma_fQ open; two sources are offered: the part's manufacturing tolerances
(standard deviations of mass and principal moments, independent), or dedicated estimation runs
(the scatter of the features estimated on real parts with a rich excitation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .invariant_features import N_FEATURES

__all__ = ["ReferenceFeatures"]


@dataclass(frozen=True)
class ReferenceFeatures:
    """Reference features f_Q = [m, I1, I2, I3] (kg, kg m^2) with covariance (4, 4) and its inverse."""

    f: np.ndarray
    cov: np.ndarray
    cov_inv: np.ndarray

    @classmethod
    def from_tolerances(
        cls,
        mass_kg: float,
        principal_moments_kgm2: np.ndarray,
        mass_std_kg: float,
        principal_moments_std_kgm2: np.ndarray,
    ) -> "ReferenceFeatures":
        """From CAD values and tolerances given as standard deviations (not +- bounds).

        Args:
            mass_kg: nominal mass.
            principal_moments_kgm2: (3,) nominal principal moments about the COM (any order).
            mass_std_kg: standard deviation of the mass over parts.
            principal_moments_std_kgm2: (3,) standard deviations of the moments, in the same order.
        """
        moments = np.asarray(principal_moments_kgm2, dtype=float)
        std_m = np.asarray(principal_moments_std_kgm2, dtype=float)
        order = np.argsort(moments)
        f = np.concatenate([[float(mass_kg)], moments[order]])
        std = np.concatenate([[float(mass_std_kg)], std_m[order]])
        if not np.all(std > 0.0):
            raise ValueError("tolerances must be positive standard deviations")
        cov = np.diag(std**2)
        return cls(f, cov, np.diag(1.0 / std**2))

    @classmethod
    def from_covariance(cls, f: np.ndarray, cov: np.ndarray) -> "ReferenceFeatures":
        """From CAD values f (4,) and a given covariance (4, 4), e.g. the feature covariance a
        dedicated estimation run reached (the precision the stop rule should wait for)."""
        f = np.asarray(f, dtype=float).reshape(N_FEATURES)
        cov = np.asarray(cov, dtype=float).reshape(N_FEATURES, N_FEATURES)
        cov = 0.5 * (cov + cov.T)
        return cls(f, cov, np.linalg.inv(cov))

    @classmethod
    def from_runs(cls, features: np.ndarray) -> "ReferenceFeatures":
        """From features (N, 4) estimated in N dedicated runs: their mean and sample covariance."""
        F = np.asarray(features, dtype=float)
        if F.ndim != 2 or F.shape[1] != N_FEATURES or F.shape[0] <= N_FEATURES:
            raise ValueError(f"need (N, {N_FEATURES}) features with N > {N_FEATURES}")
        cov = np.cov(F, rowvar=False)
        return cls(F.mean(axis=0), cov, np.linalg.inv(cov))
