"""Malformed payloads on typed keys are counted, logged once and dropped; good ones keep flowing."""
from __future__ import annotations

import time

import pytest
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from binpick import codec, keys
from binpick.errors import MalformedMessage
from binpick.launch.probe import probe_wrench
from binpick.msgs.v1 import cycle_pb2, sensors_pb2, stats_pb2
from binpick.transport import DropCounter, TypedPublisher, TypedSubscriber, close_session, get, open_session

from conftest import run_binpick
from support.probes import probe_cmd, running, wait_ready, wait_until

CELL = "badcell"
N_GOOD = 20


def _image(n_bytes: int) -> RawImage:
    image = RawImage(width=4, height=2, step=8, encoding="16UC1", frame_id="kinect", data=bytes(range(n_bytes)))
    image.timestamp.seconds = 1
    return image


def _child_counters(session, service: str) -> dict[str, int]:
    for reply in get(session, keys.stats_key(service, CELL), timeout_s=2.0):
        if reply.ok is not None:
            return dict(codec.decode(stats_pb2.ServiceStats, reply.ok.payload.to_bytes()).counters)
    return {}


def test_malformed_payloads_counted_and_dropped_in_this_process_and_in_a_service(zenoh_router, peer_session, peer_settings):
    wrench_key, depth_key = keys.JR3_WRENCH.key(CELL), keys.KINECT_DEPTH.key(CELL)
    drops = DropCounter()
    wrenches = TypedSubscriber(peer_session, wrench_key, keys.JR3_WRENCH, drops=drops)
    images = TypedSubscriber(peer_session, depth_key, keys.KINECT_DEPTH, drops=drops)
    pub_session = open_session(peer_settings)  # a second session: samples cross the router, as between processes
    try:
        wrench_pub = TypedPublisher(pub_session, keys.JR3_WRENCH, CELL)
        depth_pub = TypedPublisher(pub_session, keys.KINECT_DEPTH, CELL)
        with running(probe_cmd("listener", zenoh_router, CELL, "--subscribe")) as child:
            wait_ready(child)
            # Warm up until both this process and the child receive wrenches from this publisher.
            deadline = time.monotonic() + 10.0
            while not (wrenches.received and _child_counters(pub_session, "listener").get("received", 0)):
                assert time.monotonic() < deadline, "warm-up wrenches never arrived"
                wrench_pub.put(probe_wrench(0))
                time.sleep(0.1)
            time.sleep(0.3)
            baseline = _child_counters(pub_session, "listener").get("received", 0)
            wrenches.drain()

            # Through the same declared publishers (same QoS, so the order on the wire is kept):
            wrench_pub.put_raw(b"\x0a\xff\x01")  # garbage: a length prefix that runs past the end
            event = cycle_pb2.CycleEvent(cycle=7, phase="grasp")
            event.header.stamp_ns = 5
            wrench_pub.put_raw(codec.encode(event))  # a valid message of the wrong type
            depth_pub.put_raw(codec.encode(_image(15)))  # a RawImage whose data is one byte short
            for i in range(N_GOOD):
                wrench_pub.put(probe_wrench(100 + i))
            depth_pub.put(_image(16))

            good = [wrenches.get(timeout_s=5.0) for _ in range(N_GOOD)]
            assert all(r is not None for r in good), "good wrenches after the malformed ones did not all arrive"
            assert [r.msg.force_n.x for r in good] == [0.5 * (100 + i) for i in range(N_GOOD)]
            image = images.get(timeout_s=5.0)
            assert image is not None and image.msg.data == bytes(range(16))
            assert drops.by_key == {wrench_key: 2, depth_key: 1}
            assert drops.total == 3

            # The service counted the same two on its wrench subscriber and answers them on its stats key.
            assert wait_until(lambda: _child_counters(pub_session, "listener").get("received", 0) == baseline + N_GOOD, 5.0)
            counters = _child_counters(pub_session, "listener")
            assert counters["dropped_malformed"] == 2
            assert counters[f"dropped_malformed/{wrench_key}"] == 2
            status = run_binpick("status", "--cell", CELL, "--zenoh-mode", "client", "--connect", zenoh_router, timeout=30)
            assert child.poll() is None
        assert "listener" in status.stdout.splitlines()
        assert "  dropped_malformed: 2" in status.stdout.splitlines()
        assert f"  received: {baseline + N_GOOD}" in status.stdout.splitlines()
    finally:
        close_session(pub_session)


def test_a_wrench_on_the_depth_key_is_not_an_image():
    wrench = sensors_pb2.Wrench(force_n={"x": 1.0}, torque_nm={"z": -2.0})
    wrench.header.stamp_ns, wrench.header.frame_id = 2_000_000, "S"
    with pytest.raises(MalformedMessage):
        codec.decode(RawImage, codec.encode(wrench))
