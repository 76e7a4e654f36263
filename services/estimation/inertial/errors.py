"""Exceptions of the inertial estimation package."""

from __future__ import annotations


class InertialEstimationError(ValueError):
    """Base class of the errors raised by ``services.estimation.inertial``."""


class NotEnoughExcitationError(InertialEstimationError):
    """The data seen so far do not determine all parameters (information matrix singular)."""


class NotPositiveDefiniteError(InertialEstimationError):
    """A covariance that must be positive definite is not (e.g. before the estimator has converged)."""


class NonPhysicalParametersError(InertialEstimationError):
    """Inertial parameters without a physical meaning (mass <= 0) where one is required."""
