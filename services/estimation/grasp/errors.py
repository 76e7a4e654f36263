"""Exceptions of the grasp-pose package."""

from __future__ import annotations


class GraspPoseError(ValueError):
    """Base class of the errors raised by ``services.estimation.grasp``."""


class InvalidPartDescriptionError(GraspPoseError):
    """A part description that is inconsistent (non-positive mass, non-unit bore axis, ...)."""


class NoFeasibleHypothesisError(GraspPoseError):
    """Every pose hypothesis was pruned: the estimate contradicts the gripper or the part."""
