"""The weighted instrumental-variables estimate in information form, solved afresh every cycle.

Algebraically the same estimate as the recursive IV of Sec. III-A (P_k^-1 = P_0^-1 + sum Z^T W V,
phi_k = P_k (P_0^-1 phi_0 + sum Z^T W y)), but the recursion's rank-6 updates of the non-symmetric P
drift numerically on the transfer's weakly exciting signals (measured in the emulator: the recursive
form diverged on 3 of 3 seeds where this form did not). Accumulating the normal equations and
solving the 16 x 16 system each cycle costs a few tens of microseconds and is exact. Prior
information can be given on any block (here: the JR3 offset from the rest reference).
"""
from __future__ import annotations

import numpy as np


class InformationFormIV:
    """A = I0 + sum Z^T W V, r = I0 x0 + sum Z^T W y, S = I0 + sum Z^T W Z; phi = A^-1 r,
    Cov = A^-1 S A^-T (the IV sandwich, for correctly scaled weights W = noise_cov^-1).

    Args:
        n_params: size of phi (16 with the offsets).
        max_condition: the estimate exists once the unit-diagonal-scaled A has a condition number
            below this.
    """

    def __init__(self, n_params: int, max_condition: float = 1e8):
        self.n_params = n_params
        self.max_condition = max_condition
        self.A = np.zeros((n_params, n_params))
        self.r = np.zeros(n_params)
        self.S = np.zeros((n_params, n_params))
        self.n_updates = 0
        self.started = False
        self.phi = np.zeros(n_params)
        self._A_inv = None

    def add_prior(self, index: slice, mean: np.ndarray, cov: np.ndarray) -> None:
        """Prior information on the parameters ``index``: mean (k,) with covariance (k, k)."""
        info = np.linalg.inv(cov)
        self.A[index, index] += info
        self.r[index] += info @ mean
        self.S[index, index] += info

    def update(self, V: np.ndarray, Z: np.ndarray, y: np.ndarray, noise_cov: np.ndarray) -> bool:
        """One sample: regressor V (6, n), instruments Z (6, n), measurement y (6,), its residual
        covariance (6, 6). True once the estimate exists."""
        ZtW = Z.T @ np.linalg.inv(noise_cov)
        self.A += ZtW @ V
        self.r += ZtW @ y
        self.S += ZtW @ Z
        self.n_updates += 1
        if not self.started:
            if 6 * self.n_updates < self.n_params:
                return False
            d = np.sqrt(np.abs(np.diag(self.A)))
            if np.any(d == 0.0) or np.linalg.cond(self.A / np.outer(d, d)) > self.max_condition:
                return False
            self.started = True
        self._A_inv = np.linalg.inv(self.A)
        self.phi = self._A_inv @ self.r
        return True

    @property
    def covariance(self) -> np.ndarray:
        C = self._A_inv @ self.S @ self._A_inv.T
        return 0.5 * (C + C.T)
