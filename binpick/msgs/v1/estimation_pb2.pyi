from binpick.msgs.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class InertialEstimate(_message.Message):
    __slots__ = ("header", "phi", "covariance", "features", "feature_covariance", "skld", "samples", "estimation_step", "projected", "phi_raw")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    PHI_FIELD_NUMBER: _ClassVar[int]
    COVARIANCE_FIELD_NUMBER: _ClassVar[int]
    FEATURES_FIELD_NUMBER: _ClassVar[int]
    FEATURE_COVARIANCE_FIELD_NUMBER: _ClassVar[int]
    SKLD_FIELD_NUMBER: _ClassVar[int]
    SAMPLES_FIELD_NUMBER: _ClassVar[int]
    ESTIMATION_STEP_FIELD_NUMBER: _ClassVar[int]
    PROJECTED_FIELD_NUMBER: _ClassVar[int]
    PHI_RAW_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    phi: _containers.RepeatedScalarFieldContainer[float]
    covariance: _containers.RepeatedScalarFieldContainer[float]
    features: _containers.RepeatedScalarFieldContainer[float]
    feature_covariance: _containers.RepeatedScalarFieldContainer[float]
    skld: float
    samples: int
    estimation_step: int
    projected: bool
    phi_raw: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., phi: _Optional[_Iterable[float]] = ..., covariance: _Optional[_Iterable[float]] = ..., features: _Optional[_Iterable[float]] = ..., feature_covariance: _Optional[_Iterable[float]] = ..., skld: _Optional[float] = ..., samples: _Optional[int] = ..., estimation_step: _Optional[int] = ..., projected: _Optional[bool] = ..., phi_raw: _Optional[_Iterable[float]] = ...) -> None: ...

class GraspPoseHypothesis(_message.Message):
    __slots__ = ("X_GO", "score", "label", "reject_reason")
    X_GO_FIELD_NUMBER: _ClassVar[int]
    SCORE_FIELD_NUMBER: _ClassVar[int]
    LABEL_FIELD_NUMBER: _ClassVar[int]
    REJECT_REASON_FIELD_NUMBER: _ClassVar[int]
    X_GO: _common_pb2.Pose
    score: float
    label: str
    reject_reason: str
    def __init__(self, X_GO: _Optional[_Union[_common_pb2.Pose, _Mapping]] = ..., score: _Optional[float] = ..., label: _Optional[str] = ..., reject_reason: _Optional[str] = ...) -> None: ...

class GraspPoseEstimate(_message.Message):
    __slots__ = ("header", "hypotheses", "chosen", "X_GO", "skld", "converged")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    HYPOTHESES_FIELD_NUMBER: _ClassVar[int]
    CHOSEN_FIELD_NUMBER: _ClassVar[int]
    X_GO_FIELD_NUMBER: _ClassVar[int]
    SKLD_FIELD_NUMBER: _ClassVar[int]
    CONVERGED_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    hypotheses: _containers.RepeatedCompositeFieldContainer[GraspPoseHypothesis]
    chosen: int
    X_GO: _common_pb2.Pose
    skld: float
    converged: bool
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., hypotheses: _Optional[_Iterable[_Union[GraspPoseHypothesis, _Mapping]]] = ..., chosen: _Optional[int] = ..., X_GO: _Optional[_Union[_common_pb2.Pose, _Mapping]] = ..., skld: _Optional[float] = ..., converged: _Optional[bool] = ...) -> None: ...
