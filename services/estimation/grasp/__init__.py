"""Grasp-pose hypotheses from inertial parameters and their pruning (paper Sec. III-B).

Pure algorithms: numpy arrays in, numpy arrays / dataclasses out; no transport.
"""

from .depth_region_features import RegionFeatures, depth_region_features, predicted_region_features
from .errors import GraspPoseError, InvalidPartDescriptionError, NoFeasibleHypothesisError
from .grasp_constraints import (
    GraspCheck,
    GraspTolerances,
    check_grasp,
    check_inner_grasp,
    check_outer_grasp,
    check_palm_clearance,
)
from .hypothesis_scoring import ScoredHypothesis, VisualEvidence, score_hypotheses, visual_likelihood
from .part_description import Bore, GraspType, PartDescription
from .pose_hypotheses import FLIPS, PoseHypothesis, degenerate_axis, pose_hypotheses

__all__ = [
    "FLIPS",
    "Bore",
    "GraspCheck",
    "GraspPoseError",
    "GraspTolerances",
    "GraspType",
    "InvalidPartDescriptionError",
    "NoFeasibleHypothesisError",
    "PartDescription",
    "PoseHypothesis",
    "RegionFeatures",
    "ScoredHypothesis",
    "VisualEvidence",
    "check_grasp",
    "check_inner_grasp",
    "check_outer_grasp",
    "check_palm_clearance",
    "degenerate_axis",
    "depth_region_features",
    "pose_hypotheses",
    "predicted_region_features",
    "score_hypotheses",
    "visual_likelihood",
]
