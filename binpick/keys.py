"""The key space: every Zenoh key of a cell is built here and nowhere else.

Keys are ``binpick/<cell>/<topic>``. A :class:`Topic` couples the key suffix with the message type
that travels on it and the quality of service it needs, so the codec, the recorder and the
services all read the same table.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from enum import Enum

from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.message import Message

from binpick.msgs.v1 import (
    cycle_pb2,
    estimation_pb2,
    robot_pb2,
    sensors_pb2,
    stats_pb2,
    truth_pb2,
    vision_pb2,
)

ROOT = "binpick"
DEFAULT_CELL = "cell0"
_CHUNK = re.compile(r"^[a-z0-9][a-z0-9_\-]*$")


class Delivery(Enum):
    """How a stream travels: every stream is reliable; they differ in priority and batching."""

    LARGE = "large"      # depth frames: congestion control BLOCK, data priority
    CONTROL = "control"  # 500 Hz control and sensor streams: BLOCK, real-time priority, batched (bench express)
    EVENT = "event"      # low-rate results and events: BLOCK, interactive priority


@dataclass(frozen=True)
class Topic:
    """One stream of the cell: key suffix, message type, delivery, and whether ``get`` answers it."""

    suffix: str
    msg_type: type[Message]
    delivery: Delivery = Delivery.EVENT
    latest: bool = False  # latest value answers a Zenoh get (pose keys)
    truth: bool = False   # emulator ground truth: evaluators only

    def key(self, cell: str = DEFAULT_CELL) -> str:
        return f"{cell_prefix(cell)}/{self.suffix}"


def cell_prefix(cell: str = DEFAULT_CELL) -> str:
    if not _CHUNK.match(cell):
        raise ValueError(f"cell name {cell!r} must be lowercase letters, digits, '_' or '-'")
    return f"{ROOT}/{cell}"


# Sensors (the emulator, or real hardware drivers)
KINECT_DEPTH = Topic("sensors/kinect/depth", RawImage, Delivery.LARGE)
KINECT_CAMERA_INFO = Topic("sensors/kinect/camera_info", CameraCalibration, Delivery.EVENT, latest=True)
JR3_WRENCH = Topic("sensors/jr3/wrench", sensors_pb2.Wrench, Delivery.CONTROL)
ADIS_IMU = Topic("sensors/adis/imu", sensors_pb2.Imu, Delivery.CONTROL)
# Robot and gripper
JOINT_STATE = Topic("robot/joint_state", sensors_pb2.JointState, Delivery.CONTROL)
ROBOT_STATE = Topic("robot/state", robot_pb2.RobotState, Delivery.CONTROL, latest=True)
ROBOT_COMMAND = Topic("robot/command", robot_pb2.RobotCommand, Delivery.CONTROL)
GRIPPER_COMMAND = Topic("gripper/command", robot_pb2.GripperCommand, Delivery.CONTROL)
GRIPPER_STATE = Topic("gripper/state", robot_pb2.GripperState, Delivery.CONTROL, latest=True)
TRANSFORMS = Topic("tf", FrameTransforms, Delivery.EVENT)  # the frame tree at 50 Hz sim time (controller)
SCENE = Topic("scene", SceneUpdate, Delivery.EVENT, latest=True)  # cell and arm entities, sent when they change
# Vision
VISION_REQUEST = Topic("vision/request", vision_pb2.GripperPoseRequest, Delivery.EVENT)
VISION_RESULT = Topic("vision/result", vision_pb2.GripperPoseResult, Delivery.EVENT, latest=True)
GRIPPER_POSE = Topic("vision/gripper_pose", PoseInFrame, Delivery.EVENT, latest=True)
VISION_CORRELATION = Topic("vision/debug/correlation", RawImage, Delivery.LARGE)
VISION_FOOTPRINTS = Topic("vision/debug/footprints", SceneUpdate, Delivery.EVENT, latest=True)
VISION_POINTS = Topic("vision/debug/points", PointCloud, Delivery.LARGE)  # depth in C, decimated, at most 5 Hz
# Estimation / control
INERTIAL_ESTIMATE = Topic("estimation/inertial", estimation_pb2.InertialEstimate, Delivery.CONTROL)
GRASP_POSE = Topic("estimation/grasp_pose", estimation_pb2.GraspPoseEstimate, Delivery.EVENT, latest=True)
PLACE_POSE = Topic("estimation/place_pose", PoseInFrame, Delivery.EVENT, latest=True)
CYCLE_EVENTS = Topic("cycle/events", cycle_pb2.CycleEvent, Delivery.EVENT)
# Ground truth (evaluators only)
TRUTH_PARTS = Topic("sim/truth/parts", truth_pb2.PartPoses, Delivery.EVENT, latest=True, truth=True)
TRUTH_GRASP = Topic("sim/truth/grasp", truth_pb2.GraspTruth, Delivery.CONTROL, truth=True)

TOPICS: tuple[Topic, ...] = tuple(v for v in list(globals().values()) if isinstance(v, Topic))
_BY_SUFFIX = {t.suffix: t for t in TOPICS}


def stats_key(service: str, cell: str = DEFAULT_CELL) -> str:
    """Key on which ``service`` answers ``get`` with its :class:`ServiceStats`."""
    return f"{cell_prefix(cell)}/stats/{_checked(service)}"


def stats_topic() -> type[Message]:
    return stats_pb2.ServiceStats


def liveliness_key(service: str, cell: str = DEFAULT_CELL) -> str:
    """Liveliness token of a running service."""
    return f"{cell_prefix(cell)}/alive/{_checked(service)}"


def liveliness_pattern(cell: str | None = DEFAULT_CELL) -> str:
    """The liveliness tokens of ``cell``'s services; of every cell's with None."""
    return f"{ROOT}/*/alive/*" if cell is None else f"{cell_prefix(cell)}/alive/*"


def cell_of_key(key: str) -> str | None:
    """The cell chunk of a binpick key (``binpick/<cell>/...``); None for other keys."""
    parts = key.split("/", 2)
    return parts[1] if len(parts) >= 3 and parts[0] == ROOT else None


def all_keys(cell: str = DEFAULT_CELL) -> str:
    return f"{cell_prefix(cell)}/**"


def service_of_liveliness_key(key: str) -> str:
    return key.rsplit("/", 1)[-1]


def topic_for_key(key: str) -> Topic | None:
    """The topic a concrete key belongs to, whatever its cell; None for unknown keys."""
    parts = key.split("/", 2)
    if len(parts) < 3 or parts[0] != ROOT:
        return None
    return _BY_SUFFIX.get(parts[2])


def message_type_for_key(key: str) -> type[Message] | None:
    topic = topic_for_key(key)
    if topic is not None:
        return topic.msg_type
    parts = key.split("/")
    if len(parts) == 4 and parts[0] == ROOT and parts[2] == "stats":
        return stats_pb2.ServiceStats
    return None


def _checked(chunk: str) -> str:
    if not _CHUNK.match(chunk):
        raise ValueError(f"key chunk {chunk!r} must be lowercase letters, digits, '_' or '-'")
    return chunk
