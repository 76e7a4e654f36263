"""The contract every message must keep before a service acts on it, checked once at the edge.

:func:`check` is called by :func:`binpick.codec.decode` on every parsed payload: a message that
breaks its type's contract raises :class:`MalformedMessage` with a ``reason`` slug under which the
receiving service counts it, and never reaches an algorithm. What is checked is what protobuf
cannot say: array lengths, finite values, enum values inside their range (proto3 keeps unknown
ones), stamps a clock can hold, image buffers whose rows and encoding agree.

Ranges that are a drive's or an algorithm's to judge (joint limits, a jump the drives cannot
follow) stay with them: a setpoint past a joint limit is a well-formed message the drives refuse.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable

from google.protobuf.descriptor import FieldDescriptor
from google.protobuf.message import Message

from binpick.errors import MalformedMessage
from binpick.robot.parameters import N_JOINTS

# A stamp above 2^62 ns (146 years of sim time) is no clock's: it would overflow a signed 64-bit
# sum of two stamps, and MCAP's and numpy's int64 arithmetic with it.
MAX_STAMP_NS = 1 << 62
STEP_NS = 2_000_000
MAX_STEP = MAX_STAMP_NS // STEP_NS
# vision keeps the last 12 depth frames; a request for more would wait for ever
MAX_FRAMES_PER_REQUEST = 12
MAX_EXCLUDED_POINTS = 256
MAX_EXCLUDE_RADIUS_M = 1.0
MAX_GRIPPER_WIDTH_M = 1.0
MAX_IMAGE_SIDE_PX = 16384
# bytes per pixel of the encodings Foxglove's RawImage knows
IMAGE_ENCODINGS: dict[str, int] = {
    "8UC1": 1, "mono8": 1, "8UC3": 3, "rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4,
    "16UC1": 2, "mono16": 2, "rgb16": 6, "bgr16": 6, "rgba16": 8, "bgra16": 8, "32FC1": 4,
    "bayer_rggb8": 1, "bayer_bggr8": 1, "bayer_gbrg8": 1, "bayer_grbg8": 1,
    "bayer_rggb16": 2, "bayer_bggr16": 2, "bayer_gbrg16": 2, "bayer_grbg16": 2,
    "uyvy": 2, "yuyv": 2, "yuv422": 2, "yuv422_yuy2": 2,
}


def _fail(name: str, reason: str, text: str) -> None:
    raise MalformedMessage(f"{name}: {text}", reason)


def _finite(name: str, what: str, values: Iterable[float]) -> None:
    if not all(map(math.isfinite, values)):
        _fail(name, "non_finite", f"{what} holds a NaN or an infinity")


def _vec3(name: str, what: str, v) -> None:
    if not (math.isfinite(v.x) and math.isfinite(v.y) and math.isfinite(v.z)):
        _fail(name, "non_finite", f"{what} holds a NaN or an infinity")


def _length(name: str, what: str, values, allowed: tuple[int, ...]) -> None:
    if len(values) not in allowed:
        want = " or ".join(str(n) for n in allowed)
        _fail(name, "length", f"{what} has {len(values)} entries, needs {want}")


def _joints(name: str, what: str, values, optional: bool = False) -> None:
    _length(name, what, values, (0, N_JOINTS) if optional else (N_JOINTS,))
    _finite(name, what, values)


_ENUM_VALUES: dict[tuple[str, str], frozenset[int]] = {}


def _enum(name: str, msg: Message, field: str) -> None:
    valid = _ENUM_VALUES.get((name, field))
    if valid is None:
        enum = msg.DESCRIPTOR.fields_by_name[field].enum_type
        valid = _ENUM_VALUES[(name, field)] = frozenset(enum.values_by_number)
    value = getattr(msg, field)
    if value not in valid:
        _fail(name, "enum", f"{field} = {value} is not one of its enum's values")


def _all_finite(name: str, msg: Message) -> None:
    """Every float and double anywhere in ``msg``, for the low-rate types."""
    for field, value in msg.ListFields():
        if field.type == FieldDescriptor.TYPE_MESSAGE:
            for sub in (value if field.is_repeated else (value,)):
                _all_finite(name, sub)
        elif field.type in (FieldDescriptor.TYPE_DOUBLE, FieldDescriptor.TYPE_FLOAT):
            _finite(name, field.name, value if field.is_repeated else (value,))


def _header(name: str, msg: Message) -> None:
    if not msg.HasField("header"):
        _fail(name, "no_header", "no header")
    h = msg.header
    if h.stamp_ns > MAX_STAMP_NS:
        _fail(name, "stamp_range", f"header stamp {h.stamp_ns} ns is past any clock's ({MAX_STAMP_NS})")
    if h.step > MAX_STEP:
        _fail(name, "step_range", f"header step {h.step} is past {MAX_STEP}")


def _timestamp(name: str, msg: Message) -> None:
    if not msg.HasField("timestamp"):
        _fail(name, "no_header", "no timestamp")
    t = msg.timestamp
    if t.seconds < 0 or not 0 <= t.nanos < 1_000_000_000 or t.seconds * 1_000_000_000 + t.nanos > MAX_STAMP_NS:
        _fail(name, "stamp_range", f"timestamp {t.seconds} s {t.nanos} ns is no sim time")


def _robot_command(name: str, m) -> None:
    _joints(name, "position_rad", m.position_rad)
    _joints(name, "velocity_radps", m.velocity_radps, optional=True)
    _joints(name, "acceleration_radps2", m.acceleration_radps2, optional=True)
    if m.HasField("gripper_action"):
        _enum(name, m, "gripper_action")


def _joint_state(name: str, m) -> None:
    _joints(name, "position_rad", m.position_rad)
    _joints(name, "velocity_radps", m.velocity_radps)
    _joints(name, "effort_nm", m.effort_nm, optional=True)


def _wrench(name: str, m) -> None:
    _vec3(name, "force_n", m.force_n)
    _vec3(name, "torque_nm", m.torque_nm)
    _vec3(name, "linear_acceleration_mps2", m.linear_acceleration_mps2)
    _vec3(name, "angular_acceleration_radps2", m.angular_acceleration_radps2)


def _imu(name: str, m) -> None:
    _vec3(name, "angular_velocity_radps", m.angular_velocity_radps)
    _vec3(name, "linear_acceleration_mps2", m.linear_acceleration_mps2)


def _robot_state(name: str, m) -> None:
    if m.HasField("joints"):
        _joint_state(name, m.joints)
    _joints(name, "commanded_position_rad", m.commanded_position_rad, optional=True)
    _enum(name, m.fault, "code")
    if m.fault.step > MAX_STEP:
        _fail(name, "step_range", f"fault step {m.fault.step} is past {MAX_STEP}")


def _gripper_state(name: str, m) -> None:
    _enum(name, m, "phase")
    if not (math.isfinite(m.width_m) and 0.0 <= m.width_m <= MAX_GRIPPER_WIDTH_M):
        _fail(name, "range", f"width_m = {m.width_m} is outside 0 .. {MAX_GRIPPER_WIDTH_M} m")


def _gripper_command(name: str, m) -> None:
    _enum(name, m, "action")


def _pose_request(name: str, m) -> None:
    _enum(name, m, "grasp_type")
    if m.n_frames > MAX_FRAMES_PER_REQUEST:
        _fail(name, "range", f"n_frames = {m.n_frames}, at most {MAX_FRAMES_PER_REQUEST} frames are kept")
    if len(m.exclude_p_w) > MAX_EXCLUDED_POINTS:
        _fail(name, "length", f"{len(m.exclude_p_w)} excluded points, at most {MAX_EXCLUDED_POINTS}")
    for p in m.exclude_p_w:
        _vec3(name, "exclude_p_w", p)
    if not (math.isfinite(m.exclude_radius_m) and 0.0 <= m.exclude_radius_m <= MAX_EXCLUDE_RADIUS_M):
        _fail(name, "range", f"exclude_radius_m = {m.exclude_radius_m} is outside 0 .. {MAX_EXCLUDE_RADIUS_M} m")
    if m.min_frame_stamp_ns > MAX_STAMP_NS:
        _fail(name, "stamp_range", f"min_frame_stamp_ns {m.min_frame_stamp_ns} is past any clock's")


def _pose_result(name: str, m) -> None:
    _enum(name, m, "status")
    _enum(name, m, "grasp_type")
    if m.request_stamp_ns > MAX_STAMP_NS:
        _fail(name, "stamp_range", f"request_stamp_ns {m.request_stamp_ns} is past any clock's")
    _all_finite(name, m)


def _raw_image(name: str, m) -> None:
    if m.width == 0 or m.height == 0 or not m.encoding:
        _fail(name, "image_size", "an image needs a width, a height and an encoding")
    bpp = IMAGE_ENCODINGS.get(m.encoding)
    if bpp is None:
        _fail(name, "image_encoding", f"encoding {m.encoding[:32]!r} is none of Foxglove's")
    if m.width > MAX_IMAGE_SIDE_PX or m.height > MAX_IMAGE_SIDE_PX:
        _fail(name, "image_size", f"{m.width} x {m.height} px is larger than {MAX_IMAGE_SIDE_PX} px a side")
    if m.step < m.width * bpp or m.step % bpp:
        _fail(name, "image_step", f"step {m.step} does not hold {m.width} pixels of {bpp} bytes in whole pixels")
    expected = m.step * m.height
    if len(m.data) != expected:
        _fail(name, "image_size", f"data holds {len(m.data)} bytes, {m.height} rows of step {m.step} need {expected}")


def _camera_calibration(name: str, m) -> None:
    if m.width == 0 or m.height == 0:
        _fail(name, "image_size", "a calibration needs a width and a height")
    _length(name, "K", m.K, (9,))
    _length(name, "R", m.R, (0, 9))
    _length(name, "P", m.P, (0, 12))
    _all_finite(name, m)
    if m.K[0] <= 0.0 or m.K[4] <= 0.0:
        _fail(name, "range", f"focal lengths fx = {m.K[0]}, fy = {m.K[4]} must be positive")


_CHECKS: dict[str, Callable[[str, Message], None]] = {
    "binpick.v1.RobotCommand": _robot_command,
    "binpick.v1.GripperCommand": _gripper_command,
    "binpick.v1.JointState": _joint_state,
    "binpick.v1.Wrench": _wrench,
    "binpick.v1.Imu": _imu,
    "binpick.v1.RobotState": _robot_state,
    "binpick.v1.GripperState": _gripper_state,
    "binpick.v1.GripperPoseRequest": _pose_request,
    "binpick.v1.GripperPoseResult": _pose_result,
    "foxglove.RawImage": _raw_image,
    "foxglove.CameraCalibration": _camera_calibration,
    "foxglove.PoseInFrame": _all_finite,
}


_PLANS: dict[type, tuple[str, Callable | None, Callable | None]] = {}


def _plan(msg_type: type) -> tuple[str, Callable | None, Callable | None]:
    """What to check for a type, worked out once: its name, its stamp check, its own clauses."""
    d = msg_type.DESCRIPTOR
    stamp = _header if "header" in d.fields_by_name else _timestamp if "timestamp" in d.fields_by_name else None
    plan = _PLANS[msg_type] = (d.full_name, stamp, _CHECKS.get(d.full_name))
    return plan


def check(msg: Message) -> None:
    """Raise :class:`MalformedMessage` (with its ``reason``) if ``msg`` breaks its type's contract."""
    name, stamp, specific = _PLANS.get(type(msg)) or _plan(type(msg))
    if stamp is not None:
        stamp(name, msg)
    if specific is not None:
        specific(name, msg)
