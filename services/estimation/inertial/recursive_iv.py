"""Weighted recursive instrumental-variables estimator (paper Sec. III-A, refs [12], [16]).

Textbook form (Soederstroem and Stoica): with V_k the data matrix built from one signal source, Z_k the
same matrix built from a second, independent source (the instruments), W_k the measurement weight and
y_k the measured wrench,

    K_k   = P_{k-1} Z_k^T (W_k^-1 + V_k P_{k-1} Z_k^T)^-1
    phi_k = phi_{k-1} + K_k (y_k - V_k phi_{k-1})
    P_k   = P_{k-1} - K_k V_k P_{k-1}

so that P_k^-1 = P_0^-1 + sum Z_j^T W_j V_j and phi_k = P_k (P_0^-1 phi_0 + sum Z_j^T W_j y_j).

P is *not* the covariance of the estimate unless Z = V (then the estimator is weighted recursive least
squares). With y_j = V_j phi + e_j, Cov(e_j) = W_j^-1, the estimation error is
P_k (P_0^-1 (phi_0 - phi) + sum Z_j^T W_j e_j), whose covariance is the sandwich

    Cov_k = P_k S_k P_k^T,   S_k = P_0^-1 + sum Z_j^T W_j Z_j,

which this class tracks alongside P (S is one rank-6 update per sample).

Start without a prior: a large P_0 biases the estimate by P_k P_0^-1 (phi_0 - phi) and costs precision
(P collapses from 1e12 to 1e-6 in one step). Without ``P0`` the estimator accumulates the normal
equations sum Z^T W V and sum Z^T W y until they are well conditioned, solves them once (the batch IV
solution) and continues recursively from there; the result is then the exact batch IV estimate at
every step. With ``P0`` and ``phi0`` the recursion starts at once from that prior.
"""

from __future__ import annotations

import numpy as np

from .errors import NotEnoughExcitationError

__all__ = ["RecursiveInstrumentalVariables"]

_N_WRENCH = 6


