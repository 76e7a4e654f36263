"""Hypothesis strategies for every message type of the key space: valid, boundary and corrupted.

``valid(T)`` fills every field of T with a non-default value that keeps T's contract
(:mod:`binpick.contract`); ``boundary(T)`` valid ones at the contract's edges (zero and the
largest stamps, optional arrays empty, the smallest image); ``corrupted(T)`` payloads that must be
refused: random bytes, a valid payload truncated or with a flipped byte, and messages that break
one clause of the contract (a wrong length, a NaN, a stamp past any clock, an unknown enum value,
an image whose step does not match its width).
"""
from __future__ import annotations

import math

from google.protobuf.descriptor import FieldDescriptor
from hypothesis import strategies as st

from binpick import codec, contract, keys
from binpick.msgs.v1 import stats_pb2

F = FieldDescriptor
_FLOAT = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e6, max_value=1e6).filter(lambda x: x != 0.0)
_FLOAT32 = st.floats(allow_nan=False, allow_infinity=False, width=32, min_value=-1e6, max_value=1e6).filter(lambda x: x != 0.0)
_SCALARS = {
    F.TYPE_DOUBLE: _FLOAT,
    F.TYPE_FLOAT: _FLOAT32,
    F.TYPE_INT32: st.integers(-(2**31), 2**31 - 1).filter(bool),
    F.TYPE_SINT32: st.integers(-(2**31), 2**31 - 1).filter(bool),
    F.TYPE_SFIXED32: st.integers(-(2**31), 2**31 - 1).filter(bool),
    F.TYPE_INT64: st.integers(-(2**63), 2**63 - 1).filter(bool),
    F.TYPE_SINT64: st.integers(-(2**63), 2**63 - 1).filter(bool),
    F.TYPE_SFIXED64: st.integers(-(2**63), 2**63 - 1).filter(bool),
    F.TYPE_UINT32: st.integers(1, 2**32 - 1),
    F.TYPE_FIXED32: st.integers(1, 2**32 - 1),
    F.TYPE_UINT64: st.integers(1, 2**64 - 1),
    F.TYPE_FIXED64: st.integers(1, 2**64 - 1),
    F.TYPE_BOOL: st.just(True),
    F.TYPE_STRING: st.text(min_size=1, max_size=8),
    F.TYPE_BYTES: st.binary(min_size=1, max_size=16),
}
JOINT_ARRAYS = {"position_rad", "velocity_radps", "acceleration_radps2", "effort_nm", "commanded_position_rad"}
_LENGTHS = {"K": 9, "R": 9, "P": 12, **{name: 6 for name in JOINT_ARRAYS}}

TYPES = sorted({t.msg_type for t in keys.TOPICS} | {stats_pb2.ServiceStats}, key=lambda t: t.DESCRIPTOR.full_name)


