from binpick.msgs.v1 import common_pb2 as _common_pb2
from binpick.msgs.v1 import sensors_pb2 as _sensors_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class RobotCommand(_message.Message):
    __slots__ = ("header", "position_rad", "velocity_radps", "acceleration_radps2", "gripper_action", "reset_fault")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    POSITION_RAD_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_RADPS_FIELD_NUMBER: _ClassVar[int]
    ACCELERATION_RADPS2_FIELD_NUMBER: _ClassVar[int]
    GRIPPER_ACTION_FIELD_NUMBER: _ClassVar[int]
    RESET_FAULT_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    position_rad: _containers.RepeatedScalarFieldContainer[float]
    velocity_radps: _containers.RepeatedScalarFieldContainer[float]
    acceleration_radps2: _containers.RepeatedScalarFieldContainer[float]
    gripper_action: GripperCommand.Action
    reset_fault: bool
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., position_rad: _Optional[_Iterable[float]] = ..., velocity_radps: _Optional[_Iterable[float]] = ..., acceleration_radps2: _Optional[_Iterable[float]] = ..., gripper_action: _Optional[_Union[GripperCommand.Action, str]] = ..., reset_fault: _Optional[bool] = ...) -> None: ...

class RobotFault(_message.Message):
    __slots__ = ("code", "message", "step")
    class Code(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        NONE: _ClassVar[RobotFault.Code]
        JOINT_LIMIT: _ClassVar[RobotFault.Code]
        VELOCITY_JUMP: _ClassVar[RobotFault.Code]
        MALFORMED: _ClassVar[RobotFault.Code]
    NONE: RobotFault.Code
    JOINT_LIMIT: RobotFault.Code
    VELOCITY_JUMP: RobotFault.Code
    MALFORMED: RobotFault.Code
    CODE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    code: RobotFault.Code
    message: str
    step: int
    def __init__(self, code: _Optional[_Union[RobotFault.Code, str]] = ..., message: _Optional[str] = ..., step: _Optional[int] = ...) -> None: ...

class RobotState(_message.Message):
    __slots__ = ("header", "joints", "fault", "commands_received", "commands_held", "commands_refused", "commanded_position_rad", "holding", "last_command_age_steps")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    JOINTS_FIELD_NUMBER: _ClassVar[int]
    FAULT_FIELD_NUMBER: _ClassVar[int]
    COMMANDS_RECEIVED_FIELD_NUMBER: _ClassVar[int]
    COMMANDS_HELD_FIELD_NUMBER: _ClassVar[int]
    COMMANDS_REFUSED_FIELD_NUMBER: _ClassVar[int]
    COMMANDED_POSITION_RAD_FIELD_NUMBER: _ClassVar[int]
    HOLDING_FIELD_NUMBER: _ClassVar[int]
    LAST_COMMAND_AGE_STEPS_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    joints: _sensors_pb2.JointState
    fault: RobotFault
    commands_received: int
    commands_held: int
    commands_refused: int
    commanded_position_rad: _containers.RepeatedScalarFieldContainer[float]
    holding: bool
    last_command_age_steps: int
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., joints: _Optional[_Union[_sensors_pb2.JointState, _Mapping]] = ..., fault: _Optional[_Union[RobotFault, _Mapping]] = ..., commands_received: _Optional[int] = ..., commands_held: _Optional[int] = ..., commands_refused: _Optional[int] = ..., commanded_position_rad: _Optional[_Iterable[float]] = ..., holding: _Optional[bool] = ..., last_command_age_steps: _Optional[int] = ...) -> None: ...

class GripperCommand(_message.Message):
    __slots__ = ("header", "action")
    class Action(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        OPEN: _ClassVar[GripperCommand.Action]
        CLOSE: _ClassVar[GripperCommand.Action]
    OPEN: GripperCommand.Action
    CLOSE: GripperCommand.Action
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ACTION_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    action: GripperCommand.Action
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., action: _Optional[_Union[GripperCommand.Action, str]] = ...) -> None: ...

class GripperState(_message.Message):
    __slots__ = ("header", "phase", "width_m")
    class Phase(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        OPEN: _ClassVar[GripperState.Phase]
        CLOSED: _ClassVar[GripperState.Phase]
        OPENING: _ClassVar[GripperState.Phase]
        CLOSING: _ClassVar[GripperState.Phase]
    OPEN: GripperState.Phase
    CLOSED: GripperState.Phase
    OPENING: GripperState.Phase
    CLOSING: GripperState.Phase
    HEADER_FIELD_NUMBER: _ClassVar[int]
    PHASE_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    header: _common_pb2.Header
    phase: GripperState.Phase
    width_m: float
    def __init__(self, header: _Optional[_Union[_common_pb2.Header, _Mapping]] = ..., phase: _Optional[_Union[GripperState.Phase, str]] = ..., width_m: _Optional[float] = ...) -> None: ...
