"""Codec round trips for every message of the key space, every field filled with a non-default value."""
from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from binpick import codec, contract, keys
from binpick.errors import MalformedMessage
from binpick.msgs.v1 import sensors_pb2, stats_pb2
from binpick.service.stats import Stats
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from support.messages import TYPES, valid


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


def test_every_topic_has_a_type_in_the_round_trip():
    assert len(keys.TOPICS) >= 20
    assert {t.msg_type for t in keys.TOPICS} <= set(TYPES)


@pytest.mark.parametrize("msg_type", TYPES, ids=lambda t: t.DESCRIPTOR.full_name)
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_round_trip_every_field(msg_type, data):
    msg = data.draw(valid(msg_type))
    assert_all_set(msg)
    payload = codec.encode(msg)
    back = codec.decode(msg_type, payload)
    assert back == msg
    assert codec.encode(back) == payload  # deterministic serialisation: same bytes again


@given(stamp=st.integers(0, contract.MAX_STAMP_NS))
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