class RecursiveInstrumentalVariables:
    """Weighted recursive IV estimator of a parameter vector phi (n,) from y = V phi + e, y in R^6.

    Args:
        n_params: number of parameters (10 for phi, 16 with the sensor offsets appended).
        weight: default (6, 6) measurement weight W = inverse noise covariance of y (1/N^2, 1/(N m)^2
            entries), used when :meth:`update` is called without one. Identity if omitted.
        phi0: (n,) prior estimate; only with ``P0``.
        P0: (n, n) prior covariance of ``phi0``. If omitted, the estimator starts from the batch
            solution once the data determine phi (see module docstring).
        max_condition: condition number of the accumulated information matrix (scaled to unit
            diagonal) below which the batch start is taken.
    """

    def __init__(
        self,
        n_params: int,
        weight: np.ndarray | None = None,
        phi0: np.ndarray | None = None,
        P0: np.ndarray | None = None,
        max_condition: float = 1e8,
    ) -> None:
        n = int(n_params)
        self.n_params = n
        self.max_condition = float(max_condition)
        self._W = np.eye(_N_WRENCH) if weight is None else np.array(weight, dtype=float)
        self._W_inv = np.linalg.inv(self._W)
        self._phi = np.zeros(n)
        self._P = np.zeros((n, n))
        self._S = np.zeros((n, n))
        # Normal equations for the batch start.
        self._A = np.zeros((n, n))
        self._b = np.zeros(n)
        # Scratch buffers for the hot path.
        self._PZt = np.empty((n, _N_WRENCH))
        self._G = np.empty((_N_WRENCH, _N_WRENCH))
        self._innov = np.empty(_N_WRENCH)
        self._VP = np.empty((_N_WRENCH, n))
        self._KVP = np.empty((n, n))
        self._ZtW = np.empty((n, _N_WRENCH))
        self._ZtWZ = np.empty((n, n))
        self._dphi = np.empty(n)
        self.n_updates = 0
        if P0 is not None:
            P0 = np.array(P0, dtype=float)
            self._P[...] = P0
            self._S[...] = np.linalg.inv(P0)
            self._phi[...] = 0.0 if phi0 is None else np.asarray(phi0, dtype=float)
            self._started = True
        else:
            if phi0 is not None:
                raise ValueError("phi0 needs P0 (its covariance)")
            self._started = False

    # -- state -------------------------------------------------------------------------------------
    @property
    def started(self) -> bool:
        """True once an estimate exists (prior given, or the batch start taken)."""
        return self._started

    @property
    def phi(self) -> np.ndarray:
        """Current estimate (n,) (a copy). Raises NotEnoughExcitationError before the start."""
        self._require_started()
        return self._phi.copy()

    @property
    def P(self) -> np.ndarray:
        """The recursion's matrix P = (P_0^-1 + sum Z^T W V)^-1 (a copy); the covariance only if Z = V."""
        self._require_started()
        return self._P.copy()

    @property
    def covariance(self) -> np.ndarray:
        """Covariance (n, n) of the estimate, P S P^T (symmetrised), for correctly scaled weights."""
        self._require_started()
        C = self._P @ self._S @ self._P.T
        return 0.5 * (C + C.T)

    def _require_started(self) -> None:
        if not self._started:
            raise NotEnoughExcitationError(
                f"no estimate yet after {self.n_updates} samples: the data do not determine phi"
            )

    # -- update ------------------------------------------------------------------------------------
    def update(
        self,
        V: np.ndarray,
        Z: np.ndarray,
        y: np.ndarray,
        weight: np.ndarray | None = None,
        noise_cov: np.ndarray | None = None,
    ) -> bool:
        """Take one sample.

        Args:
            V: (6, n) data matrix from the primary source (the regressor).
            Z: (6, n) data matrix from the secondary source (the instruments); Z = V gives RLS.
            y: (6,) measured wrench [f (N); tau (N m)], sensor offset removed or modelled in V.
            weight: (6, 6) weight W_k of this sample; the constructor's default if omitted.
            noise_cov: alternatively W_k^-1 (6, 6), the covariance of this sample's residual noise
                (e.g. from ``effective_wrench_covariance``); saves one inversion.

        Returns:
            True if an estimate exists after this sample.
        """
        if noise_cov is not None:
            if weight is not None:
                raise ValueError("give weight or noise_cov, not both")
            W_inv = np.asarray(noise_cov, dtype=float)
            W = np.linalg.inv(W_inv)
        elif weight is None:
            W, W_inv = self._W, self._W_inv
        else:
            W = np.asarray(weight, dtype=float)
            W_inv = np.linalg.inv(W)
        self.n_updates += 1
        np.matmul(Z.T, W, out=self._ZtW)
        np.matmul(self._ZtW, Z, out=self._ZtWZ)
        self._S += self._ZtWZ
        if not self._started:
            self._accumulate(V, y)
            return self._started
        P = self._P
        np.matmul(P, Z.T, out=self._PZt)
        np.matmul(V, self._PZt, out=self._G)
        self._G += W_inv
        # K = P Z^T G^-1, i.e. K^T = G^-T (P Z^T)^T.
        K = np.linalg.solve(self._G.T, self._PZt.T).T
        np.matmul(V, self._phi, out=self._innov)
        np.subtract(y, self._innov, out=self._innov)
        np.matmul(K, self._innov, out=self._dphi)
        self._phi += self._dphi
        np.matmul(V, P, out=self._VP)
        np.matmul(K, self._VP, out=self._KVP)
        P -= self._KVP
        return True

    def _accumulate(self, V: np.ndarray, y: np.ndarray) -> None:
        """Batch phase: sum Z^T W V and Z^T W y until they determine phi."""
        self._A += self._ZtW @ V
        self._b += self._ZtW @ y
        if self.n_updates * _N_WRENCH < self.n_params:
            return
        d = np.sqrt(np.abs(np.diag(self._A)))
        if np.any(d == 0.0):
            return
        A_scaled = self._A / np.outer(d, d)
        if np.linalg.cond(A_scaled) > self.max_condition:
            return
        self._P[...] = np.linalg.inv(self._A)
        self._phi[...] = np.linalg.solve(self._A, self._b)
        self._started = True
