"""Weighted recursive least squares: the instrumental-variables recursion with Z = V.

Kept for comparison: with noise in the regressor signals (accelerometer, gyro noise in V) least
squares is biased, because the noise in V is correlated with the residual y - V phi; instruments from
an independent source are not (see ``recursive_iv``).
"""

from __future__ import annotations

import numpy as np

from .recursive_iv import RecursiveInstrumentalVariables

__all__ = ["RecursiveLeastSquares"]


class RecursiveLeastSquares:
    """Weighted RLS estimator of phi (n,) from y = V phi + e; same arguments as the IV estimator.

    Args:
        n_params: number of parameters.
        weight: default (6, 6) weight W = inverse covariance of the wrench noise.
        phi0, P0: optional prior (see ``RecursiveInstrumentalVariables``).
        max_condition: batch-start conditioning limit.
    """

    def __init__(
        self,
        n_params: int,
        weight: np.ndarray | None = None,
        phi0: np.ndarray | None = None,
        P0: np.ndarray | None = None,
        max_condition: float = 1e8,
    ) -> None:
        self._riv = RecursiveInstrumentalVariables(n_params, weight, phi0, P0, max_condition)
        self.n_params = self._riv.n_params

    @property
    def started(self) -> bool:
        """True once an estimate exists."""
        return self._riv.started

    @property
    def n_updates(self) -> int:
        """Number of samples taken."""
        return self._riv.n_updates

    @property
    def phi(self) -> np.ndarray:
        """Current estimate (n,)."""
        return self._riv.phi

    @property
    def covariance(self) -> np.ndarray:
        """Covariance (n, n) of the estimate; equals P for least squares (symmetrised)."""
        P = self._riv.P
        return 0.5 * (P + P.T)

    def update(
        self,
        V: np.ndarray,
        y: np.ndarray,
        weight: np.ndarray | None = None,
        noise_cov: np.ndarray | None = None,
    ) -> bool:
        """Take one sample: V (6, n) data matrix, y (6,) wrench (N, N m), optional (6, 6) weight or
        its inverse, the noise covariance."""
        return self._riv.update(V, V, y, weight, noise_cov)
