from binpick.msgs.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class PartTruth(_message.Message):
    __slots__ = ("name", "kind", "X_WO", "p_W_com")
    NAME_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    X_WO_FIELD_NUMBER: _ClassVar[int]
    P_W_COM_FIELD_NUMBER: _ClassVar[int]
    name: str
    kind: str
    X_WO: _common_pb2.Pose
    p_W_com: _common_pb2.Vector3
    def __init__(self, name: _Optional[str] = ..., kind: _Optional[str] = ..., X_WO: _Optional[_Union[_common_pb2.Pose, _Mapping]] = ..., p_W_com: _Optional[_Union[_common_pb2.Vector3, _Mapping]] = ...) -> None: ...

class PartPoses(_message.Message):
    __slots__ = ("header", "parts")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    PARTS_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    parts: _containers.RepeatedCompositeFieldContainer[PartTruth]
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., parts: _Optional[_Iterable[_Union[PartTruth, _Mapping]]] = ...) -> None: ...

class GraspTruth(_message.Message):
    __slots__ = ("header", "part", "X_GO", "phi_S")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    PART_FIELD_NUMBER: _ClassVar[int]
    X_GO_FIELD_NUMBER: _ClassVar[int]
    PHI_S_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    part: str
    X_GO: _common_pb2.Pose
    phi_S: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., part: _Optional[str] = ..., X_GO: _Optional[_Union[_common_pb2.Pose, _Mapping]] = ..., phi_S: _Optional[_Iterable[float]] = ...) -> None: ...
