from binpick.msgs.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Wrench(_message.Message):
    __slots__ = ("header", "force_n", "torque_nm", "linear_acceleration_mps2", "angular_acceleration_radps2")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    FORCE_N_FIELD_NUMBER: _ClassVar[int]
    TORQUE_NM_FIELD_NUMBER: _ClassVar[int]
    LINEAR_ACCELERATION_MPS2_FIELD_NUMBER: _ClassVar[int]
    ANGULAR_ACCELERATION_RADPS2_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    force_n: _common_pb2.Vector3
    torque_nm: _common_pb2.Vector3
    linear_acceleration_mps2: _common_pb2.Vector3
    angular_acceleration_radps2: _common_pb2.Vector3
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., force_n: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., torque_nm: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., linear_acceleration_mps2: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., angular_acceleration_radps2: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ...) -> None: ...

class Imu(_message.Message):
    __slots__ = ("header", "angular_velocity_radps", "linear_acceleration_mps2")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ANGULAR_VELOCITY_RADPS_FIELD_NUMBER: _ClassVar[int]
    LINEAR_ACCELERATION_MPS2_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    angular_velocity_radps: _common_pb2.Vector3
    linear_acceleration_mps2: _common_pb2.Vector3
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., angular_velocity_radps: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ..., linear_acceleration_mps2: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ...) -> None: ...

class JointState(_message.Message):
    __slots__ = ("header", "position_rad", "velocity_radps", "effort_nm")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    POSITION_RAD_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_RADPS_FIELD_NUMBER: _ClassVar[int]
    EFFORT_NM_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    position_rad: _containers.RepeatedScalarFieldContainer[float]
    velocity_radps: _containers.RepeatedScalarFieldContainer[float]
    effort_nm: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., position_rad: _Optional[_Iterable[float]] = ..., velocity_radps: _Optional[_Iterable[float]] = ..., effort_nm: _Optional[_Iterable[float]] = ...) -> None: ...
