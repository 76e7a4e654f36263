from binpick.msgs.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class GraspType(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    OUTER: _ClassVar[GraspType]
    INNER: _ClassVar[GraspType]
OUTER: GraspType
INNER: GraspType

class GripperPoseRequest(_message.Message):
    __slots__ = ("header", "grasp_type", "n_frames", "exclude_p_w", "exclude_radius_m", "min_frame_stamp_ns")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    GRASP_TYPE_FIELD_NUMBER: _ClassVar[int]
    N_FRAMES_FIELD_NUMBER: _ClassVar[int]
    EXCLUDE_P_W_FIELD_NUMBER: _ClassVar[int]
    EXCLUDE_RADIUS_M_FIELD_NUMBER: _ClassVar[int]
    MIN_FRAME_STAMP_NS_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    grasp_type: GraspType
    n_frames: int
    exclude_p_w: _containers.RepeatedCompositeFieldContainer[_common_pb2.Vector3]
    exclude_radius_m: float
    min_frame_stamp_ns: int
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., grasp_type: _Optional[_Union[GraspType, str]] = ..., n_frames: _Optional[int] = ..., exclude_p_w: _Optional[_Iterable[_Union[_common_pb2.Vector3, _Mapping]]] = ..., exclude_radius_m: _Optional[float] = ..., min_frame_stamp_ns: _Optional[int] = ...) -> None: ...

class GripperPoseHypothesis(_message.Message):
    __slots__ = ("u_px", "v_px", "score", "phi_rad", "approach_depth_m", "reject_reason", "X_WG", "p_w", "to_support")
    U_PX_FIELD_NUMBER: _ClassVar[int]
    V_PX_FIELD_NUMBER: _ClassVar[int]
    SCORE_FIELD_NUMBER: _ClassVar[int]
    PHI_RAD_FIELD_NUMBER: _ClassVar[int]
    APPROACH_DEPTH_M_FIELD_NUMBER: _ClassVar[int]
    REJECT_REASON_FIELD_NUMBER: _ClassVar[int]
    X_WG_FIELD_NUMBER: _ClassVar[int]
    P_W_FIELD_NUMBER: _ClassVar[int]
    TO_SUPPORT_FIELD_NUMBER: _ClassVar[int]
    u_px: float
    v_px: float
    score: float
    phi_rad: float
    approach_depth_m: float
    reject_reason: str
    X_WG: _common_pb2.Pose
    p_w: _common_pb2.Vector3
    to_support: bool
    def __init__(self, u_px: _Optional[float] = ..., v_px: _Optional[float] = ..., score: _Optional[float] = ..., phi_rad: _Optional[float] = ..., approach_depth_m: _Optional[float] = ..., reject_reason: _Optional[str] = ..., X_WG: _Optional[_Union[_common_pb2.Pose, _Mapping]] = ..., p_w: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., to_support: _Optional[bool] = ...) -> None: ...

class VisionTimings(_message.Message):
    __slots__ = ("correlation_ms", "evaluation_ms", "total_ms")
    CORRELATION_MS_FIELD_NUMBER: _ClassVar[int]
    EVALUATION_MS_FIELD_NUMBER: _ClassVar[int]
    TOTAL_MS_FIELD_NUMBER: _ClassVar[int]
    correlation_ms: float
    evaluation_ms: float
    total_ms: float
    def __init__(self, correlation_ms: _Optional[float] = ..., evaluation_ms: _Optional[float] = ..., total_ms: _Optional[float] = ...) -> None: ...

class GripperPoseResult(_message.Message):
    __slots__ = ("header", "status", "reason", "grasp_type", "X_WG", "phi_rad", "approach_depth_m", "hypotheses", "frame_seqs", "frame_stamps_ns", "region_direction_rad", "region_extent_major_m", "region_extent_minor_m", "timings", "request_stamp_ns", "to_support")
    class Status(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        POSE: _ClassVar[GripperPoseResult.Status]
        NO_VALID_POSE: _ClassVar[GripperPoseResult.Status]
        BIN_EMPTY: _ClassVar[GripperPoseResult.Status]
        INVALID_FRAME: _ClassVar[GripperPoseResult.Status]
    POSE: GripperPoseResult.Status
    NO_VALID_POSE: GripperPoseResult.Status
    BIN_EMPTY: GripperPoseResult.Status
    INVALID_FRAME: GripperPoseResult.Status
    HEADER_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    GRASP_TYPE_FIELD_NUMBER: _ClassVar[int]
    X_WG_FIELD_NUMBER: _ClassVar[int]
    PHI_RAD_FIELD_NUMBER: _ClassVar[int]
    APPROACH_DEPTH_M_FIELD_NUMBER: _ClassVar[int]
    HYPOTHESES_FIELD_NUMBER: _ClassVar[int]
    FRAME_SEQS_FIELD_NUMBER: _ClassVar[int]
    FRAME_STAMPS_NS_FIELD_NUMBER: _ClassVar[int]
    REGION_DIRECTION_RAD_FIELD_NUMBER: _ClassVar[int]
    REGION_EXTENT_MAJOR_M_FIELD_NUMBER: _ClassVar[int]
    REGION_EXTENT_MINOR_M_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    REQUEST_STAMP_NS_FIELD_NUMBER: _ClassVar[int]
    TO_SUPPORT_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    status: GripperPoseResult.Status
    reason: str
    grasp_type: GraspType
    X_WG: _common_pb2.Pose
    phi_rad: float
    approach_depth_m: float
    hypotheses: _containers.RepeatedCompositeFieldContainer[GripperPoseHypothesis]
    frame_seqs: _containers.RepeatedScalarFieldContainer[int]
    frame_stamps_ns: _containers.RepeatedScalarFieldContainer[int]
    region_direction_rad: float
    region_extent_major_m: float
    region_extent_minor_m: float
    timings: VisionTimings
    request_stamp_ns: int
    to_support: bool
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., status: _Optional[_Union[GripperPoseResult.Status, str]] = ..., reason: _Optional[str] = ..., grasp_type: _Optional[_Union[GraspType, str]] = ..., X_WG: _Optional[_Union[_common_pb2.Pose, _Mapping]] = ..., phi_rad: _Optional[float] = ..., approach_depth_m: _Optional[float] = ..., hypotheses: _Optional[_Iterable[_Union[GripperPoseHypothesis, _Mapping]]] = ..., frame_seqs: _Optional[_Iterable[int]] = ..., frame_stamps_ns: _Optional[_Iterable[int]] = ..., region_direction_rad: _Optional[float] = ..., region_extent_major_m: _Optional[float] = ..., region_extent_minor_m: _Optional[float] = ..., timings: _Optional[_Union[VisionTimings, _Mapping]] = ..., request_stamp_ns: _Optional[int] = ..., to_support: _Optional[bool] = ...) -> None: ...
