"""Codec round trips for every message of the key space, every field filled with a non-default value."""
from __future__ import annotations

import pytest
from google.protobuf.descriptor import FieldDescriptor
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from binpick import codec, keys
from binpick.errors import MalformedMessage
from binpick.msgs.v1 import sensors_pb2, stats_pb2
from binpick.service.stats import Stats
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

F = FieldDescriptor
_FLOAT = st.floats(allow_nan=False, allow_infinity=False, width=64).filter(lambda x: x != 0.0)
_FLOAT32 = st.floats(allow_nan=False, allow_infinity=False, width=32).filter(lambda x: x != 0.0)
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


def _value(draw, field: FieldDescriptor):
    if field.name == "nanos":  # google.protobuf.Timestamp / Duration: a valid nanosecond count
        return draw(st.integers(1, 999_999_999))
    if field.type == F.TYPE_ENUM:
        values = [v.number for v in field.enum_type.values if v.number != 0]
        return draw(st.sampled_from(values)) if values else 0
    return draw(_SCALARS[field.type])


def fill(draw, msg) -> None:
    """Set every field of ``msg`` (one member per oneof) to a non-default value, recursively."""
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
            for _ in range(draw(st.integers(1, 2))):
                if field.message_type is not None:
                    fill(draw, target.add())
                else:
                    target.append(_value(draw, field))
        elif field.message_type is not None:
            fill(draw, getattr(msg, field.name))
        else:
            setattr(msg, field.name, _value(draw, field))
    if msg.DESCRIPTOR.full_name == "foxglove.RawImage":  # a buffer of the stated size, as the codec checks
        msg.height = draw(st.integers(1, 4))
        msg.width = draw(st.integers(1, 4))
        msg.step = 2 * msg.width
        msg.encoding = "16UC1"
        msg.data = draw(st.binary(min_size=msg.step * msg.height, max_size=msg.step * msg.height))


def assert_all_set(msg, path: str = "") -> None:
    """Every field holds a non-default value (or, for a oneof, exactly one member does)."""
    set_names = {f.name for f, _ in msg.ListFields()}
    for field in msg.DESCRIPTOR.fields:
        oneof = field.containing_oneof
        if oneof is not None:
            assert msg.WhichOneof(oneof.name) is not None, f"{path}{oneof.name} unset"
            continue
        assert field.name in set_names, f"{path}{field.name} has its default value"
        if field.message_type is not None and not field.message_type.GetOptions().map_entry:
            children = getattr(msg, field.name)
            for child in children if field.is_repeated else [children]:
                assert_all_set(child, f"{path}{field.name}.")


@st.composite
def filled(draw, msg_type):
    msg = msg_type()
    fill(draw, msg)
    return msg


TYPES = sorted({t.msg_type for t in keys.TOPICS} | {stats_pb2.ServiceStats}, key=lambda t: t.DESCRIPTOR.full_name)


def test_every_topic_has_a_type_in_the_round_trip():
    assert len(keys.TOPICS) >= 20
    assert {t.msg_type for t in keys.TOPICS} <= set(TYPES)


@pytest.mark.parametrize("msg_type", TYPES, ids=lambda t: t.DESCRIPTOR.full_name)
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_round_trip_every_field(msg_type, data):
    msg = data.draw(filled(msg_type))
    assert_all_set(msg)
    payload = codec.encode(msg)
    back = codec.decode(msg_type, payload)
    assert back == msg
    assert codec.encode(back) == payload  # deterministic serialisation: same bytes again


@given(stamp=st.integers(0, 2**63 - 1))
def test_stamp_round_trip_header_and_foxglove_timestamp(stamp):
    wrench = sensors_pb2.Wrench()
    image = RawImage(width=1, height=1, step=2, encoding="16UC1", data=b"\x00\x00")  # an image needs a size
    for msg in (wrench, image):
        codec.set_stamp_ns(msg, stamp)
        assert codec.stamp_ns(codec.decode(type(msg), codec.encode(msg))) == stamp


def test_stats_message_from_a_service_round_trips():
    stats = Stats("probe")
    stats.count("received", 41)
    stats.count("received")
    stats.set_value("rate_hz", 499.5)
    for ms in (1.0, 2.0, 3.0, 4.0):
        stats.latency("loop").add(ms)
    msg = stats.to_msg(stamp_ns=2_000_000, uptime_s=3.5, extra_counters={"dropped_malformed": 2})
    back = codec.decode(stats_pb2.ServiceStats, codec.encode(msg))
    assert back.service == "probe" and back.header.stamp_ns == 2_000_000 and back.uptime_s == 3.5
    assert dict(back.counters) == {"received": 42, "dropped_malformed": 2}
    assert dict(back.values) == {"rate_hz": 499.5}
    (loop,) = back.latencies
    assert (loop.name, loop.count, loop.p50_ms, loop.max_ms) == ("loop", 4, 2.5, 4.0)


def test_decode_rejects_what_cannot_be_used():
    with pytest.raises(MalformedMessage, match="cannot parse"):
        codec.decode(sensors_pb2.Wrench, b"\x0a\xff")
    with pytest.raises(MalformedMessage, match="no header"):
        codec.decode(sensors_pb2.Wrench, codec.encode(sensors_pb2.Wrench(force_n={"x": 1.0})))
    image = RawImage(width=4, height=2, step=8, encoding="16UC1", data=b"\0" * 15)
    image.timestamp.seconds = 1
    with pytest.raises(MalformedMessage, match="15 bytes"):
        codec.decode(RawImage, codec.encode(image))
