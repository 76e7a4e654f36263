from binpick.msgs.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class CycleEvent(_message.Message):
    __slots__ = ("header", "cycle", "attempt", "phase", "edge", "dead_time_s", "detail")
    class Edge(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        START: _ClassVar[CycleEvent.Edge]
        END: _ClassVar[CycleEvent.Edge]
        INSTANT: _ClassVar[CycleEvent.Edge]
    START: CycleEvent.Edge
    END: CycleEvent.Edge
    INSTANT: CycleEvent.Edge
    HEADER_FIELD_NUMBER: _ClassVar[int]
    CYCLE_FIELD_NUMBER: _ClassVar[int]
    ATTEMPT_FIELD_NUMBER: _ClassVar[int]
    PHASE_FIELD_NUMBER: _ClassVar[int]
    EDGE_FIELD_NUMBER: _ClassVar[int]
    DEAD_TIME_S_FIELD_NUMBER: _ClassVar[int]
    DETAIL_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    cycle: int
    attempt: int
    phase: str
    edge: CycleEvent.Edge
    dead_time_s: float
    detail: str
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., cycle: _Optional[int] = ..., attempt: _Optional[int] = ..., phase: _Optional[str] = ..., edge: _Optional[_Union[CycleEvent.Edge, str]] = ..., dead_time_s: _Optional[float] = ..., detail: _Optional[str] = ...) -> None: ...
