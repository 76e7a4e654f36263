"""Online inertial parameter estimation and the stop rule (paper Sec. III-A and III-C).

Pure algorithms: numpy arrays in, numpy arrays / dataclasses out; no transport.
"""

from .effective_noise import effective_wrench_covariance, signal_jacobians
from .encoder_filter import EncoderKalmanFilter
from .errors import (
    InertialEstimationError,
    NonPhysicalParametersError,
    NotEnoughExcitationError,
    NotPositiveDefiniteError,
)
from .gripper_compensation import subtract_gripper
from .invariant_features import N_FEATURES, invariant_features, invariant_features_batch
from .physical_consistency import (
    PhysicalProjection,
    is_physically_consistent,
    phi_from_pseudo_inertia,
    project_to_physical,
    pseudo_inertia,
    second_moments_about_com,
)
from .principal_axes import PrincipalAxes, principal_axes
from .recursive_iv import RecursiveInstrumentalVariables
from .recursive_ls import RecursiveLeastSquares
from .reference_features import ReferenceFeatures
from .sensor_offset import (
    N_OFFSET,
    N_PARAMS_WITH_OFFSET,
    augment_with_offset,
    offset_from_rest,
    offset_prior,
    split_offset,
)
from .signal_sources import EncoderInstrumentSource, data_matrix_from_inertial, transfer_specific_force
from .skld import symmetric_kl_divergence
from .stop_rule import StopDecision, StopRule
from .unscented_features import FeatureUnscentedTransform

__all__ = [
    "EncoderInstrumentSource",
    "EncoderKalmanFilter",
    "FeatureUnscentedTransform",
    "InertialEstimationError",
    "N_FEATURES",
    "N_OFFSET",
    "N_PARAMS_WITH_OFFSET",
    "NonPhysicalParametersError",
    "NotEnoughExcitationError",
    "NotPositiveDefiniteError",
    "PhysicalProjection",
    "PrincipalAxes",
    "RecursiveInstrumentalVariables",
    "RecursiveLeastSquares",
    "ReferenceFeatures",
    "StopDecision",
    "StopRule",
    "augment_with_offset",
    "data_matrix_from_inertial",
    "effective_wrench_covariance",
    "invariant_features",
    "invariant_features_batch",
    "is_physically_consistent",
    "offset_from_rest",
    "offset_prior",
    "phi_from_pseudo_inertia",
    "principal_axes",
    "project_to_physical",
    "pseudo_inertia",
    "second_moments_about_com",
    "signal_jacobians",
    "split_offset",
    "subtract_gripper",
    "symmetric_kl_divergence",
    "transfer_specific_force",
]
