"""The stop rule of Sec. III-C: switch to the place trajectory when J_KL falls below a threshold.

Each cycle the estimate of the object's parameters (phi_obj, Sigma_phi) is mapped to the invariant
features by the unscented transform, compared with the CAD reference by the symmetric KL divergence,
and the rule fires in the first cycle the divergence is below the threshold (and then stays fired).

Choosing the threshold: J_KL is smallest when the estimate's feature covariance equals the
reference's (the trace term vanishes at Sigma_O = Sigma_Q and grows for Sigma_O both larger and
smaller). There, for the right part, df ~ N(0, 2 Sigma) and J_KL = df^T Sigma^-1 df ~ 2 chi^2_4,
so ``threshold_for(confidence)`` = 2 chi^2_4(confidence) makes the rule fire with that probability
once the estimate is as certain as the reference; a wrong part (df large) does not fire.

Caveat of Eq. (7): as the estimate keeps converging (Sigma_O << Sigma_Q) the term
tr(Sigma_O^-1 Sigma_Q) grows again, so a rule that has not fired by then never will (in full bins a
fifth of the rods held square in the jaws, their mass within 0.5 % and centre of mass within 1 mm,
went to the reject place with J_KL settled at 15-22 against a threshold of 10). So the divergence
is taken with the estimate's covariance floored at the reference's (:func:`.skld.floored_covariance`,
``floor_at_reference``): an estimate at least as certain as the reference is judged by its mean
alone, J_KL = df^T Sigma_Q^-1 df, at most the value at Sigma_O = Sigma_Q, and the rule keeps the
confidence above from then on. Sigma_Q still comes from what the estimator achieves
(``ReferenceFeatures.from_runs``, dedicated estimation runs) rather than from loose part tolerances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.stats

from .errors import NotPositiveDefiniteError
from .invariant_features import N_FEATURES
from .reference_features import ReferenceFeatures
from .skld import floored_covariance, symmetric_kl_divergence
from .unscented_features import FeatureUnscentedTransform

__all__ = ["StopDecision", "StopRule"]


@dataclass(frozen=True)
class StopDecision:
    """Outcome of one cycle of the stop rule.

    Attributes:
        cycle: index of the cycle (the caller's, or the count of updates from 0).
        skld: J_KL of this cycle (inf if the covariance was not yet positive definite).
        fired: True if the rule has fired in this cycle or before.
        fired_now: True only in the cycle it fires.
        f_mean: (4,) features' mean, NaN when not available.
        f_cov: (4, 4) features' covariance, NaN when not available.
    """

    cycle: int
    skld: float
    fired: bool
    fired_now: bool
    f_mean: np.ndarray
    f_cov: np.ndarray


class StopRule:
    """Fed each cycle's estimate; says when J_KL first drops below ``threshold``.

    Args:
        reference: the CAD reference features and covariance.
        threshold: J_KL threshold (nats); see :meth:`threshold_for`.
        transform: the unscented transform (default parameters alpha=1, beta=2, kappa=0).
        min_updates: cycles to wait before the rule may fire (0: none).
        floor_at_reference: floor the estimate's feature covariance at the reference's (False:
            Eq. 7 as printed).
    """

    def __init__(
        self,
        reference: ReferenceFeatures,
        threshold: float,
        transform: FeatureUnscentedTransform | None = None,
        min_updates: int = 0,
        floor_at_reference: bool = True,
    ) -> None:
        self.reference = reference
        self.floor_at_reference = bool(floor_at_reference)
        self.threshold = float(threshold)
        self.transform = FeatureUnscentedTransform() if transform is None else transform
        self.min_updates = int(min_updates)
        self.reset()

    @staticmethod
    def threshold_for(confidence: float, n_features: int = N_FEATURES) -> float:
        """2 chi^2_k quantile: fire probability ``confidence`` at Sigma_O = Sigma_Q for the right part."""
        return float(2.0 * scipy.stats.chi2.ppf(confidence, n_features))

    def divergence(self, f_mean: np.ndarray, f_cov: np.ndarray) -> float:
        """J_KL of features (4,) with covariance (4, 4) against the reference, as the rule takes it."""
        ref = self.reference
        cov = floored_covariance(f_cov, ref.cov) if self.floor_at_reference else f_cov
        return symmetric_kl_divergence(f_mean, cov, ref.f, ref.cov, ref.cov_inv)

    def reset(self) -> None:
        """Forget the firing (a new part)."""
        self.fired_cycle: int | None = None
        self._count = 0

    @property
    def fired(self) -> bool:
        """True once the rule has fired."""
        return self.fired_cycle is not None

    def update(
        self, phi_obj: np.ndarray, cov_obj: np.ndarray, cycle: int | None = None
    ) -> StopDecision:
        """Evaluate one cycle.

        Args:
            phi_obj: (10,) object parameters in S (after Eq. 4).
            cov_obj: (10, 10) their covariance.
            cycle: the control cycle index; the number of updates so far if omitted.
        """
        k = self._count if cycle is None else int(cycle)
        self._count += 1
        nan = np.full(N_FEATURES, np.nan)
        try:
            f_mean, f_cov = self.transform(phi_obj, cov_obj)
            skld = self.divergence(f_mean, f_cov)
        except NotPositiveDefiniteError:
            f_mean, f_cov, skld = nan, np.full((N_FEATURES, N_FEATURES), np.nan), float("inf")
        if not np.isfinite(skld):
            skld = float("inf")
        fired_now = False
        if not self.fired and self._count > self.min_updates and skld < self.threshold:
            self.fired_cycle = k
            fired_now = True
        return StopDecision(k, skld, self.fired, fired_now, f_mean, f_cov)