def _value(draw, field: FieldDescriptor):
    """A non-default value of ``field`` within the contract."""
    name = field.name
    if name == "nanos":  # google.protobuf.Timestamp / Duration: a valid nanosecond count
        return draw(st.integers(1, 999_999_999))
    if name == "seconds" and field.containing_type.full_name == "google.protobuf.Timestamp":
        return draw(st.integers(1, contract.MAX_STAMP_NS // 1_000_000_000 - 1))
    if field.type == F.TYPE_UINT64 and (name.endswith("stamp_ns") or name.endswith("stamps_ns")):
        return draw(st.integers(1, contract.MAX_STAMP_NS))
    if field.type == F.TYPE_UINT64 and name == "step":
        return draw(st.integers(1, contract.MAX_STEP))
    if name == "n_frames":
        return draw(st.integers(1, contract.MAX_FRAMES_PER_REQUEST))
    if name in ("width_m", "exclude_radius_m"):
        return draw(st.floats(1e-4, 1.0))
    if field.type == F.TYPE_ENUM:
        values = [v.number for v in field.enum_type.values if v.number != 0]
        return draw(st.sampled_from(values)) if values else 0
    return draw(_SCALARS[field.type])


def fill(draw, msg) -> None:
    """Set every field of ``msg`` (one member per oneof) to a non-default value within its contract."""
    seen_oneofs = set()
    for field in msg.DESCRIPTOR.fields:
        oneof = field.containing_oneof
        if oneof is not None:
            if oneof.name in seen_oneofs:
                continue
            seen_oneofs.add(oneof.name)
        if field.message_type is not None and field.message_type.GetOptions().map_entry:
            key_field, value_field = field.message_type.fields_by_name["key"], field.message_type.fields_by_name["value"]
            target = getattr(msg, field.name)
            for _ in range(draw(st.integers(1, 2))):
                k = _value(draw, key_field)
                if value_field.message_type is not None:
                    fill(draw, target[k])
                else:
                    target[k] = _value(draw, value_field)
        elif field.is_repeated:
            target = getattr(msg, field.name)
            n = _LENGTHS.get(field.name) or draw(st.integers(1, 2))
            for _ in range(n):
                if field.message_type is not None:
                    fill(draw, target.add())
                else:
                    target.append(_value(draw, field))
        elif field.message_type is not None:
            fill(draw, getattr(msg, field.name))
        else:
            setattr(msg, field.name, _value(draw, field))
    name = msg.DESCRIPTOR.full_name
    if name == "foxglove.RawImage":  # a buffer of the stated size
        msg.height = draw(st.integers(1, 4))
        msg.width = draw(st.integers(1, 4))
        msg.step = 2 * msg.width + 2 * draw(st.integers(0, 2))  # rows may be padded, in whole pixels
        msg.encoding = "16UC1"
        msg.data = draw(st.binary(min_size=msg.step * msg.height, max_size=msg.step * msg.height))
    elif name == "foxglove.CameraCalibration":
        msg.K[0], msg.K[4] = abs(msg.K[0]), abs(msg.K[4])


@st.composite
def valid(draw, msg_type):
    msg = msg_type()
    fill(draw, msg)
    return msg


@st.composite
def boundary(draw, msg_type):
    """A valid message at an edge of its contract."""
    msg = draw(valid(msg_type))
    fields = msg.DESCRIPTOR.fields_by_name
    edge = draw(st.sampled_from(("zero_stamp", "max_stamp", "empty_optional", "smallest_image")))
    if edge in ("zero_stamp", "max_stamp"):
        stamp = 0 if edge == "zero_stamp" else contract.MAX_STAMP_NS
        if "header" in fields:
            msg.header.stamp_ns = stamp
            msg.header.step = 0 if edge == "zero_stamp" else contract.MAX_STEP
        elif "timestamp" in fields:
            codec.set_stamp_ns(msg, stamp)
    elif edge == "empty_optional":
        for name in ("velocity_radps", "acceleration_radps2", "effort_nm", "commanded_position_rad", "exclude_p_w", "R", "P"):
            if name in fields and not (name == "velocity_radps" and msg.DESCRIPTOR.full_name == "binpick.v1.JointState"):
                msg.ClearField(name)
    elif edge == "smallest_image" and msg.DESCRIPTOR.full_name == "foxglove.RawImage":
        msg.width = msg.height = 1
        msg.encoding, msg.step, msg.data = "mono8", 1, b"\x00"
    return msg


def _break_contract(draw, msg) -> bool:
    """Break one clause of ``msg``'s contract in place; False if the type has none of these clauses."""
    name = msg.DESCRIPTOR.full_name
    fields = msg.DESCRIPTOR.fields_by_name
    choices = []
    if "header" in fields:
        choices += ["stamp", "no_header"]
    elif "timestamp" in fields:
        choices += ["stamp", "nanos"]
    if JOINT_ARRAYS & set(fields) and name != "binpick.v1.RobotState":
        choices += ["length", "nan"]
    if name in ("binpick.v1.Wrench", "binpick.v1.Imu", "foxglove.PoseInFrame", "binpick.v1.GripperPoseResult"):
        choices += ["nan"]
    if name in ("binpick.v1.GripperCommand", "binpick.v1.GripperState", "binpick.v1.GripperPoseRequest"):
        choices += ["enum"]
    if name == "foxglove.RawImage":
        choices += ["odd_step", "encoding"]
    if not choices:
        return False
    how = draw(st.sampled_from(choices))
    if how == "stamp":
        big = draw(st.integers(contract.MAX_STAMP_NS + 1, 2**64 - 1))
        if "header" in fields:
            msg.header.stamp_ns = big
        else:
            msg.timestamp.seconds = min(big // 1_000_000_000 + 1, 2**63 - 1)
    elif how == "no_header":
        msg.ClearField("header")
    elif how == "nanos":
        msg.timestamp.nanos = draw(st.sampled_from((-1, 1_000_000_000, 2**31 - 1)))
    elif how == "length":
        array = getattr(msg, "position_rad")
        n = draw(st.sampled_from((0, 1, 3, 5, 7, 12)))
        del array[:]
        array.extend([0.1] * n)
    elif how == "nan":
        bad = draw(st.sampled_from((math.nan, math.inf, -math.inf)))
        if "position_rad" in fields:
            msg.position_rad[draw(st.integers(0, len(msg.position_rad) - 1))] = bad
        elif name == "binpick.v1.Wrench":
            msg.force_n.y = bad
        elif name == "binpick.v1.Imu":
            msg.angular_velocity_radps.z = bad
        elif name == "foxglove.PoseInFrame":
            msg.pose.position.x = bad
        else:
            msg.approach_depth_m = bad
    elif how == "enum":
        field = {"binpick.v1.GripperCommand": "action", "binpick.v1.GripperState": "phase",
                 "binpick.v1.GripperPoseRequest": "grasp_type"}[name]
        setattr(msg, field, draw(st.integers(4, 2**31 - 1)))
    elif how == "odd_step":
        msg.step = 2 * msg.width + 1
        msg.data = bytes(msg.step * msg.height)
    elif how == "encoding":
        msg.encoding = draw(st.text(min_size=1, max_size=6).filter(lambda e: e not in contract.IMAGE_ENCODINGS))
    return True


@st.composite
def broken(draw, msg_type):
    """A message of ``msg_type`` that parses but breaks one clause of its contract (None if it has none)."""
    msg = draw(valid(msg_type))
    return codec.encode(msg) if _break_contract(draw, msg) else None


@st.composite
def corrupted(draw, msg_type):
    """Bytes that must not decode as ``msg_type`` (or a message whose contract is broken)."""
    kind = draw(st.sampled_from(("random", "truncated", "flipped", "contract")))
    if kind == "random":
        return draw(st.binary(min_size=1, max_size=256))
    msg = draw(valid(msg_type))
    if kind == "contract" and _break_contract(draw, msg):
        return codec.encode(msg)
    payload = codec.encode(msg)
    if kind == "truncated" or len(payload) < 2:
        return payload[: draw(st.integers(0, max(0, len(payload) - 1)))]
    i = draw(st.integers(0, len(payload) - 1))
    return payload[:i] + bytes([payload[i] ^ draw(st.integers(1, 255))]) + payload[i + 1:]


@st.composite
def any_payload(draw, msg_type):
    """A payload of any of the three classes, as a fuzzing client sends them."""
    cls = draw(st.sampled_from(("valid", "boundary", "corrupted")))
    if cls == "corrupted":
        return draw(corrupted(msg_type))
    return codec.encode(draw(valid(msg_type) if cls == "valid" else boundary(msg_type)))


class _Bytes:
    def __init__(self, data: bytes):
        self._data = data

    def to_bytes(self) -> bytes:
        return self._data


class FakeSample:
    """What a service's subscriber gets from Zenoh, for driving its decode-and-handle path in process."""

    def __init__(self, key: str, payload: bytes, attachment: bytes | None = None):
        self.key_expr = key
        self.payload = _Bytes(payload)
        self.attachment = None if attachment is None else _Bytes(attachment)
